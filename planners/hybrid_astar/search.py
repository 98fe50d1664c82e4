"""The Hybrid A* search over a static map: :class:`HybridAStar` and :func:`hybrid_astar`.

The search expands continuous poses ``(x, y, θ)`` with the motion primitives (arcs of
``n_steer`` curvatures, forward and optionally in reverse), keeps one pose per cell of an
``(x, y, θ)`` grid, orders the open poses by cost so far plus the weighted estimate of
:mod:`planners.hybrid_astar.heuristic`, and every few expansions (always near the goal) tries
an analytic shot (:mod:`planners.hybrid_astar.curves`) to the goal. Every motion is checked by
the :class:`~planners.hybrid_astar.footprint.FootprintChecker`.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planners.hybrid_astar.config import HybridAStarConfig, HybridAStarResult
from planners.hybrid_astar.curves import (
    PathPiece,
    PoseLike,
    advance,
    dubins_paths,
    pieces_length,
    reeds_shepp_paths,
    sample_pieces,
)
from planners.hybrid_astar.footprint import FootprintChecker
from planners.hybrid_astar.heuristic import HolonomicHeuristic
from raltper_gym.geometry import Polygon, Shape, wrap_angle

if TYPE_CHECKING:
    from raltper_gym.scenarios import Scenario

__all__ = ["HybridAStar", "hybrid_astar"]

_TWO_PI = 2.0 * math.pi
_KEY_STRIDE = 1 << 32  # packs (ix, iy) into one int key; |iy| < 2**31 cells


@dataclass(frozen=True)
class _Primitive:
    kappa: float
    length: float  # signed
    end: tuple[float, float, float]  # body-frame end offset (dx, dy, dθ)
    mid: tuple[float, float]  # body-frame offset of the midpoint
    checks: tuple[tuple[float, float, float], ...]  # body-frame offsets of the check poses
    extra: float  # swept-margin increment of the checks (m)
    quick_radius: float  # the whole motion lies within this of the midpoint's reference (m)
    cost: float  # arc-length cost incl. reverse and steering penalties


@dataclass(slots=True)
class _Node:
    x: float
    y: float
    th: float
    g: float
    parent: int
    kappa: float = 0.0
    length: float = 0.0  # signed arc length of the primitive from the parent


def _pose(name: str, value: PoseLike) -> tuple[float, float, float]:
    """``value`` as a finite pose ``(x, y, θ)``; ``ValueError`` naming ``name`` otherwise."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.size != 3:
        raise ValueError(f"{name} must be a pose (x, y, θ) of 3 numbers (m, m, rad), got {value!r}")
    x, y, th = (float(v) for v in arr.reshape(3))
    if not all(math.isfinite(v) for v in (x, y, th)):
        raise ValueError(f"{name} must be a finite pose (x, y, θ), got {value!r}")
    return x, y, th


