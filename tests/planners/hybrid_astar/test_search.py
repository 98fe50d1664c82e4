"""Tests of the Hybrid A* search (planners/hybrid_astar/search.py, config.py)."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from typing import Any

import numpy as np
import pytest

from planners.hybrid_astar import (
    HybridAStar,
    HybridAStarConfig,
    HybridAStarResult,
    hybrid_astar,
)
from raltper_gym.geometry import Polygon, Shape, distance, footprint_at
from raltper_gym.scenarios import Scenario, open_area_paper

GAP_CENTRE = np.array([7.0, 5.0])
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


def assert_path_valid(
    result: HybridAStarResult,
    body: Polygon,
    scenario: Scenario,
    start: np.ndarray,
    goal: np.ndarray,
    config: HybridAStarConfig,
    substeps: int = 3,
) -> None:
    path = result.path
    assert result.success, result.message
    assert path.ndim == 2 and path.shape[1] == 3 and len(path) >= 2
    assert result.directions.shape == (len(path),)
    assert set(np.unique(result.directions)) <= {-1, 1}
    np.testing.assert_allclose(path[0], start, atol=1e-9)
    end_err = math.hypot(*(path[-1, :2] - goal[:2]))
    assert end_err <= config.goal_xy_tolerance + 1e-9
    if config.goal_heading_tolerance is not None:
        heading_err = abs((path[-1, 2] - goal[2] + math.pi) % (2 * math.pi) - math.pi)
        assert heading_err <= config.goal_heading_tolerance + 1e-9
    steps = np.hypot(*np.diff(path[:, :2], axis=0).T)
    assert steps.max() <= config.path_resolution + 1e-9
    assert result.length == pytest.approx(steps.sum(), rel=0.02)
    # every output pose, and sub-samples between consecutive poses, collision-free (exact)
    obstacles = scenario.static_obstacles
    for i in range(len(path)):
        poses = [path[i]]
        if i + 1 < len(path):
            poses += [path[i] + (path[i + 1] - path[i]) * k / substeps for k in range(1, substeps)]
        for pose in poses:
            clearance = pose_clearance(body, pose, obstacles, scenario.drivable)
            assert clearance > config.collision_margin, (i, pose, clearance)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return open_area_paper()


@pytest.fixture(scope="module")
def ego_result(scenario: Scenario) -> HybridAStarResult:
    return hybrid_astar(scenario)


@pytest.fixture(scope="module")
def disk_result(scenario: Scenario) -> HybridAStarResult:
    planner = HybridAStar(disk_footprint(), scenario.static_obstacles, scenario.drivable)
    return planner.plan(scenario.start, scenario.goal)


# --- the paper's open area --------------------------------------------------------------------


def test_ego_path_is_valid(scenario: Scenario, ego_result: HybridAStarResult) -> None:
    assert_path_valid(
        ego_result, scenario.footprint, scenario, scenario.start, scenario.goal, HybridAStarConfig()
    )
    assert ego_result.message == "path found"
    assert ego_result.expansions < HybridAStarConfig().max_expansions


def test_ego_takes_the_gap(ego_result: HybridAStarResult) -> None:
    """The 3 m x 2 m ego fits the 2.6 m gap, so the short route goes through it."""
    gap_distance = np.hypot(*(ego_result.path[:, :2] - GAP_CENTRE).T).min()
    assert gap_distance < 0.5
    assert ego_result.length < 12.5


def test_disk_footprint_detours(
    scenario: Scenario, ego_result: HybridAStarResult, disk_result: HybridAStarResult
) -> None:
    """The enclosing disk (diameter 3.61 m) does not fit the gap and must go round."""
    body = disk_footprint()
    assert_path_valid(
        disk_result, body, scenario, scenario.start, scenario.goal, HybridAStarConfig()
    )
    gap_distance = np.hypot(*(disk_result.path[:, :2] - GAP_CENTRE).T).min()
    assert gap_distance > 2.0
    assert disk_result.length > ego_result.length + 1.0


def test_swept_path_keeps_the_margin(scenario: Scenario) -> None:
    cfg = HybridAStarConfig(collision_margin=0.1)
    result = hybrid_astar(scenario, cfg)
    assert_path_valid(result, scenario.footprint, scenario, scenario.start, scenario.goal, cfg)


def test_forward_only_uses_no_reverse(scenario: Scenario) -> None:
    cfg = HybridAStarConfig(allow_reverse=False)
    result = hybrid_astar(scenario, cfg)
    assert_path_valid(result, scenario.footprint, scenario, scenario.start, scenario.goal, cfg)
    assert np.all(result.directions == 1)


def test_reverse_into_a_pocket() -> None:
    """Goal facing out of a dead-end corridor: reachable only by backing in."""
    sc = _dead_end_corridor()
    start = np.array([2.0, 6.0, 0.0])
    goal = np.array([10.3, 6.0, math.pi])
    cfg = HybridAStarConfig()
    result = HybridAStar.from_scenario(sc, cfg).plan(start, goal)
    assert_path_valid(result, sc.footprint, sc, start, goal, cfg)
    assert np.any(result.directions == -1)


def test_reference_point_outside_the_footprint(scenario: Scenario) -> None:
    """The reference point need not lie inside the body (here 0.5 m behind it)."""
    body = Polygon.rectangle(3.0, 2.0, center=(2.0, 0.0))
    planner = HybridAStar(body, scenario.static_obstacles, scenario.drivable)
    assert planner.checker.inradius == -math.inf
    start, goal = np.array([1.0, 2.0, math.pi / 4]), np.array([8.5, 8.5, math.pi / 4])
    result = planner.plan(start, goal)
    assert_path_valid(result, body, scenario, start, goal, HybridAStarConfig())


def test_planner_is_reusable_and_caches_the_goal_table(scenario: Scenario) -> None:
    planner = HybridAStar.from_scenario(scenario)
    first = planner.plan(scenario.start, scenario.goal)
    second = planner.plan(scenario.start, scenario.goal)
    assert first.success and second.success
    assert second.heuristic_time_s == 0.0
    np.testing.assert_allclose(first.path, second.path)
    assert planner.build_time_s > 0.0


# --- failures ---------------------------------------------------------------------------------


def test_goal_in_collision_fails_immediately(scenario: Scenario) -> None:
    planner = HybridAStar.from_scenario(scenario)
    t0 = time.perf_counter()
    result = planner.plan(scenario.start, np.array([5.5, 6.5, 0.0]))  # on the rectangle
    assert time.perf_counter() - t0 < 0.05
    assert not result.success
    assert result.message == "goal in collision"
    assert result.expansions == 0
    assert result.path.shape == (0, 3) and result.directions.shape == (0,)


def test_goal_outside_drivable_fails(scenario: Scenario) -> None:
    result = HybridAStar.from_scenario(scenario).plan(scenario.start, [11.5, 6.0, 0.0])
    assert not result.success and result.message == "goal in collision"


def test_start_in_collision_fails_immediately(scenario: Scenario) -> None:
    result = hybrid_astar(scenario, start=np.array([7.0, 5.0, 0.0]))  # across the gap
    assert not result.success
    assert result.message == "start in collision"
    assert result.time_s < 0.05


def test_enclosed_goal_fails_fast() -> None:
    """A goal walled in (gaps far narrower than the ego) is unreachable."""
    walls = (
        Polygon.rectangle(6.0, 0.4, center=(9.0, 11.0)),
        Polygon.rectangle(6.0, 0.4, center=(9.0, 7.0)),
        Polygon.rectangle(0.4, 3.4, center=(6.2, 9.0)),
        Polygon.rectangle(0.4, 3.4, center=(11.8, 9.0)),
    )
    sc = _scenario(walls)
    planner = HybridAStar.from_scenario(sc)
    result = planner.plan(np.array([2.0, 2.0, 0.0]), np.array([9.0, 9.0, 0.0]))
    assert not result.success
    assert result.message.startswith("no path exists")
    assert result.expansions == 0  # the holonomic relaxation settles it before any expansion


def test_unreachable_goal_fails_quickly_when_the_space_is_small() -> None:
    """Forward only, the goal facing out of a dead-end corridor cannot be reached (one must
    back in, and the map is too cramped to turn around), yet the holonomic relaxation sees a
    way: the search exhausts the space."""
    sc = _dead_end_corridor()
    cfg = HybridAStarConfig(allow_reverse=False)
    result = HybridAStar.from_scenario(sc, cfg).plan([2.0, 6.0, 0.0], [10.3, 6.0, math.pi])
    assert not result.success
    assert result.message == "no path exists (search space exhausted)"
    assert result.expansions > 0
    assert result.expansions < cfg.max_expansions


def test_unreachable_goal_stops_at_the_expansion_budget() -> None:
    """The same dead end at the edge of a 30 m x 30 m map: too many poses to exhaust."""
    sc = _dead_end_corridor(size=30.0)
    cfg = HybridAStarConfig(allow_reverse=False, max_expansions=2000)
    planner = HybridAStar.from_scenario(sc, cfg)
    result = planner.plan([5.0, 15.0, 0.0], [28.3, 15.0, math.pi])
    assert not result.success
    assert result.message == "expansion budget exhausted (max_expansions=2000)"
    assert result.expansions == cfg.max_expansions


def test_expansion_budget_returns_the_best_path_so_far() -> None:
    """With a strict optimality bound the search keeps improving; at the budget it returns
    the best path it has instead of failing."""
    sc = _dead_end_corridor(size=30.0)
    cfg = HybridAStarConfig(suboptimality=0.0, max_expansions=2000)
    result = HybridAStar.from_scenario(sc, cfg).plan([5.0, 15.0, 0.0], [28.3, 15.0, math.pi])
    assert result.success
    assert result.message.startswith("path found")
    assert "expansion budget reached, max_expansions=2000" in result.message
    assert result.expansions == cfg.max_expansions


def test_too_small_a_budget_fails_and_names_it() -> None:
    """Backing into the pocket takes 790 expansions; with 100 the search gives up."""
    sc = _dead_end_corridor()
    cfg = HybridAStarConfig(max_expansions=100)
    result = HybridAStar.from_scenario(sc, cfg).plan([2.0, 6.0, 0.0], [10.3, 6.0, math.pi])
    assert not result.success
    assert result.message == "expansion budget exhausted (max_expansions=100)"
    assert result.expansions == 100
    assert result.path.shape == (0, 3)


def test_time_budget_still_applies_when_set() -> None:
    """A wall-clock budget, off by default, stops the search when a user sets it."""
    sc = _dead_end_corridor(size=30.0)
    cfg = HybridAStarConfig(allow_reverse=False, max_expansions=10**9, time_budget_s=0.3)
    planner = HybridAStar.from_scenario(sc, cfg)
    t0 = time.perf_counter()
    result = planner.plan([5.0, 15.0, 0.0], [28.3, 15.0, math.pi])
    wall = time.perf_counter() - t0
    assert not result.success
    assert result.message == "time budget exhausted (time_budget_s=0.3)"
    assert wall <= 0.3 + 0.1


def test_time_budget_returns_the_best_path_so_far() -> None:
    """At a wall-clock budget, too, the search returns the best path it has."""
    sc = _dead_end_corridor(size=30.0)
    cfg = HybridAStarConfig(suboptimality=0.0, max_expansions=10**9, time_budget_s=0.3)
    result = HybridAStar.from_scenario(sc, cfg).plan([5.0, 15.0, 0.0], [28.3, 15.0, math.pi])
    assert result.success
    assert "time budget reached, time_budget_s=0.3" in result.message
    assert result.time_s <= 0.3 + 0.1


# --- determinism ------------------------------------------------------------------------------


def test_the_same_search_gives_the_same_result() -> None:
    sc = _dead_end_corridor()
    start, goal = [2.0, 6.0, 0.0], [10.3, 6.0, math.pi]
    first = HybridAStar.from_scenario(sc).plan(start, goal)
    second = HybridAStar.from_scenario(sc).plan(start, goal)
    assert first.success and second.success
    assert first.expansions == second.expansions
    np.testing.assert_array_equal(first.path, second.path)
    np.testing.assert_array_equal(first.directions, second.directions)


def test_the_result_does_not_depend_on_machine_load() -> None:
    """No wall-clock budget (the default): a busy CPU slows the search, never changes it."""
    sc = _dead_end_corridor()
    start, goal = [2.0, 6.0, 0.0], [10.3, 6.0, math.pi]
    cfg = HybridAStarConfig(time_budget_s=None)
    idle = HybridAStar.from_scenario(sc, cfg).plan(start, goal)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.05)  # let the busy loop start
        loaded = [HybridAStar.from_scenario(sc, cfg).plan(start, goal) for _ in range(3)]
    finally:
        busy.kill()
        busy.wait()
    for res in loaded:
        assert res.success and res.message == idle.message
        assert res.expansions == idle.expansions
        np.testing.assert_array_equal(res.path, idle.path)


def test_config_rejects_bad_budgets() -> None:
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="max_expansions"):
            HybridAStarConfig(max_expansions=bad)  # type: ignore[arg-type]
    for bad_s in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="time_budget_s"):
            HybridAStarConfig(time_budget_s=bad_s)
    assert HybridAStarConfig().time_budget_s is None
    assert HybridAStarConfig(max_expansions=np.int64(5)).max_expansions == 5


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="n_steer"):
        HybridAStarConfig(n_steer=4)
    with pytest.raises(ValueError, match="min_turn_radius"):
        HybridAStarConfig(min_turn_radius=0.0)
    with pytest.raises(ValueError, match="reverse_penalty"):
        HybridAStarConfig(reverse_penalty=0.5)


@pytest.mark.parametrize(
    ("kwargs", "error", "names"),
    [
        ({"heading_bins": 2.5}, TypeError, "HybridAStarConfig.heading_bins must be an int"),
        ({"n_steer": 5.0}, TypeError, "HybridAStarConfig.n_steer must be an int"),
        ({"allow_reverse": 1}, TypeError, "HybridAStarConfig.allow_reverse must be True or"),
        ({"swept_check": "no"}, TypeError, "HybridAStarConfig.swept_check must be True or"),
        ({"xy_resolution": "0.5"}, TypeError, "HybridAStarConfig.xy_resolution must be a num"),
        ({"reverse_penalty": math.nan}, ValueError, "HybridAStarConfig.reverse_penalty must be"),
        ({"goal_xy_tolerance": math.nan}, ValueError, "HybridAStarConfig.goal_xy_tolerance"),
        ({"heuristic_weight": math.inf}, ValueError, "HybridAStarConfig.heuristic_weight"),
        ({"suboptimality": math.nan}, ValueError, "HybridAStarConfig.suboptimality"),
        ({"goal_heading_tolerance": "0.1"}, TypeError, "goal_heading_tolerance"),
    ],
)
def test_config_checks_every_field_type(
    kwargs: dict[str, Any], error: type[Exception], names: str
) -> None:
    """Every field is type-checked naming it, as RaltperConfig's and NMPCConfig's are (a float
    count, a truthy string or NaN had been accepted, a string length crashed in math)."""
    with pytest.raises(error, match=names):
        HybridAStarConfig(**kwargs)
    assert HybridAStarConfig(suboptimality=math.inf).suboptimality == math.inf  # the default
    assert HybridAStarConfig(allow_reverse=np.True_, heading_bins=np.int64(36)).heading_bins == 36


# --- helpers ----------------------------------------------------------------------------------


def _scenario(obstacles: tuple[Shape, ...], size: float = 12.0) -> Scenario:
    base = open_area_paper()
    return Scenario(
        name="test",
        drivable=Polygon.rectangle(size, size, center=(size / 2, size / 2)),
        static_obstacles=obstacles,
        start=base.start,
        goal=base.goal,
        footprint=base.footprint,
        dt=base.dt,
    )


def _dead_end_corridor(size: float = 12.0) -> Scenario:
    """A 2.3 m wide, 6 m long corridor at mid-height, closed by the map's east edge."""
    mid, east = size / 2, size - 3.0
    return _scenario(
        (
            Polygon.rectangle(6.0, 1.0, center=(east, mid - 1.65)),
            Polygon.rectangle(6.0, 1.0, center=(east, mid + 1.65)),
        ),
        size,
    )


