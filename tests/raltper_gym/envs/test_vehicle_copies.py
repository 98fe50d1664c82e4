"""The vehicle envs copy and pickle mid-episode, rendered or not, and the copies go on
identically (probe f)."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the ids)

COPIERS: dict[str, Callable[[gym.Env], gym.Env]] = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
}


@pytest.mark.parametrize("env_id", ["RaltperHighway-v0", "RaltperParking-v0"])
@pytest.mark.parametrize("how", sorted(COPIERS))
@pytest.mark.parametrize("rendered", [False, True])
def test_a_vehicle_env_copies_mid_episode(
    env_id: str, how: str, rendered: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Both failed (TypeError: cannot pickle 'module' object: the env kept the highway_env
    module as an attribute); once rendered, pickling failed on highway-env's pygame viewer."""
    pytest.importorskip("highway_env")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.make(env_id, render_mode="rgb_array" if rendered else None)
    env.reset(seed=0)
    if rendered:
        env.render()
    for _ in range(3):
        env.step(np.array([0.5, 0.05], dtype=np.float32))
    other = COPIERS[how](env)
    for _ in range(5):
        action = np.array([0.3, -0.05], dtype=np.float32)
        obs, reward, term, trunc, info = env.step(action)
        obs2, reward2, term2, trunc2, info2 = other.step(action)
        assert obs.keys() == obs2.keys()
        for key in obs:
            assert np.array_equal(obs[key], obs2[key]), key
        assert (reward, term, trunc) == (reward2, term2, trunc2)
        assert info["clearance"] == info2["clearance"]
        if term or trunc:
            break
    if rendered:  # the copy draws its own frames, the same ones
        assert np.array_equal(other.render(), env.render())
    env.close()
    other.close()
