"""Paths made of arcs of constant curvature: :class:`PathPiece`, driving and sampling them,
and the shortest Reeds–Shepp (forward and reverse) and Dubins (forward only) paths between two
poses, the analytic shot of the search.

Reeds–Shepp follows Reeds & Shepp (1990), section 8, in the corrected form that OMPL uses;
Dubins solves the six words LSL, RSR, LSR, RSL, LRL, RLR directly.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple, TypeAlias

import numpy as np

from raltper_gym.geometry import wrap_angle

__all__ = [
    "PathPiece",
    "PoseLike",
    "advance",
    "dubins_path",
    "dubins_paths",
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


class PathPiece(NamedTuple):
    """An arc of constant curvature: ``curvature`` (1/m, > 0 turns left, 0 straight) and
    signed arc ``length`` (m, < 0 driven in reverse)."""

    curvature: float
    length: float


def advance(x: float, y: float, th: float, kappa: float, s: float) -> tuple[float, float, float]:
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
        x, y, th = advance(x, y, th, kappa, s)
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
                poses.append(advance(x, y, th, kappa, d * (j * ds - cum)))
                j += 1
            x, y, th = advance(x, y, th, kappa, s)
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
