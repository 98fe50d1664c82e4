"""RaltperHighway-v0 and RaltperParking-v0: the highway-env wrappers."""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raltper_gym  # noqa: F401  (registers the ids)
from raltper_gym.envs.highway_base import (
    ACCELERATION_RANGE,
    STEERING_RANGE,
    from_highway_action,
    import_highway_env,
    to_highway_action,
)
from raltper_gym.geometry import Ellipse, Polygon, distance

pytest.importorskip("highway_env")

IDS = ["RaltperHighway-v0", "RaltperParking-v0"]
OBS_KEYS = {
    "ego",
    "goal",
    "obstacles",
    "obstacles_mask",
    "obstacles_heading",
    "obstacles_size",
    "obstacles_speed",
    "obstacles_id",
}
INFO_KEYS = {
    "is_success",
    "collision",
    "crashed",
    "cost",
    "clearance",
    "offroad",
    "distance_to_goal",
    "true_obstacles",
    "time",
}


# ------------------------------------------------------------------------------- API conformance
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_and_sb3_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    # both checkers warn that the action box is not normalised: it is physical by design
    sb3_checker.check_env(env.unwrapped, warn=True)
    env.close()


def test_registration_does_not_import_highway_env() -> None:
    code = "import sys, raltper_gym; assert 'highway_env' not in sys.modules, 'imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_missing_highway_env_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "highway_env", None)
    with pytest.raises(ImportError, match=r"pip install 'raltper-gym\[highway\]'"):
        import_highway_env()


@pytest.mark.parametrize("env_id", IDS)
def test_obs_and_info_keys(env_id: str) -> None:
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert set(obs) == OBS_KEYS and env.observation_space.contains(obs)
    assert INFO_KEYS <= set(info)
    k = int(env.unwrapped.config["obstacles_count"])
    assert obs["ego"].shape == (4,) and obs["goal"].shape == (3,)
    assert obs["obstacles"].shape == (k, 2) and obs["obstacles_size"].shape == (k, 2)
    for _ in range(3):
        obs, reward, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        assert env.observation_space.contains(obs)
        assert isinstance(reward, float) and not (term or trunc)
        assert isinstance(info["is_success"], bool) and isinstance(info["collision"], bool)
        assert isinstance(info["offroad"], bool) and info["cost"] in (0.0, 1.0)
        assert isinstance(info["clearance"], float) and info["clearance"] > 0.0
    assert env.unwrapped.config["alpha"] == 0.1
    env.close()


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(
    "bad", [np.array([np.nan, 0.0]), np.array([0.0, np.inf]), np.zeros(3), np.zeros((2, 1))]
)
def test_bad_action_raises_value_error(env_id: str, bad: np.ndarray) -> None:
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


@pytest.mark.parametrize("env_id", IDS)
def test_unknown_config_key_names_valid_keys(env_id: str) -> None:
    with pytest.raises(ValueError, match=r"valid keys are: .*acceleration_range"):
        gym.make(env_id, config={"no_such_key": 1})
    with pytest.raises(ValueError, match=r"valid highway-env keys are: .*other_vehicles_type"):
        gym.make(env_id, config={"highway_config": {"no_such_key": 1}})
    with pytest.raises(ValueError, match="simulation_frequency"):
        gym.make(env_id, config={"simulation_frequency": 15})
    with pytest.raises(ValueError, match="alpha"):
        gym.make(env_id, config={"alpha": 1.5})


# ------------------------------------------------------------------------------- action mapping
@pytest.mark.parametrize(
    ("acc", "steer"), [(ACCELERATION_RANGE, STEERING_RANGE), ((-6.0, 2.0), (-0.3, 0.3))]
)
def test_action_mapping_round_trip(acc: tuple[float, float], steer: tuple[float, float]) -> None:
    rng = np.random.default_rng(0)
    kw = {"acceleration_range": acc, "steering_range": steer}
    a = rng.uniform(*acc, size=50)
    d = rng.uniform(*steer, size=50)
    u = to_highway_action(a, d, **kw)
    assert u.shape == (50, 2) and np.all(np.abs(u) <= 1.0)
    np.testing.assert_allclose(from_highway_action(u, **kw), np.column_stack([a, d]), atol=1e-12)
    v = rng.uniform(-1, 1, size=(50, 2))
    back = from_highway_action(v, **kw)
    np.testing.assert_allclose(to_highway_action(back[:, 0], back[:, 1], **kw), v, atol=1e-12)
    np.testing.assert_allclose(to_highway_action(acc[0], steer[0], **kw), [-1.0, -1.0])
    np.testing.assert_allclose(to_highway_action(acc[1], steer[1], **kw), [1.0, 1.0])


