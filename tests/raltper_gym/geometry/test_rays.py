"""Ray casting (:mod:`raltper_gym.geometry.rays`): hand-computed cases and a convexity oracle.

Oracle: the distance from a point moving along a line to a convex set is a convex function of
the line parameter, so ``min_{s in [0, t - ε]} point_distance(shape, o + s d) > 0`` and
``point_distance(shape, o + t d) ≈ 0`` certify a first hit at ``t``, and a positive minimum
over ``[0, far]`` certifies a miss (bounded scalar minimisation, scipy).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from raltper_gym.geometry import (
    Disk,
    Ellipse,
    Polygon,
    Shape,
    disk_distances,
    exit_distances,
    inside_any,
    point_distance,
    polygon_edges,
    quadric_distances,
    quadrics,
    rectangle_edges,
    segment_distances,
)
from tests.raltper_gym.geometry.strategies import SETTINGS, angle, disks, ellipses, polygons


def _dirs(*angles: float) -> np.ndarray:
    a = np.asarray(angles, dtype=float)
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def _cast(shape: Shape, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    if isinstance(shape, Polygon):
        if inside_any(origin, shape.A, shape.b, np.array([0])):
            return np.zeros(len(dirs))
        return segment_distances(origin, dirs, *polygon_edges([shape]))
    assert isinstance(shape, (Ellipse, Disk))
    return quadric_distances(origin, dirs, *quadrics([shape]))


# ------------------------------------------------------------------------------- by hand
def test_segment_ahead_beside_and_parallel() -> None:
    o = np.zeros(2)
    starts = np.array([[3.0, -1.0]])
    vectors = np.array([[0.0, 2.0]])  # the segment x = 3, y in [-1, 1]
    d = segment_distances(
        o, _dirs(0.0, math.pi / 2, math.pi, math.atan2(1.0, 3.0)), starts, vectors
    )
    assert d[0] == pytest.approx(3.0, abs=1e-12)
    assert d[1] == math.inf and d[2] == math.inf  # beside it, behind it
    assert d[3] == pytest.approx(math.hypot(3.0, 1.0), abs=1e-12)  # exactly its end point
    # a ray along the segment's own line does not meet it
    assert segment_distances(o, _dirs(0.0), np.array([[1.0, 0.0]]), np.array([[2.0, 0.0]]))[0] == (
        math.inf
    )


def test_box_at_a_known_distance() -> None:
    box = Polygon.rectangle(2.0, 2.0, center=(5.0, 0.0))
    o = np.zeros(2)
    d = _cast(box, o, _dirs(0.0, math.atan2(1.0, 4.0), math.atan2(1.0, 4.0) + 1e-6, math.pi))
    assert d[0] == pytest.approx(4.0, abs=1e-12)  # the near face
    assert d[1] == pytest.approx(math.hypot(4.0, 1.0), abs=1e-12)  # its top-left corner
    assert d[2] == math.inf and d[3] == math.inf  # just above that corner; behind
    # the same box rotated by 45°: the ray meets its corner at 5 - √2
    diamond = Polygon.rectangle(2.0, 2.0, center=(5.0, 0.0), heading=math.pi / 4)
    assert _cast(diamond, o, _dirs(0.0))[0] == pytest.approx(5.0 - math.sqrt(2.0), abs=1e-12)
    # from inside: 0 on every ray
    assert np.all(_cast(box, np.array([5.0, 0.5]), _dirs(0.0, 2.0)) == 0.0)


def test_rectangle_edges_match_polygon_rectangle() -> None:
    c, h, size = np.array([[2.0, -1.0]]), np.array([0.7]), np.array([[4.0, 1.5]])
    starts, vectors = rectangle_edges(c, h, size)
    poly = Polygon.rectangle(4.0, 1.5, center=(2.0, -1.0), heading=0.7)
    corners = np.sort(np.round(starts, 12), axis=0)
    np.testing.assert_allclose(corners, np.sort(np.round(poly.vertices, 12), axis=0), atol=1e-12)
    np.testing.assert_allclose(np.sum(vectors, axis=0), 0.0, atol=1e-12)  # a closed loop
    o, dirs = np.array([-3.0, 2.0]), _dirs(*np.linspace(-1.0, 0.5, 9))
    np.testing.assert_allclose(
        segment_distances(o, dirs, starts, vectors), _cast(poly, o, dirs), atol=1e-12
    )


def test_disk_and_ellipse_by_hand() -> None:
    o = np.zeros(2)
    disk = Disk(np.array([5.0, 0.0]), 1.0)
    assert _cast(disk, o, _dirs(0.0))[0] == pytest.approx(4.0, abs=1e-12)
    # tangent ray: sin φ = 1/5; a hair inside the tangent hits near the tangent point
    phi = math.asin(1.0 / 5.0)
    assert _cast(disk, o, _dirs(phi - 1e-9))[0] == pytest.approx(math.sqrt(24.0), abs=1e-3)
    assert _cast(disk, o, _dirs(phi + 1e-6))[0] == math.inf
    # the disk kernel agrees with the general quadric one
    rows = np.array([[5.0, 0.0, 1.0], [1.0, 3.0, 0.5], [-2.0, -2.0, 0.8]])
    many = _dirs(*np.linspace(-math.pi, math.pi, 73))
    general = np.min([_cast(Disk(np.array(r[:2]), float(r[2])), o, many) for r in rows], axis=0)
    np.testing.assert_allclose(disk_distances(o, many, rows), general, rtol=1e-12)
    assert np.all(disk_distances(np.array([1.0, 3.2]), many, rows) == 0.0)  # inside one
    # an axis-aligned ellipse, semi-axes 2 (x) and 1 (y), centred at (5, 0)
    ell = Ellipse.from_axes((5.0, 0.0), (2.0, 1.0))
    assert _cast(ell, o, _dirs(0.0))[0] == pytest.approx(3.0, abs=1e-12)
    # from below, along +y through the centre: the lower vertex at y = -1
    assert _cast(ell, np.array([5.0, -4.0]), _dirs(math.pi / 2))[0] == pytest.approx(3.0)
    # rotated by 90°: now the x semi-axis is 1
    ell90 = Ellipse.from_axes((5.0, 0.0), (2.0, 1.0), angle=math.pi / 2)
    assert _cast(ell90, o, _dirs(0.0))[0] == pytest.approx(4.0, abs=1e-12)
    assert np.all(_cast(ell, np.array([5.5, 0.2]), _dirs(0.0, 1.0)) == 0.0)  # inside
    assert _cast(ell, o, _dirs(math.pi))[0] == math.inf  # behind


def test_exit_distances_from_inside_a_lane() -> None:
    lane = Polygon.rectangle(45.0, 3.0, center=(17.5, 0.0))  # x in [-5, 40], |y| <= 1.5
    d = exit_distances(np.zeros(2), _dirs(0.0, math.pi / 2, math.pi, -math.pi / 4), lane.A, lane.b)
    np.testing.assert_allclose(d, [40.0, 1.5, 5.0, 1.5 * math.sqrt(2.0)], rtol=1e-12)


def test_inside_any_over_stacked_polygons() -> None:
    a = Polygon.rectangle(1.0, 1.0, center=(0.0, 0.0))
    b = Polygon.regular(5, 1.0, center=(4.0, 0.0))
    A, bb = np.concatenate([a.A, b.A]), np.concatenate([a.b, b.b])
    first = np.array([0, len(a.b)])
    assert inside_any(np.array([4.0, 0.2]), A, bb, first)
    assert inside_any(np.array([0.4, -0.4]), A, bb, first)
    assert not inside_any(np.array([2.0, 0.0]), A, bb, first)


# ------------------------------------------------------------------------------- the oracle
def _check_against_oracle(shape: Shape, origin: np.ndarray, phi: float) -> None:
    d = np.array([math.cos(phi), math.sin(phi)])
    t = float(_cast(shape, origin, d[None, :])[0])

    def along(s: float) -> float:
        return point_distance(shape, origin + s * d)

    if point_distance(shape, origin) == 0.0:  # inside, or on the boundary to rounding
        assert t <= 1e-9
        return
    far = 60.0
    if math.isinf(t):
        res = minimize_scalar(along, bounds=(0.0, far), method="bounded", options={"xatol": 1e-10})
        assert res.fun > -1e-9
        return
    assert along(t) < 1e-7
    if t > 1e-5:
        res = minimize_scalar(
            along, bounds=(0.0, t - 1e-5), method="bounded", options={"xatol": 1e-12}
        )
        assert res.fun > 0.0


origins = st.tuples(st.floats(-8.0, 8.0), st.floats(-8.0, 8.0))


@SETTINGS
@given(shape=st.one_of(polygons(), disks(), ellipses()), o=origins, phi=angle)
def test_first_hit_against_the_convexity_oracle(
    shape: Shape, o: tuple[float, float], phi: float
) -> None:
    _check_against_oracle(shape, np.asarray(o, dtype=float), phi)


@SETTINGS
@given(shape=st.one_of(polygons(), ellipses()), o=origins)
def test_rays_aimed_at_the_centre_hit(shape: Shape, o: tuple[float, float]) -> None:
    origin = np.asarray(o, dtype=float)
    c = np.asarray(shape.center if isinstance(shape, Ellipse) else shape.centroid, dtype=float)
    if np.hypot(*(c - origin)) < 1e-6:
        return
    phi = math.atan2(c[1] - origin[1], c[0] - origin[0])
    t = float(_cast(shape, origin, _dirs(phi))[0])
    assert t <= math.hypot(*(c - origin)) + 1e-9
    _check_against_oracle(shape, origin, phi)
