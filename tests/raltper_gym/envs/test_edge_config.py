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
DYNAMIC_WALKER_IDS = [i for i in WALKER_IDS if i != "RaltperOpenArea-v0"]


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


@pytest.mark.parametrize("env_id", DYNAMIC_WALKER_IDS)
def test_the_high_noise_levels_are_accepted_by_every_walker_env(env_id: str) -> None:
    env = gym.make(
        env_id,
        config={
            "measurement_noise_std": 0.25,
            "process_noise_std": 0.1,
            "observation": {"ranges": 8, "dynamic": True},
        },
    )
    obs, info = env.reset(seed=0)
    noise = []
    for _ in range(60):
        assert env.observation_space.contains(obs)
        mask = obs["obstacles_mask"].astype(bool)
        noise.append(obs["obstacles"][mask] - info["true_obstacles"][mask])
        obs, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        if term or trunc:
            break
    err = np.concatenate(noise)
    assert err.size and np.std(err) == pytest.approx(0.25, rel=0.35)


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
