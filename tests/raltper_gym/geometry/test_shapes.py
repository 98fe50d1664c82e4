"""The shapes of :mod:`raltper_gym.geometry`: construction, properties, transforms, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from raltper_gym.geometry import (
    Disk,
    Ellipse,
    Polygon,
    boundary,
    distance,
    footprint_at,
    point_distance,
    rotation,
)
from tests.raltper_gym.geometry.strategies import SETTINGS, angle, centers, polygons, poses

# ---------------------------------------------------------------------------------------------
# polygons
# ---------------------------------------------------------------------------------------------


@SETTINGS
@given(p=polygons(), pose=poses)
def test_polygon_transformed(p: Polygon, pose: tuple[float, float, float]) -> None:
    x, y, th = pose
    q = p.transformed(pose)
    R = rotation(th)
    np.testing.assert_allclose(q.vertices, p.vertices @ R.T + [x, y], atol=1e-9)
    np.testing.assert_allclose(q.A, p.A @ R.T, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(q.A, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(q.b, np.sum(q.A * q.vertices, axis=1), atol=1e-9)
    assert q.area == pytest.approx(p.area, rel=1e-12)
    np.testing.assert_allclose(q.centroid, R @ p.centroid + [x, y], atol=1e-9)
    assert q.circumradius() == pytest.approx(p.circumradius(), rel=1e-12)
    assert q.inradius() == pytest.approx(p.inradius(), rel=1e-9)
    # the transformed polygon equals one rebuilt from its vertices
    r = Polygon.from_vertices(q.vertices)
    np.testing.assert_allclose(r.A, q.A, atol=1e-9)
    np.testing.assert_allclose(r.b, q.b, atol=1e-9)
    assert footprint_at(p, np.array(pose)).vertices.tolist() == q.vertices.tolist()
    assert not q.vertices.flags.writeable and not q.A.flags.writeable


def test_paper_ego_rectangle() -> None:
    ego = Polygon.rectangle(3.0, 2.0)
    G = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    g = np.array([1.5, 1.0, 1.5, 1.0])
    np.testing.assert_array_equal(ego.A, G)
    np.testing.assert_array_equal(ego.b, g)
    assert ego.area == pytest.approx(6.0)
    np.testing.assert_allclose(ego.centroid, [0.0, 0.0], atol=1e-15)
    assert ego.inradius() == 1.0
    assert ego.circumradius() == pytest.approx(math.hypot(1.5, 1.0))
    # the sets match: sample points agree with {p : G p <= g}
    pts = np.random.default_rng(0).uniform(-3, 3, size=(500, 2))
    for p in pts:
        assert ego.contains(p) == bool(np.all(G @ p <= g))
    # heading rotates the length axis; center translates
    r = Polygon.rectangle(3.0, 2.0, center=(1.0, 2.0), heading=math.pi / 2)
    assert r.contains((1.0, 2.0 + 1.49)) and not r.contains((1.0 + 1.49, 2.0))
    np.testing.assert_allclose(r.centroid, [1.0, 2.0], atol=1e-12)


def test_from_vertices_orientation_and_cleanup() -> None:
    ccw = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]
    a = Polygon.from_vertices(ccw)
    b = Polygon.from_vertices(ccw[::-1])
    assert a.area == pytest.approx(2.0) and b.area == pytest.approx(2.0)
    assert {tuple(v) for v in a.vertices.tolist()} == {tuple(v) for v in b.vertices.tolist()}
    for p in (a, b):  # CCW, unit outward normals
        V = p.vertices
        e = np.roll(V, -1, axis=0) - V
        assert np.all(
            e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0] > 0
        )
        np.testing.assert_allclose(
            p.A, np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1)[:, None]
        )
    messy = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 1.0), (0.0, 1.0), (0.0, 0.0)]
    c = Polygon.from_vertices(np.array(messy))
    assert len(c.vertices) == 4 and c.area == pytest.approx(2.0)
    # the plain constructor accepts consistent arrays and checks them
    d = Polygon(a.vertices, a.A, a.b)
    assert distance(a, d) == 0.0
    with pytest.raises(ValueError, match="normals"):
        Polygon(a.vertices, -a.A, a.b)
    with pytest.raises(ValueError, match="counter-clockwise"):
        Polygon(b.vertices[::-1], a.A, a.b)


def test_from_halfspaces() -> None:
    p = Polygon.regular(7, 2.0, (1.0, -1.0), 0.3)
    q = Polygon.from_halfspaces(3.0 * p.A, 3.0 * p.b)  # unnormalised rows
    assert q.area == pytest.approx(p.area, rel=1e-12)
    assert distance(p, q) == 0.0 and len(q.vertices) == 7
    # redundant constraint dropped, active one clips a corner
    A = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 1.0], [5.0, 5.0]]
    box = Polygon.from_halfspaces(A[:5], [1.5, 1.0, 1.5, 1.0, 10.0])
    assert len(box.vertices) == 4 and box.area == pytest.approx(6.0)
    cut = Polygon.from_halfspaces(A, [1.5, 1.0, 1.5, 1.0, 1.0, 50.0])
    assert len(cut.vertices) == 5
    assert cut.area == pytest.approx(6.0 - 0.5 * 1.5 * 1.5)
    assert not cut.contains((1.4, 0.9)) and cut.contains((0.0, 0.0))


def test_polygon_properties() -> None:
    tri = Polygon.from_vertices([(0.0, 0.0), (3.0, 0.0), (0.0, 3.0)])
    assert tri.area == pytest.approx(4.5)
    np.testing.assert_allclose(tri.centroid, [1.0, 1.0])
    assert tri.inradius() == pytest.approx(1.0 / math.sqrt(2.0))
    assert tri.inradius((0.5, 0.5)) == pytest.approx(0.5)
    assert tri.circumradius((0.0, 0.0)) == pytest.approx(3.0)
    assert tri.circumradius() == pytest.approx(math.hypot(2.0, 1.0))
    assert tri.bounding_radius == tri.circumradius()
    assert tri.contains((1.0, 1.0)) and tri.contains((0.0, 0.0)) and not tri.contains((2.0, 2.0))
    assert tri.contains((2.0, 1.1), tol=0.1)
    hexa = Polygon.regular(6, 2.0)
    assert hexa.area == pytest.approx(1.5 * math.sqrt(3.0) * 4.0)
    assert hexa.inradius() == pytest.approx(math.sqrt(3.0))
    np.testing.assert_allclose(boundary(hexa), hexa.vertices)


# ---------------------------------------------------------------------------------------------
# disks, ellipses
# ---------------------------------------------------------------------------------------------


@SETTINGS
@given(
    c=centers,
    a=st.floats(0.05, 5.0),
    b=st.floats(0.05, 5.0),
    ang=angle,
    kappa=st.floats(0.5, 4.0),
)
def test_ellipse_construction(
    c: tuple[float, float], a: float, b: float, ang: float, kappa: float
) -> None:
    e = Ellipse.from_axes(c, (a, b), ang)
    np.testing.assert_allclose(e.semi_axes, sorted([a, b], reverse=True), rtol=1e-9)
    assert e.semi_axes[0] >= e.semi_axes[1]
    if abs(a - b) > 1e-3 * max(a, b):
        major = ang if a >= b else ang + math.pi / 2
        diff = (e.angle - major) % math.pi
        assert min(diff, math.pi - diff) < 1e-6
    assert -math.pi / 2 < e.angle <= math.pi / 2
    # a point on the major axis end lies on the boundary
    tip = np.asarray(c) + e.semi_axes[0] * np.array([math.cos(e.angle), math.sin(e.angle)])
    assert e.contains(tip, tol=1e-9) and point_distance(e, tip) <= 1e-9
    assert point_distance(e, np.asarray(c) + 1.01 * (tip - np.asarray(c))) == pytest.approx(
        0.01 * e.semi_axes[0], rel=1e-6
    )
    cov = e.shape / 4.0
    g = Ellipse.from_gaussian(c, cov, kappa)
    np.testing.assert_allclose(g.shape, kappa**2 * cov)
    np.testing.assert_allclose(g.semi_axes, kappa / 2.0 * e.semi_axes, rtol=1e-9)


def test_disk_and_transforms() -> None:
    d = Disk(np.array([1.0, 2.0]), 0.5)
    assert d.contains((1.0, 2.5)) and not d.contains((1.0, 2.6)) and d.contains((1.0, 2.6), 0.11)
    assert d.bounding_radius == 0.5
    m = d.transformed((1.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(m.center, [-1.0, 1.0], atol=1e-12)
    e = Ellipse.from_axes((1.0, 0.0), (2.0, 1.0), 0.0).transformed((0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(e.center, [0.0, 1.0], atol=1e-12)
    assert abs(abs(e.angle) - math.pi / 2) < 1e-9
    np.testing.assert_allclose(
        boundary(Disk(np.zeros(2), 2.0), 4), [[2, 0], [0, 2], [-2, 0], [0, -2]], atol=1e-12
    )
    with pytest.raises(ValueError):
        d.center[0] = 5.0  # read-only


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------

_PENTAGRAM = [(math.cos(4 * math.pi * k / 5), math.sin(4 * math.pi * k / 5)) for k in range(5)]


@pytest.mark.parametrize(
    ("make", "exc", "match"),
    [
        (
            lambda: Polygon.from_vertices([(0, 0), (2, 0), (1, 0.2), (2, 2), (0, 2)]),
            ValueError,
            "convex",
        ),
        (lambda: Polygon.from_vertices(_PENTAGRAM), ValueError, "convex"),
        (lambda: Polygon.from_vertices([(0, 0), (2, 0), (1, 0), (1, 1)]), ValueError, "convex"),
        (lambda: Polygon.from_vertices([(0, 0), (1, 0), (math.nan, 1)]), ValueError, "NaN"),
        (lambda: Polygon.from_vertices([(0, 0), (1, 0), (math.inf, 1)]), ValueError, "NaN"),
        (lambda: Polygon.from_vertices([(0, 0), (1, 1)]), ValueError, "at least 3"),
        (lambda: Polygon.from_vertices([(0, 0), (1, 1), (2, 2)]), ValueError, "degenerate"),
        (lambda: Polygon.from_vertices([(0, 0), (0, 0), (0, 0)]), ValueError, "degenerate"),
        (lambda: Polygon.from_vertices([1.0, 2.0, 3.0]), ValueError, "shape"),  # type: ignore[list-item]
        (lambda: Polygon.from_vertices("abc"), TypeError, "vertices"),  # type: ignore[arg-type]
        (
            lambda: Polygon.from_halfspaces([[1, 0], [0, 1], [-1, 0]], [1, 1, 1]),
            ValueError,
            "bound",
        ),
        (
            lambda: Polygon.from_halfspaces([[1, 0], [0, 1], [-1, 1], [0, -1]], [-5, 1, -5, 1]),
            ValueError,
            "empty",
        ),
        (lambda: Polygon.rectangle(-3.0, 2.0), ValueError, "length"),
        (lambda: Polygon.rectangle(3.0, 2.0, center=(math.nan, 0.0)), ValueError, "center"),
        (lambda: Polygon.regular(2, 1.0), ValueError, "n >= 3"),
        (lambda: Polygon.regular(3.5, 1.0), TypeError, "integer"),  # type: ignore[arg-type]
        (lambda: Polygon.rectangle(3.0, 2.0).inradius((9.0, 9.0)), ValueError, "outside"),
        (lambda: Polygon.rectangle(3.0, 2.0).transformed((1.0, 2.0)), TypeError, "pose"),
        (
            lambda: Polygon.rectangle(3.0, 2.0).transformed((1.0, 2.0, math.nan)),
            ValueError,
            "finite",
        ),
        (lambda: Disk(np.zeros(2), -1.0), ValueError, "radius"),
        (lambda: Disk(np.zeros(2), 0.0), ValueError, "radius"),
        (lambda: Disk(np.array([0.0, math.nan]), 1.0), ValueError, "finite"),
        (
            lambda: Ellipse(np.zeros(2), np.array([[1.0, 2.0], [2.0, 1.0]])),
            ValueError,
            "positive definite",
        ),
        (
            lambda: Ellipse(np.zeros(2), np.array([[-1.0, 0.0], [0.0, 1.0]])),
            ValueError,
            "positive definite",
        ),
        (lambda: Ellipse(np.zeros(2), np.array([[1.0, 0.5], [0.0, 1.0]])), ValueError, "symmetric"),
        (
            lambda: Ellipse(np.zeros(2), np.array([[1.0, math.nan], [math.nan, 1.0]])),
            ValueError,
            "NaN",
        ),
        (lambda: Ellipse(np.zeros(2), np.eye(3)), ValueError, r"\(2, 2\)"),
        (lambda: Ellipse.from_axes((0.0, 0.0), (1.0, 0.0)), ValueError, "semi_axes"),
        (lambda: Ellipse.from_gaussian((0.0, 0.0), np.eye(2), 0.0), ValueError, "kappa"),
        (lambda: boundary(Disk(np.zeros(2), 1.0), 2), ValueError, "n must"),
    ],
)
def test_bad_input_raises(make: object, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        make()  # type: ignore[operator]
