"""Obstacle tracking and prediction: measured centres -> :class:`ObstaclePrediction`.

This is the "tracker (Kalman) -> prediction" box of the pipeline (``MATH.md`` section 4,
paper III-A and Illustrative Example 2). Each tracker filters noisy measurements of one
obstacle centre ``(x, y)`` (world frame, metres) taken every ``dt`` seconds, and predicts the
centre ``N`` steps ahead as Gaussians ``N(means[k], covs[k])``, ``k = 1..N``, by propagating
``P_{k+1|k} = F P F^T + Q`` (linearised for the EKF, sigma points for the UKF, a moment-matched
mode mixture for the IMM) and keeping the 2 x 2 position block.

Trackers (all satisfy the :class:`Tracker` protocol):

* :class:`ConstantVelocityKF` -- linear KF, state ``(x, y, vx, vy)``, optionally with a
  lane-keeping lateral reversion ``y_{k+1} = y_k + vy dt + beta (y_ref - y_k) + w``.
* :class:`CTRVEKF` / :class:`CTRVUKF` -- state ``s = (x, y, theta, v, omega)`` with the CTRV
  model of ``MATH.md`` 4: ``s_k = s_{k-1} + [v cos(theta) T, v sin(theta) T, omega T, 0, 0]``.
* :class:`IMMTracker` -- an IMM over a CV mode and the CTRV mode on the common 5-D state.

Noise conventions (all trackers): standard deviations are *per filter step* ``dt``; the
process noise is additive and diagonal, ``Q = diag(std**2)``, added after the motion step
(e.g. ``process_std`` is the paper's 0.05 m position random walk per step). Predicting with
another step ``dt'`` scales ``Q`` by ``dt' / dt`` (variances of a random walk grow linearly in
time). Measurement noise is ``R = measurement_std**2 I`` (m^2).

:class:`MultiObstacleTracker` keeps one tracker per obstacle (association by id, by slot
index, or gated nearest neighbour; births and deaths).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, get_args, runtime_checkable

import numpy as np
from filterpy.kalman import (
    ExtendedKalmanFilter,
    IMMEstimator,
    KalmanFilter,
    MerweScaledSigmaPoints,
    UnscentedKalmanFilter,
)
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

__all__ = [
    "CTRVEKF",
    "CTRVUKF",
    "ConstantVelocityKF",
    "IMMTracker",
    "MultiObstacleTracker",
    "ObstaclePrediction",
    "Track",
    "Tracker",
    "TrackerConfig",
    "TrackerKind",
    "make_tracker",
]

FloatArray = NDArray[np.float64]
TrackerKind = Literal["kf", "ekf", "ukf", "imm"]

#: Relative tolerance for symmetry / positive semi-definiteness checks of covariances.
_COV_RTOL = 1e-8

_H_POS = np.array([[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0]])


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


def _wrap(angle: FloatArray) -> FloatArray:
    """Wrap angles (rad) to ``[-pi, pi)``."""
    return np.asarray((angle + np.pi) % (2.0 * np.pi) - np.pi, dtype=float)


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
# constant velocity linear KF
# --------------------------------------------------------------------------------------------


class ConstantVelocityKF:
    """Linear constant-velocity Kalman filter (``filterpy.kalman.KalmanFilter``).

    State ``(x, y, vx, vy)`` (m, m, m/s, m/s). Per step ``dt``::

        x_{k+1}  = x_k + vx_k dt                           + w_x
        y_{k+1}  = y_k + vy_k dt + beta (y_ref - y_k)      + w_y
        vx_{k+1} = vx_k + w_vx,    vy_{k+1} = vy_k + w_vy

    with ``w_x, w_y ~ N(0, process_std^2)`` and ``w_vx, w_vy ~ N(0, velocity_std^2)``. The
    lane-keeping term (``beta = lateral_reversion``, ``y_ref = lateral_reference``) models a
    pedestrian keeping to one side of a lane; ``beta = 0`` is the plain CV model. The affine
    part enters through the control input ``B u`` with ``u = y_ref``.

    Args:
        dt: filter step (s), > 0.
        measurement_std: measurement noise per coordinate (m), > 0.
        process_std: position random walk per step (m), > 0 (the paper's 0.05 m).
        initial_position: first measured centre ``(2,)`` (m); the state starts here with
            covariance ``measurement_std^2 I``.
        velocity_std: velocity random walk per step (m/s), >= 0.
        initial_velocity: initial velocity guess ``(2,)`` (m/s).
        initial_velocity_std: standard deviation of that guess per axis (m/s), > 0.
        lateral_reversion: ``beta`` in ``[0, 1)``, fraction of the lateral offset from
            ``lateral_reference`` removed per step (dimensionless).
        lateral_reference: the lateral line ``y_ref`` the obstacle keeps to (m).
    """

    def __init__(
        self,
        dt: float,
        measurement_std: float,
        process_std: float,
        initial_position: ArrayLike,
        *,
        velocity_std: float = 0.02,
        initial_velocity: ArrayLike = (0.0, 0.0),
        initial_velocity_std: float = 1.0,
        lateral_reversion: float = 0.0,
        lateral_reference: float = 0.0,
    ) -> None:
        self._dt = _positive("dt", dt)
        r = _positive("measurement_std", measurement_std)
        self._q_pos = _positive("process_std", process_std) ** 2
        self._q_vel = _positive("velocity_std", velocity_std, allow_zero=True) ** 2
        p0 = _vector("initial_position", initial_position, 2)
        v0 = _vector("initial_velocity", initial_velocity, 2)
        sv0 = _positive("initial_velocity_std", initial_velocity_std)
        beta = _finite_scalar("lateral_reversion", lateral_reversion)
        if not 0.0 <= beta < 1.0:
            raise ValueError(f"lateral_reversion must be in [0, 1), got {lateral_reversion!r}")
        self._beta = beta
        self._u = np.array([[_finite_scalar("lateral_reference", lateral_reference)]])

        kf = KalmanFilter(dim_x=4, dim_z=2, dim_u=1)
        kf.x = np.concatenate([p0, v0]).reshape(4, 1)
        kf.P = np.diag([r**2, r**2, sv0**2, sv0**2])
        kf.F, kf.B = self._transition(self._dt)
        kf.Q = self._process_cov(self._dt)
        kf.H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
        kf.R = np.eye(2) * r**2
        self._kf = kf

    @property
    def dt(self) -> float:
        """Filter step (s)."""
        return self._dt

    @property
    def filter(self) -> Any:
        """The underlying ``filterpy.kalman.KalmanFilter`` (read it, do not step it)."""
        return self._kf

    @property
    def state(self) -> FloatArray:
        """Posterior state ``(x, y, vx, vy)`` (m, m, m/s, m/s), a copy."""
        return np.asarray(self._kf.x[:, 0], dtype=float).copy()

    @property
    def covariance(self) -> FloatArray:
        """Posterior state covariance ``(4, 4)``, a copy."""
        return np.asarray(self._kf.P, dtype=float).copy()

    @property
    def position(self) -> FloatArray:
        """Posterior centre ``(2,)`` (m)."""
        return np.asarray(self._kf.x[:2, 0], dtype=float).copy()

    @property
    def position_cov(self) -> FloatArray:
        """Posterior centre covariance ``(2, 2)`` (m^2)."""
        return np.asarray(self._kf.P[:2, :2], dtype=float).copy()

    def _transition(self, dt: float) -> tuple[FloatArray, FloatArray]:
        # beta is per filter step; over a step of dt the remaining offset is (1-beta)^(dt/dt0).
        beta = 1.0 - (1.0 - self._beta) ** (dt / self._dt)
        f = np.eye(4)
        f[0, 2] = dt
        f[1, 3] = dt
        f[1, 1] = 1.0 - beta
        b = np.zeros((4, 1))
        b[1, 0] = beta
        return f, b

    def _process_cov(self, dt: float) -> FloatArray:
        s = dt / self._dt
        return np.diag([self._q_pos, self._q_pos, self._q_vel, self._q_vel]) * s

    def update(self, measurement: ArrayLike | None) -> None:
        """Predict one step ``dt``, then fuse ``measurement`` ``(2,)`` (m) unless it is None."""
        z = None if measurement is None else _measurement(measurement)
        self._kf.predict(u=self._u)
        if z is not None:
            self._kf.update(z.reshape(2, 1))
        self._kf.P = _sym(self._kf.P)

    def predict(self, n: int, dt: float | None = None) -> ObstaclePrediction:
        """Predict the centre at steps ``1..n`` of ``dt`` s (default ``self.dt``).

        Exact linear propagation ``x <- F x + B u``, ``P <- F P F^T + Q``; state unchanged.
        """
        n = _steps(n)
        step = _step_dt(dt, self._dt)
        f, b = self._transition(step)
        q = self._process_cov(step)
        x = np.asarray(self._kf.x, dtype=float).copy()
        p = np.asarray(self._kf.P, dtype=float).copy()
        bu = b @ self._u
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            x = f @ x + bu
            p = _sym(f @ p @ f.T + q)
            means[k] = x[:2, 0]
            covs[k] = p[:2, :2]
        return ObstaclePrediction(means, covs)


# --------------------------------------------------------------------------------------------
# CTRV model shared by EKF, UKF and IMM
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _MotionModel:
    """Polar motion model on ``s = (x, y, theta, v, omega)``.

    ``turn=True`` is CTRV (``MATH.md`` 4): ``theta += omega dt``, ``omega`` constant.
    ``turn=False`` is the CV mode of the IMM: heading constant and ``omega`` forced to 0.
    ``q_step`` holds the per-step (``dt``) process-noise variances of the 5 states.
    """

    dt: float
    q_step: FloatArray
    turn: bool = True

    def f(self, s: FloatArray, dt: float) -> FloatArray:
        """Propagate states ``(..., 5)`` by ``dt`` s (vectorised over leading axes)."""
        out = np.array(s, dtype=float)
        th = out[..., 2]
        v = out[..., 3]
        out[..., 0] += v * np.cos(th) * dt
        out[..., 1] += v * np.sin(th) * dt
        if self.turn:
            out[..., 2] += out[..., 4] * dt
        else:
            out[..., 4] = 0.0
        return out

    def jacobian(self, s: FloatArray, dt: float) -> FloatArray:
        """``df/ds`` at the state ``(5,)``."""
        th, v = float(s[2]), float(s[3])
        c, sn = math.cos(th), math.sin(th)
        jac = np.eye(5)
        jac[0, 2] = -v * sn * dt
        jac[0, 3] = c * dt
        jac[1, 2] = v * c * dt
        jac[1, 3] = sn * dt
        if self.turn:
            jac[2, 4] = dt
        else:
            jac[4, 4] = 0.0
        return jac

    def q(self, dt: float) -> FloatArray:
        """Process-noise covariance ``(5, 5)`` for a step of ``dt`` s."""
        return np.diag(self.q_step * (dt / self.dt))


@dataclass(frozen=True)
class _PolarSetup:
    """Validated constructor arguments shared by the polar-state trackers."""

    dt: float
    r: float
    q_step: FloatArray
    x0: FloatArray
    p0: FloatArray


def _polar_setup(
    dt: float,
    measurement_std: float,
    process_std: float,
    initial_position: ArrayLike,
    heading_std: float,
    speed_std: float,
    yaw_rate_std: float,
    initial_heading: float,
    initial_speed: float,
    initial_yaw_rate: float,
    initial_heading_std: float,
    initial_speed_std: float,
    initial_yaw_rate_std: float,
) -> _PolarSetup:
    step = _positive("dt", dt)
    r = _positive("measurement_std", measurement_std)
    qp = _positive("process_std", process_std)
    q_step = np.array(
        [
            qp**2,
            qp**2,
            _positive("heading_std", heading_std, allow_zero=True) ** 2,
            _positive("speed_std", speed_std, allow_zero=True) ** 2,
            _positive("yaw_rate_std", yaw_rate_std, allow_zero=True) ** 2,
        ]
    )
    pos = _vector("initial_position", initial_position, 2)
    x0 = np.array(
        [
            pos[0],
            pos[1],
            _finite_scalar("initial_heading", initial_heading),
            _finite_scalar("initial_speed", initial_speed),
            _finite_scalar("initial_yaw_rate", initial_yaw_rate),
        ]
    )
    p0 = np.diag(
        [
            r**2,
            r**2,
            _positive("initial_heading_std", initial_heading_std) ** 2,
            _positive("initial_speed_std", initial_speed_std) ** 2,
            _positive("initial_yaw_rate_std", initial_yaw_rate_std) ** 2,
        ]
    )
    return _PolarSetup(step, r, q_step, x0, p0)


def _h_jacobian(_x: FloatArray) -> FloatArray:
    return _H_POS


def _hx_col(x: FloatArray) -> FloatArray:
    return np.asarray(x[:2], dtype=float)


class _PolarEKF(ExtendedKalmanFilter):  # type: ignore[misc]
    """``filterpy`` EKF on the polar state with the model's Jacobian.

    ``predict(u)`` / ``update(z)`` have the one-argument signatures that
    ``filterpy.kalman.IMMEstimator`` calls. The heading is kept continuous (not wrapped) so
    that the IMM can mix mode states linearly.
    """

    def __init__(self, model: _MotionModel, x0: FloatArray, p0: FloatArray, r: float) -> None:
        super().__init__(dim_x=5, dim_z=2)
        self.model = model
        self.x = x0.reshape(5, 1).copy()
        self.P = p0.copy()
        self.R = np.eye(2) * r**2
        self.Q = model.q(model.dt)
        self.x_prior = self.x.copy()
        self.P_prior = self.P.copy()
        self.x_post = self.x.copy()
        self.P_post = self.P.copy()

    def predict(self, u: object = None) -> None:
        """One step ``dt``: ``F`` is the Jacobian at the prior mean (``u`` is ignored)."""
        x = self.x[:, 0]
        self.F = self.model.jacobian(x, self.model.dt)
        self.x = self.model.f(x, self.model.dt).reshape(5, 1)
        self.P = _sym(self.F @ self.P @ self.F.T + self.Q)
        self.x_prior = self.x.copy()
        self.P_prior = self.P.copy()

    def update(self, z: FloatArray | None) -> None:  # type: ignore[override]
        """Fuse a ``(2, 1)`` measurement (linear position measurement)."""
        super().update(z, HJacobian=_h_jacobian, Hx=_hx_col)
        self.P = _sym(self.P)

    @property
    def log_likelihood(self) -> float:
        """Closed-form 2-D Gaussian log-likelihood of the last innovation (fast path)."""
        cached: float | None = vars(self).get("_log_likelihood")
        if cached is None:
            y = np.asarray(self.y, dtype=float).reshape(2)
            s = np.asarray(self.S, dtype=float)
            det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
            maha = float(y @ np.linalg.solve(s, y))
            cached = -0.5 * (maha + math.log(det) + 2.0 * math.log(2.0 * math.pi))
            self._log_likelihood = cached
        return float(cached)


def _ekf_propagate(
    model: _MotionModel, x: FloatArray, p: FloatArray, dt: float, q: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """One linearised step: ``x <- f(x)``, ``P <- F P F^T + q`` with ``F = df/ds`` at ``x``."""
    jac = model.jacobian(x, dt)
    return model.f(x, dt), _sym(jac @ p @ jac.T + q)


class CTRVEKF:
    """Extended Kalman filter (``filterpy.kalman.ExtendedKalmanFilter``) with the CTRV model.

    State ``s = (x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s); per step ``T = dt``
    (``MATH.md`` 4)::

        s_k = s_{k-1} + [v cos(theta) T, v sin(theta) T, omega T, 0, 0] + w,
        w ~ N(0, diag(process_std^2, process_std^2, heading_std^2, speed_std^2,
                      yaw_rate_std^2)).

    The measurement is the centre ``(x, y)`` with noise ``measurement_std`` per axis.
    Prediction linearises ``F = df/ds`` at each predicted mean. The heading is kept
    continuous (not wrapped to ``[-pi, pi)``); only ``cos``/``sin`` of it are used.

    Args:
        dt: filter step ``T`` (s), > 0.
        measurement_std: measurement noise per coordinate (m), > 0.
        process_std: position random walk per step (m), > 0 (the paper's 0.05 m).
        initial_position: first measured centre ``(2,)`` (m).
        heading_std: heading random walk per step (rad), >= 0.
        speed_std: speed random walk per step (m/s), >= 0.
        yaw_rate_std: yaw-rate random walk per step (rad/s), >= 0.
        initial_heading, initial_speed, initial_yaw_rate: initial guesses (rad, m/s, rad/s).
        initial_heading_std, initial_speed_std, initial_yaw_rate_std: their standard
            deviations (rad, m/s, rad/s), > 0. The defaults describe an unknown walker.
    """

    def __init__(
        self,
        dt: float,
        measurement_std: float,
        process_std: float,
        initial_position: ArrayLike,
        *,
        heading_std: float = 0.01,
        speed_std: float = 0.05,
        yaw_rate_std: float = 0.05,
        initial_heading: float = 0.0,
        initial_speed: float = 0.0,
        initial_yaw_rate: float = 0.0,
        initial_heading_std: float = math.pi,
        initial_speed_std: float = 2.0,
        initial_yaw_rate_std: float = 1.0,
    ) -> None:
        cfg = _polar_setup(
            dt,
            measurement_std,
            process_std,
            initial_position,
            heading_std,
            speed_std,
            yaw_rate_std,
            initial_heading,
            initial_speed,
            initial_yaw_rate,
            initial_heading_std,
            initial_speed_std,
            initial_yaw_rate_std,
        )
        self._dt = cfg.dt
        self._model = _MotionModel(cfg.dt, cfg.q_step, turn=True)
        self._ekf = _PolarEKF(self._model, cfg.x0, cfg.p0, cfg.r)

    @property
    def dt(self) -> float:
        """Filter step (s)."""
        return self._dt

    @property
    def filter(self) -> Any:
        """The underlying ``filterpy`` EKF (read it, do not step it)."""
        return self._ekf

    @property
    def state(self) -> FloatArray:
        """Posterior state ``(x, y, theta, v, omega)``, a copy."""
        return np.asarray(self._ekf.x[:, 0], dtype=float).copy()

    @property
    def covariance(self) -> FloatArray:
        """Posterior state covariance ``(5, 5)``, a copy."""
        return np.asarray(self._ekf.P, dtype=float).copy()

    @property
    def position(self) -> FloatArray:
        """Posterior centre ``(2,)`` (m)."""
        return np.asarray(self._ekf.x[:2, 0], dtype=float).copy()

    @property
    def position_cov(self) -> FloatArray:
        """Posterior centre covariance ``(2, 2)`` (m^2)."""
        return np.asarray(self._ekf.P[:2, :2], dtype=float).copy()

    def update(self, measurement: ArrayLike | None) -> None:
        """Predict one step ``dt``, then fuse ``measurement`` ``(2,)`` (m) unless it is None."""
        z = None if measurement is None else _measurement(measurement)
        self._ekf.predict()
        if z is not None:
            self._ekf.update(z.reshape(2, 1))

    def predict(self, n: int, dt: float | None = None) -> ObstaclePrediction:
        """Predict steps ``1..n`` of ``dt`` s with ``P <- F P F^T + Q``; state unchanged."""
        n = _steps(n)
        step = _step_dt(dt, self._dt)
        q = self._model.q(step)
        x = np.asarray(self._ekf.x[:, 0], dtype=float).copy()
        p = np.asarray(self._ekf.P, dtype=float).copy()
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            x, p = _ekf_propagate(self._model, x, p, step, q)
            means[k] = x[:2]
            covs[k] = p[:2, :2]
        return ObstaclePrediction(means, covs)


# --------------------------------------------------------------------------------------------
# UKF
# --------------------------------------------------------------------------------------------


def _residual_x(a: FloatArray, b: FloatArray) -> FloatArray:
    """State difference ``a - b`` with the heading difference wrapped (vectorised)."""
    d = np.subtract(a, b)
    d[..., 2] = _wrap(d[..., 2])
    return d


def _state_mean(sigmas: FloatArray, wm: FloatArray) -> FloatArray:
    """Weighted mean of sigma points; the heading is averaged as wrapped offsets from the
    central point, ``theta_0 + sum_i Wm_i wrap(theta_i - theta_0)``.

    (A circular mean ``atan2(sum Wm sin, sum Wm cos)`` is wrong here: with scaled sigma
    points ``sum Wm cos(delta) ~ 1 - P_theta/2`` turns negative for a large heading variance
    and flips the mean by pi.)
    """
    x = np.asarray(wm @ sigmas, dtype=float)
    ref = float(sigmas[0, 2])
    x[2] = float(_wrap(np.asarray(ref + wm @ _wrap(sigmas[:, 2] - ref))))
    return x


def _unscented_transform(
    sigmas: FloatArray,
    wm: FloatArray,
    wc: FloatArray,
    noise_cov: FloatArray | None = None,
    mean_fn: Callable[[FloatArray, FloatArray], FloatArray] | None = None,
    residual_fn: Callable[[FloatArray, FloatArray], FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Vectorised drop-in for ``filterpy.kalman.unscented_transform`` (same signature).

    ``residual_fn`` must accept stacked ``(2n+1, dim)`` arrays, as :func:`_residual_x` does.
    """
    x = np.asarray(wm @ sigmas, dtype=float) if mean_fn is None else mean_fn(sigmas, wm)
    d = sigmas - x if residual_fn is None else residual_fn(sigmas, x)
    p = (d.T * wc) @ d
    if noise_cov is not None:
        p = p + noise_cov
    return x, _sym(p)


def _psd_sqrt(m: FloatArray) -> FloatArray:
    """Upper factor ``U`` with ``U^T U = m``: Cholesky, else a clipped eigen-factor."""
    m = _sym(np.asarray(m, dtype=float))
    try:
        return np.asarray(np.linalg.cholesky(m).T, dtype=float)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(m)
        return np.asarray((v * np.sqrt(np.clip(w, 0.0, None))).T, dtype=float)


def _hx_flat(x: FloatArray) -> FloatArray:
    return np.asarray(x[:2], dtype=float)


class _PolarUKF(UnscentedKalmanFilter):  # type: ignore[misc]
    """``filterpy`` UKF whose per-sigma-point Python loops are vectorised.

    ``fx`` must accept stacked ``(2n+1, 5)`` states (as :meth:`_MotionModel.f` does) and the
    residuals stacked arrays (as :func:`_residual_x`); the results equal filterpy's loops.
    """

    def compute_process_sigmas(self, dt: float, fx: Any = None, **fx_args: Any) -> None:
        """``sigmas_f = fx(sigma_points(x, P), dt)`` in one call."""
        f = self.fx if fx is None else fx
        self.sigmas_f = np.asarray(
            f(self.points_fn.sigma_points(self.x, self.P), dt, **fx_args), dtype=float
        )

    def cross_variance(
        self, x: FloatArray, z: FloatArray, sigmas_f: FloatArray, sigmas_h: FloatArray
    ) -> FloatArray:
        """``P_xz = sum_i Wc_i dx_i dz_i^T``."""
        dx = self.residual_x(sigmas_f, x)
        dz = self.residual_z(sigmas_h, z)
        return np.asarray((dx.T * self.Wc) @ dz, dtype=float)


class CTRVUKF:
    """Unscented Kalman filter (``filterpy.kalman.UnscentedKalmanFilter``) with CTRV.

    Same state, model, noise and arguments as :class:`CTRVEKF`. Sigma points are
    ``MerweScaledSigmaPoints(5, alpha=sigma_alpha, beta=2, kappa=0)``; the heading is wrapped
    in the state residual, averaged as wrapped offsets from the central sigma point (see
    :func:`_state_mean`), and the posterior heading is kept in ``[-pi, pi)``. Prediction
    pushes the sigma points through the model at each step (``P <- sum_i Wc_i d_i d_i^T + Q``).
    filterpy's per-sigma-point loops are vectorised (same results, checked in the tests).

    Args:
        sigma_alpha: sigma-point spread ``alpha`` in ``(0, 1]`` (dimensionless). Heading
            sigma points sit at ``+-alpha sqrt(5) sigma_theta``; keep that below ``pi`` or the
            wrapped residuals fold them over and the heading variance collapses. The default
            0.3 does so for the default initial heading std ``pi`` (``alpha = 1`` does not).
        (others): see :class:`CTRVEKF`.
    """

    def __init__(
        self,
        dt: float,
        measurement_std: float,
        process_std: float,
        initial_position: ArrayLike,
        *,
        heading_std: float = 0.01,
        speed_std: float = 0.05,
        yaw_rate_std: float = 0.05,
        initial_heading: float = 0.0,
        initial_speed: float = 0.0,
        initial_yaw_rate: float = 0.0,
        initial_heading_std: float = math.pi,
        initial_speed_std: float = 2.0,
        initial_yaw_rate_std: float = 1.0,
        sigma_alpha: float = 0.3,
    ) -> None:
        cfg = _polar_setup(
            dt,
            measurement_std,
            process_std,
            initial_position,
            heading_std,
            speed_std,
            yaw_rate_std,
            initial_heading,
            initial_speed,
            initial_yaw_rate,
            initial_heading_std,
            initial_speed_std,
            initial_yaw_rate_std,
        )
        alpha = _positive("sigma_alpha", sigma_alpha)
        if alpha > 1.0:
            raise ValueError(f"sigma_alpha must be in (0, 1], got {sigma_alpha!r}")
        self._dt = cfg.dt
        self._model = _MotionModel(cfg.dt, cfg.q_step, turn=True)
        self._points = MerweScaledSigmaPoints(
            5, alpha=alpha, beta=2.0, kappa=0.0, sqrt_method=_psd_sqrt
        )
        ukf = _PolarUKF(
            dim_x=5,
            dim_z=2,
            dt=cfg.dt,
            hx=_hx_flat,
            fx=self._model.f,
            points=self._points,
            sqrt_fn=_psd_sqrt,
            x_mean_fn=_state_mean,
            residual_x=_residual_x,
        )
        x0 = cfg.x0.copy()
        x0[2] = float(_wrap(np.array(x0[2])))
        ukf.x = x0
        ukf.P = cfg.p0.copy()
        ukf.Q = self._model.q(cfg.dt)
        ukf.R = np.eye(2) * cfg.r**2
        self._ukf = ukf

    @property
    def dt(self) -> float:
        """Filter step (s)."""
        return self._dt

    @property
    def filter(self) -> Any:
        """The underlying ``filterpy`` UKF (read it, do not step it)."""
        return self._ukf

    @property
    def state(self) -> FloatArray:
        """Posterior state ``(x, y, theta, v, omega)``, heading in ``[-pi, pi)``, a copy."""
        return np.asarray(self._ukf.x, dtype=float).copy()

    @property
    def covariance(self) -> FloatArray:
        """Posterior state covariance ``(5, 5)``, a copy."""
        return np.asarray(self._ukf.P, dtype=float).copy()

    @property
    def position(self) -> FloatArray:
        """Posterior centre ``(2,)`` (m)."""
        return np.asarray(self._ukf.x[:2], dtype=float).copy()

    @property
    def position_cov(self) -> FloatArray:
        """Posterior centre covariance ``(2, 2)`` (m^2)."""
        return np.asarray(self._ukf.P[:2, :2], dtype=float).copy()

    def update(self, measurement: ArrayLike | None) -> None:
        """Predict one step ``dt``, then fuse ``measurement`` ``(2,)`` (m) unless it is None."""
        z = None if measurement is None else _measurement(measurement)
        ukf = self._ukf
        ukf.predict(UT=_unscented_transform)
        if z is not None:
            ukf.update(z)
        ukf.x = np.asarray(ukf.x, dtype=float)
        ukf.x[2] = float(_wrap(np.array(ukf.x[2])))
        ukf.P = _sym(np.asarray(ukf.P, dtype=float))

    def predict(self, n: int, dt: float | None = None) -> ObstaclePrediction:
        """Predict steps ``1..n`` of ``dt`` s by the unscented transform; state unchanged."""
        n = _steps(n)
        step = _step_dt(dt, self._dt)
        q = self._model.q(step)
        wm = np.asarray(self._points.Wm, dtype=float)
        wc = np.asarray(self._points.Wc, dtype=float)
        x = np.asarray(self._ukf.x, dtype=float).copy()
        p = np.asarray(self._ukf.P, dtype=float).copy()
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            sig = self._model.f(self._points.sigma_points(x, p), step)
            x, p = _unscented_transform(sig, wm, wc, q, _state_mean, _residual_x)
            means[k] = x[:2]
            covs[k] = p[:2, :2]
        return ObstaclePrediction(means, covs)


# --------------------------------------------------------------------------------------------
# IMM
# --------------------------------------------------------------------------------------------


def _mix_stacked(
    xs: FloatArray, ps: FloatArray, weights: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Moment-matched mixtures for several weight vectors at once.

    ``xs`` ``(M, d)``, ``ps`` ``(M, d, d)``, ``weights`` ``(J, M)``; returns ``(J, d)`` means
    and ``(J, d, d)`` covariances ``sum_m w_jm (P_m + (x_m - x_j)(x_m - x_j)^T)``.
    """
    x = weights @ xs
    d = xs[None, :, :] - x[:, None, :]  # (J, M, d)
    p = np.einsum("jm,mab->jab", weights, ps) + np.einsum("jm,jma,jmb->jab", weights, d, d)
    return x, 0.5 * (p + p.transpose(0, 2, 1))


def _mixing_weights(mu: FloatArray, trans: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``cbar = mu M`` and ``omega[i, j] = M[i, j] mu[i] / cbar[j]`` (filterpy's convention)."""
    cbar = mu @ trans
    omega = trans * mu[:, None] / cbar[None, :]
    return cbar, omega


class IMMTracker:
    """Interacting multiple model (``filterpy.kalman.IMMEstimator``) over CV and CTRV modes.

    Both modes are EKFs on the common state ``s = (x, y, theta, v, omega)`` so the IMM can mix
    them: mode 0 ("cv") moves straight at constant speed and forces ``omega = 0`` (its
    ``F`` row for ``omega`` is zero, so its ``omega`` variance is just ``yaw_rate_std^2``);
    mode 1 ("ctrv") is the model of :class:`CTRVEKF`. Both use the same process noise.

    ``predict(n)`` is the IMM prior ``n`` steps ahead without measurements: at each step the
    mode states are mixed with the Markov transition matrix, propagated per mode
    (``P <- F P F^T + Q``), and the position Gaussian reported is the moment-matched mixture
    with the predicted mode probabilities. This equals what ``n`` calls of ``update(None)``
    would give.

    Args:
        transition: ``(2, 2)`` row-stochastic Markov matrix, ``transition[i, j]`` = probability
            of switching from mode ``i`` to mode ``j`` in one step (order: cv, ctrv).
        initial_mode_probabilities: ``(2,)`` prior mode probabilities (cv, ctrv).
        (others): see :class:`CTRVEKF`.
    """

    MODES: tuple[str, str] = ("cv", "ctrv")

    def __init__(
        self,
        dt: float,
        measurement_std: float,
        process_std: float,
        initial_position: ArrayLike,
        *,
        heading_std: float = 0.01,
        speed_std: float = 0.05,
        yaw_rate_std: float = 0.05,
        initial_heading: float = 0.0,
        initial_speed: float = 0.0,
        initial_yaw_rate: float = 0.0,
        initial_heading_std: float = math.pi,
        initial_speed_std: float = 2.0,
        initial_yaw_rate_std: float = 1.0,
        transition: ArrayLike = ((0.95, 0.05), (0.05, 0.95)),
        initial_mode_probabilities: ArrayLike = (0.5, 0.5),
    ) -> None:
        cfg = _polar_setup(
            dt,
            measurement_std,
            process_std,
            initial_position,
            heading_std,
            speed_std,
            yaw_rate_std,
            initial_heading,
            initial_speed,
            initial_yaw_rate,
            initial_heading_std,
            initial_speed_std,
            initial_yaw_rate_std,
        )
        trans = np.asarray(transition, dtype=float)
        if (
            trans.shape != (2, 2)
            or not np.all(np.isfinite(trans))
            or np.any(trans < 0.0)
            or not np.allclose(trans.sum(axis=1), 1.0)
        ):
            raise ValueError(
                "transition must be a (2, 2) matrix of probabilities whose rows sum to 1, "
                f"got {trans.tolist()}"
            )
        mu0 = np.asarray(initial_mode_probabilities, dtype=float)
        if (
            mu0.shape != (2,)
            or not np.all(np.isfinite(mu0))
            or np.any(mu0 < 0.0)
            or mu0.sum() <= 0.0
        ):
            raise ValueError(
                "initial_mode_probabilities must be 2 non-negative numbers with a positive "
                f"sum, got {mu0.tolist()}"
            )
        self._dt = cfg.dt
        self._trans = trans
        self._models = (
            _MotionModel(cfg.dt, cfg.q_step, turn=False),
            _MotionModel(cfg.dt, cfg.q_step, turn=True),
        )
        filters = [_PolarEKF(m, cfg.x0, cfg.p0, cfg.r) for m in self._models]
        self._imm = IMMEstimator(filters, mu0 / mu0.sum(), trans)

    @property
    def dt(self) -> float:
        """Filter step (s)."""
        return self._dt

    @property
    def filter(self) -> Any:
        """The underlying ``filterpy`` IMM estimator (read it, do not step it)."""
        return self._imm

    @property
    def mode_probabilities(self) -> FloatArray:
        """Posterior mode probabilities ``(2,)`` in the order of :attr:`MODES`."""
        return np.asarray(self._imm.mu, dtype=float).copy()

    @property
    def state(self) -> FloatArray:
        """Mixed posterior state ``(x, y, theta, v, omega)``, a copy."""
        return np.asarray(self._imm.x[:, 0], dtype=float).copy()

    @property
    def covariance(self) -> FloatArray:
        """Mixed (moment-matched) posterior covariance ``(5, 5)``, a copy."""
        return np.asarray(self._imm.P, dtype=float).copy()

    @property
    def position(self) -> FloatArray:
        """Mixed posterior centre ``(2,)`` (m)."""
        return np.asarray(self._imm.x[:2, 0], dtype=float).copy()

    @property
    def position_cov(self) -> FloatArray:
        """Mixed posterior centre covariance ``(2, 2)`` (m^2)."""
        return np.asarray(self._imm.P[:2, :2], dtype=float).copy()

    def update(self, measurement: ArrayLike | None) -> None:
        """Predict one step ``dt``, then fuse ``measurement`` ``(2,)`` (m) unless it is None.

        A missing measurement leaves the mode probabilities at their predicted values
        ``mu M`` (``IMMEstimator.update`` would reuse stale likelihoods).
        """
        z = None if measurement is None else _measurement(measurement)
        imm = self._imm
        imm.predict()
        if z is not None:
            imm.update(z.reshape(2, 1))
            return
        imm.mu = np.asarray(imm.cbar, dtype=float).copy()
        imm.cbar, imm.omega = _mixing_weights(imm.mu, self._trans)
        xs = np.array([f.x[:, 0] for f in imm.filters], dtype=float)
        ps = np.array([f.P for f in imm.filters], dtype=float)
        x, p = _mix_stacked(xs, ps, imm.mu[None, :])
        imm.x = x[0].reshape(5, 1)
        imm.P = p[0]
        imm.x_prior = imm.x.copy()
        imm.P_prior = imm.P.copy()
        imm.x_post = imm.x.copy()
        imm.P_post = imm.P.copy()

    def predict(self, n: int, dt: float | None = None) -> ObstaclePrediction:
        """IMM prior at steps ``1..n`` of ``dt`` s (mixture moments); state unchanged."""
        n = _steps(n)
        step = _step_dt(dt, self._dt)
        # mode switching probability per step of dt: use the matrix power for multiples of dt
        trans = self._trans
        ratio = step / self._dt
        if not math.isclose(ratio, 1.0):
            w, v = np.linalg.eig(trans)
            trans = np.real(v @ np.diag(np.power(w.astype(complex), ratio)) @ np.linalg.inv(v))
            trans = np.clip(trans, 0.0, None)
            trans /= trans.sum(axis=1, keepdims=True)
        xs = np.array([f.x[:, 0] for f in self._imm.filters], dtype=float)  # (2, 5)
        ps = np.array([f.P for f in self._imm.filters], dtype=float)  # (2, 5, 5)
        mu = np.asarray(self._imm.mu, dtype=float).copy()
        qs = [model.q(step) for model in self._models]
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            cbar, omega = _mixing_weights(mu, trans)
            x0, p0 = _mix_stacked(xs, ps, omega.T)  # mixed initial condition of each mode
            for j, model in enumerate(self._models):
                xs[j], ps[j] = _ekf_propagate(model, x0[j], p0[j], step, qs[j])
            mu = cbar
            x, p = _mix_stacked(xs[:, :2], ps[:, :2, :2], mu[None, :])
            means[k] = x[0]
            covs[k] = p[0]
        return ObstaclePrediction(means, covs)


# --------------------------------------------------------------------------------------------
# factory
# --------------------------------------------------------------------------------------------

_KF_OPTIONS = frozenset(
    {
        "velocity_std",
        "initial_velocity",
        "initial_velocity_std",
        "lateral_reversion",
        "lateral_reference",
    }
)
_POLAR_OPTIONS = frozenset(
    {
        "heading_std",
        "speed_std",
        "yaw_rate_std",
        "initial_heading",
        "initial_speed",
        "initial_yaw_rate",
        "initial_heading_std",
        "initial_speed_std",
        "initial_yaw_rate_std",
    }
)
_OPTIONS: dict[str, frozenset[str]] = {
    "kf": _KF_OPTIONS,
    "ekf": _POLAR_OPTIONS,
    "ukf": _POLAR_OPTIONS | {"sigma_alpha"},
    "imm": _POLAR_OPTIONS | {"transition", "initial_mode_probabilities"},
}
_CLASSES: dict[str, type[Any]] = {
    "kf": ConstantVelocityKF,
    "ekf": CTRVEKF,
    "ukf": CTRVUKF,
    "imm": IMMTracker,
}


def _check_kind_options(kind: str, options: Mapping[str, Any]) -> None:
    kinds = get_args(TrackerKind)
    if kind not in kinds:
        raise ValueError(f"kind must be one of {list(kinds)}, got {kind!r}")
    unknown = sorted(set(options) - _OPTIONS[kind])
    if unknown:
        raise ValueError(
            f"unknown option(s) {unknown} for tracker kind {kind!r}; "
            f"valid options: {sorted(_OPTIONS[kind])}"
        )


def make_tracker(
    kind: TrackerKind,
    measurement: ArrayLike,
    dt: float,
    measurement_std: float,
    process_std: float,
    **kw: Any,
) -> Tracker:
    """Build a tracker initialised at ``measurement`` ``(2,)`` (m).

    Args:
        kind: ``"kf"`` (:class:`ConstantVelocityKF`), ``"ekf"`` (:class:`CTRVEKF`),
            ``"ukf"`` (:class:`CTRVUKF`) or ``"imm"`` (:class:`IMMTracker`).
        measurement: first measured centre (m).
        dt: filter step (s).
        measurement_std: measurement noise per coordinate (m).
        process_std: position random walk per step (m).
        **kw: keyword options of that class; an unknown one raises ``ValueError`` naming the
            valid ones.
    """
    _check_kind_options(kind, kw)
    tracker: Tracker = _CLASSES[kind](dt, measurement_std, process_std, measurement, **kw)
    return tracker


@dataclass(frozen=True)
class TrackerConfig:
    """Settings for :func:`make_tracker`; calling the config builds a tracker, so an instance
    is a ``factory`` for :class:`MultiObstacleTracker`.

    Attributes:
        kind: tracker kind, ``"kf" | "ekf" | "ukf" | "imm"``.
        dt: filter step (s).
        measurement_std: measurement noise per coordinate (m).
        process_std: position random walk per step (m).
        options: class-specific keyword options (see the tracker classes).
    """

    kind: TrackerKind = "kf"
    dt: float = 0.1
    measurement_std: float = 0.1
    process_std: float = 0.05
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_kind_options(self.kind, self.options)
        _positive("dt", self.dt)
        _positive("measurement_std", self.measurement_std)
        _positive("process_std", self.process_std)

    def make(self, measurement: ArrayLike) -> Tracker:
        """A new tracker initialised at ``measurement`` ``(2,)`` (m)."""
        return make_tracker(
            self.kind,
            measurement,
            self.dt,
            self.measurement_std,
            self.process_std,
            **dict(self.options),
        )

    def __call__(self, measurement: ArrayLike) -> Tracker:
        return self.make(measurement)


# --------------------------------------------------------------------------------------------
# multiple obstacles
# --------------------------------------------------------------------------------------------


@dataclass
class Track:
    """One obstacle track kept by :class:`MultiObstacleTracker`.

    Attributes:
        track_id: the track's id (the given id / slot index, or an automatic counter).
        tracker: its single-obstacle tracker.
        hits: number of measurements fused, including the one it was born from.
        missed: consecutive updates without a measurement.
    """

    track_id: int
    tracker: Tracker
    hits: int = 1
    missed: int = 0


_FAR = 1e12


class MultiObstacleTracker:
    """One :class:`Tracker` per obstacle, with association, births and deaths.

    Association per :meth:`update`:

    * by id when ``ids`` are given (or, with ``by_index=True`` and ``ids=None``, by the row
      index: the envs give each obstacle a fixed slot);
    * otherwise gated nearest neighbour: the optimal assignment
      (``scipy.optimize.linear_sum_assignment``) on the Euclidean distances between each
      track's one-step predicted centre and the measurements; pairs farther than ``gate`` are
      not associated.

    A measurement left unassociated starts a new track (``factory(measurement)``). A track
    without a measurement is predicted only (``update(None)``); it is removed at the update
    that brings its consecutive misses to ``max_missed``.

    Args:
        factory: builds a tracker from a first measured centre ``(2,)`` (m), e.g. a
            :class:`TrackerConfig`.
        gate: association gate (m), > 0, for nearest-neighbour association.
        max_missed: consecutive misses at which a track is deleted, >= 1.
        by_index: associate by row index when ``ids`` is None.
        factory_takes_id: call ``factory(measurement, track_id)`` instead, so that a new
            track can take the prior of its own obstacle (e.g. a slot's noise model).
    """

    def __init__(
        self,
        factory: Callable[..., Tracker],
        *,
        gate: float = 2.0,
        max_missed: int = 5,
        by_index: bool = False,
        factory_takes_id: bool = False,
    ) -> None:
        if not callable(factory):
            raise ValueError("factory must be callable: measurement (2,) -> Tracker")
        self._factory = factory
        self._gate = _positive("gate", gate)
        if isinstance(max_missed, bool) or not isinstance(max_missed, (int, np.integer)):
            raise ValueError(f"max_missed must be an int >= 1, got {max_missed!r}")
        if max_missed < 1:
            raise ValueError(f"max_missed must be an int >= 1, got {max_missed!r}")
        self._max_missed = int(max_missed)
        self._by_index = bool(by_index)
        self._factory_takes_id = bool(factory_takes_id)
        self._tracks: dict[int, Track] = {}
        self._next_id = 0

    def reset(self) -> None:
        """Forget every track and restart automatic ids at 0."""
        self._tracks = {}
        self._next_id = 0

    @property
    def tracks(self) -> dict[int, Track]:
        """Live tracks by id (a new dict; the :class:`Track` objects are the live ones)."""
        return dict(sorted(self._tracks.items()))

    def __len__(self) -> int:
        return len(self._tracks)

    def update(
        self,
        measurements: ArrayLike,
        mask: ArrayLike | None = None,
        ids: ArrayLike | None = None,
    ) -> None:
        """Advance every track by one step and fuse this step's measurements.

        Args:
            measurements: ``(K, 2)`` measured centres (m); rows with ``mask`` False are
                ignored (they may hold padding or NaN).
            mask: ``(K,)`` bool, True where the row is a real measurement (default: all).
            ids: ``(K,)`` int obstacle ids for association by id (unique among valid rows).
        """
        z, valid, id_arr = self._check_inputs(measurements, mask, ids)
        rows = np.flatnonzero(valid)
        assigned: dict[int, int] = {}  # track id -> row
        births: list[tuple[int | None, int]] = []  # (id or None for automatic, row)
        if id_arr is not None:
            for r in rows.tolist():
                tid = int(id_arr[r])
                if tid in self._tracks:
                    assigned[tid] = r
                else:
                    births.append((tid, r))
        else:
            assigned, unmatched = self._associate_nearest(z, rows)
            births.extend((None, row) for row in unmatched)

        for tid in list(self._tracks):
            track = self._tracks[tid]
            if tid in assigned:
                track.tracker.update(z[assigned[tid]])
                track.hits += 1
                track.missed = 0
            else:
                track.tracker.update(None)
                track.missed += 1
                if track.missed >= self._max_missed:
                    del self._tracks[tid]

        for given, row in births:
            tid = self._next_id if given is None else given
            self._next_id = max(self._next_id, tid + 1)
            first = z[row].copy()
            tracker = self._factory(first, tid) if self._factory_takes_id else self._factory(first)
            self._tracks[tid] = Track(tid, tracker)

    def predict(self, n: int, dt: float | None = None) -> list[tuple[int, ObstaclePrediction]]:
        """``(track id, prediction of steps 1..n)`` for every live track, sorted by id."""
        n = _steps(n)
        return [(tid, self._tracks[tid].tracker.predict(n, dt)) for tid in sorted(self._tracks)]

    def _check_inputs(
        self, measurements: ArrayLike, mask: ArrayLike | None, ids: ArrayLike | None
    ) -> tuple[FloatArray, NDArray[np.bool_], NDArray[np.int64] | None]:
        z = np.asarray(measurements, dtype=float)
        if z.size == 0:
            z = z.reshape(0, 2)
        if z.ndim != 2 or z.shape[1] != 2:
            raise ValueError(f"measurements must have shape (K, 2), got {z.shape}")
        k = z.shape[0]
        if mask is None:
            valid = np.ones(k, dtype=bool)
        else:
            m = np.asarray(mask)
            if m.shape != (k,) or m.dtype != np.bool_:
                raise ValueError(
                    f"mask must be a bool array of shape ({k},), got dtype {m.dtype} shape "
                    f"{m.shape}; use np.asarray(mask, dtype=bool)"
                )
            valid = m.copy()
        if not np.all(np.isfinite(z[valid])):
            raise ValueError(
                "measurements contain NaN or inf in rows marked valid; set those rows False in mask"
            )
        id_arr: NDArray[np.int64] | None = None
        if ids is not None:
            a = np.asarray(ids)
            if a.shape != (k,) or not np.issubdtype(a.dtype, np.integer):
                raise ValueError(
                    f"ids must be an integer array of shape ({k},), got dtype {a.dtype} shape "
                    f"{a.shape}"
                )
            id_arr = a.astype(np.int64)
        elif self._by_index:
            id_arr = np.arange(k, dtype=np.int64)
        if id_arr is not None:
            used = id_arr[valid]
            if np.unique(used).size != used.size:
                raise ValueError("ids must be unique among the valid (mask True) rows")
        return z, valid, id_arr

    def _associate_nearest(
        self, z: FloatArray, rows: NDArray[np.intp]
    ) -> tuple[dict[int, int], list[int]]:
        tids = sorted(self._tracks)
        if not tids or rows.size == 0:
            return {}, [int(r) for r in rows]
        predicted = np.array([self._tracks[t].tracker.predict(1).means[0] for t in tids])
        dist = np.linalg.norm(predicted[:, None, :] - z[rows][None, :, :], axis=2)
        cost = np.where(dist <= self._gate, dist, _FAR)
        ti, ri = linear_sum_assignment(cost)
        assigned: dict[int, int] = {}
        for t, r in zip(ti, ri, strict=True):
            if dist[t, r] <= self._gate:
                assigned[tids[t]] = int(rows[r])
        used = set(assigned.values())
        return assigned, [int(r) for r in rows if int(r) not in used]
