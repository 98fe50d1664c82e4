"""Unscented Kalman filter with the CTRV model (:class:`CTRVUKF`).

The heading is an angle: the state residual wraps it and the sigma-point mean averages it as
wrapped offsets from the central point. filterpy's per-sigma-point Python loops are
vectorised (:class:`_PolarUKF`, :func:`_unscented_transform`) with the same results.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from numpy.typing import ArrayLike

from planners.prediction.base import FilterTracker, FloatArray, _positive, _sym
from planners.prediction.ctrv import _hx, _MotionModel, _polar_setup
from raltper_gym.geometry import wrap_angle


def _residual_x(a: FloatArray, b: FloatArray) -> FloatArray:
    """State difference ``a - b`` with the heading difference wrapped (vectorised)."""
    d = np.subtract(a, b)
    d[..., 2] = wrap_angle(d[..., 2])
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
    x[2] = wrap_angle(ref + float(wm @ wrap_angle(sigmas[:, 2] - ref)))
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


class CTRVUKF(FilterTracker):
    """Unscented Kalman filter (``filterpy.kalman.UnscentedKalmanFilter``) with CTRV.

    Same state, model, noise and arguments as :class:`~planners.prediction.ekf.CTRVEKF`.
    Sigma points are ``MerweScaledSigmaPoints(5, alpha=sigma_alpha, beta=2, kappa=0)``; the
    heading is wrapped in the state residual, averaged as wrapped offsets from the central
    sigma point (see :func:`_state_mean`), and the posterior heading (``state[2]``) is kept in
    ``[-pi, pi)``. Prediction pushes the sigma points through the model at each step
    (``P <- sum_i Wc_i d_i d_i^T + Q``). filterpy's per-sigma-point loops are vectorised
    (same results, checked in the tests).

    Args:
        sigma_alpha: sigma-point spread ``alpha`` in ``(0, 1]`` (dimensionless). Heading
            sigma points sit at ``+-alpha sqrt(5) sigma_theta``; keep that below ``pi`` or the
            wrapped residuals fold them over and the heading variance collapses. The default
            0.3 does so for the default initial heading std ``pi`` (``alpha = 1`` does not).
        (others): see :class:`~planners.prediction.ekf.CTRVEKF`.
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
        alpha = _positive("sigma_alpha", sigma_alpha)
        if alpha > 1.0:
            raise ValueError(f"sigma_alpha must be in (0, 1], got {sigma_alpha!r}")
        self._model = _MotionModel(self._dt, cfg.q_step, turn=True)
        self._points = MerweScaledSigmaPoints(
            5, alpha=alpha, beta=2.0, kappa=0.0, sqrt_method=_psd_sqrt
        )
        ukf = _PolarUKF(
            dim_x=5,
            dim_z=2,
            dt=self._dt,
            hx=_hx,
            fx=self._model.f,
            points=self._points,
            sqrt_fn=_psd_sqrt,
            x_mean_fn=_state_mean,
            residual_x=_residual_x,
        )
        x0 = cfg.x0.copy()
        x0[2] = wrap_angle(float(x0[2]))
        ukf.x = x0
        ukf.P = cfg.p0.copy()
        ukf.Q = self._model.q(self._dt)
        ukf.R = np.eye(2) * cfg.r**2
        self._filterpy = ukf

    def _filter_step(self, z: FloatArray | None) -> None:
        """UKF predict, update unless ``z`` is None; heading wrapped, covariance symmetrised."""
        ukf = self._filterpy
        ukf.predict(UT=_unscented_transform)
        if z is not None:
            ukf.update(z)
        ukf.x = np.asarray(ukf.x, dtype=float)
        ukf.x[2] = wrap_angle(float(ukf.x[2]))
        ukf.P = _sym(np.asarray(ukf.P, dtype=float))

    def _predict_moments(self, n: int, dt: float) -> tuple[FloatArray, FloatArray]:
        """Sigma points through the model at each step, ``P <- sum_i Wc_i d_i d_i^T + Q``."""
        q = self._model.q(dt)
        wm = np.asarray(self._points.Wm, dtype=float)
        wc = np.asarray(self._points.Wc, dtype=float)
        x = np.asarray(self._filterpy.x, dtype=float).copy()
        p = np.asarray(self._filterpy.P, dtype=float).copy()
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            sig = self._model.f(self._points.sigma_points(x, p), dt)
            x, p = _unscented_transform(sig, wm, wc, q, _state_mean, _residual_x)
            means[k] = x[:2]
            covs[k] = p[:2, :2]
        return means, covs
