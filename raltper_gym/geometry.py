"""Exact 2-D collision geometry: convex polygons, disks and ellipses.

This module is the collision *ground truth* of the Gymnasium environments and the reference
against which the NMPC planner's constraints are checked.  All lengths are in metres, all
angles in radians, and every shape is a closed convex set in the world (or body) plane.

Shapes
    :class:`Polygon` (convex, stored as counter-clockwise vertices plus the half-space form
    ``{p : A p <= b}`` with unit outward normals), :class:`Disk` and :class:`Ellipse`
    (``{p : (p - c)^T shape^{-1} (p - c) <= 1}``, e.g. the ``kappa``-sigma risk ellipse of a
    Gaussian prediction).

Queries
    :func:`distance` (Euclidean distance between the two *sets*; exactly ``0.0`` when they
    touch or overlap), :func:`intersects`, :func:`closest_points`, :func:`point_distance`,
    :func:`boundary` and :func:`footprint_at`.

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
    apart; :func:`distance` and :func:`intersects` always agree with each other.

Speed
    The hot paths (polygon-polygon and polygon-disk with a handful of vertices, and
    :meth:`Polygon.transformed`) are written in pure Python on cached float tuples, which beats
    numpy for such small inputs; large polygon pairs switch to a vectorised numpy kernel.  Every
    query first compares the distance between the shapes' reference centres with their
    inscribed and circumscribed radii (:attr:`Polygon.bounding_radius` etc.), which decides
    overlap without further work in many cases, and :func:`distance` accepts an optional
    ``cutoff`` beyond which only a cheap lower bound is returned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

__all__ = [
    "Disk",
    "Ellipse",
    "Polygon",
    "Pose",
    "Shape",
    "boundary",
    "closest_points",
    "distance",
    "footprint_at",
    "intersects",
    "point_distance",
    "rotation",
    "wrap_angle",
]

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

_INF = math.inf
_NAN = math.nan
_hypot = math.hypot
_sqrt = math.sqrt

# Relative tolerances (dimensionless) used when validating user input.
_COLLINEAR_RTOL = 1e-12
_DEGENERATE_RTOL = 1e-12
_CONSISTENCY_RTOL = 1e-9
# Pairs of polygons with more than this many vertex-edge pairs use the numpy kernel.
_NUMPY_PAIRS = 80
# GJK (ellipse-ellipse) stops at this relative duality gap; Newton polishing does the rest.
_GJK_REL_GAP = 1e-2


# ---------------------------------------------------------------------------------------------
# input helpers
# ---------------------------------------------------------------------------------------------


def _xy(point: Any, name: str = "point") -> tuple[float, float]:
    """Return ``point`` as two finite floats (metres); raise with a helpful message otherwise."""
    try:
        x, y = point
        fx = float(x)
        fy = float(y)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{name} must be a length-2 sequence or array (x, y) of floats in metres, got {point!r}"
        ) from exc
    if not (math.isfinite(fx) and math.isfinite(fy)):
        raise ValueError(f"{name} must be finite, got ({fx}, {fy}); replace NaN/inf entries")
    return fx, fy


def _pose3(pose: Any) -> tuple[float, float, float]:
    """Return ``pose`` as three finite floats ``(x [m], y [m], theta [rad])``."""
    try:
        x, y, th = pose
        fx = float(x)
        fy = float(y)
        ft = float(th)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            "pose must be a length-3 sequence or array (x [m], y [m], theta [rad]) of floats, "
            f"got {pose!r}"
        ) from exc
    if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(ft)):
        raise ValueError(f"pose must be finite, got ({fx}, {fy}, {ft}); replace NaN/inf entries")
    return fx, fy, ft


def _positive(value: Any, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number, got {value!r}") from exc
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {v}; pass a positive value")
    return v


def _finite_float(value: Any, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr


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


# ---------------------------------------------------------------------------------------------
# Polygon
# ---------------------------------------------------------------------------------------------


def _edges_from_ccw(verts: _Verts) -> _Edges:
    """Unit outward normals, offsets and lengths of the edges of a CCW vertex list."""
    n = len(verts)
    edges: _Edges = []
    for i in range(n):
        x0, y0 = verts[i]
        x1, y1 = verts[i + 1 if i + 1 < n else 0]
        dx = x1 - x0
        dy = y1 - y0
        length = _hypot(dx, dy)
        ax = dy / length
        ay = -dx / length
        # the larger of the two endpoint offsets: both vertices satisfy A p <= b exactly as
        # evaluated in floating point, so a polygon always contains its own corners
        edges.append((ax, ay, max(ax * x0 + ay * y0, ax * x1 + ay * y1), length))
    return edges


def _make_polygon(verts: _Verts, edges: _Edges) -> Polygon:
    """Build a :class:`Polygon` from already validated CCW data without re-validation.

    Only the float tuples are stored; the numpy ``vertices``, ``A`` and ``b`` arrays are
    materialised on first access (see ``Polygon.__getattr__``), which keeps
    :meth:`Polygon.transformed` cheap on the simulation hot path.
    """
    poly = object.__new__(Polygon)
    poly.__dict__["_data"] = (verts, edges)
    return poly


def _clean_ccw(points: np.ndarray) -> _Verts:
    """Validate an ordered vertex array and return a strictly convex CCW vertex list.

    Accepts clockwise or counter-clockwise order, drops repeated points (including a repeated
    closing point) and collinear intermediate points; raises ``ValueError`` if the outline is
    not convex, self-intersecting, degenerate or has fewer than 3 distinct corners.
    """
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(
            f"vertices must have shape (n, 2) with n >= 3, got shape {points.shape}; "
            "pass an ordered list of (x, y) corners in metres"
        )
    if points.shape[0] < 3:
        raise ValueError(f"a polygon needs at least 3 vertices, got {points.shape[0]}")
    if not np.all(np.isfinite(points)):
        raise ValueError("vertices contain NaN or inf; pass finite coordinates in metres")
    span = float(np.max(np.ptp(points, axis=0)))
    scale = max(span, float(np.max(np.abs(points))), 1e-300)
    pts = [(float(x), float(y)) for x, y in points.tolist()]
    # 1. drop repeated consecutive points (cyclically)
    eps = 1e-12 * scale
    dedup: _Verts = []
    for p in pts:
        if not dedup or _hypot(p[0] - dedup[-1][0], p[1] - dedup[-1][1]) > eps:
            dedup.append(p)
    while len(dedup) > 1 and _hypot(dedup[0][0] - dedup[-1][0], dedup[0][1] - dedup[-1][1]) <= eps:
        dedup.pop()
    if len(dedup) < 3:
        raise ValueError("polygon is degenerate: fewer than 3 distinct vertices")
    # 2. orientation from the signed area
    area2 = 0.0
    n = len(dedup)
    for i in range(n):
        x0, y0 = dedup[i]
        x1, y1 = dedup[(i + 1) % n]
        area2 += x0 * y1 - x1 * y0
    if abs(area2) <= _DEGENERATE_RTOL * span * span or span == 0.0:
        raise ValueError("polygon is degenerate (area ~ 0); its vertices must span a 2-D region")
    if area2 < 0.0:
        dedup.reverse()
    # 3. drop collinear points, detect reflex corners and spikes
    changed = True
    verts = dedup
    while changed:
        changed = False
        n = len(verts)
        if n < 3:
            raise ValueError("polygon is degenerate: all vertices are collinear")
        for i in range(n):
            xp, yp = verts[i - 1]
            x0, y0 = verts[i]
            x1, y1 = verts[(i + 1) % n]
            e1x, e1y = x0 - xp, y0 - yp
            e2x, e2y = x1 - x0, y1 - y0
            cross = e1x * e2y - e1y * e2x
            tol = _COLLINEAR_RTOL * _hypot(e1x, e1y) * _hypot(e2x, e2y)
            if abs(cross) <= tol:
                if e1x * e2x + e1y * e2y < 0.0:
                    raise ValueError(
                        "vertices are not convex (the outline doubles back on itself at "
                        f"vertex {verts[i]}); pass the corners of a convex polygon in order"
                    )
                del verts[i]
                changed = True
                break
            if cross < 0.0:
                raise ValueError(
                    f"vertices are not convex (reflex corner at {verts[i]}); pass the corners "
                    "of a convex polygon in boundary order, or take their convex hull first"
                )
    # 4. a polygon with only left turns may still wind more than once (e.g. a pentagram)
    n = len(verts)
    turning = 0.0
    for i in range(n):
        xp, yp = verts[i - 1]
        x0, y0 = verts[i]
        x1, y1 = verts[(i + 1) % n]
        e1x, e1y = x0 - xp, y0 - yp
        e2x, e2y = x1 - x0, y1 - y0
        turning += math.atan2(e1x * e2y - e1y * e2x, e1x * e2x + e1y * e2y)
    if abs(turning - 2.0 * math.pi) > 1e-6:
        raise ValueError(
            "vertices are not convex (the outline winds around more than once / "
            "self-intersects); pass the corners of a convex polygon in boundary order"
        )
    return verts


def _convex_hull(points: list[tuple[float, float]]) -> _Verts:
    """Andrew's monotone chain; returns the strictly convex hull in CCW order."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: _Verts = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    upper: _Verts = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


