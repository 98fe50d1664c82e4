"""What every env shares (:mod:`raltper_gym.envs.common`): presets, action checks, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from raltper_gym.envs.common import CommonEnvMixin, check_action
from raltper_gym.envs.lane import LaneEnv
from raltper_gym.envs.open_area import OpenAreaEnv


def test_planner_preset_names() -> None:
    assert CommonEnvMixin.planner_preset == "paper"
    assert LaneEnv.planner_preset == "paper" and OpenAreaEnv.planner_preset == "paper"
    pytest.importorskip("highway_env")
    from raltper_gym.envs.highway import HighwayEnv
    from raltper_gym.envs.parking import ParkingEnv

    assert HighwayEnv.planner_preset == "highway"
    assert ParkingEnv.planner_preset == "parking"
    assert gym.make("RaltperParking-v0").unwrapped.planner_preset == "parking"


def test_check_action() -> None:
    box = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    a = check_action([0.5, 3.0], box)  # out of range is the env's to clip, not an error
    assert a.dtype == np.float64 and a.tolist() == [0.5, 3.0]
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        check_action(np.zeros(3), box)
    with pytest.raises(ValueError, match="finite"):
        check_action([np.nan, 0.0], box)
    with pytest.raises(ValueError, match="numeric"):
        check_action(["a", "b"], box)


def test_render_without_render_mode_warns_and_returns_none() -> None:
    env = gym.make("RaltperLane-v0").unwrapped
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    with pytest.raises(ValueError, match="render_mode must be one of"):
        gym.make("RaltperLane-v0", render_mode="video")
