"""The Hybrid A* reference: searches that keep clear of the pedestrians standing at a stall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners import RaltperConfig
from planners.raltper.planner import RaltperPlanner
from planners.raltper.reference import ReferencePath
from planners.raltper.tracking import CycleObstacles
from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.geometry import Ellipse, point_distance
from raltper_gym.scenarios import open_area_paper


def _reference() -> ReferencePath:
    sc = open_area_paper()
    return ReferencePath(DifferentialDrive(), sc, RaltperConfig(), sc.footprint, 30, sc.dt)


def _clearance(path: np.ndarray, disk: Ellipse, footprint) -> float:
    """The smallest distance from the disk's centre to the footprint along ``path``."""
    return min(point_distance(footprint.transformed(pose), disk.center) for pose in path)


def test_a_search_keeps_clear_of_a_disk_in_the_gap() -> None:
    ref = _reference()
    start = np.array([2.0, 2.0, math.pi / 4])
    plain = ref.search(start)
    # a walker standing in the gap the static path takes (the gap is centred at (7, 5))
    disk = Ellipse(np.array([7.0, 5.0]), 1.0**2 * np.eye(2))
    footprint = ref.scenario.footprint
    assert _clearance(plain, disk, footprint) < 1.0  # the static path drives through it
    ref.keep_clear([disk])
    around = ref.search(start)
    assert _clearance(around, disk, footprint) >= 1.0 - 1e-6
    np.testing.assert_allclose(around[-1, :2], ref.scenario.goal[:2], atol=0.5)
    ref.keep_clear([])  # the static map alone again: the first path
    np.testing.assert_allclose(ref.search(start), plain)


def test_a_disk_with_no_way_round_falls_back_to_the_static_path() -> None:
    ref = _reference()
    start = np.array([2.0, 2.0, math.pi / 4])
    plain = ref.search(start)
    ref.keep_clear([Ellipse(np.array(ref.scenario.goal[:2]), 1.5**2 * np.eye(2))])  # on the goal
    np.testing.assert_allclose(ref.search(start), plain)


def _cycle(means: np.ndarray, covs: np.ndarray, kappa: float = 3.0) -> CycleObstacles:
    n = len(means)
    return CycleObstacles(
        slots=[],
        long=[],
        means=means,
        covs=covs,
        d_min=np.full(n, 0.35),
        slot_ids=np.arange(n),
        kappa=kappa,
        step_alpha=0.01,
        dropouts=0,
    )


@pytest.fixture(scope="module")
def planner() -> RaltperPlanner:
    return RaltperPlanner(DifferentialDrive(), open_area_paper(), RaltperConfig(), n_dynamic=2)


def test_standing_walkers_become_disks_of_their_mid_horizon_risk_radius(planner) -> None:
    n = planner.N
    x0 = np.array([2.0, 2.0, math.pi / 4])
    steps = np.arange(1, n + 1, dtype=float)[:, None]
    # creeping at 0.2 m/s (a tracker's lagging estimate after a stop) and walking at 1 m/s
    standing = np.array([[8.0, 8.0]]) + steps * np.array([[0.02, 0.0]])
    walking = np.array([[2.0, 9.0]]) + steps * np.array([[0.1, 0.0]])
    sigma = 0.1 * np.sqrt(steps[:, 0])
    covs = np.einsum("k,ij->kij", sigma**2, np.eye(2))
    cycle = _cycle(np.stack([standing, walking]), np.stack([covs, covs]))
    risk = 0.35 + 3.0 * sigma[n // 2]
    assert 0.02 * n <= risk < 0.1 * n  # the creep stays inside its risk radius, the walk not
    disks = planner._standing_disks(x0, cycle)
    assert len(disks) == 1
    np.testing.assert_allclose(disks[0].center, [8.0, 8.0], atol=1e-9)
    radius = risk + 0.02 * (n // 2 + 1)  # and the disk holds its creep to mid-horizon
    np.testing.assert_allclose(disks[0].shape, radius**2 * np.eye(2), rtol=1e-9)


def test_a_standing_walker_near_the_ego_shrinks_or_is_left_out(planner) -> None:
    n = planner.N
    x0 = np.array([5.0, 8.0, 0.0])
    body = planner.footprint.transformed(x0)
    covs = np.repeat(0.25 * np.eye(2)[None], n, axis=0)  # σ 0.5: radius 1.85 unshrunk
    near = np.repeat([[5.0, 10.5]], n, axis=0)  # 1.5 m beside the 2 m wide ego
    (disk,) = planner._standing_disks(x0, _cycle(near[None], covs[None]))
    room = point_distance(body, near[0]) - 0.1
    np.testing.assert_allclose(disk.shape, room**2 * np.eye(2), rtol=1e-9)
    close = np.repeat([[5.0, 9.3]], n, axis=0)  # 0.3 m from its side: no room
    assert planner._standing_disks(x0, _cycle(close[None], covs[None])) == []


def test_no_disks_when_switched_off() -> None:
    cfg = RaltperConfig(stall_avoidance=False)
    planner = RaltperPlanner(DifferentialDrive(), open_area_paper(), cfg, n_dynamic=1)
    n = planner.N
    covs = np.repeat(0.01 * np.eye(2)[None], n, axis=0)
    cycle = _cycle(np.repeat([[[8.0, 8.0]]], n, axis=1), covs[None])
    assert planner._standing_disks(np.array([2.0, 2.0, 0.8]), cycle) == []