class HybridAStar:
    """Hybrid A* over a static map: convex ``footprint`` (body frame, reference point at the
    origin), ``obstacles`` and the convex ``drivable`` polygon.

    Construction builds the clearance grid and the free-cell graph of the heuristic (once per
    map); :meth:`plan` builds the holonomic table of its goal (cached per goal cell) and
    searches within ``config.max_expansions`` node expansions (and within
    ``config.time_budget_s`` of wall-clock time, when that is set).
    """

    def __init__(
        self,
        footprint: Polygon,
        obstacles: Sequence[Shape],
        drivable: Polygon,
        config: HybridAStarConfig | None = None,
    ) -> None:
        t0 = time.perf_counter()
        if config is not None and not isinstance(config, HybridAStarConfig):
            raise TypeError(
                "config must be a HybridAStarConfig or None (HybridAStarConfig.from_dict(...) "
                f"builds one from a dict), got {type(config).__name__}"
            )
        self.config = config if config is not None else HybridAStarConfig()
        cfg = self.config
        self.checker = FootprintChecker(
            footprint,
            obstacles,
            drivable,
            margin=cfg.collision_margin,
            resolution=cfg.clearance_resolution,
        )
        self._primitives = self._make_primitives()
        self._heuristic = HolonomicHeuristic(
            self.checker, cfg.collision_margin, cfg.heuristic_resolution
        )
        #: wall-clock time (s) of building the map tables at construction
        self.build_time_s = time.perf_counter() - t0

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, config: HybridAStarConfig | None = None
    ) -> HybridAStar:
        """A planner for the static part of ``scenario`` (footprint, obstacles, drivable)."""
        return cls(scenario.footprint, scenario.static_obstacles, scenario.drivable, config)

    @property
    def max_cached_goals(self) -> int:
        """How many goals' holonomic tables are kept (least recently used dropped first)."""
        return self._heuristic.max_cached_goals

    @max_cached_goals.setter
    def max_cached_goals(self, value: int) -> None:
        self._heuristic.max_cached_goals = value

    # -- set-up ----------------------------------------------------------------------------

    def _make_primitives(self) -> list[_Primitive]:
        cfg = self.config
        kmax = 1.0 / cfg.min_turn_radius
        kappas = [0.0] if cfg.n_steer == 1 else np.linspace(-kmax, kmax, cfg.n_steer).tolist()
        n_sub = max(1, math.ceil(cfg.step / cfg.collision_step))
        ds = cfg.step / n_sub
        prims = []
        for d in (1.0, -1.0) if cfg.allow_reverse else (1.0,):
            for kappa in kappas:
                checks = tuple(
                    advance(0.0, 0.0, 0.0, kappa, d * (k + 0.5) * ds) for k in range(n_sub)
                )
                mid = advance(0.0, 0.0, 0.0, kappa, d * 0.5 * cfg.step)
                rc = self.checker.circumradius
                extra = 0.5 * ds * (1.0 + abs(kappa) * rc) if cfg.swept_check else 0.0
                cost = cfg.step * (1.0 if d > 0 else cfg.reverse_penalty)
                cost += cfg.steer_penalty * cfg.step * abs(kappa) / kmax
                prims.append(
                    _Primitive(
                        kappa=kappa,
                        length=d * cfg.step,
                        end=advance(0.0, 0.0, 0.0, kappa, d * cfg.step),
                        mid=(mid[0], mid[1]),
                        checks=checks,
                        extra=extra,
                        quick_radius=rc + 0.5 * cfg.step,
                        cost=cost,
                    )
                )
        return prims

    # -- planning --------------------------------------------------------------------------

    def heuristic(self, pose: PoseLike, goal: PoseLike) -> float:
        """The search's cost-to-go estimate (m) from ``pose`` to ``goal`` (inf: unreachable)."""
        px, py, _ = _pose("pose", pose)
        gx, gy, _ = _pose("goal", goal)
        table = self._heuristic.table(gx, gy)
        return self._heuristic.estimate(px, py, gx, gy, table)

    def plan(self, start: PoseLike, goal: PoseLike) -> HybridAStarResult:
        """Search a path from pose ``start`` to pose ``goal`` (``(x, y, θ)``, m and rad)."""
        t0 = time.perf_counter()
        cfg = self.config
        chk = self.checker
        sx, sy, sth = _pose("start", start)
        gx, gy, gth = _pose("goal", goal)

        def elapsed() -> float:
            return time.perf_counter() - t0

        if not chk.free(gx, gy, gth):
            return HybridAStarResult.failure("goal in collision", 0, elapsed())
        if not chk.free(sx, sy, sth):
            return HybridAStarResult.failure("start in collision", 0, elapsed())
        table = self._heuristic.table(gx, gy)
        h_time = table.time_s if table is not None else 0.0
        h0 = self._heuristic.estimate(sx, sy, gx, gy, table)
        if not math.isfinite(h0):
            return HybridAStarResult.failure(
                "no path exists (goal unreachable even for the holonomic relaxation)",
                0,
                elapsed(),
                h_time,
            )
        if self._at_goal(sx, sy, sth, gx, gy, gth):
            return self._result([], (sx, sy, sth), 0, elapsed(), h_time, analytic=False)

        nodes: list[_Node] = [_Node(sx, sy, sth, 0.0, -1)]
        tie = 0
        open_heap: list[tuple[float, int, int]] = [(cfg.heuristic_weight * h0, tie, 0)]
        best_g: dict[int, float] = {self._key(sx, sy, sth): 0.0}
        closed: set[int] = set()
        expansions = 0
        kmax = 1.0 / cfg.min_turn_radius
        w = cfg.heuristic_weight
        max_expansions = cfg.max_expansions
        timed = cfg.time_budget_s is not None  # the wall-clock budget is checked only when set
        deadline = cfg.time_budget_s if cfg.time_budget_s is not None else math.inf
        accept = 1.0 + cfg.suboptimality
        prims = self._primitives
        shots = reeds_shepp_paths if cfg.allow_reverse else dubins_paths
        start_pose = (sx, sy, sth)
        goal_pose = (gx, gy, gth)
        # the best solution so far: (cost, node id, analytic tail)
        incumbent: tuple[float, int, tuple[PathPiece, ...]] | None = None

        def finish(note: str = "") -> HybridAStarResult:
            assert incumbent is not None
            _, inid, tail = incumbent
            res = self._result(
                self._pieces_to(nodes, inid) + list(tail),
                start_pose,
                expansions,
                elapsed(),
                h_time,
                analytic=bool(tail),
                goal=goal_pose if tail else None,
            )
            res.message += note
            return res

        def out_of(budget: str) -> HybridAStarResult:
            """The result when the ``budget`` ("expansion" or "time") has run out."""
            if budget == "expansion":
                name = f"max_expansions={max_expansions}"
            else:
                name = f"time_budget_s={deadline:g}"
            if incumbent is not None:
                return finish(f" ({budget} budget reached, {name}; best so far)")
            return HybridAStarResult.failure(
                f"{budget} budget exhausted ({name})", expansions, elapsed(), h_time
            )

        while open_heap:
            if timed and elapsed() > deadline:
                return out_of("time")
            f, _, nid = heapq.heappop(open_heap)
            if incumbent is not None and incumbent[0] <= accept * f:
                return finish()
            node = nodes[nid]
            key = self._key(node.x, node.y, node.th)
            if key in closed or node.g > best_g.get(key, math.inf) + 1e-9:
                continue
            if expansions >= max_expansions:
                return out_of("expansion")
            closed.add(key)
            expansions += 1
            x, y, th = node.x, node.y, node.th
            ndir = 0.0 if node.length == 0.0 else math.copysign(1.0, node.length)
            if self._at_goal(x, y, th, gx, gy, gth) and (
                incumbent is None or node.g < incumbent[0]
            ):
                incumbent = (node.g, nid, ())
                if incumbent[0] <= accept * f:
                    return finish()
            if (
                expansions == 1
                or expansions % cfg.analytic_expansion_every == 0
                or math.hypot(x - gx, y - gy) < cfg.analytic_near_distance
            ) and (incumbent is None or node.g + math.hypot(x - gx, y - gy) < incumbent[0]):
                for cand in shots(
                    (x, y, th), goal_pose, cfg.min_turn_radius, cfg.analytic_candidates
                ):
                    if timed and elapsed() > deadline:
                        break
                    cost = node.g + self._pieces_cost(cand, ndir, node.kappa)
                    if incumbent is not None and cost >= incumbent[0]:
                        continue
                    if chk.pieces_free(
                        (x, y, th), cand, cfg.collision_step, cfg.swept_check, cfg.step
                    ):
                        incumbent = (cost, nid, cand)
                        break
                if incumbent is not None and incumbent[0] <= accept * f:
                    return finish()
            c, s = math.cos(th), math.sin(th)
            for prim in prims:
                if timed and elapsed() > deadline:
                    break
                dx, dy, dth = prim.end
                nx_ = x + c * dx - s * dy
                ny_ = y + s * dx + c * dy
                nth = th + dth
                nkey = self._key(nx_, ny_, nth)
                if nkey in closed:
                    continue
                hval = self._heuristic.estimate(nx_, ny_, gx, gy, table)
                if hval == math.inf:
                    continue
                g2 = node.g + prim.cost
                g2 += cfg.steer_change_penalty * abs(prim.kappa - node.kappa) / kmax
                if ndir != 0.0 and (prim.length > 0.0) != (ndir > 0.0):
                    g2 += cfg.direction_change_penalty
                if g2 >= best_g.get(nkey, math.inf) - 1e-9:
                    continue
                if incumbent is not None and g2 + hval >= incumbent[0]:
                    continue
                if not self._primitive_free(x, y, th, c, s, prim):
                    continue
                best_g[nkey] = g2
                nodes.append(_Node(nx_, ny_, nth, g2, nid, prim.kappa, prim.length))
                tie += 1
                heapq.heappush(open_heap, (g2 + w * hval, tie, len(nodes) - 1))
        if incumbent is not None:
            return finish()
        return HybridAStarResult.failure(
            "no path exists (search space exhausted)", expansions, elapsed(), h_time
        )

    def _pieces_cost(self, pieces: Sequence[PathPiece], direction: float, kappa: float) -> float:
        """Search cost of driving ``pieces`` after a primitive of ``direction`` and ``kappa``."""
        cfg = self.config
        kmax = 1.0 / cfg.min_turn_radius
        cost = 0.0
        for k, s in pieces:
            length = abs(s)
            cost += length * (1.0 if s > 0.0 else cfg.reverse_penalty)
            cost += cfg.steer_penalty * length * abs(k) / kmax
            cost += cfg.steer_change_penalty * abs(k - kappa) / kmax
            d = 1.0 if s > 0.0 else -1.0
            if direction != 0.0 and d != direction:
                cost += cfg.direction_change_penalty
            direction, kappa = d, k
        return cost

    # -- helpers ---------------------------------------------------------------------------

    def _key(self, x: float, y: float, th: float) -> int:
        cfg = self.config
        ix = math.floor(x / cfg.xy_resolution)
        iy = math.floor(y / cfg.xy_resolution)
        ith = int((th % _TWO_PI) / _TWO_PI * cfg.heading_bins) % cfg.heading_bins
        return (ix * _KEY_STRIDE + iy) * cfg.heading_bins + ith

    def _at_goal(self, x: float, y: float, th: float, gx: float, gy: float, gth: float) -> bool:
        cfg = self.config
        if math.hypot(x - gx, y - gy) > cfg.goal_xy_tolerance:
            return False
        tol = cfg.goal_heading_tolerance
        return tol is None or abs(wrap_angle(th - gth)) <= tol

    def _primitive_free(
        self, x: float, y: float, th: float, c: float, s: float, prim: _Primitive
    ) -> bool:
        chk = self.checker
        mx, my = prim.mid
        if chk.disk_free(x + c * mx - s * my, y + s * mx + c * my, prim.quick_radius):
            return True
        extra = prim.extra
        for dx, dy, dth in prim.checks:
            if not chk.free(x + c * dx - s * dy, y + s * dx + c * dy, th + dth, extra):
                return False
        return True

    @staticmethod
    def _pieces_to(nodes: list[_Node], nid: int) -> list[PathPiece]:
        pieces: list[PathPiece] = []
        while nid > 0:
            node = nodes[nid]
            pieces.append(PathPiece(node.kappa, node.length))
            nid = node.parent
        pieces.reverse()
        return pieces

    def _result(
        self,
        pieces: list[PathPiece],
        start: tuple[float, float, float],
        expansions: int,
        time_s: float,
        h_time: float,
        *,
        analytic: bool = False,
        goal: tuple[float, float, float] | None = None,
    ) -> HybridAStarResult:
        path, dirs = sample_pieces(start, pieces, self.config.path_resolution)
        if goal is not None:  # the analytic shot ends at the goal up to round-off
            path[-1, :2] = goal[:2]
            path[-1, 2] = path[-1, 2] + wrap_angle(goal[2] - path[-1, 2])
        return HybridAStarResult(
            success=True,
            path=path,
            directions=dirs,
            length=pieces_length(pieces),
            expansions=expansions,
            time_s=time_s,
            message="path found",
            heuristic_time_s=h_time,
            analytic=analytic,
        )


def hybrid_astar(
    scenario: Scenario,
    config: HybridAStarConfig | None = None,
    start: PoseLike | None = None,
    goal: PoseLike | None = None,
) -> HybridAStarResult:
    """Plan on ``scenario`` from ``start`` (default ``scenario.start``) to ``goal`` (default
    ``scenario.goal``); builds a :class:`HybridAStar` (map tables) and calls :meth:`plan`."""
    planner = HybridAStar.from_scenario(scenario, config)
    return planner.plan(
        scenario.start if start is None else start, scenario.goal if goal is None else goal
    )
