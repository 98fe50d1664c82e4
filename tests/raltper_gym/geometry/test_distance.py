"""The distance queries of :mod:`raltper_gym.geometry` (exact collision ground truth).

Oracles
    * dense sampling of both boundaries (``_brute``): every sample lies in its set, so the
      brute-force minimum is an upper bound on the set distance; for disjoint shapes it
      exceeds the exact value by at most half the two sampling spacings;
    * shapely (if installed): polygons are exact, disks/ellipses are bracketed by inscribed and
      circumscribed 2000-gons, so ``dist(outer) <= exact <= dist(inner)`` rigorously;
    * closed-form constructions (touching shapes, containment, shifts along the closest
      direction, rigid motions).

Timing (``timeit``, best of 5, CPython 3.11 / numpy 2.4, one core of a shared 2-core dev box;
ego = 3 m x 2 m rectangle at a world pose, obstacles a few metres away):

    footprint_at(ego, pose)                     ~2.9 us
    distance  poly4-poly4   separated           ~5.0 us   (overlapping, inscribed exit ~0.3 us)
    distance  poly4-disk                        ~1.3 us
    distance  disk-disk                         ~0.3 us
    distance  poly4-ellipse                     ~8 us
    distance  disk-ellipse                      ~2.4 us
    distance  ellipse-ellipse                   ~11 us    (30 m x 0.2 m ellipses ~20 us)
    distance  poly4-poly16 / poly32-poly32      ~18 us / ~30 us  (numpy kernel above 80 pairs)
    intersects poly4-poly4                      ~0.3 us bounding-circle exit, ~1.2 us SAT
    closest_points poly4-poly4                  ~6 us
    point_distance ellipse                      ~1.8 us
    one env step: footprint + distance to a polygon, a disk and an ellipse   ~19 us
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial import cKDTree

import raltper_gym.geometry.polygon_kernels as polygon_kernels
from raltper_gym.geometry import (
    Disk,
    Ellipse,
    Polygon,
    Shape,
    boundary,
    closest_points,
    distance,
    intersects,
    point_distance,
    rotation,
)
from tests.raltper_gym.geometry.strategies import (
    PAIRS,
    SETTINGS,
    STRATEGY,
    angle,
    polygons,
    poses,
)

try:
    from shapely.geometry import Polygon as ShapelyPolygon
except ImportError:  # pragma: no cover - shapely is an optional test oracle
    ShapelyPolygon = None

needs_shapely = pytest.mark.skipif(ShapelyPolygon is None, reason="shapely not installed")

# ---------------------------------------------------------------------------------------------
# oracles
# ---------------------------------------------------------------------------------------------


def _conic_params(s: Disk | Ellipse) -> tuple[float, float, float]:
    if isinstance(s, Disk):
        return s.radius, s.radius, 0.0
    a, b = s.semi_axes
    return float(a), float(b), s.angle


def _samples(s: Shape, spacing: float = 2e-3) -> tuple[np.ndarray, float]:
    """Boundary samples of ``s`` and the largest boundary length between consecutive samples
    (m): the arc, not the chord, on a curved boundary (a point just outside a disk, midway
    between two samples, is half the arc from the nearer one, more than half the chord)."""
    if isinstance(s, Polygon):
        V = s.vertices
        W = np.roll(V, -1, axis=0)
        parts = []
        for v, w in zip(V, W, strict=True):
            k = max(2, math.ceil(np.linalg.norm(w - v) / spacing))
            t = np.linspace(0.0, 1.0, k, endpoint=False)[:, None]
            parts.append(v + t * (w - v))
        pts = np.concatenate(parts)
    else:
        a, b, ang = _conic_params(s)
        n = max(64, math.ceil(2.0 * math.pi * a / spacing))
        sub = 16  # each arc as 16 chords: within (θ/16)³ R / 24 of its length
        t = np.linspace(0.0, 2.0 * np.pi, n * sub, endpoint=False)
        fine = s.center + np.stack([a * np.cos(t), b * np.sin(t)], axis=1) @ rotation(ang).T
        pieces = np.linalg.norm(np.roll(fine, -1, axis=0) - fine, axis=1)
        return fine[::sub], float(np.max(pieces.reshape(n, sub).sum(axis=1)))
    gap = float(np.max(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)))
    return pts, gap


def _brute(a: Shape, b: Shape) -> tuple[float, float]:
    """(min distance between boundary samples, admissible excess over the exact distance)."""
    pa, ga = _samples(a)
    pb, gb = _samples(b)
    d, _ = cKDTree(pa).query(pb, k=1)
    return float(np.min(d)), 0.5 * (ga + gb) + 1e-9


def _approx(s: Shape, outer: bool, n: int = 2000) -> ShapelyPolygon:
    """Shapely polygon: exact for polygons; inscribed/circumscribed n-gon for disks/ellipses."""
    if isinstance(s, Polygon):
        return ShapelyPolygon(s.vertices)
    a, b, ang = _conic_params(s)
    k = 1.0 / math.cos(math.pi / n) if outer else 1.0
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = s.center + k * np.stack([a * np.cos(t), b * np.sin(t)], axis=1) @ rotation(ang).T
    return ShapelyPolygon(pts)


def _move(s: Shape, pose: tuple[float, float, float]) -> Shape:
    return s.transformed(pose)


def _shift(s: Shape, v: np.ndarray) -> Shape:
    if isinstance(s, Polygon):
        return s.transformed((float(v[0]), float(v[1]), 0.0))
    if isinstance(s, Disk):
        return Disk(s.center + v, s.radius)
    return Ellipse(s.center + v, s.shape)


def _check_closest(a: Shape, b: Shape, d: float) -> None:
    pa, pb = closest_points(a, b)
    assert pa.shape == (2,) and pb.shape == (2,)
    assert abs(float(np.linalg.norm(pa - pb)) - d) <= 1e-9
    assert a.contains(pa, tol=1e-9), (pa, point_distance(a, pa))
    assert b.contains(pb, tol=1e-9), (pb, point_distance(b, pb))
    if d == 0.0:
        np.testing.assert_allclose(pa, pb, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# distance against the oracles
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data())
def test_distance_vs_bruteforce(ka: str, kb: str, data: st.DataObject) -> None:
    a = data.draw(STRATEGY[ka], label="a")
    b = data.draw(STRATEGY[kb], label="b")
    d = distance(a, b)
    assert d >= 0.0
    assert distance(b, a) == pytest.approx(d, abs=1e-12)
    assert intersects(a, b) == (d == 0.0) == intersects(b, a)
    brute, excess = _brute(a, b)
    assert d <= brute + 1e-9
    if d > 0.0:
        assert brute - d <= excess
    _check_closest(a, b, d)
    pb, pa = closest_points(b, a)
    assert abs(float(np.linalg.norm(pa - pb)) - d) <= 1e-9


@needs_shapely
@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data())
def test_distance_vs_shapely_bracket(ka: str, kb: str, data: st.DataObject) -> None:
    a = data.draw(STRATEGY[ka], label="a")
    b = data.draw(STRATEGY[kb], label="b")
    d = distance(a, b)
    inner = _approx(a, outer=False).distance(_approx(b, outer=False))
    outer = _approx(a, outer=True).distance(_approx(b, outer=True))
    assert outer - 1e-9 <= d <= inner + 1e-9
    assert intersects(a, b) == (d == 0.0)
    # Exact touching (e.g. a shared vertex) is decided in floating point, so a gap of a few ulp
    # (~1e-17 m) may remain; anything larger must agree with the rigorous brackets.
    if inner == 0.0:  # inscribed approximants overlap => the shapes do
        assert d <= 1e-12
    if outer > 1e-12:  # circumscribed approximants are disjoint => so are the shapes
        assert d > 0.0 and not intersects(a, b)


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data(), gap=st.sampled_from([1e-1, 1e-3, 1e-6, 1e-9]))
def test_shift_along_closest_direction(ka: str, kb: str, data: st.DataObject, gap: float) -> None:
    """Moving b towards a along the closest-point direction leaves exactly the requested gap."""
    a = data.draw(STRATEGY[ka], label="a")
    b = data.draw(STRATEGY[kb], label="b")
    d = distance(a, b)
    assume(d > 1e-3)
    pa, pb = closest_points(a, b)
    u = (pb - pa) / d
    b2 = _shift(b, -(d - gap) * u)
    d2 = distance(a, b2)
    assert d2 == pytest.approx(gap, abs=1e-9)
    assert d2 > 0.0 and not intersects(a, b2)
    assert distance(b2, a) == pytest.approx(gap, abs=1e-9)


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data())
def test_containment_is_zero(ka: str, kb: str, data: st.DataObject) -> None:
    """A small shape placed strictly inside a big one: distance 0 and intersects, both ways."""
    big = data.draw(STRATEGY[ka], label="big")
    if isinstance(big, Polygon):
        c = big.centroid
        room = big.inradius()
    elif isinstance(big, Disk):
        c, room = big.center, big.radius
    else:
        c, room = big.center, float(big.semi_axes[1])
    size = 0.4 * room
    if kb == "polygon":
        small: Shape = Polygon.regular(data.draw(st.integers(3, 8)), size, c, data.draw(angle))
    elif kb == "disk":
        small = Disk(c, size)
    else:
        small = Ellipse.from_axes(c, (size, size / data.draw(st.floats(1, 10))), data.draw(angle))
    for x, y in ((big, small), (small, big)):
        assert distance(x, y) == 0.0
        assert intersects(x, y)
        _check_closest(x, y, 0.0)
    # shrink the small shape to a near-point and move it near the big one's boundary: still 0
    far = boundary(big, 16)[0]
    tiny = _shift(small, (far - c) * 0.97)
    assert distance(big, tiny) == 0.0 and intersects(tiny, big)


def test_touching_shapes_are_exactly_zero() -> None:
    ego = Polygon.rectangle(3.0, 2.0)
    cases: list[tuple[Shape, Shape]] = [
        (ego, Polygon.rectangle(3.0, 2.0, center=(3.0, 0.5))),  # edge on edge
        (ego, Polygon.rectangle(2.0, 2.0, center=(2.5, 2.0))),  # corner on corner
        (ego, Disk(np.array([2.5, 0.0]), 1.0)),  # disk tangent to an edge
        (ego, Disk(np.array([2.25, 2.0]), 1.25)),  # disk through a corner (3-4-5 triangle)
        (Disk(np.array([0.0, 0.0]), 1.0), Disk(np.array([2.0, 0.0]), 1.0)),
        (ego, Ellipse.from_axes((3.5, 0.0), (2.0, 1.0))),  # ellipse tangent to an edge
        (ego, Ellipse.from_axes((0.0, 4.0), (1.0, 3.0))),
        (Disk(np.array([0.0, 0.0]), 1.0), Ellipse.from_axes((3.0, 0.0), (2.0, 0.5))),
    ]
    for a, b in cases:
        assert distance(a, b) == 0.0 and distance(b, a) == 0.0, (a, b)
        assert intersects(a, b) and intersects(b, a)
        _check_closest(a, b, 0.0)
    # ellipse-ellipse tangency is decided iteratively: zero up to round-off, and consistent
    e1 = Ellipse.from_axes((0.0, 0.0), (2.0, 1.0))
    e2 = Ellipse.from_axes((3.0, 0.0), (1.0, 3.0))
    d = distance(e1, e2)
    assert d <= 1e-12 and intersects(e1, e2) == (d == 0.0)


def test_crossing_polygons_without_vertex_containment() -> None:
    """A plus sign: no vertex of either rectangle lies in the other, yet they overlap."""
    h = Polygon.rectangle(6.0, 1.0)
    v = Polygon.rectangle(1.0, 6.0)
    assert distance(h, v) == 0.0 and intersects(h, v)
    pa, pb = closest_points(h, v)
    assert h.contains(pa) and v.contains(pa) and np.allclose(pa, pb)


def test_known_distances() -> None:
    ego = Polygon.rectangle(3.0, 2.0)
    assert distance(ego, Polygon.rectangle(2.0, 2.0, center=(5.0, 0.5))) == pytest.approx(2.5)
    # corner-to-corner: (1.5, 1) to (3.5, 4)
    sq = Polygon.rectangle(2.0, 2.0, center=(4.5, 5.0))
    assert distance(ego, sq) == pytest.approx(math.hypot(2.0, 3.0))
    assert distance(ego, Disk(np.array([0.0, 4.0]), 1.0)) == pytest.approx(2.0)
    assert distance(ego, Disk(np.array([4.5, 5.0]), 1.0)) == pytest.approx(4.0)
    assert distance(Disk(np.array([0.0, 0.0]), 1.0), Disk(np.array([3.0, 4.0]), 2.0)) == 2.0
    assert distance(ego, Ellipse.from_axes((6.5, 0.0), (3.0, 1.0))) == pytest.approx(2.0)
    assert distance(ego, Ellipse.from_axes((0.0, 4.0), (3.0, 1.0))) == pytest.approx(2.0)
    e1 = Ellipse.from_axes((0.0, 0.0), (2.0, 1.0))
    assert distance(e1, Ellipse.from_axes((0.0, 5.0), (3.0, 1.5))) == pytest.approx(2.5)
    assert distance(e1, Ellipse.from_axes((7.0, 0.0), (1.0, 3.0), 0.0)) == pytest.approx(4.0)
    assert distance(Disk(np.array([5.0, 0.0]), 1.0), e1) == pytest.approx(2.0)


def test_thin_nearly_parallel_ellipses() -> None:
    """Long thin ellipses stress the GJK + Newton path (large |g''|)."""
    rng = np.random.default_rng(3)
    for _ in range(25):
        a1, a2 = rng.uniform(5.0, 50.0, 2)
        b1, b2 = a1 / rng.uniform(50, 400), a2 / rng.uniform(20, 400)
        ang = rng.uniform(-3, 3)
        n = np.array([-math.sin(ang), math.cos(ang)])
        e1 = Ellipse.from_axes((0.0, 0.0), (a1, b1), ang)
        e2 = Ellipse.from_axes(n * 10.0, (a2, b2), ang + rng.normal() * 1e-3)
        d = distance(e1, e2)
        pa, pb = closest_points(e1, e2)
        gap = 10.0 ** rng.uniform(-8, -1)
        e3 = _shift(e2, -(d - gap) * (pb - pa) / d)
        assert distance(e1, e3) == pytest.approx(gap, abs=1e-9)
        _check_closest(e1, e3, distance(e1, e3))


@SETTINGS
@given(a=polygons(), b=polygons())
def test_numpy_and_python_polygon_kernels_agree(a: Polygon, b: Polygon) -> None:
    d_py = distance(a, b)
    p_py = closest_points(a, b)
    old = polygon_kernels._NUMPY_PAIRS
    polygon_kernels._NUMPY_PAIRS = 0
    try:
        d_np = distance(a, b)
        p_np = closest_points(a, b)
    finally:
        polygon_kernels._NUMPY_PAIRS = old
    assert d_np == pytest.approx(d_py, abs=1e-12)
    assert (d_np == 0.0) == (d_py == 0.0)
    assert abs(float(np.linalg.norm(p_np[0] - p_np[1])) - d_py) <= 1e-9
    assert abs(float(np.linalg.norm(p_py[0] - p_py[1])) - d_py) <= 1e-9


def test_large_polygons_use_numpy_kernel_correctly() -> None:
    big = Polygon.regular(40, 2.0, (0.0, 0.0), 0.01)
    other = Polygon.regular(33, 1.5, (4.0, 0.3), 0.2)
    assert len(big.vertices) * len(other.vertices) > polygon_kernels._NUMPY_PAIRS
    d = distance(big, other)
    brute, excess = _brute(big, other)
    assert d <= brute + 1e-9 and brute - d <= excess
    _check_closest(big, other, d)
    assert distance(big, Polygon.regular(33, 1.5, (2.5, 0.3))) == 0.0


# ---------------------------------------------------------------------------------------------
# rigid motions, point queries, cutoff
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data(), pose=poses)
def test_rigid_motion_preserves_distance(
    ka: str, kb: str, data: st.DataObject, pose: tuple[float, float, float]
) -> None:
    a = data.draw(STRATEGY[ka], label="a")
    b = data.draw(STRATEGY[kb], label="b")
    d = distance(a, b)
    a2, b2 = _move(a, pose), _move(b, pose)
    assert distance(a2, b2) == pytest.approx(d, abs=1e-9)
    if d > 1e-9:
        assert intersects(a2, b2) == intersects(a, b)


@pytest.mark.parametrize("kind", ["polygon", "disk", "ellipse"])
@SETTINGS
@given(data=st.data(), q=st.tuples(st.floats(-8, 8), st.floats(-8, 8)))
def test_point_distance_and_boundary(
    kind: str, data: st.DataObject, q: tuple[float, float]
) -> None:
    s = data.draw(STRATEGY[kind])
    d = point_distance(s, q)
    pts, gap = _samples(s)
    brute = float(np.min(np.linalg.norm(pts - np.asarray(q), axis=1)))
    if s.contains(q):
        assert d == 0.0
    else:
        assert d > 0.0 and d <= brute + 1e-9 and brute - d <= 0.5 * gap + 1e-9
    assert d == pytest.approx(distance(s, Disk(np.asarray(q), 1e-3)) + 1e-3, abs=1e-9) or (
        d <= 1e-3
    )
    outline = boundary(s, 32)
    assert outline.ndim == 2 and outline.shape[1] == 2
    for p in outline:
        assert s.contains(p, tol=1e-9) and point_distance(s, p) <= 1e-9


def test_cutoff_early_exit() -> None:
    ego = Polygon.rectangle(3.0, 2.0)
    far = Disk(np.array([50.0, 0.0]), 1.0)
    near = Disk(np.array([4.0, 0.0]), 1.0)
    lb = distance(ego, far, cutoff=5.0)
    assert 5.0 < lb <= distance(ego, far)
    assert distance(ego, near, cutoff=5.0) == distance(ego, near) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="cutoff"):
        distance(ego, near, cutoff=-1.0)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "exc", "match"),
    [
        (lambda: distance(Disk(np.zeros(2), 1.0), "disk"), TypeError, "Polygon, Disk or Ellipse"),  # type: ignore[arg-type]
        (lambda: point_distance(Disk(np.zeros(2), 1.0), (1.0, 2.0, 3.0)), TypeError, "point"),
    ],
)
def test_bad_query_input_raises(make: object, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        make()  # type: ignore[operator]
