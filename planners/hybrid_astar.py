"""Hybrid A*: the initial path search of RALTPER (paper Algorithm 1, line 4), with a time budget.

The search (Dolgov et al., 2010) expands continuous poses ``(x, y, θ)`` with arcs of constant
curvature, forward and (optionally) in reverse, and keeps one pose per cell of an
``(x, y, θ)`` grid. Its cost-to-go estimate is the larger of the Euclidean distance and a
holonomic distance with obstacles (a 2-D Dijkstra from the goal over the cells where a disk of
the footprint's inradius fits). Every few expansions, and always near the goal, it tries an
analytic shot to the goal: the shortest Reeds–Shepp path (Dubins when reverse is not allowed),
accepted when it is collision-free.

Collision checks are exact: the footprint placed at a pose must keep a distance greater than
``collision_margin`` from every obstacle, and its corners must lie in the (convex) drivable
polygon. They are made fast by a precomputed clearance grid that settles most poses without
geometry (the pose is surely free when the clearance of the reference point exceeds the
footprint's circumradius, surely in collision when it is below the inradius), and by pure-Python
exact tests (separating axes, point–polygon distances, an affine map that turns an ellipse
into the unit disk) for the rest.

With ``swept_check`` (the default) a motion is checked at the midpoints of sub-steps no longer
than ``collision_step``, with the margin raised by how far any footprint point can move within
half a sub-step: then every pose along the continuous path, not only the samples, keeps
``collision_margin`` from the obstacles and stays in the drivable area.

Example::

    from raltper_gym.scenarios import open_area_paper
    from planners.hybrid_astar import hybrid_astar

    result = hybrid_astar(open_area_paper())
    result.success, result.path.shape, result.length
"""

from __future__ import annotations

import heapq
import math
import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, TypeAlias

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, distance, point_distance, wrap_angle

if TYPE_CHECKING:
    from raltper_gym.scenarios import Scenario

__all__ = [
    "FootprintChecker",
    "HybridAStar",
    "HybridAStarConfig",
    "HybridAStarResult",
    "PathPiece",
    "PoseLike",
    "dubins_path",
    "dubins_paths",
    "hybrid_astar",
    "integrate_pieces",
    "pieces_length",
    "reeds_shepp_path",
    "reeds_shepp_paths",
    "sample_pieces",
]

PoseLike: TypeAlias = "Sequence[float] | np.ndarray"
"""A pose ``(x, y, θ)``: metres and radians."""

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_RS_EPS = 1e-9  # tolerance of the sign tests in the Reeds–Shepp formulas (radius units)
_KEY_STRIDE = 1 << 32  # packs (ix, iy) into one int key; |iy| < 2**31 cells


# --------------------------------------------------------------------------------------------
# Configuration and result
# --------------------------------------------------------------------------------------------