def test_action_mapping_matches_highway_env() -> None:
    """highway-env's own ContinuousAction decodes our mapping to the physical action."""
    cfg = {"acceleration_range": [-4.0, 3.0], "steering_max": 0.5}
    env = gym.make("RaltperHighway-v0", config=cfg).unwrapped
    env.reset(seed=0)
    action_type = env.highway_env.action_type
    for a, d in [(-4.0, -0.5), (3.0, 0.5), (0.0, 0.0), (1.3, -0.21)]:
        got = action_type.get_action(env.to_highway_action(a, d))
        assert got["acceleration"] == pytest.approx(a, abs=1e-12)
        assert got["steering"] == pytest.approx(d, abs=1e-12)
    env.step(np.array([1.3, -0.21], dtype=np.float32))
    applied = env.highway_env.vehicle.action
    assert applied["acceleration"] == pytest.approx(1.3, abs=1e-6)
    assert applied["steering"] == pytest.approx(-0.21, abs=1e-6)
    assert np.all(env.action_space.low == np.float32([-4.0, -0.5]))
    assert np.all(env.action_space.high == np.float32([3.0, 0.5]))


# ------------------------------------------------------------------------------- noise worlds
def _noise_run(actions: np.ndarray, seed: int = 5) -> tuple[dict, list[np.ndarray]]:
    """Per (step, car id): measured - true centre; and the ego trajectory."""
    env = gym.make("RaltperHighway-v0")
    obs, info = env.reset(seed=seed)
    noise: dict[tuple[int, int], np.ndarray] = {}
    egos = []
    for t in range(len(actions) + 1):
        for s in np.flatnonzero(obs["obstacles_mask"]):
            car = int(obs["obstacles_id"][s])
            noise[(t, car)] = obs["obstacles"][s] - info["true_obstacles"][s]
        egos.append(obs["ego"].copy())
        if t == len(actions):
            break
        obs, _, term, trunc, info = env.step(actions[t])
        if term or trunc:
            break
    env.close()
    return noise, egos


def test_noise_identical_whatever_the_actions() -> None:
    n = 40
    straight = np.zeros((n, 2), dtype=np.float32)
    other = np.column_stack([np.full(n, -2.0), np.full(n, -0.003)]).astype(np.float32)
    a, ego_a = _noise_run(straight)
    b, ego_b = _noise_run(other)
    assert len(ego_a) == len(ego_b) == n + 1  # neither run ended early
    assert not np.allclose(ego_a[-1], ego_b[-1])  # the two runs did drive differently
    common = a.keys() & b.keys()
    assert len(common) >= 5 * n // 2
    for key in common:
        np.testing.assert_allclose(a[key], b[key], atol=2e-4)  # float32 observation rounding
    # the raw per-car draws are the same arrays
    e1 = gym.make("RaltperHighway-v0").unwrapped
    e2 = gym.make("RaltperHighway-v0").unwrapped
    e1.reset(seed=9)
    e2.reset(seed=9)
    for t in range(10):
        np.testing.assert_array_equal(e1._noise, e2._noise)
        e1.step(straight[t])
        e2.step(other[t])


def test_noise_statistics_match_config() -> None:
    sigma = 0.5
    env = gym.make("RaltperHighway-v0", config={"position_noise_std": sigma})
    obs, info = env.reset(seed=1)
    errs = []
    for _ in range(60):
        m = obs["obstacles_mask"].astype(bool)
        errs.append(obs["obstacles"][m] - info["true_obstacles"][m])
        obs, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        assert not (term or trunc)
    e = np.concatenate(errs)
    assert e.shape[0] > 200
    assert abs(e.std() - sigma) < 0.06 and abs(e.mean()) < 0.06
    zero = gym.make("RaltperHighway-v0", config={"position_noise_std": 0.0})
    obs, info = zero.reset(seed=1)
    m = obs["obstacles_mask"].astype(bool)
    np.testing.assert_allclose(obs["obstacles"][m], info["true_obstacles"][m], atol=1e-4)


def test_same_seed_same_actions_is_deterministic() -> None:
    actions = np.random.default_rng(2).uniform([-3, -0.02], [3, 0.02], size=(30, 2))
    runs = [_noise_run(actions.astype(np.float32), seed=11) for _ in range(2)]
    np.testing.assert_array_equal(np.array(runs[0][1]), np.array(runs[1][1]))
    assert runs[0][0].keys() == runs[1][0].keys()


