"""What RaltperHighway-v0 and RaltperParking-v0 share: the highway-env wrapper base
(:mod:`raltper_gym.envs.highway_base`), checked on both envs."""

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
    vehicle_rectangle,
)
from raltper_gym.geometry import Ellipse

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


def test_vehicle_rectangle_is_the_cars_box() -> None:
    env = gym.make("RaltperHighway-v0").unwrapped
    env.reset(seed=2)
    ego = env.highway_env.vehicle
    others = [v for v in env.highway_env.road.vehicles if v is not ego]
    assert len(others) == len(env.vehicle_polygons()) > 0
    for v, poly in zip(others, env.vehicle_polygons(), strict=True):
        rect = vehicle_rectangle(v)
        np.testing.assert_array_equal(rect.vertices, poly.vertices)
        assert rect.area == pytest.approx(v.LENGTH * v.WIDTH)
        np.testing.assert_allclose(rect.centroid, v.position, atol=1e-9)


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
