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


def test_has_dynamic_obstacles_reads_the_config() -> None:
    """Walkers or cars, per class and config, without building an env."""
    from raltper_gym import env_class

    def dynamic(env_id: str, config: dict[str, object] | None = None) -> bool:
        cls = env_class(env_id)
        assert isinstance(cls, type) and issubclass(cls, CommonEnvMixin)
        return cls.has_dynamic_obstacles(config)

    for env_id in ("RaltperLane-v0", "RaltperCrossing-v0", "RaltperOpenAreaDynamic-v0"):
        assert dynamic(env_id)
    assert not dynamic("RaltperOpenArea-v0")
    pytest.importorskip("highway_env")
    assert dynamic("RaltperHighway-v0") and not dynamic("RaltperParking-v0")
    assert not dynamic("RaltperHighway-v0", {"vehicles_count": 0})
    with pytest.raises(ValueError, match="vehicles_cont"):
        dynamic("RaltperHighway-v0", {"vehicles_cont": 0})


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


def _run_out(env: gym.Env) -> int:  # type: ignore[type-arg]
    steps = 0
    while True:
        steps += 1
        *_, terminated, truncated, _ = env.step(np.zeros(2))
        if terminated or truncated:
            return steps


@pytest.mark.parametrize("env_id", ["RaltperLane-v0", "RaltperLaneCrowd-v0"])
def test_episode_count_counts_resets(env_id: str) -> None:
    env = gym.make(env_id, config={"max_steps": 3}, max_episode_steps=3)
    assert env.unwrapped.episode_count == 0
    for n in (1, 2, 3):
        env.reset(seed=n)
        assert env.unwrapped.episode_count == n
        _run_out(env)
        assert env.unwrapped.episode_count == n  # steps do not count


def test_a_registration_time_limit_below_max_steps_is_named_once() -> None:
    # the env cannot see gym.make's TimeLimit; the warning used to read spec.max_episode_steps
    # of the unwrapped env, which Gymnasium leaves at None, so it never fired
    env = gym.make("RaltperLane-v0", config={"max_steps": 500})  # TimeLimit: 300 steps
    env.reset(seed=0)
    assert _run_out(env) == 300
    with pytest.warns(UserWarning, match=r"stopped after 300 steps.*max_episode_steps=500"):
        env.reset(seed=1)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _run_out(env)
        env.reset(seed=2)  # once
        long = gym.make("RaltperLane-v0", config={"max_steps": 500}, max_episode_steps=500)
        long.reset(seed=0)
        assert _run_out(long) == 500
        long.reset(seed=1)  # the env ended its own episode: nothing to say


def test_an_env_that_has_rendered_pickles_and_copies() -> None:
    import copy
    import pickle

    env = gym.make("RaltperOpenAreaDynamic-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    for other in copies:
        assert np.array_equal(other.render(), frame)  # draws its own frames
        assert other.unwrapped.episode_count == 1
    action = np.array([0.5, 0.1])
    obs = env.step(action)[0]
    for other in copies:  # the same episode goes on in the copies
        assert all(np.array_equal(obs[k], v) for k, v in other.step(action)[0].items())
    env.close()


def test_an_overlay_without_ellipses() -> None:
    env = gym.make("RaltperLane-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.unwrapped.set_render_overlay(np.zeros((3, 3)), None)  # used to raise a bare TypeError
    plan, ellipses, _ = env.unwrapped.render_overlay
    assert plan.shape == (3, 3) and ellipses == ()
    assert env.render().shape[2] == 3
