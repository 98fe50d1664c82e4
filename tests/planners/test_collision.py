"""Dual collision constraints: strong duality against exact geometry, warm starts, risk bound."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from planners.collision import (
    ConstraintBlock,
    dual_distance,
    ellipse_block,
    ellipse_dual_guess,
    ellipse_duals_function,
    polygon_block,
    polygon_dual_guess,
)
from planners.risk import kappa
from raltper_gym.geometry import Ellipse, Polygon, distance, rotation

EGO = Polygon.rectangle(3.0, 2.0)

poses = st.tuples(st.floats(-6, 6), st.floats(-6, 6), st.floats(-math.pi, math.pi)).map(np.array)


@st.composite
def covariances(draw: st.DrawFn) -> np.ndarray:
    s1 = draw(st.floats(0.05, 1.5))
    s2 = draw(st.floats(0.05, 1.5))
    phi = draw(st.floats(0, math.pi))
    R = rotation(phi)
    return R @ np.diag([s1**2, s2**2]) @ R.T


@st.composite
def polygons(draw: st.DrawFn) -> Polygon:
    n = draw(st.integers(3, 7))
    r = draw(st.floats(0.3, 2.0))
    c = (draw(st.floats(-4, 4)), draw(st.floats(-4, 4)))
    return Polygon.regular(n, r, center=c, heading=draw(st.floats(0, 2 * math.pi)))


@settings(max_examples=200, deadline=None)
@given(pose=poses, cov=covariances(), mean=st.tuples(st.floats(-5, 5), st.floats(-5, 5)))
def test_strong_duality_ellipse(pose: np.ndarray, cov: np.ndarray, mean: tuple) -> None:
    k = kappa(0.1)
    ell = Ellipse(np.array(mean), k**2 * cov)
    exact = distance(EGO.transformed(pose), ell)
    dual = dual_distance(EGO, pose, ell)
    if exact > 1e-6:
        assert dual == pytest.approx(exact, abs=1e-5)
    else:
        assert dual <= 1e-6


_ELLIPSE_DUALS = ellipse_duals_function(EGO)


@settings(max_examples=200, deadline=None)
@given(
    pose=poses,
    cov=covariances(),
    mean=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    body=st.sampled_from([EGO, Polygon.regular(5, 1.2, heading=0.3)]),
)
def test_the_symbolic_ellipse_duals_are_the_closest_points(
    pose: np.ndarray, cov: np.ndarray, mean: tuple, body: Polygon
) -> None:
    """:func:`ellipse_duals_function` (sampled directions refined by golden section, one
    CasADi expression) gives :func:`ellipse_dual_guess`'s duals (the closest points') to
    1e-5 for separated footprints and ellipses, and its λ and μ meet the dual rows exactly:
    ``‖λ‖ = 1``, ``μ ≥ 0``, ``Gᵀμ + R(θ)ᵀλ = 0``; its dual objective is then the distance."""
    ell = Ellipse(np.array(mean), kappa(0.1) ** 2 * cov)
    gap = distance(body.transformed(pose), ell)
    fn = _ELLIPSE_DUALS if body is EGO else ellipse_duals_function(body)
    S = ell.shape
    lam, mu = (np.asarray(v).ravel() for v in fn(pose, np.array(mean), [S[0, 0], S[0, 1], S[1, 1]]))
    assert np.linalg.norm(lam) == pytest.approx(1.0, abs=1e-12)
    assert np.all(mu >= 0.0)
    np.testing.assert_allclose(body.A.T @ mu + rotation(pose[2]).T @ lam, 0.0, atol=1e-9)
    if gap > 0.05:  # the closest points' direction is unique and well conditioned
        ref_lam, ref_mu = ellipse_dual_guess(body, pose, ell)
        np.testing.assert_allclose(lam, ref_lam, atol=1e-5)
        np.testing.assert_allclose(mu, ref_mu, atol=1e-5)
        corners = body.transformed(pose).vertices
        bound = np.min(corners @ lam) - lam @ np.array(mean) - math.sqrt(lam @ S @ lam)
        assert bound == pytest.approx(gap, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(pose=poses, poly=polygons())
def test_strong_duality_polygon(pose: np.ndarray, poly: Polygon) -> None:
    exact = distance(EGO.transformed(pose), poly)
    dual = dual_distance(EGO, pose, poly)
    if exact > 1e-6:
        assert dual == pytest.approx(exact, abs=1e-5)
    else:
        assert dual <= 1e-6


def _signed_gap(ego: Polygon, points: np.ndarray, shape: np.ndarray) -> float:
    """The signed distance between ``ego`` and ``conv(points) ⊕ ellipse(shape)``: the largest
    separating-hyperplane gap over unit directions (negative by the depth when they overlap),
    on a grid of 20001 directions refined around the best."""

    def gap(phis: np.ndarray) -> np.ndarray:
        n = np.column_stack((np.cos(phis), np.sin(phis)))
        return (
            (ego.vertices @ n.T).min(axis=0)
            - (points @ n.T).max(axis=0)
            - np.sqrt(np.einsum("ni,ij,nj->n", n, shape, n))
        )

    phis = np.linspace(0, 2 * math.pi, 20001)
    best = phis[int(np.argmax(gap(phis)))]
    step = phis[1] - phis[0]
    res = minimize_scalar(
        lambda p: -gap(np.array([p]))[0],
        bounds=(best - step, best + step),
        method="bounded",
        options={"xatol": 1e-12},
    )
    return float(max(-res.fun, gap(np.array([best]))[0]))


def _minkowski_distance(ego: Polygon, poly: Polygon, shape: np.ndarray) -> float:
    """dist(ego, poly ⊕ ellipse(shape)) by maximising the separating-hyperplane gap."""
    return max(_signed_gap(ego, poly.vertices, shape), 0.0)


@settings(max_examples=60, deadline=None)
@given(pose=poses, poly=polygons(), cov=covariances())
def test_gaussian_polygon_dual_is_distance_to_inflated_polygon(
    pose: np.ndarray, poly: Polygon, cov: np.ndarray
) -> None:
    k = kappa(0.05)
    truth = _minkowski_distance(EGO.transformed(pose), poly, k**2 * cov)
    dual = dual_distance(EGO, pose, poly, cov=cov, kappa=k)
    if truth > 1e-6:
        assert dual == pytest.approx(truth, abs=1e-5)
    else:
        assert dual <= 1e-6


@settings(max_examples=50, deadline=None)
@given(pose=poses, poly=polygons())
def test_geometric_warm_start_is_dual_feasible(pose: np.ndarray, poly: Polygon) -> None:
    lam, mu = polygon_dual_guess(EGO, pose, poly)
    R = rotation(float(pose[2]))
    assert np.all(lam >= 0) and np.all(mu >= 0)
    np.testing.assert_allclose(EGO.A.T @ mu + R.T @ poly.A.T @ lam, 0.0, atol=1e-9)
    assert np.linalg.norm(poly.A.T @ lam) <= 1 + 1e-9
    # and, when separated, it attains the distance (closest-point direction)
    value = (poly.A @ pose[:2] - poly.b) @ lam - EGO.b @ mu
    exact = distance(EGO.transformed(pose), poly)
    assert value <= exact + 1e-9
    if exact > 1e-3:
        assert value == pytest.approx(exact, abs=1e-6)


def test_ellipse_warm_start_from_centres_is_feasible() -> None:
    lam, mu = ellipse_dual_guess(EGO, np.array([0.0, 0.0, 0.4]), mean=np.array([3.0, 1.0]))
    R = rotation(0.4)
    assert np.linalg.norm(lam) == pytest.approx(1.0)
    np.testing.assert_allclose(EGO.A.T @ mu + R.T @ lam, 0.0, atol=1e-12)
    assert np.all(mu >= 0)


def _ellipse_rows(
    mean: np.ndarray, cov: np.ndarray, k: float, **options: Any
) -> tuple[ConstraintBlock, Any]:
    """``(block, g(t, θ, λ, μ))``: :func:`ellipse_block` for ``EGO`` with ``d_min = 0``."""
    t, th = ca.SX.sym("t", 2), ca.SX.sym("th")
    lam, mu = ca.SX.sym("lam", 2), ca.SX.sym("mu", 4)
    blk = ellipse_block(t, th, lam, mu, EGO.A, EGO.b, ca.DM(mean), ca.DM(cov), k, 0.0, **options)
    return blk, ca.Function("g", [t, th, lam, mu], [ca.vertcat(*blk.g)])


@pytest.mark.parametrize("smooth", [False, True])
def test_casadi_block_is_satisfied_exactly_at_distance(smooth: bool) -> None:
    """The symbolic block, evaluated at the geometric duals, reproduces the exact distance."""
    pose = np.array([0.0, 0.0, 0.3])
    mean = np.array([4.0, 1.0])
    cov = np.array([[0.3, 0.1], [0.1, 0.2]])
    k = kappa(0.1)
    ell = Ellipse(mean, k**2 * cov)
    lam_v, mu_v = ellipse_dual_guess(EGO, pose, ell)
    blk, f = _ellipse_rows(mean, cov, k, eps=0.0 if smooth else 1e-12, smooth=smooth)
    g = np.asarray(f(pose[:2], pose[2], lam_v, mu_v)).ravel()
    exact = distance(EGO.transformed(pose), ell)
    if smooth:
        assert g[blk.distance_rows[0]] == pytest.approx(exact + k * math.sqrt(lam_v @ cov @ lam_v))
        assert g[blk.distance_rows[1]] >= 0
    else:
        assert g[blk.distance_rows[0]] == pytest.approx(exact, abs=1e-6)
    eq = [i for i in range(len(blk.g)) if blk.lbg[i] == blk.ubg[i] == 0.0]
    np.testing.assert_allclose(g[eq], 0.0, atol=1e-9)


@pytest.mark.parametrize("alpha", [0.05, 0.1])
def test_risk_bound_monte_carlo_on_the_boundary(alpha: float) -> None:
    """Ego exactly on the constraint boundary: collision frequency ≤ α for both bounds, and
    the half-space bound's frequency is closer to α (face-on, where it is tight)."""
    r = 0.3
    cov = np.diag([0.2**2, 0.15**2])
    rng = np.random.default_rng(7)
    n = 200_000
    se = math.sqrt(alpha * (1 - alpha) / n)
    freqs = {}
    for bound in ("ellipse", "halfspace"):
        k = kappa(alpha, bound)  # type: ignore[arg-type]
        mean = np.array([1.5 + r + k * math.sqrt(cov[0, 0]), 0.0])  # in front of the front face
        region = Ellipse(mean, k**2 * cov)
        assert distance(EGO, region) == pytest.approx(r, abs=1e-6)  # on the boundary
        assert dual_distance(EGO, np.zeros(3), region) == pytest.approx(r, abs=1e-5)
        centres = rng.multivariate_normal(mean, cov, size=n)
        # disk of radius r at each centre hits the ego rectangle [-1.5, 1.5] x [-1, 1]
        dx = np.maximum(np.abs(centres[:, 0]) - 1.5, 0.0)
        dy = np.maximum(np.abs(centres[:, 1]) - 1.0, 0.0)
        freqs[bound] = float(np.mean(np.hypot(dx, dy) <= r))
        assert freqs[bound] <= alpha + 3 * se
    assert abs(freqs["halfspace"] - alpha) < abs(freqs["ellipse"] - alpha)
    assert freqs["halfspace"] == pytest.approx(alpha, abs=4 * se + 0.01)


