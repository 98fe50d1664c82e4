"""The optional range-sensor observation (``config={"observation": {"ranges": n}}``) on every
env: API conformance, hand-computed readings, the goal in the ego frame, determinism."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raltper_gym
from raltper_gym.envs.observation import (
    BASE_KEYS,
    GOAL_EGO,
    RANGES,
    SENSOR_KEYS,
    add_sensor_spaces,
    goal_ego_bound,
    to_ego_frame,
    walker_observation_space,
)
from raltper_gym.geometry import Polygon, distance

ENV_IDS = sorted(raltper_gym.ENV_IDS)
VEHICLE_IDS = {"RaltperHighway-v0", "RaltperParking-v0"}
SENSOR = {"observation": {"ranges": 8, "dynamic": True}}


def _make(env_id: str, config: dict | None = None, **kw: object) -> gym.Env:
    if env_id in VEHICLE_IDS:
        pytest.importorskip("highway_env")
    return gym.make(env_id, config=config, **kw)


# ------------------------------------------------------------------------------- the contract
def test_to_ego_frame_by_hand() -> None:
    np.testing.assert_allclose(to_ego_frame((0, 0, 0), (30, 0, 0)), [30, 0, 0])
    # ego at (1, 1) facing +y: a goal 2 m further along +y is 2 m ahead; its heading 0 is -π/2
    np.testing.assert_allclose(
        to_ego_frame((1.0, 1.0, math.pi / 2), (1.0, 3.0, 0.0)), [2.0, 0.0, -math.pi / 2], atol=1e-12
    )
    # a goal to the ego's right, and a heading difference that wraps
    ge = to_ego_frame((0.0, 0.0, math.pi / 4), (1.0, -1.0, -3.0))
    np.testing.assert_allclose(ge[:2], [0.0, -math.sqrt(2.0)], atol=1e-12)
    assert ge[2] == pytest.approx(-3.0 - math.pi / 4 + 2 * math.pi)
    assert -math.pi <= ge[2] < math.pi


def test_add_sensor_spaces() -> None:
    bounds = (-5.0, 40.0, -1.5, 1.5)
    space = add_sensor_spaces(walker_observation_space(bounds, 1), bounds, 12, 10.0)
    assert set(space.spaces) == set(BASE_KEYS) | set(SENSOR_KEYS)
    assert space[RANGES].shape == (12,) and float(space[RANGES].high[0]) == 10.0
    g = goal_ego_bound(bounds)
    assert g == pytest.approx(math.hypot(145.0, 103.0))
    assert float(space[GOAL_EGO].high[0]) == pytest.approx(g)
    assert gym.spaces.flatten_space(space).shape == (3 + 3 + 2 + 1 + 12 + 3,)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_default_observation_has_no_sensor_keys(env_id: str) -> None:
    env = _make(env_id)
    obs, _ = env.reset(seed=0)
    assert not set(SENSOR_KEYS) & set(obs) and not set(SENSOR_KEYS) & set(env.observation_space)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_and_flatten_with_ranges(env_id: str) -> None:
    env = _make(env_id, SENSOR)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_env_checker.check_env(env.unwrapped, warn=True)
    flat = gym.wrappers.FlattenObservation(env)
    obs, _ = flat.reset(seed=1)
    assert obs.ndim == 1 and flat.observation_space.contains(obs)
    for _ in range(5):
        obs, *_ = flat.step(flat.action_space.sample())
        assert flat.observation_space.contains(obs)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_ranges_are_bounded_and_deterministic(env_id: str) -> None:
    def rollout() -> list[np.ndarray]:
        env = _make(env_id, {"observation": {"ranges": 12, "dynamic": True}})
        obs, _ = env.reset(seed=4)
        rng = np.random.default_rng(0)
        out = [np.concatenate([obs[RANGES], obs[GOAL_EGO]])]
        for _ in range(20):
            a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
            obs, _, term, trunc, _ = env.step(a)
            assert env.observation_space.contains(obs)
            out.append(np.concatenate([obs[RANGES], obs[GOAL_EGO]]))
            if term or trunc:
                break
        env.close()
        return out

    a, b = rollout(), rollout()
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sensor_keeps_the_base_observation(env_id: str) -> None:
    """Turning the sensor on changes nothing else: same base keys, rewards and infos."""
    plain, sensed = _make(env_id), _make(env_id, SENSOR)
    o1, _ = plain.reset(seed=3)
    o2, _ = sensed.reset(seed=3)
    for _ in range(5):
        for key in o1:
            np.testing.assert_array_equal(o1[key], o2[key])
        a = np.asarray(plain.action_space.sample(), dtype=np.float32) * 0.5
        o1, r1, *_ = plain.step(a)
        o2, r2, *_ = sensed.step(a)
        assert r1 == r2


# ------------------------------------------------------------------------------- by hand
def test_lane_readings_at_the_start() -> None:
    env = _make("RaltperLane-v0", {"observation": {"ranges": 8}})
    obs, _ = env.reset(seed=0)
    diag = 1.5 * math.sqrt(2.0)  # the kerbs at ±45°
    np.testing.assert_allclose(
        obs[RANGES], [10.0, diag, 1.5, diag, 5.0, diag, 1.5, diag], rtol=1e-6
    )
    np.testing.assert_allclose(obs[GOAL_EGO], [30.0, 0.0, 0.0])
    # turn left on the spot: the goal swings to the ego's right, dθ = -θ
    obs, *_ = env.step(np.array([0.0, math.pi / 6], dtype=np.float32))
    th = float(obs["ego"][2])
    assert th == pytest.approx(0.1 * math.pi / 6, rel=1e-5)
    np.testing.assert_allclose(
        obs[GOAL_EGO], [30 * math.cos(th), -30 * math.sin(th), -th], rtol=1e-5, atol=1e-6
    )
    assert obs[RANGES][2] == pytest.approx(1.5 / math.cos(th), rel=1e-5)


def test_lane_pedestrian_ahead_with_dynamic() -> None:
    cfg = {
        "pedestrian_x": 4.0,
        "pedestrian_y": 0.0,
        "pedestrian_speed": 0.0,
        "measurement_noise_std": 0.0,
    }
    static = _make("RaltperLane-v0", {**cfg, "observation": {"ranges": 4}})
    dynamic = _make("RaltperLane-v0", {**cfg, "observation": {"ranges": 4, "dynamic": True}})
    assert static.reset(seed=0)[0][RANGES][0] == pytest.approx(10.0)
    obs, _ = dynamic.reset(seed=0)
    assert obs[RANGES][0] == pytest.approx(4.0 - 0.3, abs=1e-6)  # the disk, r = 0.3 m


def test_open_area_reading_hits_the_rectangle() -> None:
    """From (2, 2) along the diagonal the paper's rectangle is 4√2 - 1.5 m away: its 3 m side
    lies along the diagonal, centred on the diagonal's foot (8.49 m from the origin)."""
    env = _make("RaltperOpenArea-v0", {"observation": {"ranges": 4, "max_range": 15.0}})
    obs, _ = env.reset(seed=0)
    assert obs[RANGES][0] == pytest.approx(12 / math.sqrt(2) - 1.5 - 4 / math.sqrt(2), rel=1e-6)
    np.testing.assert_allclose(obs[GOAL_EGO], [8 * math.sqrt(2.0), 0.0, 0.0], atol=1e-5)


