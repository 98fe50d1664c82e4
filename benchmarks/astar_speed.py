"""Speed of the Hybrid A* initial path search (planners/hybrid_astar/).

Run: ``python benchmarks/astar_speed.py [--runs 10]``. Prints a markdown table with, per case,
the median over ``--runs`` runs of

* build: constructing :class:`HybridAStar` (clearance grid + free-cell graph of the heuristic),
* table: the goal's holonomic Dijkstra table (built inside ``plan``, part of its time),
* plan (cold): ``plan`` on a fresh planner, table included,
* plan (warm): ``plan`` again on the same planner (the goal's table is cached),
* total: build + plan (cold), what a one-shot :func:`hybrid_astar` call costs,

beside the work the search did: its node expansions (deterministic: the same in every run),
the budget it had (``max_expansions``, and ``time_budget_s`` where set) and the plan time per
expansion.

Target: total <= 100 ms on the paper's open area; unreachable goals fail within their budget.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

from planners.hybrid_astar import HybridAStar, HybridAStarConfig, HybridAStarResult
from raltper_gym.geometry import Polygon, Shape
from raltper_gym.scenarios import Scenario, open_area_paper


@dataclass
class Case:
    """One benchmark case: a map, a footprint, a query and a planner configuration."""

    name: str
    scenario: Scenario
    footprint: Polygon
    start: np.ndarray
    goal: np.ndarray
    config: HybridAStarConfig


@dataclass
class Row:
    """Medians (ms) of one case and its last result."""

    case: Case
    build_ms: float
    table_ms: float
    cold_ms: float
    warm_ms: float
    result: HybridAStarResult

    @property
    def total_ms(self) -> float:
        return self.build_ms + self.cold_ms


def _with_obstacles(obstacles: tuple[Shape, ...], size: float = 12.0) -> Scenario:
    base = open_area_paper()
    return Scenario(
        name="custom",
        drivable=Polygon.rectangle(size, size, center=(size / 2, size / 2)),
        static_obstacles=obstacles,
        start=base.start,
        goal=base.goal,
        footprint=base.footprint,
        dt=base.dt,
    )


def _dead_end(size: float) -> Scenario:
    """A 2.3 m wide, 6 m long corridor at mid-height, closed by the map's east edge."""
    mid, east = size / 2, size - 3.0
    return _with_obstacles(
        (
            Polygon.rectangle(6.0, 1.0, center=(east, mid - 1.65)),
            Polygon.rectangle(6.0, 1.0, center=(east, mid + 1.65)),
        ),
        size,
    )


def cases() -> list[Case]:
    """The benchmark cases."""
    paper = open_area_paper()
    disk = Polygon.regular(
        32, math.sqrt(13.0) / 2.0 / math.cos(math.pi / 32), center=(0.0, 0.0), heading=0.0
    )
    corridor = _dead_end(12.0)
    big = _dead_end(30.0)
    walled = _with_obstacles(
        (
            Polygon.rectangle(6.0, 0.4, center=(9.0, 11.0)),
            Polygon.rectangle(6.0, 0.4, center=(9.0, 7.0)),
            Polygon.rectangle(0.4, 3.4, center=(6.2, 9.0)),
            Polygon.rectangle(0.4, 3.4, center=(11.8, 9.0)),
        )
    )
    pocket_start = np.array([2.0, 6.0, 0.0])
    pocket_goal = np.array([10.3, 6.0, math.pi])
    return [
        Case("open area, 3x2 ego", paper, paper.footprint, paper.start, paper.goal,
             HybridAStarConfig()),
        Case("open area, disk footprint", paper, disk, paper.start, paper.goal,
             HybridAStarConfig()),
        Case("dead-end pocket, reverse in", corridor, corridor.footprint, pocket_start,
             pocket_goal, HybridAStarConfig()),
        Case("30 m map, dead end, reverse in", big, big.footprint, np.array([5.0, 15.0, 0.0]),
             np.array([28.3, 15.0, math.pi]), HybridAStarConfig()),
        Case("unreachable: 12 m dead end, forward only", corridor, corridor.footprint,
             pocket_start, pocket_goal, HybridAStarConfig(allow_reverse=False)),
        Case("unreachable: 30 m dead end, forward only (3000 expansions)", big, big.footprint,
             np.array([5.0, 15.0, 0.0]), np.array([28.3, 15.0, math.pi]),
             HybridAStarConfig(allow_reverse=False, max_expansions=3000)),
        Case("unreachable: 30 m dead end, forward only (time budget 0.3 s)", big,
             big.footprint, np.array([5.0, 15.0, 0.0]), np.array([28.3, 15.0, math.pi]),
             HybridAStarConfig(allow_reverse=False, max_expansions=1_000_000, time_budget_s=0.3)),
        Case("unreachable: walled-in goal", walled, walled.footprint, np.array([2.0, 2.0, 0.0]),
             np.array([9.0, 9.0, 0.0]), HybridAStarConfig()),
        Case("goal in collision", paper, paper.footprint, paper.start,
             np.array([5.5, 6.5, 0.0]), HybridAStarConfig()),
    ]  # fmt: skip