@dataclass(frozen=True, eq=False)
class Polygon:
    """A closed convex polygon ``{p : A p <= b}``.

    Attributes:
        vertices: ``(n, 2)`` corners in metres, counter-clockwise, strictly convex, ``n >= 3``.
        A: ``(n, 2)`` unit outward normals; row ``i`` belongs to edge ``i`` running from vertex
            ``i`` to vertex ``i + 1`` (cyclically).
        b: ``(n,)`` offsets in metres, ``b[i] = A[i] . vertices[i] = A[i] . vertices[i + 1]``
            (the larger of the two as evaluated in floating point, so that every vertex passes
            ``A p <= b``).

    Build polygons with :meth:`from_vertices`, :meth:`from_halfspaces`, :meth:`rectangle` or
    :meth:`regular`; the plain constructor validates that the three arrays are consistent.
    Arrays are stored read-only.
    """

    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        try:
            V = np.array(self.vertices, dtype=float)
            A = np.array(self.A, dtype=float)
            b = np.array(self.b, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                "Polygon(vertices, A, b) needs numeric arrays of shapes (n, 2), (n, 2), (n,); "
                "use Polygon.from_vertices(...) to build one from corners"
            ) from exc
        n = V.shape[0] if V.ndim == 2 else -1
        if V.ndim != 2 or V.shape[1] != 2 or n < 3 or A.shape != (n, 2) or b.shape != (n,):
            raise ValueError(
                f"Polygon arrays must have shapes (n, 2), (n, 2), (n,) with n >= 3, got "
                f"{V.shape}, {A.shape}, {b.shape}; use Polygon.from_vertices(...)"
            )
        if not (np.all(np.isfinite(V)) and np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise ValueError("Polygon arrays contain NaN or inf; pass finite values")
        verts = _clean_ccw(V)
        if len(verts) != n or not np.allclose(np.array(verts), V, rtol=0.0, atol=0.0):
            raise ValueError(
                "Polygon vertices must be strictly convex and counter-clockwise without "
                "repeated or collinear points; use Polygon.from_vertices(...) to normalise them"
            )
        edges = _edges_from_ccw(verts)
        ref = np.array([(e[0], e[1]) for e in edges])
        scale = max(float(np.max(np.abs(V))), float(np.max(np.ptp(V, axis=0))))
        if not np.allclose(A, ref, rtol=0.0, atol=_CONSISTENCY_RTOL):
            raise ValueError(
                "Polygon.A must hold the unit outward normals of the edges (row i for the edge "
                "from vertex i to vertex i+1); use Polygon.from_vertices(...) to compute them"
            )
        if not np.allclose(b, np.sum(A * V, axis=1), rtol=0.0, atol=_CONSISTENCY_RTOL * scale):
            raise ValueError("Polygon.b must equal A[i] . vertices[i]; use from_vertices(...)")
        self.__dict__.update(
            vertices=_readonly(V),
            A=_readonly(A),
            b=_readonly(b),
            _data=(
                verts,
                [
                    (ax, ay, bi, e[3])
                    for (ax, ay), bi, e in zip(A.tolist(), b.tolist(), edges, strict=True)
                ],
            ),
        )

    if not TYPE_CHECKING:

        def __getattr__(self, name: str) -> Any:
            # Lazily materialise the read-only arrays of polygons built by _make_polygon.
            if name in ("vertices", "A", "b"):
                d = self.__dict__
                data = d.get("_data")
                if data is not None:
                    verts, edges = data
                    d["vertices"] = _readonly(np.array(verts, dtype=float))
                    d["A"] = _readonly(np.array([(e[0], e[1]) for e in edges], dtype=float))
                    d["b"] = _readonly(np.array([e[2] for e in edges], dtype=float))
                    return d[name]
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # -- construction -------------------------------------------------------------------------

    @classmethod
    def from_vertices(cls, vertices: Sequence[Sequence[float]] | np.ndarray) -> Polygon:
        """Build a convex polygon from its corners (metres) in CW or CCW boundary order.

        Repeated points (including a closing point equal to the first) and collinear
        intermediate points are dropped.  Raises ``ValueError`` for fewer than 3 distinct
        corners, NaN/inf, zero area, or a non-convex / self-intersecting outline.
        """
        try:
            pts = np.asarray(vertices, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                "vertices must be an (n, 2) array-like of floats (metres), got "
                f"{type(vertices).__name__}"
            ) from exc
        verts = _clean_ccw(pts)
        return _make_polygon(verts, _edges_from_ccw(verts))

    @classmethod
    def from_halfspaces(
        cls, A: Sequence[Sequence[float]] | np.ndarray, b: Sequence[float] | np.ndarray
    ) -> Polygon:
        """Build the polygon ``{p : A p <= b}`` (``A`` is ``(m, 2)``, ``b`` is ``(m,)`` in metres
        times the row norm).  Rows need not be normalised; redundant rows are dropped.

        Raises ``ValueError`` if the intersection is unbounded, empty or has zero area.
        """
        try:
            Am = np.asarray(A, dtype=float)
            bm = np.asarray(b, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError("A and b must be numeric arrays of shapes (m, 2) and (m,)") from exc
        if Am.ndim != 2 or Am.shape[1] != 2 or bm.shape != (Am.shape[0],):
            raise ValueError(
                f"A must have shape (m, 2) and b shape (m,), got {Am.shape} and {bm.shape}"
            )
        if not (np.all(np.isfinite(Am)) and np.all(np.isfinite(bm))):
            raise ValueError("A and b contain NaN or inf; pass finite values")
        norms = np.hypot(Am[:, 0], Am[:, 1])
        zero = norms <= 1e-300
        if np.any(zero & (bm < 0.0)):
            raise ValueError("half-spaces are infeasible (a zero row of A with b < 0): empty set")
        Am = Am[~zero] / norms[~zero, None]
        bm = bm[~zero] / norms[~zero]
        m = Am.shape[0]
        if m < 3:
            raise ValueError(
                "at least 3 half-spaces with non-zero normals are needed for a bounded polygon"
            )
        angles = np.sort(np.arctan2(Am[:, 1], Am[:, 0]))
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * np.pi]))
        if float(np.max(gaps)) >= np.pi - 1e-12:
            raise ValueError(
                "half-spaces do not bound a polygon (their normals leave a gap >= pi); "
                "add constraints that close the region"
            )
        i, j = np.triu_indices(m, k=1)
        det = Am[i, 0] * Am[j, 1] - Am[i, 1] * Am[j, 0]
        ok = np.abs(det) > 1e-12
        i, j, det = i[ok], j[ok], det[ok]
        px = (bm[i] * Am[j, 1] - bm[j] * Am[i, 1]) / det
        py = (Am[i, 0] * bm[j] - Am[j, 0] * bm[i]) / det
        cand = np.stack([px, py], axis=1)
        scale = 1.0 + float(np.max(np.abs(cand))) if cand.size else 1.0
        feasible = np.all(cand @ Am.T - bm[None, :] <= 1e-9 * scale, axis=1)
        pts = [(float(x), float(y)) for x, y in cand[feasible].tolist()]
        hull = _convex_hull(pts)
        if len(hull) < 3:
            raise ValueError("half-spaces are empty or degenerate (no 2-D intersection)")
        return cls.from_vertices(hull)

    @classmethod
    def rectangle(
        cls,
        length: float,
        width: float,
        center: PointLike = (0.0, 0.0),
        heading: float = 0.0,
    ) -> Polygon:
        """Rectangle of ``length`` (m, along ``heading`` rad) by ``width`` (m) about ``center``.

        For ``center = (0, 0)`` and ``heading = 0`` the rows are exactly
        ``A = [[1, 0], [0, 1], [-1, 0], [0, -1]]``, ``b = [length/2, width/2, length/2, width/2]``.
        """
        half_l = 0.5 * _positive(length, "length")
        half_w = 0.5 * _positive(width, "width")
        cx, cy = _xy(center, "center")
        th = _finite_float(heading, "heading")
        c = math.cos(th)
        s = math.sin(th)
        normals = [(c + 0.0, s + 0.0), (0.0 - s, c + 0.0), (0.0 - c, 0.0 - s), (s + 0.0, 0.0 - c)]
        lengths = [2.0 * half_w, 2.0 * half_l, 2.0 * half_w, 2.0 * half_l]
        local = [(half_l, -half_w), (half_l, half_w), (-half_l, half_w), (-half_l, -half_w)]
        verts = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in local]
        edges = []
        for i, ((ax, ay), ln) in enumerate(zip(normals, lengths, strict=True)):
            x0, y0 = verts[i]
            x1, y1 = verts[(i + 1) % 4]
            edges.append((ax, ay, max(ax * x0 + ay * y0, ax * x1 + ay * y1), ln))
        return _make_polygon(verts, edges)

    @classmethod
    def regular(
        cls,
        n: int,
        circumradius: float,
        center: PointLike = (0.0, 0.0),
        heading: float = 0.0,
    ) -> Polygon:
        """Regular ``n``-gon with vertex ``k`` at ``center + R (cos, sin)(heading + 2 pi k / n)``.

        ``circumradius`` R in metres, ``heading`` in radians (direction of the first vertex).
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"n must be an integer >= 3, got {n!r}")
        if n < 3:
            raise ValueError(f"a regular polygon needs n >= 3 vertices, got {n}")
        radius = _positive(circumradius, "circumradius")
        cx, cy = _xy(center, "center")
        th = _finite_float(heading, "heading")
        step = 2.0 * math.pi / int(n)
        verts = [
            (cx + radius * math.cos(th + k * step), cy + radius * math.sin(th + k * step))
            for k in range(int(n))
        ]
        return _make_polygon(verts, _edges_from_ccw(verts))

    # -- cached data --------------------------------------------------------------------------

    @cached_property
    def _data(self) -> tuple[_Verts, _Edges]:  # pragma: no cover - always pre-populated
        verts = [(float(x), float(y)) for x, y in self.vertices.tolist()]
        edges = [
            (ax, ay, bi, e[3])
            for (ax, ay), bi, e in zip(
                self.A.tolist(), self.b.tolist(), _edges_from_ccw(verts), strict=True
            )
        ]
        return verts, edges

    @cached_property
    def _area_centroid(self) -> tuple[float, float, float]:
        verts = self._data[0]
        n = len(verts)
        x0, y0 = verts[0]  # shift for accuracy far from the origin
        a2 = cx = cy = 0.0
        for i in range(1, n - 1):
            x1, y1 = verts[i][0] - x0, verts[i][1] - y0
            x2, y2 = verts[i + 1][0] - x0, verts[i + 1][1] - y0
            cr = x1 * y2 - x2 * y1
            a2 += cr
            cx += cr * (x1 + x2)
            cy += cr * (y1 + y2)
        return 0.5 * a2, x0 + cx / (3.0 * a2), y0 + cy / (3.0 * a2)

    @cached_property
    def _bounds(self) -> _Bounds:
        _, cx, cy = self._area_centroid
        verts, edges = self._data
        r_out = max(_hypot(x - cx, y - cy) for x, y in verts)
        r_in = min(b - ax * cx - ay * cy for ax, ay, b, _ in edges)
        return cx, cy, r_out, r_in

    # -- geometry -----------------------------------------------------------------------------

    @property
    def area(self) -> float:
        """Area in square metres."""
        return self._area_centroid[0]

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid ``(2,)`` in metres."""
        b = self._bounds
        return np.array([b[0], b[1]])

    @property
    def bounding_radius(self) -> float:
        """Circumscribed radius about the centroid in metres (= ``circumradius()``)."""
        return self._bounds[2]

    def circumradius(self, about: PointLike | None = None) -> float:
        """Largest distance (m) from ``about`` (default: the centroid) to a vertex."""
        if about is None:
            return self._bounds[2]
        px, py = _xy(about, "about")
        return max(_hypot(x - px, y - py) for x, y in self._data[0])

    def inradius(self, about: PointLike | None = None) -> float:
        """Smallest distance (m) from ``about`` (default: the centroid) to an edge line.

        This is the radius of the largest disk about ``about`` inside the polygon; ``about``
        must lie inside the polygon (``ValueError`` otherwise).
        """
        if about is None:
            return self._bounds[3]
        px, py = _xy(about, "about")
        r = min(b - ax * px - ay * py for ax, ay, b, _ in self._data[1])
        if r < 0.0:
            raise ValueError(
                f"about={px, py} lies outside the polygon; inradius needs an interior point"
            )
        return r

    def contains(self, point: PointLike, tol: float = 0.0) -> bool:
        """True if ``point`` (m) satisfies ``A p <= b + tol`` (``tol`` in metres)."""
        px, py = _xy(point)
        for ax, ay, b, _ in self._data[1]:
            if ax * px + ay * py - b > tol:
                return False
        return True

    def transformed(self, pose: Pose) -> Polygon:
        """Map body-frame coordinates to the world: rotate about the ORIGIN by ``theta`` (rad),
        then translate by ``(x, y)`` (m).  ``pose = (x, y, theta)``."""
        x, y, th = _pose3(pose)
        c = math.cos(th)
        s = math.sin(th)
        verts0, edges0 = self._data
        verts = [(c * vx - s * vy + x, s * vx + c * vy + y) for vx, vy in verts0]
        edges: _Edges = []
        # edge i runs from verts[i] to verts[i + 1]
        for (ax0, ay0, _, ln), (x0, y0), (x1, y1) in zip(
            edges0, verts, verts[1:] + verts[:1], strict=True
        ):
            ax = c * ax0 - s * ay0
            ay = s * ax0 + c * ay0
            b0 = ax * x0 + ay * y0
            b1 = ax * x1 + ay * y1
            edges.append((ax, ay, b0 if b0 > b1 else b1, ln))
        poly = _make_polygon(verts, edges)
        # rigid motions preserve area, radii; move the centroid along
        area, gx, gy = self._area_centroid
        bx, by, r_out, r_in = self._bounds
        d = poly.__dict__
        d["_area_centroid"] = (area, c * gx - s * gy + x, s * gx + c * gy + y)
        d["_bounds"] = (c * bx - s * by + x, s * bx + c * by + y, r_out, r_in)
        return poly


