"""What every tracker shares: the typed prediction, the protocol, the filter base class.

* :class:`ObstaclePrediction` -- the typed container a tracker hands to the planner: the
  predicted Gaussians ``N(means[k], covs[k])`` of one obstacle centre at steps ``1..N``.
* :class:`Tracker` -- the protocol the planner and :class:`~planners.prediction.multi.
  MultiObstacleTracker` rely on (``update``, ``predict``, ``position``, ``position_cov``).
* :class:`FilterTracker` -- the abstract base of the four ``filterpy``-backed filters. It holds
  what they share once (``dt``, ``filter``, ``state``, ``covariance``, ``position``,
  ``position_cov``, and the argument checks of ``update`` / ``predict``); a filter defines
  only its step (:meth:`FilterTracker._filter_step`) and its prediction
  (:meth:`FilterTracker._predict_moments`).
* The validation helpers the modules of this package share (``ValueError`` naming the fix).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Relative tolerance for symmetry / positive semi-definiteness checks of covariances.
_COV_RTOL = 1e-8

# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _finite_scalar(name: str, value: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    out = _finite_scalar(name, value)
    if out < 0.0 or (out == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return out


def _vector(name: str, value: ArrayLike, size: int) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{name} must be {size} real numbers, got {value!r}; pass a flat numeric array"
        ) from exc
    if arr.shape != (size,):
        raise ValueError(
            f"{name} must have shape ({size},), got shape {arr.shape}; pass a flat array of "
            f"{size} numbers"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be finite, got {arr.tolist()}; pass None to the tracker's update() "
            "for a missing measurement"
        )
    return arr.copy()


def _measurement(value: ArrayLike) -> FloatArray:
    return _vector("measurement", value, 2)


def _steps(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n (number of prediction steps) must be an int >= 1, got {n!r}")
    return int(n)


def _step_dt(dt: float | None, default: float) -> float:
    return default if dt is None else _positive("dt", dt)


def _sym(m: FloatArray) -> FloatArray:
    return 0.5 * (m + m.T)


# --------------------------------------------------------------------------------------------
# typed container
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObstaclePrediction:
    """Predicted Gaussian of one obstacle centre at steps ``1..N`` (world frame).

    Attributes:
        means: ``(N, 2)`` predicted centre positions at steps ``1..N`` (m).
        covs: ``(N, 2, 2)`` position covariances (m^2), symmetric positive semi-definite.

    The arrays are copied and made read-only on construction.
    """

    means: FloatArray
    covs: FloatArray

    def __post_init__(self) -> None:
        means = np.array(self.means, dtype=float)
        covs = np.array(self.covs, dtype=float)
        if means.ndim != 2 or means.shape[1] != 2 or means.shape[0] < 1:
            raise ValueError(f"means must have shape (N, 2) with N >= 1, got {means.shape}")
        if covs.shape != (means.shape[0], 2, 2):
            raise ValueError(
                f"covs must have shape (N, 2, 2) = ({means.shape[0]}, 2, 2) to match means, "
                f"got {covs.shape}"
            )
        if not (np.all(np.isfinite(means)) and np.all(np.isfinite(covs))):
            raise ValueError("means and covs must be finite (no NaN or inf)")
        scale = max(1.0, float(np.max(np.abs(covs))))
        if np.max(np.abs(covs - covs.transpose(0, 2, 1))) > _COV_RTOL * scale:
            raise ValueError("covs must be symmetric; symmetrise with 0.5 * (C + C.T)")
        a, b, c = covs[:, 0, 0], covs[:, 0, 1], covs[:, 1, 1]
        min_eig = 0.5 * (a + c) - np.hypot(0.5 * (a - c), b)  # closed form for 2 x 2
        if np.min(min_eig) < -_COV_RTOL * scale:
            raise ValueError("covs must be positive semi-definite (no negative eigenvalues)")
        means.setflags(write=False)
        covs.setflags(write=False)
        object.__setattr__(self, "means", means)
        object.__setattr__(self, "covs", covs)

    @property
    def horizon(self) -> int:
        """Number of predicted steps ``N``."""
        return int(self.means.shape[0])


# --------------------------------------------------------------------------------------------
# protocol
# --------------------------------------------------------------------------------------------


@runtime_checkable
class Tracker(Protocol):
    """A single-obstacle tracker.

    ``update`` advances the filter by one step ``dt`` and fuses the measured centre
    (``None``: missing, predict only). ``predict`` never modifies the filter's state.
    """

    def update(self, measurement: ArrayLike | None) -> None:
        """Advance one step ``dt`` and fuse ``measurement`` ``(2,)`` (m); ``None`` = missing.

        Raises:
            ValueError: if the measurement is not a finite ``(2,)`` array.
        """
        ...

    def predict(self, n: int, dt: float | None = None) -> ObstaclePrediction:
        """Predict the centre at steps ``1..n`` of ``dt`` seconds (default: the filter's)."""
        ...

    @property
    def position(self) -> FloatArray:
        """Current (posterior) centre estimate ``(2,)`` (m)."""
        ...

    @property
    def position_cov(self) -> FloatArray:
        """Current (posterior) centre covariance ``(2, 2)`` (m^2)."""
        ...


# --------------------------------------------------------------------------------------------
# base class of the filters
# --------------------------------------------------------------------------------------------


class FilterTracker(ABC):
    """Abstract base of the ``filterpy``-backed single-obstacle filters (a :class:`Tracker`).

    It holds what the filters share: the filter step :attr:`dt`, the ``filterpy`` object
    :attr:`filter`, the posterior :attr:`state`, :attr:`covariance`, :attr:`position` and
    :attr:`position_cov` read from that object's ``x`` and ``P``, and the public
    :meth:`update` / :meth:`predict`, which check their arguments and then call the
    filter-specific :meth:`_filter_step` / :meth:`_predict_moments`.

    A subclass calls ``super().__init__(dt)`` first (``dt`` is checked before the subclass's
    own arguments), sets :attr:`_filterpy` to its ``filterpy`` filter, and implements the two
    abstract methods; a subclass missing one cannot be instantiated (``TypeError``).

    Args:
        dt: filter step (s), > 0.
    """

    #: The ``filterpy`` filter, set by the subclass's ``__init__``: its ``x`` is the state
    #: (a column ``(d, 1)`` or flat ``(d,)``, position first) and ``P`` its covariance.
    _filterpy: Any

    def __init__(self, dt: float) -> None:
        self._dt = _positive("dt", dt)

    @property
    def dt(self) -> float:
        """Filter step (s)."""
        return self._dt

    @property
    def filter(self) -> Any:
        """The underlying ``filterpy`` filter (read it, do not step it)."""
        return self._filterpy

    @property
    def state(self) -> FloatArray:
        """Posterior state (the layout is in the class docstring), a copy."""
        return np.asarray(self._filterpy.x, dtype=float).reshape(-1).copy()

    @property
    def covariance(self) -> FloatArray:
        """Posterior state covariance ``(d, d)``, a copy."""
        return np.asarray(self._filterpy.P, dtype=float).copy()

    @property
    def position(self) -> FloatArray:
        """Posterior centre ``(2,)`` (m), a copy."""
        return np.asarray(self._filterpy.x, dtype=float).reshape(-1)[:2].copy()

    @property
    def position_cov(self) -> FloatArray:
        """Posterior centre covariance ``(2, 2)`` (m^2), a copy."""
        return np.asarray(self._filterpy.P[:2, :2], dtype=float).copy()

    def update(self, measurement: ArrayLike | None) -> None:
        """Predict one step ``dt``, then fuse ``measurement`` ``(2,)`` (m) unless it is None.

        Raises:
            ValueError: if the measurement is not a finite ``(2,)`` array (the filter is left
                unchanged; pass None for a missing measurement).
        """
        self._filter_step(None if measurement is None else _measurement(measurement))

    def predict(self, n: int, dt: float | None = None) -> ObstaclePrediction:
        """Predict the centre at steps ``1..n`` of ``dt`` s (default :attr:`dt`).

        The filter's state is unchanged.

        Raises:
            ValueError: if ``n`` is not an int >= 1 or ``dt`` is not a finite number > 0.
        """
        n = _steps(n)
        means, covs = self._predict_moments(n, _step_dt(dt, self._dt))
        return ObstaclePrediction(means, covs)

    @abstractmethod
    def _filter_step(self, z: FloatArray | None) -> None:
        """Predict one step :attr:`dt`, then fuse the checked measurement ``z`` ``(2,)`` (m)
        unless it is None (missing: predict only)."""

    @abstractmethod
    def _predict_moments(self, n: int, dt: float) -> tuple[FloatArray, FloatArray]:
        """``(n, 2)`` means (m) and ``(n, 2, 2)`` covariances (m^2) of the centre at steps
        ``1..n`` of ``dt`` s (both checked), without changing the filter."""
