"""Vehicle models, defined once for numpy (the envs) and CasADi symbols (the NMPC).

Each model writes its continuous-time right-hand side ``ẋ = f(x, u)`` a single time, against a
small math namespace (``math`` for floats, ``casadi`` for symbols); RK4 integrates it with step
``dt``. ``model.step(x, u, dt)`` works on numpy arrays, ``model.step_casadi(x, u, dt)`` on
``casadi.SX``/``MX``; a test proves the two agree to 1e-12.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["DifferentialDrive", "KinematicBicycle", "VehicleModel"]


@dataclass(frozen=True)
class _Ops:
    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    tan: Callable[[Any], Any]


_FLOAT_OPS = _Ops(math.cos, math.sin, math.tan)
_CASADI_OPS = _Ops(ca.cos, ca.sin, ca.tan)


class VehicleModel(ABC):
    """A vehicle: state and control names, control bounds and ``ẋ = f(x, u)``."""

    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    v_max: float  #: largest forward speed (m/s)
    v_min: float  #: most negative (reverse) speed (m/s)

    @property
    def max_speed(self) -> float:
        """The largest speed (m/s) the model can reach, forward or in reverse."""
        return max(abs(float(self.v_max)), abs(float(self.v_min)))

    @property
    def nx(self) -> int:
        """State dimension."""
        return len(self.state_names)

    @property
    def nu(self) -> int:
        """Control dimension."""
        return len(self.control_names)

    @property
    @abstractmethod
    def control_lower(self) -> np.ndarray:
        """Lower control bounds, shape ``(nu,)``."""

    @property
    @abstractmethod
    def control_upper(self) -> np.ndarray:
        """Upper control bounds, shape ``(nu,)``."""

    @abstractmethod
    def rhs(self, x: Sequence[Any], u: Sequence[Any], ops: _Ops) -> list[Any]:
        """Continuous-time derivative as a list of ``nx`` expressions."""

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """One RK4 step of length ``dt`` (s) on numpy arrays; returns a new state."""
        xs = [float(v) for v in x]
        us = [float(v) for v in u]
        rhs, ops, h = self.rhs, _FLOAT_OPS, 0.5 * dt
        k1 = rhs(xs, us, ops)
        k2 = rhs([a + h * b for a, b in zip(xs, k1)], us, ops)  # noqa: B905 (equal lengths)
        k3 = rhs([a + h * b for a, b in zip(xs, k2)], us, ops)  # noqa: B905
        k4 = rhs([a + dt * b for a, b in zip(xs, k3)], us, ops)  # noqa: B905
        w = dt / 6.0
        return np.array(
            [
                a + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                for a, b1, b2, b3, b4 in zip(xs, k1, k2, k3, k4)  # noqa: B905
            ],
            dtype=float,
        )

    def step_casadi(self, x: Any, u: Any, dt: float | Any) -> Any:
        """One RK4 step on CasADi column vectors ``x`` (nx×1) and ``u`` (nu×1)."""

        def f(s: Any) -> Any:
            return ca.vertcat(
                *self.rhs(
                    [s[i] for i in range(self.nx)], [u[i] for i in range(self.nu)], _CASADI_OPS
                )
            )

        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        return x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def clip_control(self, u: np.ndarray) -> np.ndarray:
        """``u`` clipped to the control bounds."""
        return np.clip(u, self.control_lower, self.control_upper)

    def stopping_control(self, x: np.ndarray, dt: float) -> np.ndarray:
        """A control that brings the vehicle towards standstill within the bounds in one step."""
        return np.zeros(self.nu)

    def pose(self, x: np.ndarray) -> np.ndarray:
        """``(x, y, θ)`` of a state."""
        return np.asarray(x[:3], dtype=float)


@dataclass(frozen=True)
class DifferentialDrive(VehicleModel):
    """Differential drive (the paper's platform): state ``(x, y, θ)``, control ``(v, ω)``.

    ``ẋ = v cos θ``, ``ẏ = v sin θ``, ``θ̇ = ω``; bounds in m/s and rad/s.
    """

    v_max: float = 2.0
    v_min: float = -2.0
    omega_max: float = math.pi / 6

    state_names = ("x", "y", "theta")
    control_names = ("v", "omega")

    @property
    def control_lower(self) -> np.ndarray:
        return np.array([self.v_min, -self.omega_max])

    @property
    def control_upper(self) -> np.ndarray:
        return np.array([self.v_max, self.omega_max])

    def rhs(self, x: Sequence[Any], u: Sequence[Any], ops: _Ops) -> list[Any]:
        theta = x[2]
        v, omega = u[0], u[1]
        return [v * ops.cos(theta), v * ops.sin(theta), omega]


@dataclass(frozen=True)
class KinematicBicycle(VehicleModel):
    """Kinematic bicycle (Ackermann): state ``(x, y, θ, v)``, control ``(a, δ)``.

    The reference point is the rear axle: ``ẋ = v cos θ``, ``ẏ = v sin θ``,
    ``θ̇ = v tan δ / wheelbase``, ``v̇ = a``. Units: m, rad, m/s, m/s², rad.
    """

    wheelbase: float = 2.5
    a_max: float = 3.0
    a_min: float = -5.0
    delta_max: float = math.radians(35.0)
    v_max: float = 15.0
    v_min: float = -3.0

    state_names = ("x", "y", "theta", "v")
    control_names = ("a", "delta")

    @property
    def control_lower(self) -> np.ndarray:
        return np.array([self.a_min, -self.delta_max])

    @property
    def control_upper(self) -> np.ndarray:
        return np.array([self.a_max, self.delta_max])

    @property
    def min_turn_radius(self) -> float:
        """Smallest turning radius (m) at full steering."""
        return self.wheelbase / math.tan(self.delta_max)

    def rhs(self, x: Sequence[Any], u: Sequence[Any], ops: _Ops) -> list[Any]:
        theta, v = x[2], x[3]
        a, delta = u[0], u[1]
        return [v * ops.cos(theta), v * ops.sin(theta), v * ops.tan(delta) / self.wheelbase, a]

    def stopping_control(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Brake as hard as the bounds allow, without reversing, steering straight."""
        v = float(x[3])
        a = float(np.clip(-v / dt, self.a_min, self.a_max))
        return np.array([a, 0.0])