@pytest.mark.parametrize(
    ("start", "goal", "names"),
    [
        ([2.0, 2.0], [10.0, 10.0, 0.0], "start must be a pose"),
        ([2.0, 2.0, 0.0], [10.0, 10.0], "goal must be a pose"),
        ("ab", [10.0, 10.0, 0.0], "start must be a pose"),
        (None, [10.0, 10.0, 0.0], "start must be a pose"),
        ([2.0, 2.0, 0.0], [10.0, 10.0, math.inf], "goal must be a finite pose"),
    ],
)
def test_plan_names_a_bad_pose(scenario: Scenario, start: Any, goal: Any, names: str) -> None:
    """A pose that is not 3 finite numbers is refused naming it (a 2-vector had raised
    numpy's "cannot reshape array of size 2 into shape (3,)", a NaN heuristic pose
    "cannot convert float NaN to integer")."""
    planner = HybridAStar.from_scenario(scenario)
    with pytest.raises(ValueError, match=names):
        planner.plan(start, goal)
    with pytest.raises(ValueError, match="pose must be a finite pose"):
        planner.heuristic([math.nan, 2.0, 0.0], [10.0, 10.0, 0.0])


def test_planner_config_must_be_a_config(scenario: Scenario) -> None:
    with pytest.raises(TypeError, match=r"HybridAStarConfig\.from_dict"):
        HybridAStar.from_scenario(scenario, {"max_expansions": 5})  # type: ignore[arg-type]
