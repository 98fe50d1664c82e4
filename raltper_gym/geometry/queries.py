"""The public distance queries and the dispatch to the pair kernels.

:func:`distance` (Euclidean distance between the two *sets*; exactly ``0.0`` when they touch or
overlap), :func:`intersects`, :func:`closest_points` and :func:`point_distance`. Every query
first compares the distance between the shapes' reference centres with their inscribed and
circumscribed radii, which decides overlap without further work in many cases; :func:`_pair`
then picks the kernel of :mod:`~raltper_gym.geometry.polygon_kernels` or
:mod:`~raltper_gym.geometry.ellipse_kernels`, swapping the arguments (and the points) when
needed.
"""

from __future__ import annotations

import math

import numpy as np

from raltper_gym.geometry.ellipse_kernels import _de, _ee, _ee_intersects, _pe
from raltper_gym.geometry.ellipse_math import _pt_ellipse
from raltper_gym.geometry.polygon_kernels import _dd, _pd, _poly_point, _pp, _pp_intersects
from raltper_gym.geometry.shapes import (
    Disk,
    Ellipse,
    Polygon,
    Shape,
    _bad_shape,
    _check_shape,
    _xy,
)
from raltper_gym.geometry.type_aliases import PointLike, _Result

__all__ = ["closest_points", "distance", "intersects", "point_distance"]

_hypot = math.hypot


def _swap(r: _Result) -> _Result:
    return r[0], r[3], r[4], r[1], r[2]


def _pair(a: Shape, b: Shape, points: bool) -> _Result:
    """Dispatch to the pair kernel, swapping the arguments (and the points) when needed."""
    if isinstance(a, Polygon):
        if isinstance(b, Polygon):
            return _pp(a, b, points)
        if isinstance(b, Disk):
            return _pd(a, b, points)
        if isinstance(b, Ellipse):
            return _pe(a, b, points)
    elif isinstance(a, Disk):
        if isinstance(b, Polygon):
            return _swap(_pd(b, a, points))
        if isinstance(b, Disk):
            return _dd(a, b, points)
        if isinstance(b, Ellipse):
            return _de(a, b, points)
    elif isinstance(a, Ellipse):
        if isinstance(b, Polygon):
            return _swap(_pe(b, a, points))
        if isinstance(b, Disk):
            return _swap(_de(b, a, points))
        if isinstance(b, Ellipse):
            return _ee(a, b, points)
    else:
        raise _bad_shape("a", a)
    raise _bad_shape("b", b)


def distance(a: Shape, b: Shape, *, cutoff: float | None = None) -> float:
    """Euclidean distance in metres between the SETS ``a`` and ``b``; exactly ``0.0`` when they
    touch or overlap (including one containing the other).

    ``cutoff`` (m, optional, >= 0): if the circumscribed circles of the shapes are already
    further apart than ``cutoff``, that cheap lower bound (which is > ``cutoff``) is returned
    instead of the exact distance.  Results ``<= cutoff`` are always exact.
    """
    _check_shape(a, "a")
    _check_shape(b, "b")
    ax, ay, ra, ia = a._bounds
    bx, by, rb, ib = b._bounds
    dc = _hypot(bx - ax, by - ay)
    if dc <= ia + ib:  # the inscribed disks overlap
        return 0.0
    if cutoff is not None:
        if not cutoff >= 0.0:
            raise ValueError(f"cutoff must be >= 0 metres (or None), got {cutoff}")
        lb = dc - ra - rb
        if lb > cutoff:
            return lb
    return _pair(a, b, False)[0]


def intersects(a: Shape, b: Shape) -> bool:
    """True if the closed sets ``a`` and ``b`` share a point (touching counts)."""
    _check_shape(a, "a")
    _check_shape(b, "b")
    ax, ay, ra, ia = a._bounds
    bx, by, rb, ib = b._bounds
    dc = _hypot(bx - ax, by - ay)
    if dc > ra + rb:
        return False
    if dc <= ia + ib:
        return True
    if isinstance(a, Polygon) and isinstance(b, Polygon):
        return _pp_intersects(a, b)
    if isinstance(a, Ellipse) and isinstance(b, Ellipse):
        return _ee_intersects(a, b)
    return _pair(a, b, False)[0] == 0.0


def closest_points(a: Shape, b: Shape) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(pa, pb)`` (each ``(2,)``, metres) of ``a`` and ``b`` with
    ``|pa - pb| == distance(a, b)``; when the shapes intersect, ``pa == pb`` is a common point.
    """
    _, ax, ay, bx, by = _pair(a, b, True)
    return np.array([ax, ay]), np.array([bx, by])


def point_distance(shape: Shape, point: PointLike) -> float:
    """Distance in metres from ``point`` to ``shape`` (``0.0`` inside or on the boundary)."""
    _check_shape(shape, "shape")
    px, py = _xy(point)
    if isinstance(shape, Polygon):
        return _poly_point(shape, px, py)[0]
    if isinstance(shape, Disk):
        cx, cy, r, _ = shape._bounds
        return max(0.0, _hypot(px - cx, py - cy) - r)
    return _pt_ellipse(shape._p, px, py)[0]
