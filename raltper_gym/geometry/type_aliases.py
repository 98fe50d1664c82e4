"""Type aliases of :mod:`raltper_gym.geometry`.

The public :data:`Pose` and :data:`PointLike` (the shapes themselves are aliased as
:data:`~raltper_gym.geometry.shapes.Shape`), and the layouts of the cached float data that the
shapes store and the pair kernels read.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import numpy as np

__all__ = ["PointLike", "Pose"]

Pose: TypeAlias = Sequence[float] | np.ndarray
"""A planar pose ``(x, y, theta)``: position in metres, heading in radians."""

PointLike: TypeAlias = Sequence[float] | np.ndarray
"""A planar point ``(x, y)`` in metres."""

_Verts: TypeAlias = list[tuple[float, float]]
# One entry per edge i (from vertex i to vertex i + 1): (a_x, a_y, b, length), where (a_x, a_y)
# is the unit outward normal, b the offset (a . p <= b inside) and length the edge length in m.
_Edges: TypeAlias = list[tuple[float, float, float, float]]
# (centre_x, centre_y, circumscribed radius, inscribed radius) about the reference centre, in m.
_Bounds: TypeAlias = tuple[float, float, float, float]
# What every pair kernel returns: (distance, ax, ay, bx, by), the distance in metres and a point
# of the first and of the second shape realising it (a common point when they intersect).
_Result: TypeAlias = tuple[float, float, float, float, float]
