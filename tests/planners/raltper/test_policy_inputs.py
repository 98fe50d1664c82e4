"""The policy's input check: an observation of another env, or with keys missing, is refused
at the first ``predict`` with a message that names what does not match."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import RaltperPolicy
from planners.raltper.planner import STATS_KEYS


def test_open_area_observations_given_to_a_lane_policy() -> None:
    policy = RaltperPolicy.from_env(gym.make("RaltperLane-v0"))
    obs, _ = gym.make("RaltperOpenArea-v0").reset(seed=0)
    with pytest.raises(ValueError, match="does not match the env this policy was built for"):
        policy.predict(obs)


def test_lane_observations_given_to_an_open_area_policy() -> None:
    policy = RaltperPolicy.from_env(gym.make("RaltperOpenArea-v0"))
    obs, _ = gym.make("RaltperLane-v0").reset(seed=0)
    with pytest.raises(ValueError, match=r"goal .* outside the scenario's drivable area"):
        policy.predict(obs)


def test_highway_observations_given_to_a_lane_policy() -> None:
    pytest.importorskip("highway_env")
    policy = RaltperPolicy.from_env(gym.make("RaltperLane-v0"))
    obs, _ = gym.make("RaltperHighway-v0").reset(seed=0)
    with pytest.raises(ValueError, match=r"'ego' has shape \(4,\), expected \(3,\)"):
        policy.predict(obs)


def test_missing_keys_are_named() -> None:
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"lacks key.*'goal', 'obstacles', 'obstacles_mask'"):
        policy.predict({"ego": obs["ego"]})


def test_its_own_observations_pass_batched_or_not() -> None:
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == (2,) and np.all(np.isfinite(action))
    with pytest.raises(ValueError, match="built for 1 envs, got 2"):
        policy.predict({k: np.stack([v, v]) for k, v in obs.items()})


def test_filter_names_bad_proposals() -> None:
    """A NaN proposal used to be reported as "pose must be finite", a (1, 3) one as a numpy
    broadcast error."""
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"proposals must be finite, got \[nan, 0\.0\]"):
        policy.filter(obs, np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"one action of 2 controls per env \(1\).*got \(1, 3\)"):
        policy.filter(obs, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="proposals must be numeric"):
        policy.filter(obs, "go")  # type: ignore[arg-type]
    action = policy.filter(obs, np.array([[50.0, 9.0]]))  # clipped to the box, as the env does
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))


def test_a_long_env_step_is_not_taken_for_a_reset() -> None:
    """The pose-jump test of a reset the caller did not report bounds a step by the model's
    top speed over the env's dt: with NMPCConfig's default dt (0.1 s) instead, an env at
    dt = 0.6 s moved farther than that in one step and its episode was restarted every few
    steps (trackers, path and warm start dropped)."""
    env = gym.make("RaltperLane-v0", config={"dt": 0.6})
    obs, _ = env.reset(seed=0)
    policy = RaltperPolicy.from_env(env, {"horizon": 10})
    assert policy.stats() == [dict.fromkeys(STATS_KEYS, 0)]  # before the first predict too
    starts: list[bool] = []
    real = policy._planner

    def spy(index: int, new_episode: bool) -> Any:
        starts.append(new_episode)
        return real(index, new_episode)

    policy._planner = spy  # type: ignore[method-assign]
    for _ in range(8):
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    assert obs["ego"][0] > 1.5  # it drove (≥ 0.6 m a step at full speed)
    assert not any(starts)