# ---------------------------------------------------------------------------------------------
# Disk
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Disk:
    """Closed disk ``{p : |p - center| <= radius}``; ``center`` ``(2,)`` and ``radius`` > 0 in m."""

    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        cx, cy = _xy(self.center, "center")
        r = _positive(self.radius, "radius")
        self.__dict__.update(center=_readonly(np.array([cx, cy])), radius=r, _bounds=(cx, cy, r, r))

    @cached_property
    def _bounds(self) -> _Bounds:  # pragma: no cover - pre-populated in __post_init__
        return float(self.center[0]), float(self.center[1]), self.radius, self.radius

    @property
    def bounding_radius(self) -> float:
        """Circumscribed radius about the centre in metres (the radius)."""
        return self.radius

    def contains(self, point: PointLike, tol: float = 0.0) -> bool:
        """True if ``point`` (m) is within ``radius + tol`` (m) of the centre."""
        px, py = _xy(point)
        cx, cy, r, _ = self._bounds
        return _hypot(px - cx, py - cy) <= r + tol

    def transformed(self, pose: Pose) -> Disk:
        """Rotate about the origin by ``theta`` (rad), then translate by ``(x, y)`` (m)."""
        x, y, th = _pose3(pose)
        cx, cy, r, _ = self._bounds
        c = math.cos(th)
        s = math.sin(th)
        return Disk(np.array([c * cx - s * cy + x, s * cx + c * cy + y]), r)