def measure(case: Case, runs: int) -> Row:
    """Median timings of ``case`` over ``runs`` fresh planners."""
    build, table, cold, warm = [], [], [], []
    result: HybridAStarResult | None = None
    sc = case.scenario
    for _ in range(runs):
        t0 = time.perf_counter()
        planner = HybridAStar(case.footprint, sc.static_obstacles, sc.drivable, case.config)
        build.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        result = planner.plan(case.start, case.goal)
        cold.append(time.perf_counter() - t0)
        table.append(result.heuristic_time_s)
        t0 = time.perf_counter()
        planner.plan(case.start, case.goal)
        warm.append(time.perf_counter() - t0)
    assert result is not None
    return Row(
        case,
        1e3 * statistics.median(build),
        1e3 * statistics.median(table),
        1e3 * statistics.median(cold),
        1e3 * statistics.median(warm),
        result,
    )


def _budget(config: HybridAStarConfig) -> str:
    """The budget of ``config`` as the table shows it."""
    text = f"{config.max_expansions:,} expansions"
    if config.time_budget_s is not None:
        text += f", {config.time_budget_s:g} s"
    return text


def table(rows: list[Row]) -> str:
    """The markdown table of ``rows``."""
    lines = [
        "| case | build ms | table ms | plan ms (cold) | plan ms (warm) | total ms "
        "| expansions | budget | µs / expansion (warm) | length m | outcome |",
        "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---|",
    ]
    for r in rows:
        res = r.result
        length = f"{res.length:.2f}" if res.success else "-"
        per_exp = f"{1e3 * r.warm_ms / res.expansions:.0f}" if res.expansions else "-"
        lines.append(
            f"| {r.case.name} | {r.build_ms:.1f} | {r.table_ms:.1f} | {r.cold_ms:.1f} "
            f"| {r.warm_ms:.1f} | {r.total_ms:.1f} | {res.expansions} | {_budget(r.case.config)} "
            f"| {per_exp} | {length} | {res.message} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="runs per case (median)")
    args = parser.parse_args(argv)
    rows = [measure(c, args.runs) for c in cases()]
    print(f"Hybrid A* speed, median of {args.runs} runs\n")
    print(table(rows))
    paper = rows[0]
    verdict = "met" if paper.total_ms <= 100.0 else "MISSED"
    print(f"\nopen-area target (build + plan <= 100 ms): {verdict} ({paper.total_ms:.1f} ms)")
    for r in rows:
        cfg, res = r.case.config, r.result
        if res.expansions > cfg.max_expansions:
            print(f"WARNING: {r.case.name} expanded {res.expansions} > {cfg.max_expansions}")
        if cfg.time_budget_s is not None and r.cold_ms > 1e3 * cfg.time_budget_s + 50.0:
            budget_ms = 1e3 * cfg.time_budget_s
            print(f"WARNING: {r.case.name} took {r.cold_ms:.0f} ms > budget {budget_ms:.0f} ms")


if __name__ == "__main__":
    main()