@settings(max_examples=40, deadline=None)
@given(
    pose=st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-math.pi, math.pi)).map(np.array),
    cov=covariances(),
)
def test_signed_dual_distance_is_the_signed_distance_to_an_ellipse(
    pose: np.ndarray, cov: np.ndarray
) -> None:
    """With ‖λ‖ = 1 the dual maximum is the signed distance: the distance when apart, minus
    the depth when the ego and the ellipse overlap (docs/math.md 7); the relaxed ‖λ‖ ≤ 1
    cannot go below 0 (−κ sqrt(ε) with the planner's ε) and says nothing of the depth."""
    ell = Ellipse(np.zeros(2), cov)
    ego = EGO.transformed(pose)
    exact = _signed_gap(ego, np.zeros((1, 2)), cov)
    signed = dual_distance(EGO, pose, ell, signed=True)
    assert signed == pytest.approx(exact, abs=2e-3)
    if exact < -0.05:  # overlapping: the relaxed bound is at most 0, whatever the depth
        assert dual_distance(EGO, pose, ell) <= 1e-6


def _unit_rows(obstacle: Ellipse | Polygon, pose: np.ndarray, scale: float) -> np.ndarray:
    """The rows of the ``unit_duals`` block at ``pose`` with the geometric duals, ``λ``
    multiplied by ``scale`` (``μ`` as it is: it pairs with the unit direction)."""
    if isinstance(obstacle, Ellipse):
        lam_v, mu_v = ellipse_dual_guess(EGO, pose, obstacle)
        blk, f = _ellipse_rows(obstacle.center, obstacle.shape, 1.0, eps=1e-12, unit_duals="band")
    else:
        lam_v, mu_v = polygon_dual_guess(EGO, pose, obstacle)
        t, th, mu = ca.SX.sym("t", 2), ca.SX.sym("th"), ca.SX.sym("mu", 4)
        lam = ca.SX.sym("lam", len(obstacle.b))
        A, b = ca.DM(obstacle.A), ca.DM(obstacle.b)
        blk = polygon_block(t, th, lam, mu, EGO.A, EGO.b, A, b, 0.0, unit_duals="band")
        f = ca.Function("g", [t, th, lam, mu], [ca.vertcat(*blk.g)])
    assert (blk.lbg[blk.distance_rows[-1] + 1], blk.ubg[blk.distance_rows[-1] + 1]) == (0.5, 2.0)
    g = np.asarray(f(pose[:2], pose[2], scale * lam_v, mu_v)).ravel()
    return np.delete(g, blk.distance_rows[-1] + 1)  # all but the norm row


