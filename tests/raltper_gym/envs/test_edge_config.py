"""Edge values of the walker envs' config keys, and observations that stay in their space
however far the ego or the walkers go (probe f)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the ids)

WALKER_IDS = [
    "RaltperLane-v0",
    "RaltperLaneCrowd-v0",
    "RaltperCrossing-v0",
    "RaltperLaneErratic-v0",
    "RaltperOpenArea-v0",
    "RaltperOpenAreaDynamic-v0",
]


@pytest.mark.parametrize("env_id", WALKER_IDS)
@pytest.mark.parametrize("weight", ["progress", "time", "control", "goal"])
@pytest.mark.parametrize("value", [math.inf, -math.inf])
def test_an_infinite_reward_weight_is_refused(env_id: str, weight: str, value: float) -> None:
    """An inf weight was accepted and made every step's reward ±inf (or NaN)."""
    with pytest.raises(ValueError, match=rf"config\['reward'\]\['{weight}'\] must be finite"):
        gym.make(env_id, config={"reward": {weight: value}})


@pytest.mark.parametrize(
    ("env_id", "key"),
    [
        ("RaltperLaneCrowd-v0", "pedestrian_speed_range"),
        ("RaltperCrossing-v0", "crossing_speed"),
        ("RaltperCrossing-v0", "crossing_time"),
        ("RaltperOpenAreaDynamic-v0", "walker_speed"),
        ("RaltperOpenAreaDynamic-v0", "walker_start_time"),
    ],
)
def test_an_infinite_range_is_refused_by_name(env_id: str, key: str) -> None:
    """[inf, inf] passed the low <= high check and crashed in numpy's uniform draw
    (OverflowError: high - low range exceeds valid bounds)."""
    with pytest.raises(ValueError, match=rf"config\['{key}'\]\[0\] must be finite"):
        gym.make(env_id, config={key: [math.inf, math.inf]})
    with pytest.raises(ValueError, match=rf"config\['{key}'\]\[1\] must be finite"):
        gym.make(env_id, config={key: [0.5, math.inf]})


@pytest.mark.parametrize("env_id", ["RaltperCrossing-v0", "RaltperOpenAreaDynamic-v0"])
def test_a_set_off_time_of_more_steps_than_an_int_holds(env_id: str) -> None:
    """A tiny dt (1e-300 s) made the set-off step count overflow at reset (OverflowError:
    Python int too large to convert to C long); the walker now waits for good."""
    env = gym.make(env_id, config={"dt": 1e-300})
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("env_id", ["RaltperLane-v0", "RaltperLaneErratic-v0"])
def test_a_pedestrian_wider_than_the_lane_names_its_radius(env_id: str) -> None:
    """The message named pedestrian_y and asked for |pedestrian_y| <= a negative number."""
    with pytest.raises(ValueError, match=r"config\['pedestrian_radius'\].*lane_width / 2"):
        gym.make(env_id, config={"pedestrian_radius": 1e6})


def test_a_crossing_pedestrian_wider_than_the_lane_is_refused() -> None:
    """It was accepted: a 1e6 m disk that touched the ego at once."""
    with pytest.raises(ValueError, match=r"config\['pedestrian_radius'\]"):
        gym.make("RaltperCrossing-v0", config={"pedestrian_radius": 1e6})


def test_a_walker_beyond_the_lane_box_across_stays_in_the_space() -> None:
    """The measurement clip compared the (K, 2) slots with the box's smallest low and largest
    high over both axes, so a crossing pedestrian 51.5 m off the lane's centre line (beyond
    the y box, within the x range) was not clipped: out of the observation space."""
    env = gym.make(
        "RaltperCrossing-v0",
        config={"max_steps": 500, "crossing_speed": [1.6, 1.6], "crossing_x": [20.0, 20.0]},
        max_episode_steps=500,
    )
    obs, _ = env.reset(seed=0)
    space = env.observation_space
    for _ in range(400):  # 1.6 m/s × 40 s = 64 m across: well beyond the 51.5 m box
        obs, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        assert space.contains(obs), obs["obstacles"]
        assert not (term or trunc)
    assert abs(info["true_obstacles"][0, 1]) > 55.0


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_the_ego_driving_off_stays_in_the_space(env_id: str) -> None:
    """The ego's pose was not clipped into the box (the measurements were): stepping on after
    leaving the area, the observation left the space."""
    env = gym.make(env_id).unwrapped  # no TimeLimit, no order enforcing: step on
    obs, _ = env.reset(seed=0)
    for _ in range(1000):  # 2 m/s × 100 s = 200 m, beyond the box's 50 m margin
        obs, *_ = env.step(np.array([2.0, 0.0], dtype=np.float32))
        assert env.observation_space.contains(obs), obs["ego"]
    box = env.observation_space["ego"]
    assert env._state[0] > box.high[0] + 50  # the true pose is far beyond the box
    assert obs["ego"][0] == box.high[0]


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_a_step_longer_than_the_margin_stays_in_the_space(env_id: str) -> None:
    env = gym.make(env_id, config={"v_max": 1e6})
    obs, _ = env.reset(seed=0)
    obs, _, term, _, info = env.step(np.array([1e6, 0.0], dtype=np.float32))
    assert term and info["offroad"]
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize(
    ("env_id", "key", "value"),
    [
        ("RaltperHighway-v0", "dt", math.inf),  # OverflowError at construction
        ("RaltperHighway-v0", "simulation_frequency", math.inf),  # OverflowError too
        ("RaltperHighway-v0", "position_noise_std", math.inf),  # accepted: inf noise
        ("RaltperHighway-v0", "vehicles_density", math.inf),  # accepted
        ("RaltperParking-v0", "dt", math.inf),
        ("RaltperParking-v0", "goal_tolerance", math.inf),  # accepted: success anywhere
        ("RaltperParking-v0", "heading_tolerance", math.inf),  # accepted
    ],
)
def test_the_vehicle_envs_refuse_inf_by_name(env_id: str, key: str, value: float) -> None:
    pytest.importorskip("highway_env")
    with pytest.raises(ValueError, match=rf"config\['{key}'\] must be finite"):
        gym.make(env_id, config={key: value})


@pytest.mark.parametrize("env_id", ["RaltperHighway-v0", "RaltperParking-v0"])
def test_an_unbounded_acceleration_range_is_refused(env_id: str) -> None:
    """[-inf, inf] was accepted and action_space.sample() then gave NaN, which highway-env
    refused at the first step."""
    pytest.importorskip("highway_env")
    with pytest.raises(ValueError, match=r"config\['acceleration_range'\]\[0\] must be finite"):
        gym.make(env_id, config={"acceleration_range": [-math.inf, math.inf]})


def test_the_meaningful_infs_of_the_highway_stay_accepted() -> None:
    pytest.importorskip("highway_env")
    env = gym.make(
        "RaltperHighway-v0",
        config={"perception_distance": math.inf, "detection_range": math.inf},
    )
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
