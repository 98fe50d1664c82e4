"""The numpy and CasADi versions of each vehicle model agree (one definition, two backends)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raltper_gym.dynamics import DifferentialDrive, KinematicBicycle, VehicleModel

MODELS: list[VehicleModel] = [DifferentialDrive(), KinematicBicycle()]


def _casadi_step(model: VehicleModel, dt: float) -> ca.Function:
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    return ca.Function("f", [x, u], [model.step_casadi(x, u, dt)])


@pytest.mark.parametrize("model", MODELS, ids=lambda m: type(m).__name__)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_numpy_and_casadi_agree(model: VehicleModel, data: st.DataObject) -> None:
    x = np.array(data.draw(st.lists(st.floats(-10, 10), min_size=model.nx, max_size=model.nx)))
    lo, hi = model.control_lower, model.control_upper
    u = np.array([data.draw(st.floats(float(a), float(b))) for a, b in zip(lo, hi, strict=True)])
    dt = data.draw(st.floats(0.01, 0.5))
    expected = np.asarray(_casadi_step(model, dt)(x, u)).ravel()
    np.testing.assert_allclose(model.step(x, u, dt), expected, rtol=0, atol=1e-12)


def test_differential_drive_straight_and_turn() -> None:
    m = DifferentialDrive()
    x = m.step(np.zeros(3), np.array([2.0, 0.0]), 0.1)
    np.testing.assert_allclose(x, [0.2, 0.0, 0.0], atol=1e-15)
    # a quarter circle of radius v/ω = 1 m in π/2 / ω seconds
    omega = math.pi / 6
    x = np.zeros(3)
    steps = 300
    dt = (math.pi / 2 / omega) / steps
    for _ in range(steps):
        x = m.step(x, np.array([omega, omega]), dt)
    np.testing.assert_allclose(x, [1.0, 1.0, math.pi / 2], atol=1e-9)


def test_bicycle_turn_radius_and_braking() -> None:
    m = KinematicBicycle(wheelbase=2.5, delta_max=math.radians(30))
    assert m.min_turn_radius == pytest.approx(2.5 / math.tan(math.radians(30)))
    x = np.array([0.0, 0.0, 0.0, 0.4])  # stoppable within one step at a_min = -5 m/s²
    u = m.stopping_control(x, 0.1)
    assert u[0] < 0 and m.control_lower[0] <= u[0]
    assert m.step(x, u, 0.1)[3] == pytest.approx(0.0, abs=1e-12)
    fast = np.array([0.0, 0.0, 0.0, 10.0])  # too fast: brakes at the bound
    assert m.stopping_control(fast, 0.1)[0] == m.control_lower[0]


def test_control_bounds_paper_platform() -> None:
    m = DifferentialDrive()
    np.testing.assert_allclose(m.control_lower, [-2.0, -math.pi / 6])
    np.testing.assert_allclose(m.control_upper, [2.0, math.pi / 6])
    np.testing.assert_allclose(m.clip_control(np.array([5.0, -3.0])), [2.0, -math.pi / 6])


def test_max_speed_is_the_speed_bound_not_a_control_bound() -> None:
    """A bicycle's controls are (a, δ): its speed bound comes from v_min / v_max."""
    assert DifferentialDrive(v_max=1.5, v_min=-2.0).max_speed == 2.0
    bike = KinematicBicycle(v_max=40.0, v_min=-5.0, a_max=5.0)
    assert bike.max_speed == 40.0
    assert bike.max_speed > float(np.max(np.abs(bike.control_upper)))