def test_unit_duals_names_its_forms() -> None:
    t, lam, mu = ca.SX.sym("t", 2), ca.SX.sym("lam", 2), ca.SX.sym("mu", 4)
    with pytest.raises(ValueError, match="'band' or 'equality'"):
        ellipse_block(t, 0.0, lam, mu, EGO.A, EGO.b, ca.DM.zeros(2), ca.DM.eye(2), 1.0, 0.0,
                      unit_duals="unit")  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(pose=poses, cov=covariances(), poly=polygons(), scale=st.floats(0.71, 1.41))
def test_unit_dual_blocks_do_not_depend_on_the_scale_of_lambda(
    pose: np.ndarray, cov: np.ndarray, poly: Polygon, scale: float
) -> None:
    """``unit_duals`` blocks use ``λ/‖λ‖`` (``λ/‖Aᵀλ‖``) with the norm row a band ``[1/2, 2]``
    away from the equality's stationary point at 0: anywhere in the band the distance bound
    and the coupling rows are those of the unit direction, and at the geometric duals the
    bound is the exact distance of a pose apart from the obstacle."""
    ell = Ellipse(np.array([0.5, -0.5]), cov)
    for obstacle in (ell, poly):
        unit = _unit_rows(obstacle, pose, 1.0)
        np.testing.assert_allclose(_unit_rows(obstacle, pose, scale), unit, atol=1e-9)
        exact = distance(EGO.transformed(pose), obstacle)
        if exact > 1e-3:  # apart: the geometric duals certify the distance itself
            assert unit[0] == pytest.approx(exact, abs=1e-6)
        np.testing.assert_allclose(unit[1:], 0.0, atol=1e-9)  # the coupling rows


@settings(max_examples=40, deadline=None)
@given(
    pose=st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-math.pi, math.pi)).map(np.array),
    poly=polygons(),
)
def test_signed_dual_distance_is_the_signed_distance_to_a_polygon(
    pose: np.ndarray, poly: Polygon
) -> None:
    exact = _signed_gap(EGO.transformed(pose), poly.vertices, np.zeros((2, 2)))
    assert dual_distance(EGO, pose, poly, signed=True) == pytest.approx(exact, abs=2e-3)
