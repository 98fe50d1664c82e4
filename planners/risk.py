"""Gaussian risk regions: α → κ, risk ellipses and risk allocation (docs/math.md 1, 2, 5).

An obstacle centre ``o ~ N(μ, Σ)``. Requiring ``dist(E, {o : (o−μ)ᵀ Σ⁻¹ (o−μ) ≤ κ²}) ≥ d_min``
bounds the probability of a collision at that step by α, with

* ``bound="ellipse"`` (the paper): ``κ = sqrt(−2 ln α)``, the χ²₂ quantile; the centre lies in
  the ellipse with probability exactly 1 − α;
* ``bound="halfspace"`` (extension): ``κ = Φ⁻¹(1 − α)``; the same constraint bounds a
  one-dimensional Gaussian event, and is tight when one face of the ego faces the obstacle.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.stats import norm

from raltper_gym.geometry import Ellipse

__all__ = [
    "COV_EIG_FLOOR",
    "BudgetSplit",
    "RiskAllocation",
    "RiskBound",
    "RiskRegion",
    "allocate_alpha",
    "check_alpha",
    "check_covariance",
    "kappa",
    "risk_region",
    "split_budget",
]

RiskBound = Literal["ellipse", "halfspace"]
RiskAllocation = Literal["per_step", "horizon"]
BudgetSplit = Literal["uniform", "reachable"]

#: eigenvalues of a covariance below this (m²) are raised to it, so that Σ⁻¹ exists
COV_EIG_FLOOR = 1e-10
_SYM_TOL = 1e-9


def check_alpha(alpha: float, name: str = "alpha") -> float:
    """``alpha`` as a float; ``ValueError`` unless it lies in the open interval (0, 1).
    ``name`` is the probability's name in the messages (e.g. ``"RaltperConfig.risk_budget"``)."""
    try:
        a = float(alpha)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be a number in (0, 1), got {alpha!r}") from err
    if not 0.0 < a < 1.0 or math.isnan(a):
        raise ValueError(f"{name} must lie in (0, 1), e.g. 0.05 for 5 %; got {alpha!r}")
    return a


def kappa(alpha: float, bound: RiskBound = "ellipse") -> float:
    """The risk multiplier κ of the constraint for collision probability ``alpha``.

    ``"ellipse"``: ``sqrt(−2 ln α)`` (paper); ``"halfspace"``: ``Φ⁻¹(1 − α)`` (extension).
    """
    a = check_alpha(alpha)
    if bound == "ellipse":
        return math.sqrt(-2.0 * math.log(a))
    if bound == "halfspace":
        return float(norm.ppf(1.0 - a))
    raise ValueError(f"bound must be 'ellipse' or 'halfspace', got {bound!r}")