def test_slots_are_sticky_and_hold_the_nearest_cars() -> None:
    env = gym.make("RaltperHighway-v0", config={"obstacles_count": 3})
    obs, _ = env.reset(seed=4)
    base = env.unwrapped
    prev = obs["obstacles_id"].copy()
    for _ in range(40):
        obs, _, term, trunc, _ = env.step(np.array([2.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
        ids = obs["obstacles_id"]
        assert np.array_equal(ids >= 0, obs["obstacles_mask"].astype(bool))
        for s, i in enumerate(prev):
            if i >= 0 and i in ids:
                assert ids[s] == i  # a car still perceived keeps its slot
        # the slots hold the three nearest cars
        d = np.hypot(*(base._positions() - base.ego_state()[:2]).T)
        assert set(ids[ids >= 0].tolist()) == set(np.argsort(d)[:3].tolist())
        prev = ids.copy()


# ------------------------------------------------------------------------------- model mismatch
@pytest.mark.parametrize(
    ("env_id", "a", "delta", "warmup"),
    [
        ("RaltperHighway-v0", 0.0, 0.0, 0),
        ("RaltperHighway-v0", 2.0, 0.0, 0),
        ("RaltperHighway-v0", 0.0, 0.05, 0),
        ("RaltperHighway-v0", -1.0, -0.02, 0),
        ("RaltperParking-v0", 0.0, math.pi / 4, 20),
        ("RaltperParking-v0", 0.5, -0.4, 20),
    ],
)
def test_one_step_prediction_error_of_the_bicycle_model(
    env_id: str, a: float, delta: float, warmup: int
) -> None:
    """KinematicBicycle(wheelbase=L) on the centre state vs highway-env, one 0.1 s step."""
    env = gym.make(env_id, config={"vehicles_count": 0})
    base = env.unwrapped
    model, dt, length = base.model, base.dt, base.ego_length
    assert model.wheelbase == length == 5.0
    env.reset(seed=0)
    for _ in range(warmup):  # parking starts at rest: roll to 2 m/s first
        env.step(np.array([1.0, 0.0], dtype=np.float32))
    for _ in range(3):
        x = base.ego_state()
        pred = model.step(x, np.array([a, delta]), dt)
        env.step(np.array([a, delta], dtype=np.float32))
        y = base.ego_state()
        c, s = math.cos(x[2]), math.sin(x[2])
        e = y - pred
        lon, lat = c * e[0] + s * e[1], -s * e[0] + c * e[1]
        v = x[3]
        beta = math.atan(math.tan(delta) / 2)
        lat_expected = v * dt * (math.sin(beta) - v * dt * math.tan(delta) / (2 * length))
        lon_bound = abs(a) * dt**2 / 2 + abs(v) * dt * (1 - math.cos(beta))
        assert abs(lat - lat_expected) <= 0.1 * abs(lat_expected) + 2e-3
        assert abs(lon) <= 1.1 * lon_bound + 1e-6
        assert abs(math.remainder(e[2], 2 * math.pi)) <= 5e-3
        assert abs(e[3]) <= 1e-9
    if env_id == "RaltperHighway-v0" and delta == 0.05:
        assert 0.025 < abs(lat) < 0.04  # the documented 0.031 m


# ------------------------------------------------------------------------------- highway episode
def test_highway_scenario_and_goal() -> None:
    env = gym.make("RaltperHighway-v0")
    obs, _ = env.reset(seed=3)
    sc = env.unwrapped.scenario
    assert sc.bounds == (0.0, 10000.0, -2.0, 10.0)
    assert sc.static_obstacles == () and sc.goal_tolerance == 2.0
    fp = sc.footprint.vertices
    assert np.ptp(fp[:, 0]) == 5.0 and np.ptp(fp[:, 1]) == 2.0
    np.testing.assert_allclose(sc.start, obs["ego"][:3], atol=1e-4)
    assert sc.goal[0] == pytest.approx(sc.start[0] + 500.0)
    assert sc.goal[1] == pytest.approx(sc.start[1]) and sc.goal[1] in (0.0, 4.0, 8.0)
    np.testing.assert_allclose(obs["goal"], sc.goal, atol=1e-3)
    assert all(sc.drivable.contains(p) for p in sc.footprint.transformed(sc.start).vertices)


def test_highway_rear_end_collision_is_detected() -> None:
    env = gym.make("RaltperHighway-v0")
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([5.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
    assert term and info["collision"] and info["cost"] == 1.0 and not info["is_success"]
    assert info["crashed"] or info["clearance"] == 0.0


def test_highway_offroad_ends_the_episode() -> None:
    env = gym.make("RaltperHighway-v0")
    env.reset(seed=0)
    for _ in range(50):
        _, _, term, trunc, info = env.step(np.array([0.0, 0.1], dtype=np.float32))
        if term or trunc:
            break
    assert term and info["offroad"] and info["cost"] == 1.0 and not info["is_success"]


def test_highway_success_by_distance_and_by_survival() -> None:
    env = gym.make("RaltperHighway-v0", config={"goal_distance": 11.0})
    env.reset(seed=0)
    steps = 0
    for steps in range(1, 10):  # noqa: B007
        _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        if term:
            break
    assert term and info["is_success"] and steps == 5  # 2.5 m per step at 25 m/s
    env = gym.make("RaltperHighway-v0", config={"max_steps": 5}, max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
    assert trunc and not term and info["is_success"]
    env = gym.make(
        "RaltperHighway-v0",
        config={"max_steps": 5, "success_on_survival": False},
        max_episode_steps=5,
    )
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
    assert trunc and not info["is_success"]


def test_clearance_is_exact_rectangle_distance() -> None:
    env = gym.make("RaltperHighway-v0")
    _, info = env.reset(seed=2)
    base = env.unwrapped
    ego = base.ego_polygon()
    expected = min(distance(ego, p) for p in base.vehicle_polygons())
    assert info["clearance"] == pytest.approx(expected, abs=1e-9)


# ------------------------------------------------------------------------------- parking
def test_parking_scenario_matches_highway_env() -> None:
    env = gym.make("RaltperParking-v0")
    obs, info = env.reset(seed=1)
    base = env.unwrapped
    sc = base.scenario
    hw = base.highway_env
    assert sc.bounds == (-34.5, 34.5, -20.5, 20.5)
    walls = [o for o in hw.road.objects if type(o).__name__ == "Obstacle"]
    assert len(walls) == 4
    for w in walls:  # every wall touches the lot but does not enter it
        rect = Polygon.rectangle(w.LENGTH, w.WIDTH, center=w.position, heading=w.heading)
        assert distance(rect, sc.drivable) == 0.0
        inside = [sc.drivable.contains(p, tol=-1e-6) for p in rect.vertices]
        assert not any(inside)
    parked = hw.road.vehicles[1:]
    assert len(sc.static_obstacles) == len(parked) == 10
    for poly, v in zip(sc.static_obstacles, parked, strict=True):
        assert isinstance(poly, Polygon)
        np.testing.assert_allclose(poly.centroid, v.position, atol=1e-9)
        assert poly.area == pytest.approx(10.0)
    goal = hw.vehicle.goal
    np.testing.assert_allclose(sc.goal[:2], goal.position)
    assert math.cos(sc.goal[2] - goal.heading) == pytest.approx(1.0)
    np.testing.assert_allclose(obs["goal"], sc.goal, atol=1e-6)
    assert not obs["obstacles_mask"].any() and np.all(obs["obstacles_id"] == -1)
    assert info["clearance"] == pytest.approx(
        min(distance(base.ego_polygon(), p) for p in sc.static_obstacles), abs=1e-9
    )
    assert sc.extras["spot_width"] == 4.0 and sc.extras["spot_length"] == 8.0


def test_parking_success_at_the_goal_pose() -> None:
    env = gym.make("RaltperParking-v0")
    env.reset(seed=2)
    base = env.unwrapped
    g = base.scenario.goal
    ego = base.highway_env.vehicle
    ego.position = np.array([g[0] + 0.2, g[1] - 0.1])
    ego.heading = g[2] + 0.1
    ego.speed = 0.0
    _, _, term, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert term and info["is_success"] and not info["collision"]
    assert info["distance_to_goal"] < 0.5 and info["heading_error"] < 0.25
    assert info["highway_env_success"]


def test_parking_collision_with_parked_car() -> None:
    env = gym.make("RaltperParking-v0")
    env.reset(seed=2)
    base = env.unwrapped
    car = base.scenario.static_obstacles[0]
    ego = base.highway_env.vehicle
    ego.position = np.asarray(car.centroid) + np.array([1.0, 0.0])
    _, _, term, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert term and info["collision"] and info["cost"] == 1.0 and info["clearance"] == 0.0


# ------------------------------------------------------------------------------- rendering
@pytest.mark.parametrize("env_id", IDS)
def test_render_frame_and_overlay(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 1.0
    x = obs["ego"].astype(float)
    plan = x[:2] + np.outer(2.0 * np.arange(8), [math.cos(x[2]), math.sin(x[2])])
    env.unwrapped.set_render_overlay(plan, [Ellipse(plan[4], 0.5 * np.eye(2))], label="RALTPER")
    with_overlay = env.render()
    assert with_overlay is not None and with_overlay.shape == frame.shape
    assert np.any(with_overlay != frame)
    env.unwrapped.set_render_overlay()
    np.testing.assert_array_equal(env.render(), frame)
    env.close()
