"""Linear constant-velocity Kalman filter, optionally lane-keeping."""

from __future__ import annotations

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy.typing import ArrayLike

from planners.prediction.base import (
    FilterTracker,
    FloatArray,
    _finite_scalar,
    _positive,
    _sym,
    _vector,
)


class ConstantVelocityKF(FilterTracker):
    """Linear constant-velocity Kalman filter (``filterpy.kalman.KalmanFilter``).

    State ``(x, y, vx, vy)`` (m, m, m/s, m/s), covariance ``(4, 4)``. Per step ``dt``::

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
        super().__init__(dt)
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
        self._filterpy = kf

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

    def _filter_step(self, z: FloatArray | None) -> None:
        """``filterpy`` predict with ``u = y_ref``, update unless ``z`` is None, symmetrise."""
        kf = self._filterpy
        kf.predict(u=self._u)
        if z is not None:
            kf.update(z.reshape(2, 1))
        kf.P = _sym(kf.P)

    def _predict_moments(self, n: int, dt: float) -> tuple[FloatArray, FloatArray]:
        """Exact linear propagation ``x <- F x + B u``, ``P <- F P F^T + Q``."""
        f, b = self._transition(dt)
        q = self._process_cov(dt)
        x = np.asarray(self._filterpy.x, dtype=float).copy()
        p = np.asarray(self._filterpy.P, dtype=float).copy()
        bu = b @ self._u
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            x = f @ x + bu
            p = _sym(f @ p @ f.T + q)
            means[k] = x[:2, 0]
            covs[k] = p[:2, :2]
        return means, covs
