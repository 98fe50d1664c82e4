"""Exact 2-D collision geometry: convex polygons, disks and ellipses.

This package is the collision *ground truth* of the Gymnasium environments and the reference
against which the NMPC planner's constraints are checked.  All lengths are in metres, all
angles in radians, and every shape is a closed convex set in the world (or body) plane.
Import everything from here; the modules below are the implementation.

Shapes (:mod:`~raltper_gym.geometry.shapes`)
    :class:`Polygon` (convex, stored as counter-clockwise vertices plus the half-space form
    ``{p : A p <= b}`` with unit outward normals), :class:`Disk` and :class:`Ellipse`
    (``{p : (p - c)^T shape^{-1} (p - c) <= 1}``, e.g. the ``kappa``-sigma risk ellipse of a
    Gaussian prediction), :func:`boundary` and :func:`footprint_at`.

Queries (:mod:`~raltper_gym.geometry.queries`)
    :func:`distance` (Euclidean distance between the two *sets*; exactly ``0.0`` when they
    touch or overlap), :func:`intersects`, :func:`closest_points`, :func:`point_distance`.

Rays (:mod:`~raltper_gym.geometry.rays`)
    Exact, vectorised ray casting for range sensors: :func:`segment_distances` (polygon
    edges, closed form), :func:`quadric_distances` (ellipses and disks),
    :func:`disk_distances`, :func:`exit_distances` (a convex region seen from inside),
    :func:`inside_any` and the array builders :func:`polygon_edges`,
    :func:`rectangle_edges`, :func:`quadrics`.

Angles (:mod:`~raltper_gym.geometry.angles`)
    :func:`wrap_angle` (the one angle wrap of the project, to ``[-π, π)``) and :func:`rotation`.

Accuracy
    polygon-polygon, polygon-disk, disk-disk and disk-ellipse are closed form (vertex-edge
    distances and the separating-axis theorem; the point-to-ellipse distance is the root of
    the standard secular equation, solved by monotone Newton to machine precision).
    Polygon-ellipse is exact as well: the closest pair either involves a polygon vertex
    (point-to-ellipse distance) or an edge interior, in which case the ellipse point is its
    support point in the direction of the inward edge normal (closed form).  Ellipse-ellipse
    uses GJK on the Minkowski difference to find a separating direction, then Newton on the
    (there strictly concave) 1-D dual ``g(theta) = u.(c2 - c1) - |u|_S1 - |u|_S2``; the result
    is accurate to ~1e-12 m.  Touching is decided in floating point: shapes that touch exactly
    in real arithmetic (e.g. a shared vertex at an odd angle) may come out a few ulp (~1e-17 m)
    apart; :func:`distance` and :func:`intersects` always agree with each other.  The kernels
    are in :mod:`~raltper_gym.geometry.polygon_kernels` and
    :mod:`~raltper_gym.geometry.ellipse_kernels` (with :mod:`~raltper_gym.geometry.ellipse_math`
    for the point-to-ellipse distance).

Speed
    The hot paths (polygon-polygon and polygon-disk with a handful of vertices, and
    :meth:`Polygon.transformed`) are written in pure Python on cached float tuples, which beats
    numpy for such small inputs; large polygon pairs switch to a vectorised numpy kernel.  Every
    query first compares the distance between the shapes' reference centres with their
    inscribed and circumscribed radii (:attr:`Polygon.bounding_radius` etc.), which decides
    overlap without further work in many cases, and :func:`distance` accepts an optional
    ``cutoff`` beyond which only a cheap lower bound is returned.

Module dependencies (each imports only those to its left):
``type_aliases``, ``angles``, ``outline``, ``ellipse_math`` → ``shapes`` →
``polygon_kernels``, ``ellipse_kernels``, ``rays`` → ``queries``.
"""

from __future__ import annotations

from raltper_gym.geometry.angles import rotation, wrap_angle
from raltper_gym.geometry.queries import closest_points, distance, intersects, point_distance
from raltper_gym.geometry.rays import (
    disk_distances,
    exit_distances,
    inside_any,
    polygon_edges,
    quadric_distances,
    quadrics,
    rectangle_edges,
    segment_distances,
)
from raltper_gym.geometry.shapes import Disk, Ellipse, Polygon, Shape, boundary, footprint_at
from raltper_gym.geometry.type_aliases import PointLike, Pose

__all__ = [
    "Disk",
    "Ellipse",
    "PointLike",
    "Polygon",
    "Pose",
    "Shape",
    "boundary",
    "closest_points",
    "disk_distances",
    "distance",
    "exit_distances",
    "footprint_at",
    "inside_any",
    "intersects",
    "point_distance",
    "polygon_edges",
    "quadric_distances",
    "quadrics",
    "rectangle_edges",
    "rotation",
    "segment_distances",
    "wrap_angle",
]
