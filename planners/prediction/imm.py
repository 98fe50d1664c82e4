"""Interacting multiple model tracker over a CV and a CTRV mode (:class:`IMMTracker`)."""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import IMMEstimator
from numpy.typing import ArrayLike

from planners.prediction.base import FilterTracker, FloatArray
from planners.prediction.ctrv import _MotionModel, _polar_setup
from planners.prediction.ekf import _ekf_propagate, _PolarEKF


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


class IMMTracker(FilterTracker):
    """Interacting multiple model (``filterpy.kalman.IMMEstimator``) over CV and CTRV modes.

    Both modes are EKFs on the common state ``s = (x, y, theta, v, omega)`` so the IMM can mix
    them: mode 0 ("cv") moves straight at constant speed and forces ``omega = 0`` (its
    ``F`` row for ``omega`` is zero, so its ``omega`` variance is just ``yaw_rate_std^2``);
    mode 1 ("ctrv") is the model of :class:`~planners.prediction.ekf.CTRVEKF`. Both use the
    same process noise. :attr:`state` ``(5,)``, :attr:`covariance` ``(5, 5)``,
    :attr:`position` and :attr:`position_cov` are the mixed (moment-matched) posterior.

    ``predict(n)`` is the IMM prior ``n`` steps ahead without measurements: at each step the
    mode states are mixed with the Markov transition matrix, propagated per mode
    (``P <- F P F^T + Q``), and the position Gaussian reported is the moment-matched mixture
    with the predicted mode probabilities. This equals what ``n`` calls of ``update(None)``
    would give.

    Args:
        transition: ``(2, 2)`` row-stochastic Markov matrix, ``transition[i, j]`` = probability
            of switching from mode ``i`` to mode ``j`` in one step (order: cv, ctrv).
        initial_mode_probabilities: ``(2,)`` prior mode probabilities (cv, ctrv).
        (others): see :class:`~planners.prediction.ekf.CTRVEKF`.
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
        self._trans = trans
        self._models = (
            _MotionModel(self._dt, cfg.q_step, turn=False),
            _MotionModel(self._dt, cfg.q_step, turn=True),
        )
        filters = [_PolarEKF(m, cfg.x0, cfg.p0, cfg.r) for m in self._models]
        self._filterpy = IMMEstimator(filters, mu0 / mu0.sum(), trans)

    @property
    def mode_probabilities(self) -> FloatArray:
        """Posterior mode probabilities ``(2,)`` in the order of :attr:`MODES`."""
        return np.asarray(self._filterpy.mu, dtype=float).copy()

    def _filter_step(self, z: FloatArray | None) -> None:
        """IMM predict, then update unless ``z`` is None.

        A missing measurement leaves the mode probabilities at their predicted values
        ``mu M`` (``IMMEstimator.update`` would reuse stale likelihoods).
        """
        imm = self._filterpy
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

    def _predict_moments(self, n: int, dt: float) -> tuple[FloatArray, FloatArray]:
        """IMM prior at steps ``1..n`` of ``dt`` s (mixture moments)."""
        # mode switching probability per step of dt: use the matrix power for multiples of dt
        trans = self._trans
        ratio = dt / self._dt
        if not math.isclose(ratio, 1.0):
            w, v = np.linalg.eig(trans)
            trans = np.real(v @ np.diag(np.power(w.astype(complex), ratio)) @ np.linalg.inv(v))
            trans = np.clip(trans, 0.0, None)
            trans /= trans.sum(axis=1, keepdims=True)
        xs = np.array([f.x[:, 0] for f in self._filterpy.filters], dtype=float)  # (2, 5)
        ps = np.array([f.P for f in self._filterpy.filters], dtype=float)  # (2, 5, 5)
        mu = np.asarray(self._filterpy.mu, dtype=float).copy()
        qs = [model.q(dt) for model in self._models]
        means = np.empty((n, 2))
        covs = np.empty((n, 2, 2))
        for k in range(n):
            cbar, omega = _mixing_weights(mu, trans)
            x0, p0 = _mix_stacked(xs, ps, omega.T)  # mixed initial condition of each mode
            for j, model in enumerate(self._models):
                xs[j], ps[j] = _ekf_propagate(model, x0[j], p0[j], dt, qs[j])
            mu = cbar
            x, p = _mix_stacked(xs[:, :2], ps[:, :2, :2], mu[None, :])
            means[k] = x[0]
            covs[k] = p[0]
        return means, covs
