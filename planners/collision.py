"""Dual collision-distance constraints as CasADi building blocks (docs/math.md 2–3).

For the ego footprint ``E = R(θ) B + t`` with ``B = {y : G y ≤ g}``, any dual-feasible point
gives a lower bound on a distance, so requiring the dual objective ``≥ d_min`` guarantees the
distance ``≥ d_min``. Three obstacle kinds, stacked by a planner per obstacle and step:

* :func:`ellipse_block` — a Gaussian (or fixed) ellipse ``{o : (o−μ)ᵀ (κ²Σ)⁻¹ (o−μ) ≤ 1}``::

      λᵀ(t − μ) − μ_Bᵀ g − κ sqrt(λᵀ Σ λ + ε) ≥ d_min,  ‖λ‖² ≤ 1,  Gᵀμ_B + Rᵀλ = 0,  μ_B ≥ 0

* :func:`polygon_block` — a convex polygon ``{o : A (o − c) ≤ b}`` whose centre offset ``c``
  may be Gaussian ``N(μ_c, Σ)`` (deterministic with ``Σ = 0``, ``κ = 0``; OBCA)::

      (A(t − μ_c) − b)ᵀλ − gᵀμ_B − κ sqrt(λᵀ A Σ Aᵀ λ + ε) ≥ d_min,
      ‖Aᵀλ‖² ≤ 1,  Gᵀμ_B + Rᵀ Aᵀ λ = 0,  λ, μ_B ≥ 0

``unit_duals="band"`` uses the unit direction ``λ/‖λ‖`` (``Aᵀλ/‖Aᵀλ‖`` for a polygon, its
``λ`` scaled by ``1/‖Aᵀλ‖``) in the objective and the coupling row, with the norm row a
band ``1/2 ≤ ‖λ‖² ≤ 2`` that keeps ``λ`` away from 0; ``unit_duals="equality"`` keeps ``λ``
and makes the norm row the equality ``‖λ‖² = 1`` (``‖Aᵀλ‖² = 1``). Either way the largest
dual objective is the *signed* distance (the gap between the two sets along λ, negative by
the depth when they overlap) instead of its positive part, so that a slack on the distance
side is the depth of the footprint in the (risk) region, not at most ``d_min`` (docs/math.md
7). Every feasible pose stays feasible (a dual point with a positive objective, scaled to
unit norm, keeps it at least as large). The band serves IPOPT and SQP-RTI: the equality's
gradient ``2λ`` vanishes at ``λ = 0``, a stationary point and the likely end of IPOPT's
failed restorations with it, and the scale of ``λ`` inside the band changes nothing. fatrop
gets the equality: its solves failed with the band (measured, docs/math.md 7).

``smooth=True`` replaces the square root by the pair ``s ≥ 0``, ``s² ≥ κ² λᵀΣλ`` with
``s = λᵀ(t − μ) − μ_Bᵀ g − d_min`` (docs/math.md 2), which needs no ε.

The geometric warm start (:func:`ellipse_dual_guess`, :func:`polygon_dual_guess`) puts λ along
the obstacle-to-ego direction and solves ``Gᵀμ_B = −Rᵀλ`` on one pair of adjacent faces.
:func:`dual_distance` maximises the dual for one numeric pose (a small NLP), for tests and
diagnostics.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from raltper_gym.geometry import Disk, Ellipse, Polygon, closest_points, rotation

__all__ = [
    "DEFAULT_EPS",
    "ConstraintBlock",
    "dual_distance",
    "ellipse_block",
    "ellipse_dual_guess",
    "ellipse_duals_function",
    "footprint_duals",
    "polygon_block",
    "polygon_dual_guess",
    "rotation_casadi",
]

#: ε under the square root (m²): keeps the gradient finite at λ = 0; costs ≤ κ·1e-3 m
DEFAULT_EPS = 1e-6
#: the band of the norm row with ``unit_duals="band"`` (``1/2 ≤ ‖λ‖² ≤ 2``; module docstring)
_UNIT_BAND = (0.5, 2.0)
_UNIT_DUAL_FORMS = ("band", "equality")


def _unit_form(unit_duals: str | None) -> tuple[bool, tuple[float, float]]:
    """``(normalise λ, the norm row's bounds)`` of a block's ``unit_duals``."""
    if unit_duals is None:
        return False, (-math.inf, 1.0)
    if unit_duals not in _UNIT_DUAL_FORMS:
        raise ValueError(f"unit_duals must be None, 'band' or 'equality', got {unit_duals!r}")
    return (True, _UNIT_BAND) if unit_duals == "band" else (False, (1.0, 1.0))


@dataclass
class ConstraintBlock:
    """Constraint expressions ``lbg ≤ g ≤ ubg`` of one obstacle at one step.

    ``distance_rows`` index the rows that carry the distance bound: a planner deactivates an
    empty obstacle slot by setting their lower bounds to ``-inf``.
    """

    g: list[Any] = field(default_factory=list)
    lbg: list[float] = field(default_factory=list)
    ubg: list[float] = field(default_factory=list)
    distance_rows: list[int] = field(default_factory=list)

    def add(self, expr: Any, lb: float, ub: float, distance: bool = False) -> None:
        """Append the scalar or vector constraint ``lb ≤ expr ≤ ub``."""
        n = int(expr.shape[0]) if hasattr(expr, "shape") else 1
        start = len(self.g)
        for i in range(n):
            self.g.append(expr[i] if n > 1 else expr)
            self.lbg.append(lb)
            self.ubg.append(ub)
            if distance:
                self.distance_rows.append(start + i)

    def extend(self, other: ConstraintBlock) -> None:
        """Append ``other``'s rows (its distance rows re-indexed)."""
        offset = len(self.g)
        self.g.extend(other.g)
        self.lbg.extend(other.lbg)
        self.ubg.extend(other.ubg)
        self.distance_rows.extend(offset + r for r in other.distance_rows)


def rotation_casadi(theta: Any) -> Any:
    """``R(θ)`` as a 2 × 2 CasADi expression."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def _risk_term(
    block: ConstraintBlock, base: Any, quad: Any, kappa: Any, d_min: Any, eps: float, smooth: bool
) -> None:
    """Add ``base − κ sqrt(quad + ε) ≥ d_min`` (or its smooth pair); a slack is in ``base``."""
    if smooth:
        s = base - d_min
        block.add(s, 0.0, math.inf, distance=True)
        block.add(s * s - kappa**2 * quad, 0.0, math.inf, distance=True)
    else:
        block.add(base - kappa * ca.sqrt(quad + eps) - d_min, 0.0, math.inf, distance=True)


def ellipse_block(
    t: Any,
    theta: Any,
    lam: Any,
    mu: Any,
    G: np.ndarray,
    g: np.ndarray,
    mean: Any,
    cov: Any,
    kappa: Any,
    d_min: Any,
    *,
    eps: float = DEFAULT_EPS,
    smooth: bool = False,
    slack: Any = 0.0,
    unit_duals: str | None = None,
) -> ConstraintBlock:
    """Constraints keeping the footprint at pose ``(t, θ)`` ``d_min`` away from an ellipse.

    ``lam`` (2 × 1) and ``mu`` (m × 1, bounded ≥ 0 by the caller) are decision variables;
    ``mean`` (2 × 1), ``cov`` (2 × 2, Σ; for a fixed ellipse its shape matrix with ``κ = 1``),
    ``kappa`` and ``d_min`` may be parameters. ``slack`` (m, a variable ≥ 0 of a soft
    problem) is added to the distance side: the bound becomes ``dist + slack ≥ d_min``.
    ``unit_duals``: ``"band"`` (``λ/‖λ‖`` with ``1/2 ≤ ‖λ‖² ≤ 2``) or ``"equality"``
    (``‖λ‖² = 1``) instead of ``λ`` with ``‖λ‖² ≤ 1``: the signed distance (module docstring).
    """
    block = ConstraintBlock()
    normalise, bounds = _unit_form(unit_duals)
    n2 = ca.dot(lam, lam)
    lu = lam / ca.sqrt(n2) if normalise else lam  # the band keeps n2 ≥ 1/2
    base = ca.dot(lu, t - mean) - ca.dot(mu, ca.DM(g)) + slack
    quad = ca.dot(lu, ca.mtimes(cov, lu))
    _risk_term(block, base, quad, kappa, d_min, eps, smooth)
    block.add(n2, *bounds)
    block.add(ca.mtimes(ca.DM(G).T, mu) + ca.mtimes(rotation_casadi(theta).T, lu), 0.0, 0.0)
    return block


def polygon_block(
    t: Any,
    theta: Any,
    lam: Any,
    mu: Any,
    G: np.ndarray,
    g: np.ndarray,
    A: Any,
    b: Any,
    d_min: Any,
    *,
    center: Any = None,
    cov: Any = None,
    kappa: Any = 0.0,
    eps: float = DEFAULT_EPS,
    smooth: bool = False,
    slack: Any = 0.0,
    unit_duals: str | None = None,
) -> ConstraintBlock:
    """Constraints keeping the footprint ``d_min`` away from ``{o : A (o − center) ≤ b}``.

    ``lam`` (m_o × 1) and ``mu`` (m × 1) are decision variables, both bounded ≥ 0 by the
    caller. With ``cov`` (2 × 2) the centre is Gaussian ``N(center, cov)`` and ``kappa``
    scales the risk term (docs/math.md 3, extension); without, the polygon is deterministic
    (OBCA). ``slack`` is added to the distance side and ``unit_duals`` is ``"band"``
    (``λ`` scaled by ``1/‖Aᵀλ‖``, ``1/2 ≤ ‖Aᵀλ‖² ≤ 2``) or ``"equality"`` (``‖Aᵀλ‖² = 1``), as in
    :func:`ellipse_block`.
    """
    block = ConstraintBlock()
    c = ca.DM.zeros(2, 1) if center is None else center
    normalise, bounds = _unit_form(unit_duals)
    a_raw = ca.mtimes(A.T, lam)
    n2 = ca.dot(a_raw, a_raw)
    scale = 1.0 / ca.sqrt(n2) if normalise else 1.0  # the band keeps n2 ≥ 1/2
    base = scale * ca.dot(ca.mtimes(A, t - c) - b, lam) - ca.dot(mu, ca.DM(g)) + slack
    a_lam = scale * a_raw
    if cov is None:
        block.add(base - d_min, 0.0, math.inf, distance=True)
    else:
        _risk_term(block, base, ca.dot(a_lam, ca.mtimes(cov, a_lam)), kappa, d_min, eps, smooth)
    block.add(n2, *bounds)
    block.add(ca.mtimes(ca.DM(G).T, mu) + ca.mtimes(rotation_casadi(theta).T, a_lam), 0.0, 0.0)
    return block


# ---------------------------------------------------------------------------- warm starts
def _adjacent_pairs(normals: np.ndarray) -> Iterator[tuple[int, int, np.ndarray, float]]:
    """``(i, j, M, det M)`` for each pair of adjacent normals ``i``, ``j = i + 1`` (cyclic)
    whose matrix ``M = [nᵢ nⱼ]`` is invertible."""
    m = normals.shape[0]
    for i in range(m):
        j = (i + 1) % m
        M = np.column_stack((normals[i], normals[j]))
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        if abs(det) >= 1e-12:
            yield i, j, M, float(det)


def _pair_coefficients(M: np.ndarray, det: float, w: Any) -> tuple[Any, Any]:
    """``(a, b)`` with ``a nᵢ + b nⱼ = w`` (numbers or CasADi expressions alike)."""
    return (M[1, 1] * w[0] - M[0, 1] * w[1]) / det, (-M[1, 0] * w[0] + M[0, 0] * w[1]) / det


def _cone_solve(normals: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Non-negative ``μ`` with ``normalsᵀ μ = w`` using one pair of adjacent normals.

    ``normals`` are the outward unit normals of a convex polygon in counter-clockwise order,
    which positively span the plane, so some adjacent pair's cone contains ``w``.
    """
    m = normals.shape[0]
    out = np.zeros(m)
    if not np.any(w):
        return out
    for i, j, M, det in _adjacent_pairs(normals):
        a, bcoef = _pair_coefficients(M, det, w)
        if a >= -1e-12 and bcoef >= -1e-12:
            out[i] += max(a, 0.0)
            out[j] += max(bcoef, 0.0)
            return out
    # numerically on a boundary between cones: fall back to least squares, clipped
    sol, *_ = np.linalg.lstsq(normals.T, w, rcond=None)
    return np.maximum(sol, 0.0)


def _direction(
    footprint: Polygon, pose: np.ndarray, obstacle: Polygon | Ellipse | Disk
) -> np.ndarray:
    """Unit vector from the obstacle to the ego along their closest points (centres if touching)."""
    ego = footprint.transformed(pose)
    pe, po = closest_points(ego, obstacle)
    d = np.asarray(pe, dtype=float) - np.asarray(po, dtype=float)
    n = float(np.hypot(d[0], d[1]))
    if n < 1e-9:
        oc = obstacle.centroid if isinstance(obstacle, Polygon) else obstacle.center
        d = np.asarray(pose[:2], dtype=float) - np.asarray(oc, dtype=float)
        n = float(np.hypot(d[0], d[1]))
        if n < 1e-9:
            return np.array([1.0, 0.0])
    return d / n


def ellipse_dual_guess(
    footprint: Polygon,
    pose: np.ndarray,
    obstacle: Ellipse | Disk | None = None,
    mean: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Geometric ``(λ, μ_B)`` for an ellipse: λ from the obstacle towards the ego.

    With ``obstacle`` the closest points give λ (exact at the optimum); with only ``mean`` the
    centre-to-centre direction.
    """
    pose = np.asarray(pose, dtype=float)
    if obstacle is not None:
        lam = _direction(footprint, pose, obstacle)
    else:
        assert mean is not None
        d = pose[:2] - np.asarray(mean, dtype=float)
        n = float(np.hypot(d[0], d[1]))
        lam = d / n if n > 1e-9 else np.array([1.0, 0.0])
    return lam, footprint_duals(footprint, pose, lam)


def footprint_duals(footprint: Polygon, pose: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """``μ_B ≥ 0`` with ``Gᵀμ_B = −R(θ)ᵀ direction``: the footprint's duals for a separating
    direction ``direction`` (the obstacle's ``λ`` or ``Aᵀλ``)."""
    rot = rotation(float(np.asarray(pose, dtype=float)[2]))
    return _cone_solve(footprint.A, -rot.T @ np.asarray(direction, dtype=float))


def ellipse_duals_function(footprint: Polygon, samples: int = 32, refine: int = 32) -> Any:
    """``ca.Function("ellipse_duals", [pose, mean, S], [λ, μ_B])``: the geometric duals of
    :func:`ellipse_dual_guess` for the footprint at ``pose`` (3) and the ellipse
    ``{o : (o − mean)ᵀ S⁻¹ (o − mean) ≤ 1}`` (``S`` as its entries ``(S₁₁, S₁₂, S₂₂)``), as
    one symbolic expression that can be compiled to C and evaluated for many blocks at once
    (call it with ``n`` columns per argument).

    λ is the unit direction ``n`` that maximises the dual objective
    ``min_i n·v_i − n·mean − sqrt(nᵀ S n)`` over the footprint's world corners ``v_i``
    (docs/math.md 2: for separated sets its maximum is their distance and the maximiser the
    closest points' direction, as in :func:`ellipse_dual_guess`). Over the unit circle the
    objective is unimodal wherever it is positive (its superlevel sets are arcs), so the best of
    ``samples`` directions followed by ``refine`` golden-section steps on that sample's
    neighbourhood finds it to ``(4π / samples) · 0.618^refine`` rad. μ_B is
    :func:`footprint_duals`'s: ``Gᵀμ_B = −R(θ)ᵀλ`` on the first pair of adjacent face normals
    whose cone holds it (μ_B ≥ 0)."""
    pose, mean, s = ca.SX.sym("pose", 3), ca.SX.sym("mean", 2), ca.SX.sym("S", 3)
    rot = rotation_casadi(pose[2])
    corners = [pose[:2] + ca.mtimes(rot, ca.DM(v)) - mean for v in np.asarray(footprint.vertices)]

    def objective(phi: Any) -> Any:
        c, sn = ca.cos(phi), ca.sin(phi)
        near = corners[0][0] * c + corners[0][1] * sn
        for v in corners[1:]:
            near = ca.fmin(near, v[0] * c + v[1] * sn)
        return near - ca.sqrt(s[0] * c * c + 2.0 * s[1] * c * sn + s[2] * sn * sn + 1e-14)

    step = 2.0 * math.pi / samples
    best_phi, best = ca.SX(0.0), objective(ca.SX(0.0))
    for i in range(1, samples):
        f = objective(ca.SX(i * step))
        best_phi, best = ca.if_else(f > best, i * step, best_phi), ca.fmax(f, best)
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    lo, hi = best_phi - step, best_phi + step
    for _ in range(refine):
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        left = objective(a) > objective(b)
        lo, hi = ca.if_else(left, lo, a), ca.if_else(left, b, hi)
    phi = 0.5 * (lo + hi)
    lam = ca.vertcat(ca.cos(phi), ca.sin(phi))
    w = -ca.mtimes(rot.T, lam)
    normals = np.asarray(footprint.A, dtype=float)
    m = normals.shape[0]
    mu: Any = ca.SX.zeros(m)
    # the first pair whose cone holds w wins, as in _cone_solve
    for i, j, M, det in reversed(list(_adjacent_pairs(normals))):
        a, b = _pair_coefficients(M, det, w)
        pair = ca.SX.zeros(m)
        pair[i] += ca.fmax(a, 0.0)
        pair[j] += ca.fmax(b, 0.0)
        mu = ca.if_else(ca.logic_and(a >= -1e-12, b >= -1e-12), pair, mu)
    return ca.Function(
        "ellipse_duals", [pose, mean, s], [lam, mu], ["pose", "mean", "S"], ["lam", "mu"]
    )


def polygon_dual_guess(
    footprint: Polygon, pose: np.ndarray, obstacle: Polygon
) -> tuple[np.ndarray, np.ndarray]:
    """Geometric ``(λ, μ_B)`` for a polygon obstacle: ``Aᵀλ`` along the separating direction."""
    pose = np.asarray(pose, dtype=float)
    w = _direction(footprint, pose, obstacle)
    lam = _cone_solve(obstacle.A, w)
    return lam, footprint_duals(footprint, pose, obstacle.A.T @ lam)


# ---------------------------------------------------------------------------- evaluation
@lru_cache(maxsize=32)
def _dual_solver(m_body: int, m_obs: int, kind: str) -> Any:
    """A small NLP maximising the dual objective for fixed numbers of faces."""
    lam = ca.SX.sym("lam", 2 if kind == "ellipse" else m_obs)
    mu = ca.SX.sym("mu", m_body)
    t = ca.SX.sym("t", 2)
    th = ca.SX.sym("th")
    G = ca.SX.sym("G", m_body, 2)
    g = ca.SX.sym("g", m_body)
    if kind == "ellipse":
        mean = ca.SX.sym("mean", 2)
        S = ca.SX.sym("S", 2, 2)
        k = ca.SX.sym("k")
        obj = (
            ca.dot(lam, t - mean)
            - ca.dot(mu, g)
            - k * ca.sqrt(ca.dot(lam, ca.mtimes(S, lam)) + 1e-14)
        )
        cons = [ca.dot(lam, lam), ca.mtimes(G.T, mu) + ca.mtimes(rotation_casadi(th).T, lam)]
        p = ca.vertcat(t, th, ca.vec(G), g, mean, ca.vec(S), k)
    else:
        A = ca.SX.sym("A", m_obs, 2)
        b = ca.SX.sym("b", m_obs)
        c = ca.SX.sym("c", 2)
        S = ca.SX.sym("S", 2, 2)
        k = ca.SX.sym("k")
        al = ca.mtimes(A.T, lam)
        obj = (
            ca.dot(ca.mtimes(A, t - c) - b, lam)
            - ca.dot(mu, g)
            - k * ca.sqrt(ca.dot(al, ca.mtimes(S, al)) + 1e-14)
        )
        cons = [ca.dot(al, al), ca.mtimes(G.T, mu) + ca.mtimes(rotation_casadi(th).T, al)]
        p = ca.vertcat(t, th, ca.vec(G), g, ca.vec(A), b, c, ca.vec(S), k)
    nlp = {"x": ca.vertcat(lam, mu), "f": -obj, "g": ca.vertcat(*cons), "p": p}
    opts: dict[str, Any] = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-12,
        "ipopt.max_iter": 500,
    }
    return ca.nlpsol("dual_distance", "ipopt", nlp, opts)


#: the starting directions of the signed dual distance (16, evenly spaced)
_DIRECTIONS = [
    np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
]


def dual_distance(
    footprint: Polygon,
    pose: np.ndarray,
    obstacle: Polygon | Ellipse | Disk,
    *,
    cov: np.ndarray | None = None,
    kappa: float = 0.0,
    signed: bool = False,
) -> float:
    """Maximum of the dual distance problem for one numeric pose (m).

    For an ellipse or disk it equals ``dist(E, obstacle)`` when separated and is ``≤ 0`` when
    they intersect (strong duality). For a polygon, ``cov``/``kappa`` add the Gaussian-centre
    term of docs/math.md 3 (``cov=None`` is the deterministic OBCA distance). ``signed``: the
    norm row as the equality ``‖λ‖² = 1`` (the unit directions of ``unit_duals``, module
    docstring; here a separate evaluation, not the blocks), so that the maximum is the
    signed distance, minus the depth where they overlap; that problem is not concave, so it
    is started from the geometric duals and from 16 directions, and the best is returned.
    """
    pose = np.asarray(pose, dtype=float)
    G, gv = footprint.A, footprint.b
    mb = G.shape[0]
    if isinstance(obstacle, (Ellipse, Disk)):
        if isinstance(obstacle, Disk):
            mean, S = np.asarray(obstacle.center, float), np.eye(2) * obstacle.radius**2
        else:
            mean, S = np.asarray(obstacle.center, float), np.asarray(obstacle.shape, float)
        lam0, mu0 = ellipse_dual_guess(footprint, pose, mean=mean)
        solver = _dual_solver(mb, 0, "ellipse")
        p = np.concatenate([pose[:2], [pose[2]], G.T.ravel(), gv, mean, S.T.ravel(), [1.0]])
        starts = [np.concatenate([lam0, mu0])]
        for d in _DIRECTIONS if signed else []:
            starts.append(np.concatenate([d, footprint_duals(footprint, pose, d)]))
        lbx = np.concatenate([-np.inf * np.ones(2), np.zeros(mb)])
        ng = 1 + 2
    else:
        A, b = obstacle.A, obstacle.b
        mo = A.shape[0]
        S = np.zeros((2, 2)) if cov is None else np.asarray(cov, float)
        lam0, mu0 = polygon_dual_guess(footprint, pose, obstacle)
        solver = _dual_solver(mb, mo, "polygon")
        p = np.concatenate(
            [
                pose[:2],
                [pose[2]],
                G.T.ravel(),
                gv,
                A.T.ravel(),
                b,
                np.zeros(2),
                S.T.ravel(),
                [kappa],
            ]
        )
        starts = [np.concatenate([lam0, mu0])]
        for d in _DIRECTIONS if signed else []:  # λ on the faces whose cone holds d, ‖Aᵀλ‖ = 1
            lam = _cone_solve(A, d)
            norm = float(np.linalg.norm(A.T @ lam))
            if norm > 1e-9:
                lam = lam / norm
                starts.append(np.concatenate([lam, footprint_duals(footprint, pose, A.T @ lam)]))
        lbx = np.zeros(mo + mb)
        ng = 1 + 2
    lbg = np.concatenate([[1.0 if signed else -np.inf], np.zeros(ng - 1)])
    ubg = np.concatenate([[1.0], np.zeros(ng - 1)])
    best = -math.inf
    for x0 in starts:
        sol = solver(x0=x0, p=p, lbx=lbx, ubx=np.inf, lbg=lbg, ubg=ubg)
        if signed and not solver.stats()["success"]:
            continue
        best = max(best, float(-sol["f"]))
    return best
