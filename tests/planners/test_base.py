"""What every planner policy shares (:mod:`planners.base`): ``predict``'s episode starts."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import make_policy


def test_episode_start_takes_one_bool_for_one_env() -> None:
    """A single env's ``episode_start`` may be one bool (True, ``np.bool_``, a 0-d array) as
    well as SB3's one-flag array; it raised "'bool' object is not subscriptable" and an
    IndexError."""
    env = gym.make("RaltperLane-v0")
    obs, _ = env.reset(seed=0)
    reference = make_policy("astar", env).predict(obs, episode_start=np.array([True]))[0]
    for flag in (True, np.bool_(True), np.array(True), [1]):
        action = make_policy("astar", env).predict(obs, episode_start=flag)[0]
        np.testing.assert_array_equal(action, reference)


@pytest.mark.parametrize(
    ("flags", "error", "message"),
    [
        ([True, False], ValueError, "2 flags for a policy of 1 envs"),
        ([], ValueError, "0 flags"),
        (["yes"], TypeError, "episode_start must be bools"),
    ],
)
def test_episode_start_of_another_count_is_refused(
    flags: Any, error: type[Exception], message: str
) -> None:
    # [True, False] for a one-env policy was accepted, its second flag ignored
    env = gym.make("RaltperLane-v0")
    obs, _ = env.reset(seed=0)
    with pytest.raises(error, match=message):
        make_policy("astar", env).predict(obs, episode_start=flags)
