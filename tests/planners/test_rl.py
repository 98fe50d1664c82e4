"""Shipped SB3 agents load and act (their recorded metrics: tests/raltper_eval/test_agents.py)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401

pytest.importorskip("stable_baselines3")

from planners import make_policy
from planners.rl import pretrained_path

SHIPPED = [(a, e) for a in ("ppo", "sac") for e in ("RaltperLane-v0", "RaltperOpenArea-v0")]


def _shipped() -> list[tuple[str, str]]:
    """The (algo, env) pairs whose model ships (SAC may be missing; see the issue note)."""
    out = []
    for algo, env_id in SHIPPED:
        try:
            pretrained_path(algo, env_id)
        except FileNotFoundError:
            continue
        out.append((algo, env_id))
    return out


def test_at_least_the_ppo_models_ship() -> None:
    assert ("ppo", "RaltperLane-v0") in _shipped()
    assert ("ppo", "RaltperOpenArea-v0") in _shipped()


@pytest.mark.parametrize(("algo", "env_id"), _shipped())
def test_pretrained_loads_and_acts(algo: str, env_id: str) -> None:
    env = gym.make(env_id)
    policy = make_policy(algo, env)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, deterministic=True)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))
    record = json.loads(pretrained_path(algo, env_id).with_suffix(".json").read_text())
    assert record["algo"] == algo and record["env"] == env_id
    assert record["command"][:2] == ["raltper", "train"]
    assert {"seed", "timesteps", "versions"} <= record.keys()


def test_missing_model_names_the_fix(tmp_path: Path) -> None:
    env = gym.make("RaltperLane-v0")
    with pytest.raises(FileNotFoundError, match="not found"):
        make_policy(f"ppo:{tmp_path / 'none.zip'}", env)
