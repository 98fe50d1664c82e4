"""The convex shapes: :class:`Polygon`, :class:`Disk`, :class:`Ellipse`.

Each is a frozen dataclass holding read-only numpy arrays plus the cached float data that the
pair kernels read (``Polygon._data``: vertices and edges, ``Ellipse._p``: the parameter tuple,
``_bounds``: reference centre with circumscribed and inscribed radii). Also here: the input
helpers that turn user arguments into finite floats with a helpful error, :func:`boundary`
(outline points for drawing) and :func:`footprint_at`. The distance queries live in
:mod:`raltper_gym.geometry.queries`; this module does not import them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from raltper_gym.geometry.angles import rotation
from raltper_gym.geometry.ellipse_math import _ellipse_params, _pt_ellipse
from raltper_gym.geometry.outline import _clean_ccw, _convex_hull, _edges_from_ccw
from raltper_gym.geometry.type_aliases import PointLike, Pose, _Bounds, _Edges, _Verts

__all__ = ["Disk", "Ellipse", "Polygon", "Shape", "boundary", "footprint_at"]

_hypot = math.hypot

# Tolerance (relative, dimensionless) of the consistency check of Polygon(vertices, A, b).
_CONSISTENCY_RTOL = 1e-9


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


# ---------------------------------------------------------------------------------------------
# Polygon
# ---------------------------------------------------------------------------------------------


def _make_polygon(verts: _Verts, edges: _Edges) -> Polygon:
    """Build a :class:`Polygon` from already validated CCW data without re-validation.

    Only the float tuples are stored; the numpy ``vertices``, ``A`` and ``b`` arrays are
    materialised on first access (see ``Polygon.__getattr__``), which keeps
    :meth:`Polygon.transformed` cheap on the simulation hot path.
    """
    poly = object.__new__(Polygon)
    poly.__dict__["_data"] = (verts, edges)
    return poly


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
# any shape
# ---------------------------------------------------------------------------------------------


def _bad_shape(name: str, shape: object) -> TypeError:
    return TypeError(
        f"{name} must be a Polygon, Disk or Ellipse from raltper_gym.geometry, "
        f"got {type(shape).__name__}"
    )


def _check_shape(shape: object, name: str) -> None:
    if not isinstance(shape, (Polygon, Disk, Ellipse)):
        raise _bad_shape(name, shape)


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
