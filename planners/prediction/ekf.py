"""Extended Kalman filter with the CTRV model (:class:`CTRVEKF`).

Also the ``filterpy`` EKF subclass :class:`_PolarEKF` and the linearised step
:func:`_ekf_propagate` that the IMM's modes reuse.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from numpy.typing import ArrayLike

from planners.prediction.base import FilterTracker, FloatArray, _sym
from planners.prediction.ctrv import _h_jacobian, _hx, _MotionModel, _polar_setup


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
        super().update(z, HJacobian=_h_jacobian, Hx=_hx)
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


class CTRVEKF(FilterTracker):
    """Extended Kalman filter (``filterpy.kalman.ExtendedKalmanFilter``) with the CTRV model.

    State ``s = (x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s), covariance ``(5, 5)``; per
    step ``T = dt`` (``docs/math.md`` section 4)::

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
        super().__init__(dt)
        cfg = _polar_setup(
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
        self._model = _MotionModel(self._dt, cfg.q_step, turn=True)
        self._filterpy = _PolarEKF(self._model, cfg.x0, cfg.p0, cfg.r)

    def _filter_step(self, z: FloatArray | None) -> None:
        """EKF predict with the Jacobian at the prior mean, then update unless ``z`` is None."""
        self._filterpy.predict()
        if z is not None:
            self._filterpy.update(z.reshape(2, 1))

    def _predict_moments(self, n: int, dt: float) -> tuple[FloatArray, FloatArray]:
        """Linearised propagation ``x <- f(x)``, ``P <- F P F^T + Q`` at each predicted mean."""
        q = self._model.q(dt)
        x = np.asarray(self._filterpy.x[:, 0], dtype=float).copy()
        p = np.asarray(self._filterpy.P, dtype=float).copy()
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            x, p = _ekf_propagate(self._model, x, p, dt, q)
            means[k] = x[:2]
            covs[k] = p[:2, :2]
        return means, covs