@dataclass
class HybridAStarConfig:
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
    since the heuristic ignores headings). The best path so far is returned when the time
    budget runs out."""
    goal_xy_tolerance: float = 0.3
    """A search pose this close (m) to the goal position (and heading) ends the search."""
    goal_heading_tolerance: float | None = 0.15
    """Heading tolerance (rad) of that test, or ``None`` to ignore the heading there (the
    analytic shot always aims at the goal's heading)."""
    time_budget_s: float = 1.0
    """Wall-clock budget (s) of one :meth:`HybridAStar.plan` call, heuristic table included."""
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
        positive = (
            "xy_resolution",
            "step",
            "min_turn_radius",
            "time_budget_s",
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
    expansions: int  #: search nodes expanded
    time_s: float  #: wall-clock time of the call (s), heuristic table included
    message: str  #: "path found", or why it failed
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


# --------------------------------------------------------------------------------------------
# Paths made of arcs
# --------------------------------------------------------------------------------------------


class PathPiece(NamedTuple):
    """An arc of constant curvature: ``curvature`` (1/m, > 0 turns left, 0 straight) and
    signed arc ``length`` (m, < 0 driven in reverse)."""

    curvature: float
    length: float


def _advance(x: float, y: float, th: float, kappa: float, s: float) -> tuple[float, float, float]:
    """Pose after driving signed arc length ``s`` at curvature ``kappa`` from ``(x, y, th)``."""
    if abs(kappa * s) < 1e-9:
        c, sn = math.cos(th), math.sin(th)
        return x + s * c, y + s * sn, th + kappa * s
    th2 = th + kappa * s
    return (
        x + (math.sin(th2) - math.sin(th)) / kappa,
        y - (math.cos(th2) - math.cos(th)) / kappa,
        th2,
    )


def integrate_pieces(start: PoseLike, pieces: Sequence[PathPiece]) -> np.ndarray:
    """End pose ``(x, y, θ)`` (θ wrapped to ``[-π, π)``) of ``pieces`` driven from ``start``."""
    x, y, th = float(start[0]), float(start[1]), float(start[2])
    for kappa, s in pieces:
        x, y, th = _advance(x, y, th, kappa, s)
    return np.array([x, y, wrap_angle(th)])


def pieces_length(pieces: Sequence[PathPiece]) -> float:
    """Total arc length (m) of ``pieces``, reverse counted positive."""
    return float(sum(abs(p.length) for p in pieces))


def sample_pieces(
    start: PoseLike, pieces: Sequence[PathPiece], resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """Poses along ``pieces`` from ``start``, at most ``resolution`` (m) apart.

    Within each run of constant direction the samples are evenly spaced; the start, every cusp
    and the end are samples. Returns ``(poses (M, 3), directions (M,))`` with ``directions[i]``
    the direction of travel from pose ``i`` to ``i + 1`` (the last repeats the final one).
    Headings are continuous (not wrapped) along the path.
    """
    if resolution <= 0.0:
        raise ValueError(f"resolution must be > 0, got {resolution}")
    x, y, th = float(start[0]), float(start[1]), float(start[2])
    poses: list[tuple[float, float, float]] = [(x, y, th)]
    dirs: list[int] = []  # dirs[i]: direction from poses[i] to poses[i + 1]
    runs: list[list[PathPiece]] = []
    for piece in pieces:
        if piece.length == 0.0:
            continue
        if runs and (runs[-1][0].length > 0.0) == (piece.length > 0.0):
            runs[-1].append(piece)
        else:
            runs.append([piece])
    for run in runs:
        d = 1 if run[0].length > 0.0 else -1
        total = sum(abs(p.length) for p in run)
        n = max(1, math.ceil(total / resolution - 1e-9))
        ds = total / n
        dirs.append(d)  # leaving the run's first pose (the start or a cusp)
        j, cum = 1, 0.0
        for kappa, s in run:
            piece_len = abs(s)
            while j < n and j * ds <= cum + piece_len:
                poses.append(_advance(x, y, th, kappa, d * (j * ds - cum)))
                j += 1
            x, y, th = _advance(x, y, th, kappa, s)
            cum += piece_len
        while j < n:  # round-off: any remaining samples sit at the run's end
            poses.append((x, y, th))
            j += 1
        poses.append((x, y, th))
        dirs.extend([d] * (n - 1))
    dirs.append(dirs[-1] if dirs else 1)
    return np.array(poses, dtype=float), np.array(dirs, dtype=int)


# --- Reeds–Shepp ----------------------------------------------------------------------------
# The formulas of Reeds & Shepp (1990), section 8, for a unit turning radius, in the corrected
# form that OMPL uses. A word is a tuple of (kind, length) with kind +1 = left, -1 = right,
# 0 = straight, and length in radius units (< 0: reverse). Each base formula solves one
# canonical word; time-flip, reflection and backwards transforms give the other words.

_Word = tuple[tuple[int, float], ...]
_BaseFormula = Callable[[float, float, float], "_Word | None"]


def _m2pi(a: float) -> float:
    """Angle wrapped to ``[-π, π]`` (the Reeds–Shepp convention)."""
    v = math.fmod(a, _TWO_PI)
    if v < -math.pi:
        v += _TWO_PI
    elif v > math.pi:
        v -= _TWO_PI
    return v


def _tau_omega(u: float, v: float, xi: float, eta: float, phi: float) -> tuple[float, float]:
    delta = _m2pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _m2pi(t1 + math.pi) if t2 < 0.0 else _m2pi(t1)
    return tau, _m2pi(tau - u + v - phi)


def _rs_lsl(x: float, y: float, phi: float) -> _Word | None:  # 8.1: L+ S+ L+
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    u, t = math.hypot(xi, eta), math.atan2(eta, xi)
    if t >= -_RS_EPS:
        v = _m2pi(phi - t)
        if v >= -_RS_EPS:
            return ((1, t), (0, u), (1, v))
    return None


def _rs_lsr(x: float, y: float, phi: float) -> _Word | None:  # 8.2: L+ S+ R+
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho2 = xi * xi + eta * eta
    if rho2 >= 4.0:
        u = math.sqrt(rho2 - 4.0)
        t = _m2pi(math.atan2(eta, xi) + math.atan2(2.0, u))
        v = _m2pi(t - phi)
        if t >= -_RS_EPS and v >= -_RS_EPS:
            return ((1, t), (0, u), (-1, v))
    return None


def _rs_lrl(x: float, y: float, phi: float) -> _Word | None:  # 8.3/8.4: L+ R- L
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho <= 4.0:
        u = -2.0 * math.asin(0.25 * rho)
        t = _m2pi(math.atan2(eta, xi) + 0.5 * u + math.pi)
        v = _m2pi(phi - t + u)
        if t >= -_RS_EPS and u <= _RS_EPS:
            return ((1, t), (-1, u), (1, v))
    return None


def _rs_lrlr_a(x: float, y: float, phi: float) -> _Word | None:  # 8.7: L+ R+ L- R-
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.hypot(xi, eta))
    if rho <= 1.0:
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        if t >= -_RS_EPS and v <= _RS_EPS:
            return ((1, t), (-1, u), (1, -u), (-1, v))
    return None


def _rs_lrlr_b(x: float, y: float, phi: float) -> _Word | None:  # 8.8: L+ R- L- R+
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if 0.0 <= rho <= 1.0:
        u = -math.acos(rho)
        if u >= -_HALF_PI:
            t, v = _tau_omega(u, u, xi, eta, phi)
            if t >= -_RS_EPS and v >= -_RS_EPS:
                return ((1, t), (-1, u), (1, u), (-1, v))
    return None


def _rs_lrsl(x: float, y: float, phi: float) -> _Word | None:  # 8.9: L+ R-(π/2) S- L-
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho >= 2.0:
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = _m2pi(math.atan2(eta, xi) + math.atan2(r, -2.0))
        v = _m2pi(phi - _HALF_PI - t)
        if t >= -_RS_EPS and u <= _RS_EPS and v <= _RS_EPS:
            return ((1, t), (-1, -_HALF_PI), (0, u), (1, v))
    return None


def _rs_lrsr(x: float, y: float, phi: float) -> _Word | None:  # 8.10: L+ R-(π/2) S- R-
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(eta, xi)
    if rho >= 2.0:
        t = math.atan2(xi, -eta)
        u = 2.0 - rho
        v = _m2pi(t + _HALF_PI - phi)
        if t >= -_RS_EPS and u <= _RS_EPS and v <= _RS_EPS:
            return ((1, t), (-1, -_HALF_PI), (0, u), (-1, v))
    return None


def _rs_lrslr(x: float, y: float, phi: float) -> _Word | None:  # 8.11: L+ R-(π/2) S- L-(π/2) R+
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho >= 2.0:
        u = 4.0 - math.sqrt(rho * rho - 4.0)
        if u <= _RS_EPS:
            t = _m2pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
            v = _m2pi(t - phi)
            if t >= -_RS_EPS and v >= -_RS_EPS:
                return ((1, t), (-1, -_HALF_PI), (0, u), (1, -_HALF_PI), (-1, v))
    return None


#: (formula, whether the "backwards" variant also applies)
_RS_FORMULAS: tuple[tuple[_BaseFormula, bool], ...] = (
    (_rs_lsl, False),
    (_rs_lsr, False),
    (_rs_lrl, True),
    (_rs_lrlr_a, False),
    (_rs_lrlr_b, False),
    (_rs_lrsl, True),
    (_rs_lrsr, True),
    (_rs_lrslr, False),
)


def _rs_words(x: float, y: float, phi: float) -> list[_Word]:
    """Every Reeds–Shepp word from the origin (heading 0) to ``(x, y, phi)``, unit radius."""
    words: list[_Word] = []
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for formula, has_backwards in _RS_FORMULAS:
        variants = [(x, y, False)]
        if has_backwards:
            variants.append((xb, yb, True))
        for vx, vy, backwards in variants:
            # identity, time-flip, reflection, time-flip + reflection
            for sx, sy, flip, reflect in (
                (vx, vy, False, False),
                (-vx, vy, True, False),
                (vx, -vy, False, True),
                (-vx, -vy, True, True),
            ):
                sphi = -phi if flip != reflect else phi
                word = formula(sx, sy, sphi)
                if word is None:
                    continue
                lsign = -1.0 if flip else 1.0
                ksign = -1 if reflect else 1
                out = tuple((k * ksign, length * lsign) for k, length in word)
                words.append(out[::-1] if backwards else out)
    return words


def _word_pieces(word: _Word, radius: float) -> tuple[PathPiece, ...]:
    return tuple(
        PathPiece(k / radius, length * radius) for k, length in word if abs(length) > 1e-10
    )


def _local(start: PoseLike, goal: PoseLike, radius: float) -> tuple[float, ...]:
    dx, dy = float(goal[0]) - float(start[0]), float(goal[1]) - float(start[1])
    c, s = math.cos(float(start[2])), math.sin(float(start[2]))
    return (
        (c * dx + s * dy) / radius,
        (-s * dx + c * dy) / radius,
        wrap_angle(float(goal[2]) - float(start[2])),
    )


def _sorted_checked(
    words: Sequence[_Word],
    start: PoseLike,
    goal: PoseLike,
    radius: float,
    limit: int | None,
) -> list[tuple[PathPiece, ...]]:
    """Words as pieces, shortest first, keeping only those that end at ``goal``."""
    scored = sorted(words, key=lambda w: sum(abs(length) for _, length in w))
    tol = 1e-6 * max(1.0, radius)
    out: list[tuple[PathPiece, ...]] = []
    for word in scored:
        pieces = _word_pieces(word, radius)
        end = integrate_pieces(start, pieces)
        if (
            abs(end[0] - goal[0]) < tol
            and abs(end[1] - goal[1]) < tol
            and abs(wrap_angle(end[2] - float(goal[2]))) < 1e-6
        ):
            out.append(pieces)
            if limit is not None and len(out) >= limit:
                break
    return out


def reeds_shepp_paths(
    start: PoseLike, goal: PoseLike, turn_radius: float, limit: int | None = None
) -> list[tuple[PathPiece, ...]]:
    """Reeds–Shepp paths from ``start`` to ``goal`` (poses ``(x, y, θ)``), shortest first.

    Forward and reverse arcs of radius ``turn_radius`` (m) and straight segments; the shortest
    of the standard 48 words is the optimal path. ``limit`` caps how many are returned.
    """
    if turn_radius <= 0.0:
        raise ValueError(f"turn_radius must be > 0, got {turn_radius}")
    x, y, phi = _local(start, goal, turn_radius)
    return _sorted_checked(_rs_words(x, y, phi), start, goal, turn_radius, limit)


def reeds_shepp_path(start: PoseLike, goal: PoseLike, turn_radius: float) -> tuple[PathPiece, ...]:
    """The shortest Reeds–Shepp path (a tuple of :class:`PathPiece`)."""
    paths = reeds_shepp_paths(start, goal, turn_radius, limit=1)
    if not paths:  # pragma: no cover - the 48 words always contain a solution
        raise RuntimeError("no Reeds–Shepp word solved the query (numerical trouble)")
    return paths[0]


# --- Dubins -----------------------------------------------------------------------------------


def _m2pi_pos(a: float) -> float:
    """Angle wrapped to ``[0, 2π)``."""
    return a % _TWO_PI


def _dubins_left_words(x: float, y: float, phi: float) -> list[_Word]:
    """Forward words starting with a left turn (LSL, LSR, LRL), unit radius."""
    words: list[_Word] = []
    sp, cp = math.sin(phi), math.cos(phi)
    # LSL: both left circles, outer tangent
    dx, dy = x - sp, y + cp - 1.0
    psi = math.atan2(dy, dx)
    words.append(((1, _m2pi_pos(psi)), (0, math.hypot(dx, dy)), (1, _m2pi_pos(phi - psi))))
    # LSR: start's left circle to goal's right circle, inner tangent
    dx, dy = x + sp, y - cp - 1.0
    d2 = dx * dx + dy * dy
    if d2 >= 4.0:
        u = math.sqrt(d2 - 4.0)
        psi = math.atan2(dy, dx) + math.atan2(2.0, u)
        words.append(((1, _m2pi_pos(psi)), (0, u), (-1, _m2pi_pos(psi - phi))))
    # LRL: a right circle tangent to both left circles
    c1x, c1y = 0.0, 1.0
    c3x, c3y = x - sp, y + cp
    d = math.hypot(c3x - c1x, c3y - c1y)
    if 1e-12 < d <= 4.0:
        gamma = math.atan2(c3y - c1y, c3x - c1x)
        alpha = math.acos(0.25 * d)
        for sign in (1.0, -1.0):
            beta = gamma + sign * alpha
            c2x, c2y = c1x + 2.0 * math.cos(beta), c1y + 2.0 * math.sin(beta)
            psi1 = beta + _HALF_PI
            psi2 = math.atan2(0.5 * (c2y - c3y), 0.5 * (c2x - c3x)) + _HALF_PI
            words.append(
                (
                    (1, _m2pi_pos(psi1)),
                    (-1, _m2pi_pos(psi1 - psi2)),
                    (1, _m2pi_pos(phi - psi2)),
                )
            )
    return words


def dubins_paths(
    start: PoseLike, goal: PoseLike, turn_radius: float, limit: int | None = None
) -> list[tuple[PathPiece, ...]]:
    """Forward-only (Dubins) paths from ``start`` to ``goal``, shortest first.

    The six words LSL, RSR, LSR, RSL, LRL, RLR with arcs of radius ``turn_radius`` (m).
    """
    if turn_radius <= 0.0:
        raise ValueError(f"turn_radius must be > 0, got {turn_radius}")
    x, y, phi = _local(start, goal, turn_radius)
    words = _dubins_left_words(x, y, phi)
    words += [tuple((-k, length) for k, length in w) for w in _dubins_left_words(x, -y, -phi)]
    return _sorted_checked(words, start, goal, turn_radius, limit)


def dubins_path(start: PoseLike, goal: PoseLike, turn_radius: float) -> tuple[PathPiece, ...]:
    """The shortest Dubins path (a tuple of :class:`PathPiece`)."""
    paths = dubins_paths(start, goal, turn_radius, limit=1)
    if not paths:  # pragma: no cover - LSL/RSR always exist
        raise RuntimeError("no Dubins word solved the query (numerical trouble)")
    return paths[0]


# --------------------------------------------------------------------------------------------
# Exact, fast footprint collision checks
# --------------------------------------------------------------------------------------------

_Pt = tuple[float, float]
_HalfPlane = tuple[float, float, float]  # (ax, ay, b): a·p <= b inside, |a| = 1


def _seg_point_dist2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex, ey = bx - ax, by - ay
    wx, wy = px - ax, py - ay
    ee = ex * ex + ey * ey
    t = 0.0 if ee <= 0.0 else max(0.0, min(1.0, (wx * ex + wy * ey) / ee))
    dx, dy = wx - t * ex, wy - t * ey
    return dx * dx + dy * dy


def _point_polygon_dist(px: float, py: float, verts: Sequence[_Pt]) -> float:
    """Distance from a point to the boundary of a polygon (not signed)."""
    best = math.inf
    n = len(verts)
    for i in range(n):
        ax, ay = verts[i]
        bx, by = verts[(i + 1) % n]
        d2 = _seg_point_dist2(px, py, ax, ay, bx, by)
        if d2 < best:
            best = d2
    return math.sqrt(best)


def _half_planes(poly: Polygon) -> list[_HalfPlane]:
    a = np.asarray(poly.A, dtype=float)
    b = np.asarray(poly.b, dtype=float)
    norms = np.linalg.norm(a, axis=1)
    return [
        (float(ax / n), float(ay / n), float(bb / n))
        for (ax, ay), bb, n in zip(a, b, norms, strict=True)
    ]


def _convex_point_dist(
    px: float, py: float, verts: Sequence[_Pt], planes: Sequence[_HalfPlane], cutoff: float
) -> float:
    """Distance from a point to a convex polygon (0 inside); any value > ``cutoff`` may be a
    lower bound only. The closest point lies on an edge whose face the point violates."""
    n = len(verts)
    best = math.inf
    inside = True
    for i in range(n):
        ax, ay, b = planes[i]
        viol = ax * px + ay * py - b
        if viol > 0.0:
            inside = False
            if viol > cutoff:
                return viol
            x0, y0 = verts[i]
            x1, y1 = verts[(i + 1) % n]
            d2 = _seg_point_dist2(px, py, x0, y0, x1, y1)
            if d2 < best:
                best = d2
    return 0.0 if inside else math.sqrt(best)


def _bounding_circle(shape: Shape) -> tuple[float, float, float]:
    """``(cx, cy, r)``: a disk (m) that contains ``shape``."""
    if isinstance(shape, Polygon):
        v = np.asarray(shape.vertices, dtype=float)
        c = v.mean(axis=0)
        return float(c[0]), float(c[1]), float(np.max(np.hypot(*(v - c).T)))
    if isinstance(shape, Disk):
        c = np.asarray(shape.center, dtype=float)
        return float(c[0]), float(c[1]), float(shape.radius)
    if isinstance(shape, Ellipse):
        c, _, a, _ = _ellipse_frame(shape)
        return float(c[0]), float(c[1]), a
    return 0.0, 0.0, math.inf  # pragma: no cover - unknown shapes are never skipped


class _Obstacle:
    """One obstacle prepared for exact pure-Python tests against the placed footprint."""

    def __init__(self, shape: Shape) -> None:
        self.shape = shape
        self.bx, self.by, self.br = _bounding_circle(shape)

    def collides(
        self, corners: list[_Pt], planes: list[_HalfPlane], delta: float
    ) -> bool:  # pragma: no cover - overridden
        """Whether the convex footprint (``corners`` CCW, ``planes``) is within ``delta``."""
        raise NotImplementedError


class _PolygonObstacle(_Obstacle):
    def __init__(self, shape: Polygon) -> None:
        super().__init__(shape)
        self.verts: list[_Pt] = [(float(vx), float(vy)) for vx, vy in np.asarray(shape.vertices)]
        self.planes = _half_planes(shape)

    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        # separating axes: the largest gap along a face normal bounds the distance from below
        best = -math.inf
        verts = self.verts
        for ax, ay, b in planes:
            low = math.inf
            for vx, vy in verts:
                t = ax * vx + ay * vy
                if t < low:
                    low = t
            gap = low - b
            if gap > delta:
                return False
            if gap > best:
                best = gap
        for ax, ay, b in self.planes:
            low = math.inf
            for cx, cy in corners:
                t = ax * cx + ay * cy
                if t < low:
                    low = t
            gap = low - b
            if gap > delta:
                return False
            if gap > best:
                best = gap
        if best <= 0.0:
            return True  # no separating axis: the polygons intersect (or touch)
        # disjoint: the distance is attained between a vertex of one and an edge of the other
        for cx, cy in corners:
            if _convex_point_dist(cx, cy, self.verts, self.planes, delta) <= delta:
                return True
        for vx, vy in self.verts:
            if _convex_point_dist(vx, vy, corners, planes, delta) <= delta:
                return True
        return False


class _DiskObstacle(_Obstacle):
    def __init__(self, shape: Disk) -> None:
        super().__init__(shape)
        c = np.asarray(shape.center, dtype=float)
        self.cx, self.cy, self.r = float(c[0]), float(c[1]), float(shape.radius)

    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        reach = self.r + delta
        return _convex_point_dist(self.cx, self.cy, corners, planes, reach) <= reach


def _ellipse_frame(shape: Ellipse) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``(centre, R, a, b)``: semi-axes ``a >= b`` along the columns of rotation ``R``.

    ``shape.shape`` is the matrix ``Q`` of ``{x : (x - c)ᵀ Q⁻¹ (x - c) <= 1}``.
    """
    q = np.asarray(shape.shape, dtype=float)
    w, v = np.linalg.eigh(0.5 * (q + q.T))
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    if np.linalg.det(v) < 0:
        v[:, 1] = -v[:, 1]
    return np.asarray(shape.center, dtype=float), v, float(math.sqrt(w[0])), float(math.sqrt(w[1]))


class _EllipseObstacle(_Obstacle):
    def __init__(self, shape: Ellipse) -> None:
        super().__init__(shape)
        c, rot, a, b = _ellipse_frame(shape)
        self.cx, self.cy, self.a, self.b = float(c[0]), float(c[1]), a, b
        # y = T (p - c) maps the ellipse to the unit disk; T = diag(1/a, 1/b) Rᵀ (det > 0)
        t = np.diag([1.0 / a, 1.0 / b]) @ rot.T
        self.t00, self.t01 = float(t[0, 0]), float(t[0, 1])
        self.t10, self.t11 = float(t[1, 0]), float(t[1, 1])

    def _normalized_distance(self, corners: list[_Pt]) -> float:
        """Distance from the unit disk's centre to the mapped footprint (0 if inside)."""
        pts = []
        for px, py in corners:
            dx, dy = px - self.cx, py - self.cy
            pts.append((self.t00 * dx + self.t01 * dy, self.t10 * dx + self.t11 * dy))
        n = len(pts)
        inside = True
        for i in range(n):
            ax, ay = pts[i]
            bx, by = pts[(i + 1) % n]
            if (bx - ax) * (-ay) - (by - ay) * (-ax) < 0.0:  # origin right of edge a->b
                inside = False
                break
        if inside:
            return 0.0
        return _point_polygon_dist(0.0, 0.0, pts)

    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        d = self._normalized_distance(corners)
        if delta <= 0.0:
            return d <= 1.0
        # (1 + δ/a) E  ⊂  E ⊕ δ·disk  ⊂  (1 + δ/b) E
        if d <= 1.0 + delta / self.a:
            return True
        if d > 1.0 + delta / self.b:
            return False
        return distance(Polygon.from_vertices(np.array(corners)), self.shape) <= delta


class _GenericObstacle(_Obstacle):
    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        return distance(Polygon.from_vertices(np.array(corners)), self.shape) <= delta


def _prepare(shape: Shape) -> _Obstacle:
    if isinstance(shape, Polygon):
        return _PolygonObstacle(shape)
    if isinstance(shape, Disk):
        return _DiskObstacle(shape)
    if isinstance(shape, Ellipse):
        return _EllipseObstacle(shape)
    return _GenericObstacle(shape)


def _distance_field(shape: Shape, pts: np.ndarray, exact_within: float = math.inf) -> np.ndarray:
    """Distance (m) from each point of ``pts`` (N, 2) to ``shape`` (0 inside): exact where it
    is at most ``exact_within``, a lower bound (also > ``exact_within``) elsewhere."""
    if math.isfinite(exact_within):
        cx, cy, r = _bounding_circle(shape)
        lower = np.maximum(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r, 0.0)
        near = lower <= exact_within
        if not np.all(near):
            lower[near] = _distance_field(shape, pts[near])
            return lower
    if isinstance(shape, Polygon):
        v = np.asarray(shape.vertices, dtype=float)
        a = np.asarray(shape.A, dtype=float)
        b = np.asarray(shape.b, dtype=float)
        inside = np.all(pts @ a.T <= b, axis=1)
        best = np.full(len(pts), np.inf)
        for i in range(len(v)):
            p0, p1 = v[i], v[(i + 1) % len(v)]
            e = p1 - p0
            w = pts - p0
            t = np.clip((w @ e) / max(float(e @ e), 1e-300), 0.0, 1.0)
            d = np.hypot(w[:, 0] - t * e[0], w[:, 1] - t * e[1])
            best = np.minimum(best, d)
        return np.where(inside, 0.0, best)
    if isinstance(shape, Disk):
        c = np.asarray(shape.center, dtype=float)
        return np.maximum(np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]) - float(shape.radius), 0.0)
    if isinstance(shape, Ellipse):
        c, rot, sa, sb = _ellipse_frame(shape)
        q = (pts - c) @ rot  # local coordinates, semi-axis sa along the first
        y0, y1 = np.abs(q[:, 0]), np.abs(q[:, 1])
        outside = (y0 / sa) ** 2 + (y1 / sb) ** 2 > 1.0
        # closest point x_i = e_i² y_i / (t + e_i²) with t >= 0 the root of the convex,
        # decreasing F(t) = Σ (e_i y_i / (t + e_i²))² − 1; Newton from a point left of the
        # root (where one term alone is >= 1) climbs to it monotonically
        sa2, sb2 = sa * sa, sb * sb
        ay, by = sa * y0, sb * y1
        t = np.where(outside, np.maximum(np.maximum(ay - sa2, by - sb2), 0.0), 0.0)
        for _ in range(20):
            ra, rb = ay / (t + sa2), by / (t + sb2)
            f = ra * ra + rb * rb - 1.0
            df = -2.0 * (ra * ra / (t + sa2) + rb * rb / (t + sb2))
            step = np.where(outside & (df < 0.0), f / np.where(df < 0.0, df, -1.0), 0.0)
            t = t - step
            if float(np.max(np.abs(step))) <= 1e-12 * (1.0 + float(np.max(t))):
                break
        x0 = sa * sa * y0 / (t + sa * sa)
        x1 = sb * sb * y1 / (t + sb * sb)
        return np.where(outside, np.hypot(y0 - x0, y1 - x1), 0.0)
    return np.array([float(point_distance(shape, p)) for p in pts])  # pragma: no cover


