"""Tests of the exact footprint collision checks (planners/hybrid_astar/footprint.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.hybrid_astar import FootprintChecker
from raltper_gym.geometry import Disk, Polygon, Shape, distance, footprint_at
from raltper_gym.scenarios import Scenario, open_area_paper

DISK_RADIUS = math.sqrt(13.0) / 2.0  # the ego's enclosing disk (RAFTER comparison)


def disk_footprint() -> Polygon:
    """A 32-gon circumscribing the disk of radius √13/2 (so it contains that disk)."""
    return Polygon.regular(32, DISK_RADIUS / math.cos(math.pi / 32), center=(0.0, 0.0), heading=0.0)


def pose_clearance(
    body: Polygon, pose: np.ndarray, obstacles: tuple[Shape, ...], drivable: Polygon
) -> float:
    """Ground truth from the geometry module: the distance from the footprint at ``pose`` to
    the nearest obstacle, or -1 when a corner leaves the drivable area."""
    placed = footprint_at(body, pose)
    if not all(drivable.contains(v) for v in placed.vertices):
        return -1.0
    return min((distance(placed, o) for o in obstacles), default=math.inf)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return open_area_paper()


# --- exact collision checks -------------------------------------------------------------------


@pytest.mark.parametrize("margin", [0.0, 0.2])
@pytest.mark.parametrize("body", ["ego", "disk", "skewed"])
def test_checker_agrees_with_geometry(scenario: Scenario, margin: float, body: str) -> None:
    footprint = {
        "ego": scenario.footprint,
        "disk": disk_footprint(),
        "skewed": Polygon.from_vertices(
            np.array([[-1.0, -0.5], [2.0, -0.8], [2.2, 0.6], [-0.8, 0.9]])
        ),
    }[body]
    obstacles = (*scenario.static_obstacles, Disk(np.array([9.0, 3.0]), 0.8))
    checker = FootprintChecker(footprint, obstacles, scenario.drivable, margin=margin)
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(-1.0, 13.0, (1500, 2)), rng.uniform(-4.0, 4.0, 1500)])
    n_free = 0
    for pose in poses:
        truth = pose_clearance(footprint, pose, obstacles, scenario.drivable) > margin
        assert checker.pose_free(pose) == truth, pose
        n_free += truth
    assert 0 < n_free < len(poses)
