"""Planar angles: the one angle wrap of the project and the 2-D rotation matrix.

Every heading that :mod:`raltper_gym` reports in ``[-π, π)`` goes through :func:`wrap_angle`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["rotation", "wrap_angle"]


def wrap_angle(theta: Any) -> Any:
    """``theta`` (rad, a float or an array) wrapped to ``[-π, π)``: ``(θ + π) mod 2π − π``."""
    if isinstance(theta, np.ndarray):
        return np.mod(theta + math.pi, 2.0 * math.pi) - math.pi
    return (float(theta) + math.pi) % (2.0 * math.pi) - math.pi


def rotation(theta: float) -> np.ndarray:
    """Return the 2x2 rotation matrix ``[[cos, -sin], [sin, cos]]`` for ``theta`` in radians."""
    c = math.cos(theta)
    s = math.sin(theta)
    return np.array([[c, -s], [s, c]])