class FootprintChecker:
    """Exact collision test of a convex footprint placed at poses, fast in the common case.

    A pose is free when the footprint placed there keeps a distance greater than ``margin``
    (m) from every obstacle and all its corners lie in the convex ``drivable`` polygon.
    A clearance grid (cell ``resolution`` m; exact distances at the cell centres, so a lookup
    is within half a cell diagonal of the truth) settles most poses: free for sure when the
    reference point's clearance exceeds the footprint's circumradius plus the margin, colliding
    for sure when it is below the inradius plus the margin; only poses in between get the exact
    pure-Python geometry, against the nearest obstacle alone when the second nearest is surely
    out of reach. Grid distances are exact up to ``circumradius + margin + exact_range`` (m)
    and cheap lower bounds beyond, which every test above tolerates.
    """

    def __init__(
        self,
        footprint: Polygon,
        obstacles: Sequence[Shape],
        drivable: Polygon,
        *,
        margin: float = 0.0,
        resolution: float = 0.1,
        exact_range: float = 3.0,
    ) -> None:
        if margin < 0.0:
            raise ValueError(f"margin must be >= 0, got {margin}")
        if resolution <= 0.0:
            raise ValueError(f"resolution must be > 0, got {resolution}")
        self.footprint = footprint
        self.obstacles = tuple(obstacles)
        self.drivable = drivable
        self.margin = float(margin)
        body = np.asarray(footprint.vertices, dtype=float)
        self._body: list[_Pt] = [(float(vx), float(vy)) for vx, vy in body]
        self._body_planes = _half_planes(footprint)
        #: largest distance (m) from the reference point (body origin) to the footprint
        self.circumradius = float(np.max(np.hypot(body[:, 0], body[:, 1])))
        inside = all(b > 0.0 for _, _, b in self._body_planes)
        #: radius (m) of the largest disk about the reference point inside the footprint
        #: (-inf when the reference point is not inside the footprint)
        self.inradius = min(b for _, _, b in self._body_planes) if inside else -math.inf
        self._drv = _half_planes(drivable)
        self._obs = [_prepare(s) for s in self.obstacles]

        dv = np.asarray(drivable.vertices, dtype=float)
        pad = self.circumradius + 2.0 * resolution
        self.x0 = float(dv[:, 0].min()) - pad
        self.y0 = float(dv[:, 1].min()) - pad
        self.nx = math.ceil((float(dv[:, 0].max()) + pad - self.x0) / resolution) + 1
        self.ny = math.ceil((float(dv[:, 1].max()) + pad - self.y0) / resolution) + 1
        self.resolution = float(resolution)
        self._inv = 1.0 / resolution
        #: bound (m) on |clearance(p) - clearance(nearest cell centre)|
        self.grid_error = resolution * math.sqrt(0.5)
        gx = self.x0 + resolution * np.arange(self.nx)
        gy = self.y0 + resolution * np.arange(self.ny)
        xx, yy = np.meshgrid(gx, gy)  # row = iy, column = ix
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        exact = self.circumradius + self.margin + exact_range
        n_cells = len(pts)
        first = np.full(n_cells, math.inf)
        second = np.full(n_cells, math.inf)
        nearest = np.zeros(n_cells, dtype=np.int32)
        for i, shape in enumerate(self.obstacles):
            d = _distance_field(shape, pts, exact)
            closer = d < first
            second = np.where(closer, first, np.minimum(second, d))
            nearest = np.where(closer, i, nearest)
            first = np.where(closer, d, first)
        #: clearance (m) of each cell centre to the nearest obstacle, (ny, nx); exact up to
        #: ``circumradius + margin + exact_range``, a lower bound beyond
        self.clearance_grid = first.reshape(self.ny, self.nx)
        # flat arrays indexed iy * nx + ix: the nearest clearance, the second nearest and
        # which obstacle is nearest
        self._clear = array("d", first.tobytes())
        self._second = array("d", second.tobytes())
        self._nearest = array("i", nearest.astype(np.int32).tobytes())

    # -- cheap parts ---------------------------------------------------------------------

    def _cell(self, x: float, y: float) -> int:
        fx = (x - self.x0) * self._inv + 0.5
        fy = (y - self.y0) * self._inv + 0.5
        if fx < 0.0 or fy < 0.0:
            return -1
        ix, iy = int(fx), int(fy)
        if ix >= self.nx or iy >= self.ny:
            return -1
        return iy * self.nx + ix

    def interior_distance(self, x: float, y: float) -> float:
        """``min_j (b_j − a_j·p)`` over the drivable faces: the distance from ``p`` to the
        boundary when ``p`` is inside, negative outside."""
        return min(b - ax * x - ay * y for ax, ay, b in self._drv)

    def clearance(self, x: float, y: float) -> float:
        """Grid clearance (m) of the nearest cell centre (``-inf`` off the grid)."""
        idx = self._cell(x, y)
        return self._clear[idx] if idx >= 0 else -math.inf

    def disk_free(self, x: float, y: float, radius: float) -> bool:
        """Conservative test: True only if every point within ``radius`` of ``(x, y)`` keeps
        more than ``margin`` from the obstacles and lies inside the drivable area."""
        idx = self._cell(x, y)
        if idx < 0:
            return False
        if self._clear[idx] - self.grid_error <= radius + self.margin:
            return False
        return min(b - ax * x - ay * y for ax, ay, b in self._drv) >= radius

    # -- the exact test ------------------------------------------------------------------

    def placed(self, x: float, y: float, th: float) -> tuple[list[_Pt], list[_HalfPlane]]:
        """World corners (CCW) and unit face half-planes of the footprint at ``(x, y, th)``."""
        c, s = math.cos(th), math.sin(th)
        corners = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in self._body]
        planes = []
        for ax, ay, b in self._body_planes:
            wx, wy = c * ax - s * ay, s * ax + c * ay
            planes.append((wx, wy, b + wx * x + wy * y))
        return corners, planes

    def free(self, x: float, y: float, th: float, extra: float = 0.0) -> bool:
        """Whether the footprint at ``(x, y, th)`` keeps more than ``margin + extra`` from
        every obstacle and has its corners at least ``extra`` inside the drivable area."""
        fx = (x - self.x0) * self._inv + 0.5
        fy = (y - self.y0) * self._inv + 0.5
        if fx < 0.0 or fy < 0.0:
            return False
        ix, iy = int(fx), int(fy)
        if ix >= self.nx or iy >= self.ny:
            return False
        idx = iy * self.nx + ix
        m = self.margin + extra
        err = self.grid_error
        rc = self.circumradius
        cl = self._clear[idx]
        if cl + err <= self.inradius + m:
            return False
        corners: list[_Pt] | None = None
        c = s = 0.0
        inner = math.inf
        for ax, ay, b in self._drv:
            t = b - ax * x - ay * y
            if t < inner:
                inner = t
        if inner < rc + extra:
            c, s = math.cos(th), math.sin(th)
            corners = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in self._body]
            for ax, ay, b in self._drv:
                lim = b - extra
                for cx, cy in corners:
                    if ax * cx + ay * cy > lim:
                        return False
        if cl - err > rc + m:
            return True
        if corners is None:
            c, s = math.cos(th), math.sin(th)
            corners = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in self._body]
        planes = []
        for ax, ay, b in self._body_planes:
            wx, wy = c * ax - s * ay, s * ax + c * ay
            planes.append((wx, wy, b + wx * x + wy * y))
        if self._second[idx] - err > rc + m:  # only the nearest obstacle can be within reach
            return not self._obs[self._nearest[idx]].collides(corners, planes, m)
        reach = rc + m
        for ob in self._obs:
            if math.hypot(x - ob.bx, y - ob.by) - ob.br > reach:
                continue
            if ob.collides(corners, planes, m):
                return False
        return True

    def pose_free(self, pose: PoseLike) -> bool:
        """:meth:`free` for a pose ``(x, y, θ)``, without extra margin."""
        return self.free(float(pose[0]), float(pose[1]), float(pose[2]))

    def motion_free(
        self,
        x: float,
        y: float,
        th: float,
        kappa: float,
        length: float,
        step: float,
        swept: bool = True,
        quick_chunk: float = 1.0,
    ) -> bool:
        """Whether driving signed arc ``length`` at curvature ``kappa`` from ``(x, y, th)`` is
        free, checked at the midpoints of sub-steps of at most ``step`` (m); with ``swept`` the
        margin is raised so that the continuous motion is free (start pose excluded)."""
        total = abs(length)
        if total == 0.0:
            return True
        d = 1.0 if length > 0.0 else -1.0
        n_chunks = max(1, math.ceil(total / quick_chunk))
        chunk = total / n_chunks
        n_sub = max(1, math.ceil(chunk / step))
        ds = chunk / n_sub
        extra = 0.5 * ds * (1.0 + abs(kappa) * self.circumradius) if swept else 0.0
        quick_r = self.circumradius + 0.5 * chunk
        px, py, pth = x, y, th
        for _ in range(n_chunks):
            mx, my, _mth = _advance(px, py, pth, kappa, d * 0.5 * chunk)
            if not self.disk_free(mx, my, quick_r):
                for k in range(n_sub):
                    sx, sy, sth = _advance(px, py, pth, kappa, d * (k + 0.5) * ds)
                    if not self.free(sx, sy, sth, extra):
                        return False
            px, py, pth = _advance(px, py, pth, kappa, d * chunk)
        return True

    def pieces_free(
        self,
        start: PoseLike,
        pieces: Sequence[PathPiece],
        step: float,
        swept: bool = True,
        quick_chunk: float = 1.0,
    ) -> bool:
        """:meth:`motion_free` along a sequence of pieces driven from ``start``."""
        x, y, th = float(start[0]), float(start[1]), float(start[2])
        for kappa, s in pieces:
            if not self.motion_free(x, y, th, kappa, s, step, swept, quick_chunk):
                return False
            x, y, th = _advance(x, y, th, kappa, s)
        return True


