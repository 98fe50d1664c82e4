"""Risk regions (paper Illustrative Example 1), κ for both bounds, allocation, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import chi2, norm

from planners.risk import (
    COV_EIG_FLOOR,
    allocate_alpha,
    check_covariance,
    kappa,
    risk_region,
    split_budget,
)

SIGMA = np.array([[2.0, 0.5], [0.5, 1.0]])


@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.10])
def test_example_1_closed_form(alpha: float) -> None:
    region = risk_region(np.zeros(2), SIGMA, alpha)
    c = -2 * math.log(alpha)
    assert c == pytest.approx(chi2.ppf(1 - alpha, 2))
    eig = np.array([(3 + math.sqrt(2)) / 2, (3 - math.sqrt(2)) / 2])  # eigenvalues of Σ
    np.testing.assert_allclose(region.semi_axes, np.sqrt(c * eig), rtol=1e-12)
    assert region.angle == pytest.approx(math.pi / 8, abs=1e-12)  # tan 2φ = 2·0.5 / (2 − 1)
    A, F = region.rotation, region.F
    np.testing.assert_allclose(A @ np.linalg.inv(F) @ A.T, c * SIGMA, atol=1e-12)
    np.testing.assert_allclose(A.T @ A, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(region.shape, c * SIGMA)


@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.10])
def test_example_1_monte_carlo_coverage(alpha: float) -> None:
    rng = np.random.default_rng(2024)
    n = 200_000
    samples = rng.multivariate_normal(np.zeros(2), SIGMA, size=n)
    inside = risk_region(np.zeros(2), SIGMA, alpha).contains(samples).mean()
    se = math.sqrt(alpha * (1 - alpha) / n)
    assert abs(inside - (1 - alpha)) <= 3 * se


def test_kappa_table() -> None:
    table = {0.01: (3.035, 2.326), 0.05: (2.448, 1.645), 0.10: (2.146, 1.282)}
    for a, (k_ell, k_half) in table.items():
        assert kappa(a, "ellipse") == pytest.approx(k_ell, abs=1e-3)
        assert kappa(a, "halfspace") == pytest.approx(k_half, abs=1e-3)
        assert kappa(a, "halfspace") == pytest.approx(norm.ppf(1 - a))
        assert kappa(a) == kappa(a, "ellipse")


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_alpha_outside_unit_interval(alpha: float) -> None:
    with pytest.raises(ValueError, match=r"alpha must lie in \(0, 1\)"):
        kappa(alpha)


def test_unknown_bound() -> None:
    with pytest.raises(ValueError, match="ellipse"):
        kappa(0.1, "disk")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("cov", "match"),
    [
        (np.array([[1.0, 0.2], [0.0, 1.0]]), "symmetric"),
        (np.array([[1.0, 0.0], [0.0, -0.5]]), "positive semi-definite"),
        (np.array([[1.0, np.nan], [np.nan, 1.0]]), "finite"),
        (np.eye(3), "shape"),
    ],
)
def test_bad_covariances(cov: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_covariance(cov)


def test_tiny_eigenvalues_are_floored() -> None:
    out = check_covariance(np.diag([1.0, 0.0]))
    assert np.linalg.eigvalsh(out)[0] == pytest.approx(COV_EIG_FLOOR)
    region = risk_region(np.zeros(2), np.zeros((2, 2)), 0.1)
    assert np.all(np.isfinite(region.F))


def test_horizon_allocation() -> None:
    assert allocate_alpha(0.1, 20, 2, "per_step") == 0.1
    assert allocate_alpha(0.1, 20, 2, "horizon") == pytest.approx(0.1 / 40)
    with pytest.raises(ValueError, match="allocation"):
        allocate_alpha(0.1, 20, 2, "sometimes")  # type: ignore[arg-type]


@given(
    beta=st.floats(1e-4, 0.5),
    pairs=st.integers(1, 400),
    frac=st.floats(0.0, 1.0),
    share=st.floats(1e-6, 1.0),
)
def test_the_budget_split_spends_exactly_beta(
    beta: float, pairs: int, frac: float, share: float
) -> None:
    reachable = round(frac * pairs)
    near, far = split_budget(beta, pairs, reachable, share)
    # Boole: the allocations of the N · n pairs sum to β, so the plan collides w.p. <= β
    total = reachable * near + (pairs - reachable) * far
    assert total == pytest.approx(beta, rel=1e-9)
    # the reachable pairs never get less than the uniform share, the far ones never more
    assert near >= beta / pairs * (1 - 1e-12) >= far * (1 - 1e-12)
    if reachable in (0, pairs):
        assert near == far == pytest.approx(beta / pairs)
    else:
        assert far == pytest.approx(share * beta / pairs)


def test_the_budget_split_refuses_bad_counts() -> None:
    assert split_budget(0.05, 60, 30, 1e-3)[0] == pytest.approx((0.05 - 30 * 0.05e-3 / 60) / 30)
    with pytest.raises(ValueError, match="reachable <= pairs"):
        split_budget(0.05, 10, 11, 1e-3)
    with pytest.raises(ValueError, match="far_share"):
        split_budget(0.05, 10, 5, 0.0)
    with pytest.raises(ValueError, match="beta must lie"):
        split_budget(1.5, 10, 5, 1e-3)
    # a fractional count broke the sum to β; a string share failed inside the comparison
    with pytest.raises(TypeError, match="pairs must be an integer"):
        split_budget(0.05, 2.5, 1, 1e-3)
    with pytest.raises(TypeError, match="reachable must be an integer"):
        split_budget(0.05, 10, True, 1e-3)
    with pytest.raises(TypeError, match="far_share must be a number"):
        split_budget(0.05, 10, 5, "0.1")
    assert split_budget(0.05, np.int64(10), np.int64(5), 1e-3) == split_budget(0.05, 10, 5, 1e-3)
