"""The polar motion model shared by the EKF, the UKF and the IMM (``docs/math.md`` section 4).

State ``s = (x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s). The CTRV model advances it by
``s_k = s_{k-1} + [v cos(theta) T, v sin(theta) T, omega T, 0, 0] + w`` per step ``T``; the
IMM's CV mode keeps the heading and forces ``omega = 0``. :func:`_polar_setup` checks the
constructor arguments the three polar trackers share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planners.prediction.base import FloatArray, _finite_scalar, _positive, _vector


@dataclass(frozen=True)
class _MotionModel:
    """Polar motion model on ``s = (x, y, theta, v, omega)``.

    ``turn=True`` is CTRV (``docs/math.md`` section 4): ``theta += omega dt``, ``omega`` constant.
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


#: Measurement matrix of the polar state: the centre ``(x, y)`` is measured.
_H_POS = np.array([[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0]])


def _hx(x: FloatArray) -> FloatArray:
    """Measurement function: the centre ``x[:2]`` of a flat ``(5,)`` or column ``(5, 1)`` state."""
    return np.asarray(x[:2], dtype=float)


def _h_jacobian(_x: FloatArray) -> FloatArray:
    """``dh/ds`` (constant)."""
    return _H_POS


@dataclass(frozen=True)
class _PolarSetup:
    """Checked constructor arguments shared by the polar-state trackers (``dt`` is checked by
    :class:`~planners.prediction.base.FilterTracker`)."""

    r: float
    q_step: FloatArray
    x0: FloatArray
    p0: FloatArray


def _polar_setup(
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
    return _PolarSetup(r, q_step, x0, p0)