# ---------------------------------------------------------------------------------------------
# Ellipse
# ---------------------------------------------------------------------------------------------


def _ellipse_params(cx: float, cy: float, S: np.ndarray) -> tuple[float, ...]:
    """Validate an SPD shape matrix and return the cached ellipse parameters

    ``(cx, cy, S11, S12, S22, Q11, Q12, Q22, a, b, cos phi, sin phi, det S, phi)`` with
    ``Q = S^{-1}`` (1/m^2), semi-axes ``a >= b`` (m) and major-axis angle ``phi`` (rad).
    """
    s11, s12, s21, s22 = (float(v) for v in S.ravel())
    scale = max(abs(s11), abs(s22), abs(s12), abs(s21))
    if abs(s12 - s21) > 1e-9 * scale:
        raise ValueError(
            f"shape must be symmetric, got off-diagonals {s12} and {s21}; pass (S + S.T) / 2"
        )
    s12 = 0.5 * (s12 + s21)
    mean = 0.5 * (s11 + s22)
    rad = _hypot(0.5 * (s11 - s22), s12)
    lam1 = mean + rad
    det = s11 * s22 - s12 * s12
    if not (s11 > 0.0 and s22 > 0.0 and lam1 > 0.0 and det > 1e-14 * lam1 * lam1):
        raise ValueError(
            "shape must be symmetric positive definite (both eigenvalues > 0, condition "
            f"number < 1e14), got [[{s11}, {s12}], [{s12}, {s22}]]"
        )
    a = _sqrt(lam1)
    b = min(_sqrt(det / lam1), a)  # round-off must not break a >= b for circles
    phi = 0.5 * math.atan2(2.0 * s12 + 0.0, s11 - s22)  # + 0.0 maps -0.0 to +0.0
    if phi <= -0.5 * math.pi:
        phi += math.pi
    return (
        cx, cy, s11, s12, s22, s22 / det, -s12 / det, s11 / det,
        a, b, math.cos(phi), math.sin(phi), det, phi,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class Ellipse:
    """Closed ellipse ``{p : (p - center)^T shape^{-1} (p - center) <= 1}``.

    Attributes:
        center: ``(2,)`` centre in metres.
        shape: ``(2, 2)`` symmetric positive definite matrix in m^2; its eigenvalues are the
            squared semi-axes.
    """

    center: np.ndarray
    shape: np.ndarray

    def __post_init__(self) -> None:
        cx, cy = _xy(self.center, "center")
        try:
            S = np.array(self.shape, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError("shape must be a numeric (2, 2) array (m^2)") from exc
        if S.shape != (2, 2):
            raise ValueError(f"shape must be a (2, 2) matrix, got shape {S.shape}")
        if not np.all(np.isfinite(S)):
            raise ValueError("shape contains NaN or inf; pass a finite SPD matrix")
        params = _ellipse_params(cx, cy, S)
        s11, s12, s22 = params[2], params[3], params[4]
        self.__dict__.update(
            center=_readonly(np.array([cx, cy])),
            shape=_readonly(np.array([[s11, s12], [s12, s22]])),
            _p=params,
            _bounds=(cx, cy, params[8], params[9]),
        )

    @cached_property
    def _p(self) -> tuple[float, ...]:  # pragma: no cover - pre-populated in __post_init__
        return _ellipse_params(float(self.center[0]), float(self.center[1]), self.shape)

    @cached_property
    def _bounds(self) -> _Bounds:  # pragma: no cover - pre-populated in __post_init__
        p = self._p
        return p[0], p[1], p[8], p[9]

    @classmethod
    def from_axes(
        cls, center: PointLike, semi_axes: Sequence[float] | np.ndarray, angle: float = 0.0
    ) -> Ellipse:
        """Ellipse with semi-axes ``(a, b)`` > 0 (m); ``a`` lies along ``angle`` (rad)."""
        try:
            sa, sb = semi_axes
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"semi_axes must be a pair (a, b) in metres, got {semi_axes!r}"
            ) from exc
        a = _positive(sa, "semi_axes[0]")
        b = _positive(sb, "semi_axes[1]")
        th = _finite_float(angle, "angle")
        c = math.cos(th)
        s = math.sin(th)
        a2 = a * a
        b2 = b * b
        S = np.array(
            [
                [c * c * a2 + s * s * b2, c * s * (a2 - b2)],
                [c * s * (a2 - b2), s * s * a2 + c * c * b2],
            ]
        )
        return cls(np.asarray(center, dtype=float), S)

    @classmethod
    def from_gaussian(
        cls, mean: PointLike, cov: Sequence[Sequence[float]] | np.ndarray, kappa: float
    ) -> Ellipse:
        """Risk ellipse of a Gaussian: ``shape = kappa**2 * cov`` about ``mean``.

        ``mean`` in m, ``cov`` (2, 2) SPD in m^2, ``kappa`` > 0 (dimensionless, number of
        standard deviations).
        """
        k = _positive(kappa, "kappa")
        try:
            C = np.asarray(cov, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError("cov must be a numeric (2, 2) array (m^2)") from exc
        return cls(np.asarray(mean, dtype=float), (k * k) * C)

    @property
    def semi_axes(self) -> np.ndarray:
        """Semi-axes ``(a, b)`` in metres, descending."""
        p = self._p
        return np.array([p[8], p[9]])

    @property
    def angle(self) -> float:
        """Angle of the major axis in radians, in ``(-pi/2, pi/2]``."""
        return self._p[13]

    @property
    def bounding_radius(self) -> float:
        """Circumscribed radius about the centre in metres (the major semi-axis)."""
        return self._p[8]

    def contains(self, point: PointLike, tol: float = 0.0) -> bool:
        """True if ``point`` (m) is inside, or within ``tol`` metres of, the ellipse
        (i.e. ``point_distance(self, point) <= tol``)."""
        px, py = _xy(point)
        p = self._p
        dx = px - p[0]
        dy = py - p[1]
        if dx * (p[5] * dx + p[6] * dy) + dy * (p[6] * dx + p[7] * dy) <= 1.0:
            return True
        return _pt_ellipse(p, px, py)[0] <= tol  # consistent with point_distance

    def transformed(self, pose: Pose) -> Ellipse:
        """Rotate about the origin by ``theta`` (rad), then translate by ``(x, y)`` (m)."""
        x, y, th = _pose3(pose)
        R = rotation(th)
        c = R @ self.center + np.array([x, y])
        return Ellipse(c, R @ self.shape @ R.T)


Shape: TypeAlias = Polygon | Disk | Ellipse
"""Any of the convex shapes handled by :func:`distance`."""


# ---------------------------------------------------------------------------------------------
# point queries
# ---------------------------------------------------------------------------------------------


def _poly_point(P: Polygon, px: float, py: float) -> tuple[float, float, float]:
    """Distance (m) from ``(px, py)`` to polygon ``P`` and the closest point of ``P``."""
    verts, edges = P._data
    n = len(verts)
    best = _INF
    qx = qy = _NAN
    inside = True
    i = 0
    for ax, ay, b, ln in edges:
        d = ax * px + ay * py - b
        if d > 0.0:
            inside = False
            if d < best:
                x0, y0 = verts[i]
                s = (py - y0) * ax - (px - x0) * ay
                if s <= 0.0:
                    dist = _hypot(px - x0, py - y0)
                    cx, cy = x0, y0
                elif s >= ln:
                    cx, cy = verts[i + 1 if i + 1 < n else 0]
                    dist = _hypot(px - cx, py - cy)
                else:
                    dist = d
                    cx = px - d * ax
                    cy = py - d * ay
                if dist < best:
                    best = dist
                    qx = cx
                    qy = cy
        i += 1
    if inside:
        return 0.0, px, py
    return best, qx, qy


def _pt_ellipse(p: tuple[float, ...], px: float, py: float) -> tuple[float, float, float]:
    """Distance (m) from ``(px, py)`` to the ellipse with parameters ``p`` and its closest point.

    In the principal frame the closest point of an outside point ``(u, v)`` is
    ``(a^2 u / (t + a^2), b^2 v / (t + b^2))`` where ``t > 0`` is the unique root of
    ``F(t) = (a u / (t + a^2))^2 + (b v / (t + b^2))^2 - 1``.  ``F`` is convex and decreasing,
    so Newton started left of the root (at ``max(0, a|u| - a^2, b|v| - b^2)``) converges
    monotonically.
    """
    cx, cy = p[0], p[1]
    a, b, cp, sp = p[8], p[9], p[10], p[11]
    dx = px - cx
    dy = py - cy
    u = cp * dx + sp * dy
    v = cp * dy - sp * dx
    au = a * abs(u)
    bv = b * abs(v)
    a2 = a * a
    b2 = b * b
    if dx * (p[5] * dx + p[6] * dy) + dy * (p[6] * dx + p[7] * dy) <= 1.0:  # same test as contains
        return 0.0, px, py
    t = max(0.0, au - a2, bv - b2)
    for _ in range(100):
        ta = t + a2
        tb = t + b2
        ra = au / ta
        rb = bv / tb
        f = ra * ra + rb * rb - 1.0
        if f <= 0.0:
            break
        dt = f / (2.0 * (ra * ra / ta + rb * rb / tb))
        t += dt
        if dt <= 1e-15 * t:
            break
    ta = t + a2
    tb = t + b2
    x0 = a2 * u / ta
    y0 = b2 * v / tb
    dist = t * _hypot(u / ta, v / tb)
    return dist, cx + cp * x0 - sp * y0, cy + sp * x0 + cp * y0


# ---------------------------------------------------------------------------------------------
# pair kernels.  Each returns (distance, ax, ay, bx, by): the distance in metres and a point of
# the first and of the second shape realising it (a common point when they intersect).
# ---------------------------------------------------------------------------------------------

_Result: TypeAlias = tuple[float, float, float, float, float]


def _pp_sat(P: Polygon, Q: Polygon) -> bool:
    """True if the two convex polygons are separated (separating-axis theorem)."""
    vp, ep = P._data
    vq, eq = Q._data
    for ax, ay, b, _ in ep:
        for qx, qy in vq:
            if ax * qx + ay * qy <= b:
                break
        else:
            return True
    for ax, ay, b, _ in eq:
        for qx, qy in vp:
            if ax * qx + ay * qy <= b:
                break
        else:
            return True
    return False


def _pp_scan(vp: _Verts, ep: _Edges, vq: _Verts, best: float) -> tuple[bool, float, int, int]:
    """Edges of P against vertices of Q: (separating axis found, best distance, edge, vertex)."""
    sep = False
    n = len(vp)
    bi = bj = -1
    i = 0
    for ax, ay, b, ln in ep:
        dmin = _INF
        j = 0
        for qx, qy in vq:
            d = ax * qx + ay * qy - b
            if d < dmin:
                dmin = d
            if 0.0 < d < best:
                x0, y0 = vp[i]
                s = (qy - y0) * ax - (qx - x0) * ay
                if s < 0.0:
                    d = _hypot(qx - x0, qy - y0)
                elif s > ln:
                    x1, y1 = vp[i + 1 if i + 1 < n else 0]
                    d = _hypot(qx - x1, qy - y1)
                if d < best:
                    best = d
                    bi = i
                    bj = j
            j += 1
        if dmin > 0.0:
            sep = True
        i += 1
    return sep, best, bi, bj


def _closest_on_edge(P: Polygon, i: int, qx: float, qy: float) -> tuple[float, float]:
    verts, edges = P._data
    ax, ay, _, ln = edges[i]
    x0, y0 = verts[i]
    s = (qy - y0) * ax - (qx - x0) * ay
    s = min(max(s, 0.0), ln)
    return x0 - s * ay, y0 + s * ax


def _pp_common_point(P: Polygon, Q: Polygon) -> tuple[float, float] | None:
    """A point of P ∩ Q (Sutherland-Hodgman clip of P by Q), or None if the clip is empty."""
    poly = list(P._data[0])
    for ax, ay, b, _ in Q._data[1]:
        if not poly:
            break
        out: _Verts = []
        n = len(poly)
        for k in range(n):
            x0, y0 = poly[k - 1]
            x1, y1 = poly[k]
            d0 = ax * x0 + ay * y0 - b
            d1 = ax * x1 + ay * y1 - b
            if d1 <= 0.0:
                if d0 > 0.0:
                    t = d0 / (d0 - d1)
                    out.append((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))
                out.append((x1, y1))
            elif d0 <= 0.0:
                t = d0 / (d0 - d1)
                out.append((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))
        poly = out
    if not poly:
        return None
    m = len(poly)
    return sum(p[0] for p in poly) / m, sum(p[1] for p in poly) / m


def _pp_numpy(P: Polygon, Q: Polygon) -> tuple[bool, float, float, float, float, float]:
    """Kernel for large polygons: ``(separated, distance, px, py, qx, qy)``.

    The signed edge-line distances of all vertices come from two matrix products; they give
    the separating-axis test and, per vertex, a lower bound ``max_i (a_i . q - b_i)`` on its
    distance to the other polygon.  Exact vertex-to-polygon distances are then evaluated in
    order of increasing lower bound until the bound exceeds the best distance found.
    """
    D1 = P.A @ Q.vertices.T - P.b[:, None]  # edges of P x vertices of Q, m
    D2 = Q.A @ P.vertices.T - Q.b[:, None]
    lb1 = D1.max(axis=0)
    lb2 = D2.max(axis=0)
    if not (np.any(D1.min(axis=1) > 0.0) or np.any(D2.min(axis=1) > 0.0)):
        return False, 0.0, _NAN, _NAN, _NAN, _NAN
    best = _INF
    res = (_NAN, _NAN, _NAN, _NAN)
    lbs = np.concatenate([lb1, lb2])
    nq = lb1.shape[0]
    vq = Q._data[0]
    vp = P._data[0]
    for k in np.argsort(lbs).tolist():
        if lbs[k] >= best:
            break
        if k < nq:
            qx, qy = vq[k]
            d, px, py = _poly_point(P, qx, qy)
        else:
            px, py = vp[k - nq]
            d, qx, qy = _poly_point(Q, px, py)
        if d < best:
            best = d
            res = (px, py, qx, qy)
    return True, best, res[0], res[1], res[2], res[3]


def _pp(P: Polygon, Q: Polygon, points: bool) -> _Result:
    vp, ep = P._data
    vq, eq = Q._data
    if len(vp) * len(vq) > _NUMPY_PAIRS:
        sep, best, px, py, qx, qy = _pp_numpy(P, Q)
        if sep:
            return best, px, py, qx, qy
    else:
        sep1, best1, i1, j1 = _pp_scan(vp, ep, vq, _INF)
        sep2, best, i2, j2 = _pp_scan(vq, eq, vp, best1)
        sep = sep1 or sep2
    if not sep:
        if not points:
            return 0.0, _NAN, _NAN, _NAN, _NAN
        common = _pp_common_point(P, Q)
        if common is None:  # touching within round-off: report the nearest vertex pair
            common = _pp_touch_point(P, Q)
        return 0.0, common[0], common[1], common[0], common[1]
    if not points:
        return best, _NAN, _NAN, _NAN, _NAN
    if i2 < 0:  # vertex j1 of Q against edge i1 of P
        qx, qy = vq[j1]
        px, py = _closest_on_edge(P, i1, qx, qy)
    else:  # vertex j2 of P against edge i2 of Q
        px, py = vp[j2]
        qx, qy = _closest_on_edge(Q, i2, px, py)
    return best, px, py, qx, qy


def _pp_touch_point(P: Polygon, Q: Polygon) -> tuple[float, float]:
    best = _INF
    pt = P._data[0][0]
    for x, y in Q._data[0]:
        d, cx, cy = _poly_point(P, x, y)
        if d < best:
            best, pt = d, (0.5 * (x + cx), 0.5 * (y + cy))
    for x, y in P._data[0]:
        d, cx, cy = _poly_point(Q, x, y)
        if d < best:
            best, pt = d, (0.5 * (x + cx), 0.5 * (y + cy))
    return pt


def _pd(P: Polygon, D: Disk, points: bool) -> _Result:
    cx, cy, r, _ = D._bounds
    d, qx, qy = _poly_point(P, cx, cy)
    if d <= r:
        return 0.0, qx, qy, qx, qy
    k = r / d
    return d - r, qx, qy, cx + k * (qx - cx), cy + k * (qy - cy)


def _dd(D1: Disk, D2: Disk, points: bool) -> _Result:
    x1, y1, r1, _ = D1._bounds
    x2, y2, r2, _ = D2._bounds
    dx = x2 - x1
    dy = y2 - y1
    dc = _hypot(dx, dy)
    if dc <= r1 + r2:
        if dc == 0.0:
            return 0.0, x1, y1, x1, y1
        s = 0.5 * (max(0.0, dc - r2) + min(r1, dc)) / dc
        px = x1 + s * dx
        py = y1 + s * dy
        return 0.0, px, py, px, py
    k1 = r1 / dc
    k2 = r2 / dc
    return dc - r1 - r2, x1 + k1 * dx, y1 + k1 * dy, x2 - k2 * dx, y2 - k2 * dy


def _de(D: Disk, E: Ellipse, points: bool) -> _Result:
    cx, cy, r, _ = D._bounds
    d, qx, qy = _pt_ellipse(E._p, cx, cy)
    if d <= r:
        return 0.0, qx, qy, qx, qy
    k = r / d
    return d - r, cx + k * (qx - cx), cy + k * (qy - cy), qx, qy


def _pe_overlap(P: Polygon, p: tuple[float, ...]) -> tuple[float, float] | None:
    """A common point of polygon ``P`` and the ellipse ``p``, or None if they are disjoint.

    Exact test: the ellipse centre lies in ``P``, or some edge attains a quadratic-form value
    ``(q - c)^T S^{-1} (q - c) <= 1`` (minimised over the edge in closed form).
    """
    cx, cy = p[0], p[1]
    q11, q12, q22 = p[5], p[6], p[7]
    verts, edges = P._data
    inside = True
    for ax, ay, b, _ in edges:
        if ax * cx + ay * cy > b:
            inside = False
            break
    if inside:
        return cx, cy
    n = len(verts)
    for i in range(n):
        x0, y0 = verts[i]
        x1, y1 = verts[i + 1 if i + 1 < n else 0]
        wx = x0 - cx
        wy = y0 - cy
        ex = x1 - x0
        ey = y1 - y0
        qex = q11 * ex + q12 * ey
        qey = q12 * ex + q22 * ey
        s = -(wx * qex + wy * qey) / (ex * qex + ey * qey)
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        zx = wx + s * ex
        zy = wy + s * ey
        if zx * (q11 * zx + q12 * zy) + zy * (q12 * zx + q22 * zy) <= 1.0:
            return cx + zx, cy + zy
    return None


def _pe(P: Polygon, E: Ellipse, points: bool) -> _Result:
    """Polygon-ellipse distance, exact (see the module docstring)."""
    p = E._p
    common = _pe_overlap(P, p)
    if common is not None:
        return 0.0, common[0], common[1], common[0], common[1]
    cx, cy, s11, s12, s22, q11, q12, q22, a_major, b_minor = p[:10]
    verts, edges = P._data
    best = _INF
    lower = 0.0
    res = (_NAN, _NAN, _NAN, _NAN)
    # edge interiors: the ellipse point nearest to edge i's line is its support point in -a_i
    i = 0
    for ax, ay, b, ln in edges:
        sax = s11 * ax + s12 * ay
        say = s12 * ax + s22 * ay
        sig = _sqrt(ax * sax + ay * say)
        gap = ax * cx + ay * cy - sig - b
        if gap > lower:
            lower = gap
        if 0.0 < gap < best:
            ex = cx - sax / sig
            ey = cy - say / sig
            x0, y0 = verts[i]
            s = (ey - y0) * ax - (ex - x0) * ay
            if 0.0 <= s <= ln:
                best = gap
                res = (x0 - s * ay, y0 + s * ax, ex, ey)
        i += 1
    # vertices: exact point-to-ellipse distance, skipped when a lower bound already loses
    for vx, vy in verts:
        if best <= lower:
            break
        wx = vx - cx
        wy = vy - cy
        qf = wx * (q11 * wx + q12 * wy) + wy * (q12 * wx + q22 * wy)
        lb = max(_hypot(wx, wy) - a_major, b_minor * (_sqrt(qf) - 1.0))
        if lb >= best:
            continue
        d, ex, ey = _pt_ellipse(p, vx, vy)
        if d < best:
            best = d
            res = (vx, vy, ex, ey)
    return best, res[0], res[1], res[2], res[3]


def _support(p: tuple[float, ...], ux: float, uy: float) -> tuple[float, float]:
    """Point of the ellipse ``p`` maximising ``u . x`` (``u`` need not be normalised)."""
    sx = p[2] * ux + p[3] * uy
    sy = p[3] * ux + p[4] * uy
    sig = _sqrt(ux * sx + uy * sy)
    return p[0] + sx / sig, p[1] + sy / sig


def _gjk(
    p1: tuple[float, ...], p2: tuple[float, ...], stop_on_separation: bool
) -> tuple[bool, float, float, float, float, float, float]:
    """GJK on the Minkowski difference ``M = E1 - E2`` of two ellipses.

    Returns ``(separated, ux, uy, x1, y1, x2, y2)``.  ``separated`` is certified by a direction
    ``u`` (the best one seen, pointing from E1 towards E2) with ``g(u) > 0``, i.e. the support
    point ``w`` of ``M`` in ``-v`` has ``v . w > 0``.  Otherwise ``(x1, y1)`` in E1 and
    ``(x2, y2)`` in E2 are (up to ~1e-13 m) a common point, taken from the barycentric
    combination of the final simplex.  Without ``stop_on_separation`` the iteration goes on
    until the duality gap is below ``_GJK_REL_GAP`` of the distance; the caller then polishes.
    """
    c1x, c1y, c2x, c2y = p1[0], p1[1], p2[0], p2[1]
    scale = max(p1[8], p2[8], _hypot(c1x - c2x, c1y - c2y))
    tiny2 = (1e-13 * scale) ** 2
    # simplex entries: (mx, my, x1, y1, x2, y2); weights lam
    simplex = [(c1x - c2x, c1y - c2y, c1x, c1y, c2x, c2y)]
    lam = [1.0]
    vx, vy = c1x - c2x, c1y - c2y
    separated = False
    best_lb = 0.0
    ux = uy = 0.0
    for _ in range(128):
        vv = vx * vx + vy * vy
        if vv <= tiny2:
            break
        x1, y1 = _support(p1, -vx, -vy)
        x2, y2 = _support(p2, vx, vy)
        wx = x1 - x2
        wy = y1 - y2
        vw = vx * wx + vy * wy
        if vw > 0.0:
            norm = _sqrt(vv)
            if vw / norm > best_lb:
                best_lb = vw / norm
                ux = -vx / norm
                uy = -vy / norm
            separated = True
            if stop_on_separation or vv - vw <= _GJK_REL_GAP * vv:
                break
        new = (wx, wy, x1, y1, x2, y2)
        if len(simplex) == 1:
            cand = [simplex[0], new]
        else:
            cand = [simplex[0], simplex[1], new]
        simplex, lam, vx, vy, inside = _closest_simplex(cand)
        if inside:
            break
    if separated:
        return True, ux, uy, _NAN, _NAN, _NAN, _NAN
    # combine the witness points
    x = y = xx = yy = 0.0
    for (_, _, a1, b1, a2, b2), w in zip(simplex, lam, strict=True):
        x += w * a1
        y += w * b1
        xx += w * a2
        yy += w * b2
    return False, _NAN, _NAN, x, y, xx, yy


def _closest_simplex(
    pts: list[tuple[float, float, float, float, float, float]],
) -> tuple[list[tuple[float, float, float, float, float, float]], list[float], float, float, bool]:
    """Closest point to the origin of a segment or triangle of Minkowski-difference points."""
    if len(pts) == 3:
        (ax, ay, *_), (bx, by, *_), (cx, cy, *_) = pts
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area != 0.0:
            la = (bx * cy - by * cx) / area
            lb = (cx * ay - cy * ax) / area
            lc = (ax * by - ay * bx) / area
            if la >= 0.0 and lb >= 0.0 and lc >= 0.0:
                return pts, [la, lb, lc], 0.0, 0.0, True
        best: tuple[list[tuple[float, float, float, float, float, float]], list[float], float,
                    float, bool] | None = None  # fmt: skip
        bd = _INF
        for e in ((pts[0], pts[2]), (pts[1], pts[2]), (pts[0], pts[1])):
            r = _closest_simplex(list(e))
            d = r[2] * r[2] + r[3] * r[3]
            if d < bd:
                bd = d
                best = r
        assert best is not None
        return best
    (ax, ay, *_), (bx, by, *_) = pts
    ex = bx - ax
    ey = by - ay
    ee = ex * ex + ey * ey
    t = -(ax * ex + ay * ey) / ee if ee > 0.0 else 0.0
    if t <= 0.0:
        return [pts[0]], [1.0], ax, ay, False
    if t >= 1.0:
        return [pts[1]], [1.0], bx, by, False
    return pts, [1.0 - t, t], ax + t * ex, ay + t * ey, False


def _ee_dual(
    p1: tuple[float, ...], p2: tuple[float, ...], theta: float
) -> tuple[float, float, float]:
    """g(theta), g'(theta), g''(theta) of the ellipse-ellipse dual (see :func:`_ee`)."""
    ux = math.cos(theta)
    uy = math.sin(theta)
    dx = p2[0] - p1[0]
    dy = p2[1] - p1[1]
    g = ux * dx + uy * dy
    gp = uy * -dx + ux * dy
    curv = 0.0
    for p in (p1, p2):
        sx = p[2] * ux + p[3] * uy
        sy = p[3] * ux + p[4] * uy
        sig = _sqrt(ux * sx + uy * sy)
        g -= sig
        gp -= (-uy * sx + ux * sy) / sig
        curv += p[12] / (sig * sig * sig)
    return g, gp, -g - curv


def _ee(E1: Ellipse, E2: Ellipse, points: bool) -> _Result:
    """Ellipse-ellipse distance.

    For a unit direction ``u(theta)`` the dual ``g = u . (c2 - c1) - |u|_S1 - |u|_S2`` is a lower
    bound on the distance whose maximum equals it.  Where ``g > 0`` it is strictly concave
    (``g'' = -g - det S1 / |u|_S1^3 - det S2 / |u|_S2^3``), so once GJK has found a direction
    with ``g > 0``, safeguarded Newton on ``g' = 0`` (bracketing, backtracking to stay where
    ``g > 0``) converges to the maximiser; the support points of E1 in ``+u`` and of E2 in
    ``-u`` are then the closest pair.  ``theta`` is resolved to ~1e-15 rad, which matters for
    long thin ellipses where ``|g''|`` is large.
    """
    p1 = E1._p
    p2 = E2._p
    sep, ux, uy, x1, y1, x2, y2 = _gjk(p1, p2, False)
    if not sep:
        px = 0.5 * (x1 + x2)
        py = 0.5 * (y1 + y2)
        return 0.0, px, py, px, py
    theta = math.atan2(uy, ux)
    _, gp, gpp = _ee_dual(p1, p2, theta)
    lo = -_INF  # g' > 0 at lo, g' < 0 at hi (g' decreases on the arc where g > 0)
    hi = _INF
    for _ in range(100):
        if gp > 0.0:
            lo = theta
        elif gp < 0.0:
            hi = theta
        else:
            break
        cand = theta + (-gp / gpp if gpp < 0.0 else math.copysign(0.1, gp))
        if not lo < cand < hi and lo > -_INF and hi < _INF:
            cand = 0.5 * (lo + hi)
        for _ in range(80):  # stay inside the arc where g > 0
            g_new, gp_new, gpp_new = _ee_dual(p1, p2, cand)  # m, m/rad, m/rad^2
            if g_new > 0.0:
                break
            cand = 0.5 * (theta + cand)
        else:
            break
        done = abs(cand - theta) <= 1e-15 * (1.0 + abs(theta)) or hi - lo <= 1e-15
        theta, gp, gpp = cand, gp_new, gpp_new
        if done:
            break
    ux = math.cos(theta)
    uy = math.sin(theta)
    ax, ay = _support(p1, ux, uy)
    bx, by = _support(p2, -ux, -uy)
    return _hypot(bx - ax, by - ay), ax, ay, bx, by


def _swap(r: _Result) -> _Result:
    return r[0], r[3], r[4], r[1], r[2]


def _bad_shape(name: str, shape: object) -> TypeError:
    return TypeError(
        f"{name} must be a Polygon, Disk or Ellipse from raltper_gym.geometry, "
        f"got {type(shape).__name__}"
    )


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


# ---------------------------------------------------------------------------------------------
# public queries
# ---------------------------------------------------------------------------------------------


def _check_shape(shape: object, name: str) -> None:
    if not isinstance(shape, (Polygon, Disk, Ellipse)):
        raise _bad_shape(name, shape)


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
        if len(a._data[0]) * len(b._data[0]) <= _NUMPY_PAIRS:
            return not _pp_sat(a, b)  # same floating-point tests as _pp_scan
        return _pp(a, b, False)[0] == 0.0
    if isinstance(a, Ellipse) and isinstance(b, Ellipse):
        return not _gjk(a._p, b._p, True)[0]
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


def boundary(shape: Shape, n: int = 64) -> np.ndarray:
    """Outline points ``(m, 2)`` in metres for drawing, counter-clockwise, not closed.

    Polygons return a copy of their vertices (``n`` is ignored); disks and ellipses return
    ``n >= 3`` points evenly spaced in the angular parameter.
    """
    _check_shape(shape, "shape")
    if isinstance(shape, Polygon):
        return np.array(shape.vertices, dtype=float)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise ValueError(f"n must be an integer >= 3, got {n!r}")
    t = np.linspace(0.0, 2.0 * np.pi, int(n), endpoint=False)
    circle = np.stack([np.cos(t), np.sin(t)], axis=1)
    if isinstance(shape, Disk):
        a = b = shape.radius
        c, s = 1.0, 0.0
    else:
        p = shape._p
        a, b, c, s = p[8], p[9], p[10], p[11]
    R = np.array([[c * a, -s * b], [s * a, c * b]])
    out: np.ndarray = shape.center + circle @ R.T
    return out


def footprint_at(body: Polygon, pose: Pose) -> Polygon:
    """World footprint of a body-frame polygon at ``pose = (x [m], y [m], theta [rad])``;
    identical to ``body.transformed(pose)``."""
    return body.transformed(pose)