# --------------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------------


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


@dataclass
class _HeuristicTable:
    dist: list[float]
    time_s: float


@dataclass(slots=True)
class _Node:
    x: float
    y: float
    th: float
    g: float
    parent: int
    kappa: float = 0.0
    length: float = 0.0  # signed arc length of the primitive from the parent


class HybridAStar:
    """Hybrid A* over a static map: convex ``footprint`` (body frame, reference point at the
    origin), ``obstacles`` and the convex ``drivable`` polygon.

    Construction builds the clearance grid and the free-cell graph of the heuristic (once per
    map); :meth:`plan` builds the holonomic table of its goal (cached per goal cell) and
    searches within ``config.time_budget_s``.
    """

    def __init__(
        self,
        footprint: Polygon,
        obstacles: Sequence[Shape],
        drivable: Polygon,
        config: HybridAStarConfig | None = None,
    ) -> None:
        t0 = time.perf_counter()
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
        self._build_heuristic_graph()
        self._tables: dict[int, _HeuristicTable] = {}
        #: how many goals' holonomic tables are kept (least recently used dropped first)
        self.max_cached_goals = 8
        #: wall-clock time (s) of building the map tables at construction
        self.build_time_s = time.perf_counter() - t0

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, config: HybridAStarConfig | None = None
    ) -> HybridAStar:
        """A planner for the static part of ``scenario`` (footprint, obstacles, drivable)."""
        return cls(scenario.footprint, scenario.static_obstacles, scenario.drivable, config)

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
                    _advance(0.0, 0.0, 0.0, kappa, d * (k + 0.5) * ds) for k in range(n_sub)
                )
                mid = _advance(0.0, 0.0, 0.0, kappa, d * 0.5 * cfg.step)
                rc = self.checker.circumradius
                extra = 0.5 * ds * (1.0 + abs(kappa) * rc) if cfg.swept_check else 0.0
                cost = cfg.step * (1.0 if d > 0 else cfg.reverse_penalty)
                cost += cfg.steer_penalty * cfg.step * abs(kappa) / kmax
                prims.append(
                    _Primitive(
                        kappa=kappa,
                        length=d * cfg.step,
                        end=_advance(0.0, 0.0, 0.0, kappa, d * cfg.step),
                        mid=(mid[0], mid[1]),
                        checks=checks,
                        extra=extra,
                        quick_radius=rc + 0.5 * cfg.step,
                        cost=cost,
                    )
                )
        return prims

    def _build_heuristic_graph(self) -> None:
        """Free cells of the holonomic relaxation and their 8-connected graph (goal-free)."""
        cfg = self.config
        chk = self.checker
        h = cfg.heuristic_resolution
        dv = np.asarray(chk.drivable.vertices, dtype=float)
        # a reference point inside the footprint stays in the drivable area; one outside it
        # can be up to the circumradius beyond
        pad = 0.0 if chk.inradius >= 0.0 else chk.circumradius + h
        self._hx0 = float(dv[:, 0].min()) - pad
        self._hy0 = float(dv[:, 1].min()) - pad
        self._hnx = math.ceil((float(dv[:, 0].max()) + pad - self._hx0) / h) + 1
        self._hny = math.ceil((float(dv[:, 1].max()) + pad - self._hy0) / h) + 1
        self._hinv = 1.0 / h
        self._herr = h * math.sqrt(0.5)
        gx = self._hx0 + h * np.arange(self._hnx)
        gy = self._hy0 + h * np.arange(self._hny)
        xx, yy = np.meshgrid(gx, gy)
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        r_in = max(chk.inradius, 0.0)
        need = r_in + cfg.collision_margin + 1.0  # only "clearance >= r_in + margin - herr"
        clear = np.full(len(pts), np.inf)
        for shape in chk.obstacles:
            clear = np.minimum(clear, _distance_field(shape, pts, need))
        # a valid pose has its reference point's clearance > inradius + margin and, the
        # reference point being inside the footprint, at least the inradius inside the
        # drivable area; a cell centre is within herr of any point of its cell
        free = clear >= r_in + cfg.collision_margin - self._herr
        if chk.inradius >= 0.0:
            a = np.array([[ax, ay] for ax, ay, _ in chk._drv])
            b = np.array([bb for _, _, bb in chk._drv])
            free &= np.min(b - pts @ a.T, axis=1) >= r_in - self._herr
        self._hfree = free
        nx, ny = self._hnx, self._hny
        idx = np.arange(nx * ny).reshape(ny, nx)
        rows, cols, wts = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            lo, hi = max(0, -dx), nx - max(0, dx)
            a_idx = idx[0 : ny - dy, lo:hi]
            b_idx = idx[dy:ny, lo + dx : hi + dx]
            ok = free[a_idx] & free[b_idx]
            rows.append(a_idx[ok])
            cols.append(b_idx[ok])
            wts.append(np.full(int(ok.sum()), h * math.hypot(dx, dy)))
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        w_all = np.concatenate(wts)
        n = nx * ny
        self._hgraph = coo_matrix(
            (np.concatenate([w_all, w_all]), (np.concatenate([r, c]), np.concatenate([c, r]))),
            shape=(n, n),
        ).tocsr()

    def _hcell(self, x: float, y: float) -> int:
        fx = (x - self._hx0) * self._hinv + 0.5
        fy = (y - self._hy0) * self._hinv + 0.5
        if fx < 0.0 or fy < 0.0:
            return -1
        ix, iy = int(fx), int(fy)
        if ix >= self._hnx or iy >= self._hny:
            return -1
        return iy * self._hnx + ix

    def _table(self, gx: float, gy: float) -> _HeuristicTable | None:
        """Holonomic distances (m) to the goal's cell, cached per goal cell."""
        cell = self._hcell(gx, gy)
        if cell < 0 or not self._hfree[cell]:
            return None
        cached = self._tables.pop(cell, None)
        if cached is not None:
            self._tables[cell] = cached  # most recently used last
            return _HeuristicTable(cached.dist, 0.0)
        t0 = time.perf_counter()
        dist = dijkstra(self._hgraph, directed=True, indices=cell)
        table = _HeuristicTable(np.asarray(dist, dtype=float).tolist(), time.perf_counter() - t0)
        self._tables[cell] = table
        while len(self._tables) > self.max_cached_goals:
            del self._tables[next(iter(self._tables))]  # least recently used
        return table

    # -- planning --------------------------------------------------------------------------

    def heuristic(self, pose: PoseLike, goal: PoseLike) -> float:
        """The search's cost-to-go estimate (m) from ``pose`` to ``goal`` (inf: unreachable)."""
        table = self._table(float(goal[0]), float(goal[1]))
        return self._h(float(pose[0]), float(pose[1]), float(goal[0]), float(goal[1]), table)

    def _h(self, x: float, y: float, gx: float, gy: float, table: _HeuristicTable | None) -> float:
        e = math.hypot(x - gx, y - gy)
        if table is None:
            return e
        cell = self._hcell(x, y)
        if cell < 0:
            return math.inf
        return max(e, table.dist[cell] - 2.0 * self._herr)

    def plan(self, start: PoseLike, goal: PoseLike) -> HybridAStarResult:
        """Search a path from pose ``start`` to pose ``goal`` (``(x, y, θ)``, m and rad)."""
        t0 = time.perf_counter()
        cfg = self.config
        chk = self.checker
        sx, sy, sth = (float(v) for v in np.asarray(start, dtype=float).reshape(3))
        gx, gy, gth = (float(v) for v in np.asarray(goal, dtype=float).reshape(3))
        if not all(math.isfinite(v) for v in (sx, sy, sth, gx, gy, gth)):
            raise ValueError(f"start and goal must be finite poses, got {start!r}, {goal!r}")

        def elapsed() -> float:
            return time.perf_counter() - t0

        if not chk.free(gx, gy, gth):
            return HybridAStarResult.failure("goal in collision", 0, elapsed())
        if not chk.free(sx, sy, sth):
            return HybridAStarResult.failure("start in collision", 0, elapsed())
        table = self._table(gx, gy)
        h_time = table.time_s if table is not None else 0.0
        h0 = self._h(sx, sy, gx, gy, table)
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
        budget = cfg.time_budget_s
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

        while open_heap:
            if elapsed() > budget:
                if incumbent is not None:
                    return finish(" (time budget reached; best so far)")
                return HybridAStarResult.failure(
                    "time budget exhausted", expansions, elapsed(), h_time
                )
            f, _, nid = heapq.heappop(open_heap)
            if incumbent is not None and incumbent[0] <= accept * f:
                return finish()
            node = nodes[nid]
            key = self._key(node.x, node.y, node.th)
            if key in closed or node.g > best_g.get(key, math.inf) + 1e-9:
                continue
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
                    if elapsed() > budget:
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
                if elapsed() > budget:
                    break
                dx, dy, dth = prim.end
                nx_ = x + c * dx - s * dy
                ny_ = y + s * dx + c * dy
                nth = th + dth
                nkey = self._key(nx_, ny_, nth)
                if nkey in closed:
                    continue
                hval = self._h(nx_, ny_, gx, gy, table)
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