def check_covariance(cov: np.ndarray) -> np.ndarray:
    """Validate a 2 × 2 covariance; returns it symmetrised, eigenvalues floored.

    Raises ``ValueError`` unless ``cov`` is finite, symmetric (to 1e-9 relative) and positive
    semi-definite (eigenvalues ≥ −1e-9 · scale). Eigenvalues below :data:`COV_EIG_FLOOR` (m²)
    are raised to it.
    """
    c = np.asarray(cov, dtype=float)
    if c.shape != (2, 2):
        raise ValueError(f"covariance must have shape (2, 2), got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError("covariance must be finite (got NaN or inf)")
    scale = max(1.0, float(np.max(np.abs(c))))
    if abs(c[0, 1] - c[1, 0]) > _SYM_TOL * scale:
        raise ValueError(f"covariance must be symmetric, got {c.tolist()}")
    c = 0.5 * (c + c.T)
    w, v = np.linalg.eigh(c)
    if w[0] < -_SYM_TOL * scale:
        raise ValueError(
            f"covariance must be positive semi-definite; smallest eigenvalue {w[0]:.3g}"
        )
    w = np.maximum(w, COV_EIG_FLOOR)
    return (v * w) @ v.T


def allocate_alpha(
    alpha: float, horizon: int, n_obstacles: int, allocation: RiskAllocation = "per_step"
) -> float:
    """The per-step, per-obstacle α used in each constraint.

    ``"per_step"`` (paper): α itself. ``"horizon"``: ``α / (N · n_obstacles)``, so that by
    Boole's inequality the whole plan collides with probability at most α.
    """
    a = check_alpha(alpha)
    if allocation == "per_step":
        return a
    if allocation == "horizon":
        if horizon < 1 or n_obstacles < 1:
            raise ValueError("horizon and n_obstacles must be >= 1 for 'horizon' allocation")
        return a / (horizon * n_obstacles)
    raise ValueError(f"allocation must be 'per_step' or 'horizon', got {allocation!r}")


def split_budget(beta: float, pairs: int, reachable: int, far_share: float) -> tuple[float, float]:
    """``(α_reachable, α_far)``: a risk budget ``beta`` split over ``pairs`` (step, obstacle)
    chance constraints of which ``reachable`` can be reached (docs/math.md 5).

    Each unreachable pair gets ``α_far = far_share · β / pairs`` and the reachable ones share
    the rest equally, so the allocations sum to ``beta`` (Boole's inequality then bounds the
    plan's probability of any collision by ``beta``); with every pair reachable (or none) it is
    the uniform split ``β / pairs``. ``far_share`` in (0, 1].
    """
    b = check_alpha(beta, "beta")
    for name, count in (("pairs", pairs), ("reachable", reachable)):
        if isinstance(count, bool) or not isinstance(count, numbers.Integral):
            raise TypeError(f"{name} must be an integer, got {count!r}")
    if isinstance(far_share, bool) or not isinstance(far_share, numbers.Real):
        raise TypeError(f"far_share must be a number, got {far_share!r}")
    if pairs < 1 or not 0 <= reachable <= pairs:
        raise ValueError(f"need pairs >= 1 and 0 <= reachable <= pairs, got {pairs}, {reachable}")
    if not 0.0 < far_share <= 1.0:
        raise ValueError(f"far_share must lie in (0, 1], got {far_share!r}")
    uniform = b / pairs
    if reachable in (0, pairs):
        return uniform, uniform
    far = far_share * uniform
    return (b - (pairs - reachable) * far) / reachable, far


@dataclass(frozen=True)
class RiskRegion:
    """The risk region ``{o : (o − μ)ᵀ Σ⁻¹ (o − μ) ≤ κ²}`` of one obstacle at one step."""

    mean: np.ndarray  #: (2,) centre (m)
    cov: np.ndarray  #: (2, 2) position covariance (m²)
    alpha: float  #: acceptable collision probability
    bound: RiskBound  #: which κ
    kappa: float  #: the multiplier (dimensionless)

    @property
    def c_alpha(self) -> float:
        """``κ²``: for the ellipse bound, ``−2 ln α`` (the χ²₂ quantile)."""
        return self.kappa**2

    @property
    def shape(self) -> np.ndarray:
        """``κ² Σ`` (the Σ form: ``A F⁻¹ Aᵀ``)."""
        return self.c_alpha * self.cov

    @property
    def rotation(self) -> np.ndarray:
        """The paper's ``A`` (eq. 11): eigenvectors of Σ, columns by descending variance."""
        _w, v = np.linalg.eigh(self.cov)
        v = v[:, ::-1]
        if np.linalg.det(v) < 0:
            v[:, 1] = -v[:, 1]
        return v

    @property
    def F(self) -> np.ndarray:
        """The paper's ``F = diag(1/(c s₁²), 1/(c s₂²))`` (eqs. 12–13), matching ``rotation``."""
        w = np.linalg.eigvalsh(self.cov)[::-1]
        return np.diag(1.0 / (self.c_alpha * w))

    @property
    def semi_axes(self) -> np.ndarray:
        """Semi-axes ``κ s₁ ≥ κ s₂`` (m)."""
        return self.kappa * np.sqrt(np.linalg.eigvalsh(self.cov)[::-1])

    @property
    def angle(self) -> float:
        """Orientation of the major axis (rad, in (−π/2, π/2])."""
        a = self.rotation[:, 0]
        ang = math.atan2(a[1], a[0])
        if ang <= -math.pi / 2:
            ang += math.pi
        elif ang > math.pi / 2:
            ang -= math.pi
        return ang

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of which ``(n, 2)`` points lie in the region."""
        d = np.atleast_2d(points) - self.mean
        m = np.einsum("ni,ij,nj->n", d, np.linalg.inv(self.cov), d)
        return m <= self.c_alpha

    def as_ellipse(self) -> Ellipse:
        """The region as a :class:`raltper_gym.geometry.Ellipse` (for distances and drawing)."""
        return Ellipse(np.asarray(self.mean, dtype=float), self.shape)


def risk_region(
    mean: np.ndarray, cov: np.ndarray, alpha: float, bound: RiskBound = "ellipse"
) -> RiskRegion:
    """Build the :class:`RiskRegion` of ``N(mean, cov)`` at collision probability ``alpha``."""
    mu = np.asarray(mean, dtype=float)
    if mu.shape != (2,) or not np.all(np.isfinite(mu)):
        raise ValueError(f"mean must be a finite (2,) vector, got {mean!r}")
    return RiskRegion(mu, check_covariance(cov), check_alpha(alpha), bound, kappa(alpha, bound))
