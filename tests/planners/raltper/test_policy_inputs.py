"""The policy's input check: an observation of another env, or with keys missing, is refused
at the first ``predict`` with a message that names what does not match."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import RaltperPolicy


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
