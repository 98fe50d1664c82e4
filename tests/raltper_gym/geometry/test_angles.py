"""The one angle wrap of the project and the rotation matrix."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from raltper_gym.geometry import rotation, wrap_angle
from tests.raltper_gym.geometry.strategies import SETTINGS

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@SETTINGS
@given(theta=finite)
def test_wrap_angle_range_and_equivalence(theta: float) -> None:
    w = wrap_angle(theta)
    assert isinstance(w, float) and -math.pi <= w < math.pi
    assert math.cos(w) == pytest.approx(math.cos(theta), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(theta), abs=1e-9)
    # the formula every former local wrap used, bit for bit
    assert w == (theta + math.pi) % (2.0 * math.pi) - math.pi


def test_wrap_angle_fixed_points_and_arrays() -> None:
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(math.pi) == -math.pi  # [-π, π): +π maps to -π
    assert wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    theta = np.array([0.0, math.pi, -3.0 * math.pi, 7.0, -7.0])
    w = wrap_angle(theta)
    assert isinstance(w, np.ndarray) and w.shape == theta.shape
    np.testing.assert_array_equal(w, [wrap_angle(float(t)) for t in theta])


def test_rotation_matrix() -> None:
    np.testing.assert_array_equal(rotation(0.0), np.eye(2))
    np.testing.assert_allclose(rotation(math.pi / 2) @ [1.0, 0.0], [0.0, 1.0], atol=1e-15)
    R = rotation(0.7)
    np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)
