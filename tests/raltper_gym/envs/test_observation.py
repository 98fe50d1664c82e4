"""The observation contract (:mod:`raltper_gym.envs.observation`): keys, spaces, checks."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import raltper_gym
from raltper_gym.envs.observation import (
    BASE_KEYS,
    EGO,
    GOAL,
    OBSTACLES,
    OBSTACLES_HEADING,
    OBSTACLES_ID,
    OBSTACLES_MASK,
    OBSTACLES_SIZE,
    OBSTACLES_SPEED,
    VEHICLE_KEYS,
    missing_keys,
    vehicle_observation_space,
    walker_observation_space,
)

ENV_IDS = sorted(raltper_gym.ENV_IDS)
VEHICLE_IDS = {"RaltperHighway-v0", "RaltperParking-v0"}


def _make(env_id: str, **kw: object) -> gym.Env:
    if env_id in VEHICLE_IDS:
        pytest.importorskip("highway_env")
    return gym.make(env_id, **kw)


# ------------------------------------------------------------------------------- the spaces the
# envs built before the contract existed, copied from envs/base.py and envs/highway.py
def _legacy_walker_space(bounds: tuple[float, float, float, float], k: int) -> spaces.Dict:
    xmin, xmax, ymin, ymax = bounds
    m = 50.0
    pose_low = np.array([xmin - m, ymin - m, -math.pi], dtype=np.float32)
    pose_high = np.array([xmax + m, ymax + m, math.pi], dtype=np.float32)
    obs_low = np.array([xmin - m, ymin - m])
    obs_high = np.array([xmax + m, ymax + m])
    return spaces.Dict(
        {
            "ego": spaces.Box(pose_low, pose_high, dtype=np.float32),
            "goal": spaces.Box(pose_low, pose_high, dtype=np.float32),
            "obstacles": spaces.Box(
                np.tile(obs_low, (k, 1)).astype(np.float32),
                np.tile(obs_high, (k, 1)).astype(np.float32),
                dtype=np.float32,
            ),
            "obstacles_mask": spaces.MultiBinary(k),
        }
    )


def _legacy_vehicle_space(
    bounds: tuple[float, float, float, float],
    k: int,
    speed_range: tuple[float, float],
    id_high: int,
) -> spaces.Dict:
    xmin, xmax, ymin, ymax = bounds
    m = 50.0
    v_lo = float(speed_range[0]) - 10.0
    v_hi = float(speed_range[1]) + 10.0
    pos_low = np.array([xmin - m, ymin - m])
    pos_high = np.array([xmax + m, ymax + m])
    ego_low = np.array([xmin - m, ymin - m, -math.pi, v_lo])
    ego_high = np.array([xmax + m, ymax + m, math.pi, v_hi])
    speed_bound = max(abs(v_lo), abs(v_hi), 100.0)
    pose_low = ego_low[:3].astype(np.float32)
    pose_high = ego_high[:3].astype(np.float32)
    f32 = np.float32
    return spaces.Dict(
        {
            "ego": spaces.Box(ego_low.astype(f32), ego_high.astype(f32), dtype=f32),
            "goal": spaces.Box(pose_low, pose_high, dtype=f32),
            "obstacles": spaces.Box(
                np.tile(pos_low, (k, 1)).astype(f32),
                np.tile(pos_high, (k, 1)).astype(f32),
                dtype=f32,
            ),
            "obstacles_mask": spaces.MultiBinary(k),
            "obstacles_heading": spaces.Box(-math.pi, math.pi, shape=(k,), dtype=f32),
            "obstacles_size": spaces.Box(0.0, 100.0, shape=(k, 2), dtype=f32),
            "obstacles_speed": spaces.Box(-speed_bound, speed_bound, shape=(k,), dtype=f32),
            "obstacles_id": spaces.Box(-1, id_high, shape=(k,), dtype=np.int64),
        }
    )


def _assert_identical(a: spaces.Dict, b: spaces.Dict) -> None:
    """Same keys in the same order, same space types, dtypes, shapes and *exactly* the same
    bounds (``Box.__eq__`` compares bounds with a tolerance only)."""
    assert isinstance(a, spaces.Dict) and isinstance(b, spaces.Dict)
    assert list(a.spaces) == list(b.spaces)
    for key, sa in a.spaces.items():
        sb = b.spaces[key]
        assert type(sa) is type(sb), key
        assert sa.dtype == sb.dtype and sa.shape == sb.shape, key
        if isinstance(sa, spaces.Box):
            assert isinstance(sb, spaces.Box)
            np.testing.assert_array_equal(sa.low, sb.low, err_msg=key)
            np.testing.assert_array_equal(sa.high, sb.high, err_msg=key)
        else:
            assert isinstance(sa, spaces.MultiBinary) and isinstance(sb, spaces.MultiBinary)
            assert sa.n == sb.n, key
    assert a == b


# ------------------------------------------------------------------------------- the keys
def test_key_strings_are_the_documented_ones() -> None:
    assert (EGO, GOAL, OBSTACLES, OBSTACLES_MASK) == ("ego", "goal", "obstacles", "obstacles_mask")
    assert (OBSTACLES_HEADING, OBSTACLES_SIZE, OBSTACLES_SPEED, OBSTACLES_ID) == (
        "obstacles_heading",
        "obstacles_size",
        "obstacles_speed",
        "obstacles_id",
    )
    assert BASE_KEYS == (EGO, GOAL, OBSTACLES, OBSTACLES_MASK)
    assert VEHICLE_KEYS == (OBSTACLES_HEADING, OBSTACLES_SIZE, OBSTACLES_SPEED, OBSTACLES_ID)
    assert not set(BASE_KEYS) & set(VEHICLE_KEYS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_registered_env_follows_the_contract(env_id: str) -> None:
    env = _make(env_id)
    space = env.observation_space
    obs, _ = env.reset(seed=0)
    assert missing_keys(space, BASE_KEYS) == () and missing_keys(obs, BASE_KEYS) == ()
    if env_id in VEHICLE_IDS:
        assert missing_keys(space, VEHICLE_KEYS) == () and missing_keys(obs, VEHICLE_KEYS) == ()
        expected = set(BASE_KEYS) | set(VEHICLE_KEYS)
    else:
        assert missing_keys(obs, VEHICLE_KEYS) == VEHICLE_KEYS
        expected = set(BASE_KEYS)
    assert set(space.spaces) == expected == set(obs)
    assert space.contains(obs)
    env.close()


# ------------------------------------------------------------------------------- the builders
@pytest.mark.parametrize(
    ("bounds", "k"),
    [
        ((0.0, 12.0, 0.0, 12.0), 1),  # open area
        ((-5.0, 40.0, -1.5, 1.5), 1),  # lane
        ((-5.0, 2100.0, -1.5, 1.5), 3),
        ((-0.3, 12.7, 0.1, 11.9), 4),  # bounds that float32 does not represent exactly
    ],
)
def test_walker_builder_equals_the_pre_contract_space(
    bounds: tuple[float, float, float, float], k: int
) -> None:
    space = walker_observation_space(bounds, k)
    _assert_identical(space, _legacy_walker_space(bounds, k))
    flat = spaces.flatten_space(space)
    assert flat.shape == (3 + 3 + 2 * k + k,)


@pytest.mark.parametrize(
    ("bounds", "k", "speed_range", "id_high"),
    [
        ((0.0, 10000.0, -2.0, 10.0), 5, (0.0, 40.0), 20),  # highway
        ((-34.5, 34.5, -20.5, 20.5), 1, (-5.0, 5.0), 10),  # parking
        ((0.0, 10000.0, -2.0, 6.0), 3, (-120.0, 30.3), 1),
    ],
)
def test_vehicle_builder_equals_the_pre_contract_space(
    bounds: tuple[float, float, float, float],
    k: int,
    speed_range: tuple[float, float],
    id_high: int,
) -> None:
    space = vehicle_observation_space(bounds, k, speed_range, id_high)
    _assert_identical(space, _legacy_vehicle_space(bounds, k, speed_range, id_high))
    flat = spaces.flatten_space(space)
    assert flat.shape == (4 + 3 + 2 * k + k + k + 2 * k + k + k,)


@pytest.mark.parametrize(
    ("env_id", "config"),
    [
        ("RaltperOpenArea-v0", {}),
        ("RaltperOpenArea-v0", {"layout": "random"}),
        ("RaltperLane-v0", {}),
        ("RaltperLane-v0", {"lane_width": 4.0, "lane_length": 60.0}),
        ("RaltperHighway-v0", {}),
        ("RaltperHighway-v0", {"obstacles_count": 3, "speed_range": [5.0, 30.0]}),
        ("RaltperParking-v0", {}),
        ("RaltperParking-v0", {"vehicles_count": 4, "obstacles_count": 2}),
    ],
)
def test_envs_expose_the_builder_spaces(env_id: str, config: dict) -> None:
    env = _make(env_id, config=config)
    base = env.unwrapped
    bounds = base.scenario.bounds
    if env_id in VEHICLE_IDS:
        k = int(base.config["obstacles_count"])
        speed_range = (float(base.config["speed_range"][0]), float(base.config["speed_range"][1]))
        id_high = max(1, int(base.config["vehicles_count"]))
        built = vehicle_observation_space(bounds, k, speed_range, id_high)
        legacy = _legacy_vehicle_space(bounds, k, speed_range, id_high)
    else:
        built = walker_observation_space(bounds, base.max_obstacles)
        legacy = _legacy_walker_space(bounds, base.max_obstacles)
    _assert_identical(base.observation_space, built)
    _assert_identical(base.observation_space, legacy)
    env.close()


# ------------------------------------------------------------------------------- missing_keys
def test_missing_keys() -> None:
    obs = {EGO: np.zeros(3), GOAL: np.zeros(3), OBSTACLES: np.zeros((1, 2))}
    assert missing_keys(obs) == (OBSTACLES_MASK,)
    assert missing_keys({**obs, OBSTACLES_MASK: np.zeros(1)}) == ()
    assert missing_keys({EGO: np.zeros(3)}, BASE_KEYS + VEHICLE_KEYS) == (
        GOAL,
        OBSTACLES,
        OBSTACLES_MASK,
        *VEHICLE_KEYS,
    )
    # a batched (VecEnv) observation has the same keys
    batched = {key: np.zeros((4, 3)) for key in BASE_KEYS}
    assert missing_keys(batched) == ()
    # a Dict space is checked by its keys (``key in space`` would test membership instead)
    space = walker_observation_space((0.0, 1.0, 0.0, 1.0), 2)
    assert missing_keys(space) == ()
    assert missing_keys(space, VEHICLE_KEYS) == VEHICLE_KEYS
    # anything that is not a mapping lacks every key
    assert missing_keys(np.zeros(12)) == BASE_KEYS
    assert missing_keys(None, (EGO,)) == (EGO,)
