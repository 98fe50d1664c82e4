"""ShieldedPolicy: RALTPER keeps safe proposals and replaces the others."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import RaltperPolicy, make_policy
from planners.rl import ShieldedPolicy
from tests.planners.rl.tiny import LANE, OBS


class Constant:
    """An 'agent' that always proposes the same action (SB3's predict)."""

    def __init__(self, action: tuple[float, float], n_envs: int = 1) -> None:
        self.action = np.asarray(action, dtype=np.float32)
        self.n_envs = n_envs

    def reset(self) -> None:
        pass

    def predict(
        self,
        obs: dict[str, np.ndarray],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        batched = np.asarray(obs["ego"]).ndim == 2
        return (np.tile(self.action, (self.n_envs, 1)) if batched else self.action), state


def _episode(policy: Any, env: gym.Env, seed: int) -> tuple[list[dict[str, Any]], list[dict]]:
    obs, _ = env.reset(seed=seed)
    policy.reset()
    infos, last = [], []
    start = np.ones(1, dtype=bool)
    done = False
    while not done:
        action, _ = policy.predict(obs, None, start, True)
        start = np.zeros(1, dtype=bool)
        last.append(dict(getattr(policy, "last_info", [{}])[0]))
        obs, _, term, trunc, info = env.step(action)
        infos.append(info)
        done = term or trunc
    return infos, last


def test_the_shield_stops_an_agent_that_drives_into_the_pedestrian() -> None:
    env = gym.make(LANE, config={"max_steps": 100}, max_episode_steps=100)
    reckless = Constant((2.0, 0.0))  # full speed along the lane centre
    infos, _ = _episode(reckless, env, seed=0)
    assert infos[-1]["collision"]  # unshielded: it hits the pedestrian
    shielded = ShieldedPolicy(reckless, RaltperPolicy.from_env(env))
    infos, last = _episode(shielded, env, seed=0)
    assert not any(i["collision"] for i in infos)
    intervened = [x["intervened"] for x in last]
    assert any(intervened) and not all(intervened)  # kept early on, replaced near the walker
    assert shielded.stats()[0]["interventions"] == sum(intervened)
    assert all(np.array_equal(x["proposal"], reckless.action) for x in last)
    kept = [x for x in last if not x["intervened"]]
    assert all(x["decision"] == "proposal" for x in kept)


def test_a_safe_proposal_is_kept_unchanged() -> None:
    """Slow driving far behind the walker: kept, once the planner's tracker has the few
    measurements it verifies with (the first steps after a reset are the planner's own)."""
    env = gym.make(LANE, config={"max_steps": 20}, max_episode_steps=20)
    careful = Constant((0.5, 0.0))
    shielded = ShieldedPolicy(careful, RaltperPolicy.from_env(env))
    obs, _ = env.reset(seed=1)
    shielded.reset()
    replaced = 0
    for k in range(20):
        action, _ = shielded.predict(obs, None, np.array([k == 0]), True)
        if k >= 5:
            np.testing.assert_allclose(action, careful.action, atol=1e-6)
            assert not shielded.last_info[0]["intervened"]
        replaced += bool(shielded.last_info[0]["intervened"])
        obs, *_ = env.step(action)
    assert shielded.stats()[0]["interventions"] == replaced <= 5


def test_shielded_names_build_on_the_env_with_its_preset(tiny_models: dict[str, Path]) -> None:
    pytest.importorskip("stable_baselines3")
    env = gym.make(LANE, config={"observation": OBS})
    policy = make_policy(f"shielded:ppo:{tiny_models['dict']}", env, config={"alpha": 0.05})
    assert isinstance(policy, ShieldedPolicy)
    assert policy.shield.config.alpha == 0.05 and policy.shield.preset == "paper"
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, None, np.ones(1, dtype=bool), True)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))
    assert "intervened" in policy.last_info[0] and "proposal" in policy.last_info[0]
    with pytest.raises(ValueError, match="does not produce"):
        make_policy(f"shielded:ppo:{tiny_models['dict']}", gym.make(LANE))
