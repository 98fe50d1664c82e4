"""RaltperHighway-v0: noise worlds, sticky slots, the highway episode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the ids)
from raltper_gym.geometry import distance

pytest.importorskip("highway_env")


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