def _exact_ray(origin: np.ndarray, phi: float, shapes: list, limit: float) -> float:
    """First hit by bisection on the exact set distance of a growing thin segment-box."""
    lo, hi = 0.0, limit
    d = np.array([math.cos(phi), math.sin(phi)])

    def hits(t: float) -> bool:
        seg = Polygon.rectangle(t, 1e-9, center=origin + 0.5 * t * d, heading=phi)
        return any(distance(seg, s) == 0.0 for s in shapes)

    if not hits(hi):
        return limit
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if hits(mid) else (mid, hi)
    return hi


def test_parking_rays_stop_at_parked_cars() -> None:
    env = _make("RaltperParking-v0", {"observation": {"ranges": 16, "max_range": 40.0}})
    obs, _ = env.reset(seed=2)
    base = env.unwrapped
    ego = base.ego_state()
    cars = list(base.scenario.static_obstacles)
    assert cars
    r = obs[RANGES]
    for j in range(16):
        phi = float(ego[2]) + 2 * math.pi * j / 16
        walls = min(
            (base.scenario.drivable.b[i] - base.scenario.drivable.A[i] @ ego[:2])
            / (base.scenario.drivable.A[i] @ [math.cos(phi), math.sin(phi)])
            for i in range(4)
            if base.scenario.drivable.A[i] @ [math.cos(phi), math.sin(phi)] > 0
        )
        expected = min(walls, _exact_ray(ego[:2], phi, cars, 40.0), 40.0)
        assert r[j] == pytest.approx(expected, abs=1e-5), j
    env.close()


def test_highway_dynamic_rays_see_the_measured_cars() -> None:
    plain = _make("RaltperHighway-v0", {"observation": {"ranges": 32}})
    dyn = _make("RaltperHighway-v0", {"observation": {"ranges": 32, "dynamic": True}})
    po, _ = plain.reset(seed=0)
    do, _ = dyn.reset(seed=0)
    seen = False
    for _ in range(10):
        assert np.all(do[RANGES] <= po[RANGES] + 1e-6)  # same world, more in the way
        seen |= bool(np.any(do[RANGES] < po[RANGES] - 1e-3))
        a = np.array([0.0, 0.0], dtype=np.float32)
        po, *_ = plain.step(a)
        do, *_ = dyn.step(a)
    assert seen  # traffic starts within 50 m of the ego
    # without dynamic: the road edges y = -2 and y = 10 (3 lanes of 4 m), along rays ±90°
    _, y, th, _ = plain.unwrapped.ego_state()
    left, right = (10.0 - y) / math.cos(th), (y + 2.0) / math.cos(th)
    assert po[RANGES][8] == pytest.approx(left, rel=1e-5)
    assert po[RANGES][24] == pytest.approx(right, rel=1e-5)


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ({"observation": {"ranges": -1}}, "ranges"),
        ({"observation": {"max_range": 0.0}}, "max_range"),
        ({"observation": {"rays": 3}}, "valid keys are"),
    ],
)
def test_bad_sensor_config(config: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("RaltperLane-v0", config=config)
