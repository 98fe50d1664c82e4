"""Settings and outcome of the Hybrid A* search: :class:`HybridAStarConfig`,
:class:`HybridAStarResult`."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from planners.layered import LayeredConfig

__all__ = ["HybridAStarConfig", "HybridAStarResult"]


@dataclass
class HybridAStarConfig(LayeredConfig):
    """Settings of :class:`HybridAStar`. Lengths in metres, angles in radians, times in seconds."""

    xy_resolution: float = 0.5
    """Cell size (m) of the ``(x, y)`` part of the closed-set grid: one pose is kept per cell."""
    heading_bins: int = 72
    """Number of heading cells of the closed-set grid (72: 5° each)."""
    step: float = 1.0
    """Arc length (m) of one motion primitive; should exceed the cell diagonal."""
    n_steer: int = 7
    """Number of curvature samples, evenly spaced in ``[-1/R, 1/R]``; odd, so that the straight
    primitive is one of them."""
    min_turn_radius: float = 2.0
    """Smallest turning radius R (m) of the primitives and of the analytic shot. For a car it
    is ``wheelbase / tan(max_steer)``; a differential drive can turn tighter at low speed
    (``v / ω``), so the value is a choice of how sharp the initial path may bend."""
    allow_reverse: bool = True
    """Expand reverse primitives too (and shoot Reeds–Shepp instead of Dubins paths)."""
    reverse_penalty: float = 2.0
    """Cost multiplier (≥ 1) on the arc length driven in reverse."""
    steer_penalty: float = 0.2
    """Extra cost per metre driven at full curvature (scaled by ``|κ| R``)."""
    steer_change_penalty: float = 0.2
    """Extra cost (m) per change of curvature by ``1/R`` between consecutive primitives."""
    direction_change_penalty: float = 2.0
    """Extra cost (m) for each switch between forward and reverse (a cusp)."""
    heuristic_weight: float = 1.0
    """Weight on the cost-to-go estimate (1: A*; larger: greedier, faster, longer paths)."""
    analytic_expansion_every: int = 5
    """Try the analytic shot to the goal every this many expansions (1: every expansion)."""
    analytic_near_distance: float = 4.0
    """Always try the analytic shot from poses closer to the goal than this (m)."""
    analytic_candidates: int = 3
    """How many of the shortest analytic paths to check per shot (the shortest first)."""
    suboptimality: float = math.inf
    """Keep searching after the first solution until its cost is within this fraction of the
    smallest cost estimate still open (``math.inf``, the default: return the first solution,
    as classic Hybrid A* does; 0.1: a path provably within about 10 % of the best the lattice
    and the heuristic allow, at the price of many more expansions when reversing is needed,
    since the heuristic ignores headings). The best path so far is returned when a budget
    (``max_expansions``, ``time_budget_s``) runs out."""
    goal_xy_tolerance: float = 0.3
    """A search pose this close (m) to the goal position (and heading) ends the search."""
    goal_heading_tolerance: float | None = 0.15
    """Heading tolerance (rad) of that test, or ``None`` to ignore the heading there (the
    analytic shot always aims at the goal's heading)."""
    max_expansions: int = 10_000
    """Work budget of one :meth:`HybridAStar.plan` call: how many search nodes it may expand.
    The default budget, because it makes the result independent of how busy the machine is.
    It bounds all the work: an expansion checks at most one motion per primitive (``n_steer``,
    twice that with reverse) and at most ``analytic_candidates`` analytic shots, and every
    heap entry comes from one of those checks, so the primitives and the shots need no count
    of their own. When the budget is spent, the search returns the best path found so far, or
    else a failure whose message names the budget. The package's own searches (the paper's
    open area and random layouts with the rectangle and the disk footprint, the parking lot
    with its preset) use at most 71 expansions (median 1), and backing into a dead end takes
    790, so 10 000 leaves ample headroom; a search that fails at this budget takes 1 to 3 s
    on a 2-core development machine."""
    time_budget_s: float | None = None
    """Optional wall-clock budget (s) of one call, heuristic table included, checked in
    addition to ``max_expansions`` between expansions, analytic shots and primitives. ``None``
    (the default) means no wall-clock budget. Set it only where real-time behaviour is wanted:
    with it, a loaded machine can change the result."""
    collision_margin: float = 0.0
    """Required distance (m) between the footprint and every obstacle (strictly greater)."""
    collision_step: float = 0.1
    """Longest sub-step (m of arc length) between collision checks along a motion."""
    swept_check: bool = True
    """Raise the margin at each check by how far a footprint point moves in half a sub-step,
    which makes the whole continuous motion (not only its samples) collision-free."""
    clearance_resolution: float = 0.1
    """Cell size (m) of the precomputed obstacle-clearance grid (memory grows as its inverse
    square; the exact check settles what the grid cannot)."""
    heuristic_resolution: float = 0.25
    """Cell size (m) of the holonomic-with-obstacles heuristic grid (Dijkstra per goal)."""
    path_resolution: float = 0.1
    """Largest spacing (m) between consecutive poses of the output path."""

    def __post_init__(self) -> None:
        # the budgets first (their messages take any type), then every field against its
        # annotation, naming the field (``suboptimality`` may be +inf, its default)
        self._check_budgets()
        self._check_types(infinite=frozenset({"suboptimality"}))
        positive = (
            "xy_resolution",
            "step",
            "min_turn_radius",
            "collision_step",
            "clearance_resolution",
            "heuristic_resolution",
            "path_resolution",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if self.heading_bins < 1:
            raise ValueError(f"heading_bins must be >= 1, got {self.heading_bins}")
        if self.n_steer < 1 or self.n_steer % 2 == 0:
            raise ValueError(
                f"n_steer must be odd and >= 1 (so that straight is included), got {self.n_steer}"
            )
        if self.reverse_penalty < 1.0:
            raise ValueError(f"reverse_penalty must be >= 1, got {self.reverse_penalty}")
        for name in ("steer_penalty", "steer_change_penalty", "direction_change_penalty"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.heuristic_weight <= 0.0:
            raise ValueError(f"heuristic_weight must be > 0, got {self.heuristic_weight}")
        if self.analytic_expansion_every < 1:
            raise ValueError(
                f"analytic_expansion_every must be >= 1, got {self.analytic_expansion_every}"
            )
        if self.analytic_candidates < 1:
            raise ValueError(f"analytic_candidates must be >= 1, got {self.analytic_candidates}")
        if not self.suboptimality >= 0.0:
            raise ValueError(f"suboptimality must be >= 0, got {self.suboptimality}")
        if self.goal_xy_tolerance < 0.0:
            raise ValueError(f"goal_xy_tolerance must be >= 0, got {self.goal_xy_tolerance}")
        if self.goal_heading_tolerance is not None and self.goal_heading_tolerance < 0.0:
            raise ValueError(
                f"goal_heading_tolerance must be >= 0 or None, got {self.goal_heading_tolerance}"
            )
        if self.collision_margin < 0.0:
            raise ValueError(f"collision_margin must be >= 0, got {self.collision_margin}")

    def _check_budgets(self) -> None:
        if (
            isinstance(self.max_expansions, bool)
            or not isinstance(self.max_expansions, numbers.Integral)
            or self.max_expansions < 1
        ):
            raise ValueError(f"max_expansions must be an integer >= 1, got {self.max_expansions!r}")
        budget = self.time_budget_s
        if budget is not None and not (
            isinstance(budget, numbers.Real)
            and not isinstance(budget, bool)
            and math.isfinite(budget)
            and budget > 0.0
        ):
            raise ValueError(
                f"time_budget_s must be None or a positive finite number (s), got {budget!r}"
            )


@dataclass
class HybridAStarResult:
    """Outcome of one :meth:`HybridAStar.plan` call.

    ``path`` holds poses ``(x, y, θ)`` at most ``path_resolution`` apart, from the start to the
    goal (within tolerance), cusps included; ``directions[i]`` is the direction of travel
    (+1 forward, −1 reverse) from pose ``i`` to pose ``i + 1`` (the last entry repeats the
    final direction). On failure ``path`` is empty, ``(0, 3)``, and ``message`` says why.
    """

    success: bool
    path: np.ndarray  #: (M, 3) poses (m, m, rad)
    directions: np.ndarray  #: (M,) +1 forward / -1 reverse
    length: float  #: arc length of the path (m), both directions counted positive
    expansions: int  #: search nodes expanded (what ``max_expansions`` bounds)
    time_s: float  #: wall-clock time of the call (s), heuristic table included
    #: "path found" (noting the budget when one cut the search short and the best path so far
    #: is returned), or why it failed (naming the budget when one ran out)
    message: str
    heuristic_time_s: float = 0.0  #: part of ``time_s`` spent building the goal's table (s)
    analytic: bool = False  #: whether the path ends with an analytic (Reeds–Shepp/Dubins) shot

    @classmethod
    def failure(
        cls, message: str, expansions: int, time_s: float, heuristic_time_s: float = 0.0
    ) -> HybridAStarResult:
        """A failed result with an empty path."""
        return cls(
            success=False,
            path=np.zeros((0, 3)),
            directions=np.zeros(0, dtype=int),
            length=0.0,
            expansions=expansions,
            time_s=time_s,
            message=message,
            heuristic_time_s=heuristic_time_s,
        )
