"""RaltperParking-v0: the lot, the goal spot, the parked cars."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the ids)
from raltper_gym.geometry import Polygon, distance

pytest.importorskip("highway_env")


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
