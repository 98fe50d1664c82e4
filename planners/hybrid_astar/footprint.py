"""Exact, fast collision checks of a convex footprint placed at poses: :class:`FootprintChecker`.

A pose is free when the footprint placed there keeps a distance greater than the margin from
every obstacle and its corners lie in the convex drivable polygon. A precomputed clearance grid
(:func:`distance_field` at the cell centres) settles most poses without geometry: the pose is
surely free when the clearance of the reference point exceeds the footprint's circumradius,
surely in collision when it is below the inradius. The rest get pure-Python exact tests, one
class per obstacle shape: separating axes for polygons, point–polygon distances for disks, and
for ellipses an affine map that turns the ellipse into the unit disk.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence

import numpy as np

from planners.hybrid_astar.curves import PathPiece, PoseLike, advance
from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, distance, point_distance

__all__ = ["FootprintChecker", "distance_field", "half_planes"]

_Pt = tuple[float, float]
_HalfPlane = tuple[float, float, float]  # (ax, ay, b): a·p <= b inside, |a| = 1


def _seg_point_dist2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex, ey = bx - ax, by - ay
    wx, wy = px - ax, py - ay
    ee = ex * ex + ey * ey
    t = 0.0 if ee <= 0.0 else max(0.0, min(1.0, (wx * ex + wy * ey) / ee))
    dx, dy = wx - t * ex, wy - t * ey
    return dx * dx + dy * dy


def _point_polygon_dist(px: float, py: float, verts: Sequence[_Pt]) -> float:
    """Distance from a point to the boundary of a polygon (not signed)."""
    best = math.inf
    n = len(verts)
    for i in range(n):
        ax, ay = verts[i]
        bx, by = verts[(i + 1) % n]
        d2 = _seg_point_dist2(px, py, ax, ay, bx, by)
        if d2 < best:
            best = d2
    return math.sqrt(best)


def half_planes(poly: Polygon) -> list[_HalfPlane]:
    """The faces of a convex polygon as unit half-planes ``(ax, ay, b)``: ``a·p <= b`` inside."""
    a = np.asarray(poly.A, dtype=float)
    b = np.asarray(poly.b, dtype=float)
    norms = np.linalg.norm(a, axis=1)
    return [
        (float(ax / n), float(ay / n), float(bb / n))
        for (ax, ay), bb, n in zip(a, b, norms, strict=True)
    ]


def _convex_point_dist(
    px: float, py: float, verts: Sequence[_Pt], planes: Sequence[_HalfPlane], cutoff: float
) -> float:
    """Distance from a point to a convex polygon (0 inside); any value > ``cutoff`` may be a
    lower bound only. The closest point lies on an edge whose face the point violates."""
    n = len(verts)
    best = math.inf
    inside = True
    for i in range(n):
        ax, ay, b = planes[i]
        viol = ax * px + ay * py - b
        if viol > 0.0:
            inside = False
            if viol > cutoff:
                return viol
            x0, y0 = verts[i]
            x1, y1 = verts[(i + 1) % n]
            d2 = _seg_point_dist2(px, py, x0, y0, x1, y1)
            if d2 < best:
                best = d2
    return 0.0 if inside else math.sqrt(best)


def _bounding_circle(shape: Shape) -> tuple[float, float, float]:
    """``(cx, cy, r)``: a disk (m) that contains ``shape``."""
    if isinstance(shape, Polygon):
        v = np.asarray(shape.vertices, dtype=float)
        c = v.mean(axis=0)
        return float(c[0]), float(c[1]), float(np.max(np.hypot(*(v - c).T)))
    if isinstance(shape, Disk):
        c = np.asarray(shape.center, dtype=float)
        return float(c[0]), float(c[1]), float(shape.radius)
    if isinstance(shape, Ellipse):
        c, _, a, _ = _ellipse_frame(shape)
        return float(c[0]), float(c[1]), a
    return 0.0, 0.0, math.inf  # pragma: no cover - unknown shapes are never skipped


class _Obstacle:
    """One obstacle prepared for exact pure-Python tests against the placed footprint."""

    def __init__(self, shape: Shape) -> None:
        self.shape = shape
        self.bx, self.by, self.br = _bounding_circle(shape)

    def collides(
        self, corners: list[_Pt], planes: list[_HalfPlane], delta: float
    ) -> bool:  # pragma: no cover - overridden
        """Whether the convex footprint (``corners`` CCW, ``planes``) is within ``delta``."""
        raise NotImplementedError


class _PolygonObstacle(_Obstacle):
    def __init__(self, shape: Polygon) -> None:
        super().__init__(shape)
        self.verts: list[_Pt] = [(float(vx), float(vy)) for vx, vy in np.asarray(shape.vertices)]
        self.planes = half_planes(shape)

    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        # separating axes: the largest gap along a face normal bounds the distance from below
        best = -math.inf
        verts = self.verts
        for ax, ay, b in planes:
            low = math.inf
            for vx, vy in verts:
                t = ax * vx + ay * vy
                if t < low:
                    low = t
            gap = low - b
            if gap > delta:
                return False
            if gap > best:
                best = gap
        for ax, ay, b in self.planes:
            low = math.inf
            for cx, cy in corners:
                t = ax * cx + ay * cy
                if t < low:
                    low = t
            gap = low - b
            if gap > delta:
                return False
            if gap > best:
                best = gap
        if best <= 0.0:
            return True  # no separating axis: the polygons intersect (or touch)
        # disjoint: the distance is attained between a vertex of one and an edge of the other
        for cx, cy in corners:
            if _convex_point_dist(cx, cy, self.verts, self.planes, delta) <= delta:
                return True
        for vx, vy in self.verts:
            if _convex_point_dist(vx, vy, corners, planes, delta) <= delta:
                return True
        return False


class _DiskObstacle(_Obstacle):
    def __init__(self, shape: Disk) -> None:
        super().__init__(shape)
        c = np.asarray(shape.center, dtype=float)
        self.cx, self.cy, self.r = float(c[0]), float(c[1]), float(shape.radius)

    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        reach = self.r + delta
        return _convex_point_dist(self.cx, self.cy, corners, planes, reach) <= reach


def _ellipse_frame(shape: Ellipse) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``(centre, R, a, b)``: semi-axes ``a >= b`` along the columns of rotation ``R``.

    ``shape.shape`` is the matrix ``Q`` of ``{x : (x - c)ᵀ Q⁻¹ (x - c) <= 1}``.
    """
    q = np.asarray(shape.shape, dtype=float)
    w, v = np.linalg.eigh(0.5 * (q + q.T))
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    if np.linalg.det(v) < 0:
        v[:, 1] = -v[:, 1]
    return np.asarray(shape.center, dtype=float), v, float(math.sqrt(w[0])), float(math.sqrt(w[1]))


class _EllipseObstacle(_Obstacle):
    def __init__(self, shape: Ellipse) -> None:
        super().__init__(shape)
        c, rot, a, b = _ellipse_frame(shape)
        self.cx, self.cy, self.a, self.b = float(c[0]), float(c[1]), a, b
        # y = T (p - c) maps the ellipse to the unit disk; T = diag(1/a, 1/b) Rᵀ (det > 0)
        t = np.diag([1.0 / a, 1.0 / b]) @ rot.T
        self.t00, self.t01 = float(t[0, 0]), float(t[0, 1])
        self.t10, self.t11 = float(t[1, 0]), float(t[1, 1])

    def _normalized_distance(self, corners: list[_Pt]) -> float:
        """Distance from the unit disk's centre to the mapped footprint (0 if inside)."""
        pts = []
        for px, py in corners:
            dx, dy = px - self.cx, py - self.cy
            pts.append((self.t00 * dx + self.t01 * dy, self.t10 * dx + self.t11 * dy))
        n = len(pts)
        inside = True
        for i in range(n):
            ax, ay = pts[i]
            bx, by = pts[(i + 1) % n]
            if (bx - ax) * (-ay) - (by - ay) * (-ax) < 0.0:  # origin right of edge a->b
                inside = False
                break
        if inside:
            return 0.0
        return _point_polygon_dist(0.0, 0.0, pts)

    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        d = self._normalized_distance(corners)
        if delta <= 0.0:
            return d <= 1.0
        # (1 + δ/a) E  ⊂  E ⊕ δ·disk  ⊂  (1 + δ/b) E
        if d <= 1.0 + delta / self.a:
            return True
        if d > 1.0 + delta / self.b:
            return False
        return distance(Polygon.from_vertices(np.array(corners)), self.shape) <= delta


class _GenericObstacle(_Obstacle):
    def collides(self, corners: list[_Pt], planes: list[_HalfPlane], delta: float) -> bool:
        return distance(Polygon.from_vertices(np.array(corners)), self.shape) <= delta


def _prepare(shape: Shape) -> _Obstacle:
    if isinstance(shape, Polygon):
        return _PolygonObstacle(shape)
    if isinstance(shape, Disk):
        return _DiskObstacle(shape)
    if isinstance(shape, Ellipse):
        return _EllipseObstacle(shape)
    return _GenericObstacle(shape)


def distance_field(shape: Shape, pts: np.ndarray, exact_within: float = math.inf) -> np.ndarray:
    """Distance (m) from each point of ``pts`` (N, 2) to ``shape`` (0 inside): exact where it
    is at most ``exact_within``, a lower bound (also > ``exact_within``) elsewhere."""
    if math.isfinite(exact_within):
        cx, cy, r = _bounding_circle(shape)
        lower = np.maximum(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r, 0.0)
        near = lower <= exact_within
        if not np.all(near):
            lower[near] = distance_field(shape, pts[near])
            return lower
    if isinstance(shape, Polygon):
        v = np.asarray(shape.vertices, dtype=float)
        a = np.asarray(shape.A, dtype=float)
        b = np.asarray(shape.b, dtype=float)
        inside = np.all(pts @ a.T <= b, axis=1)
        best = np.full(len(pts), np.inf)
        for i in range(len(v)):
            p0, p1 = v[i], v[(i + 1) % len(v)]
            e = p1 - p0
            w = pts - p0
            t = np.clip((w @ e) / max(float(e @ e), 1e-300), 0.0, 1.0)
            d = np.hypot(w[:, 0] - t * e[0], w[:, 1] - t * e[1])
            best = np.minimum(best, d)
        return np.where(inside, 0.0, best)
    if isinstance(shape, Disk):
        c = np.asarray(shape.center, dtype=float)
        return np.maximum(np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]) - float(shape.radius), 0.0)
    if isinstance(shape, Ellipse):
        c, rot, sa, sb = _ellipse_frame(shape)
        q = (pts - c) @ rot  # local coordinates, semi-axis sa along the first
        y0, y1 = np.abs(q[:, 0]), np.abs(q[:, 1])
        outside = (y0 / sa) ** 2 + (y1 / sb) ** 2 > 1.0
        # closest point x_i = e_i² y_i / (t + e_i²) with t >= 0 the root of the convex,
        # decreasing F(t) = Σ (e_i y_i / (t + e_i²))² − 1; Newton from a point left of the
        # root (where one term alone is >= 1) climbs to it monotonically
        sa2, sb2 = sa * sa, sb * sb
        ay, by = sa * y0, sb * y1
        t = np.where(outside, np.maximum(np.maximum(ay - sa2, by - sb2), 0.0), 0.0)
        for _ in range(20):
            ra, rb = ay / (t + sa2), by / (t + sb2)
            f = ra * ra + rb * rb - 1.0
            df = -2.0 * (ra * ra / (t + sa2) + rb * rb / (t + sb2))
            step = np.where(outside & (df < 0.0), f / np.where(df < 0.0, df, -1.0), 0.0)
            t = t - step
            if float(np.max(np.abs(step))) <= 1e-12 * (1.0 + float(np.max(t))):
                break
        x0 = sa * sa * y0 / (t + sa * sa)
        x1 = sb * sb * y1 / (t + sb * sb)
        return np.where(outside, np.hypot(y0 - x0, y1 - x1), 0.0)
    return np.array([float(point_distance(shape, p)) for p in pts])  # pragma: no cover


class FootprintChecker:
    """Exact collision test of a convex footprint placed at poses, fast in the common case.

    A pose is free when the footprint placed there keeps a distance greater than ``margin``
    (m) from every obstacle and all its corners lie in the convex ``drivable`` polygon.
    A clearance grid (cell ``resolution`` m; exact distances at the cell centres, so a lookup
    is within half a cell diagonal of the truth) settles most poses: free for sure when the
    reference point's clearance exceeds the footprint's circumradius plus the margin, colliding
    for sure when it is below the inradius plus the margin; only poses in between get the exact
    pure-Python geometry, against the nearest obstacle alone when the second nearest is surely
    out of reach. Grid distances are exact up to ``circumradius + margin + exact_range`` (m)
    and cheap lower bounds beyond, which every test above tolerates.
    """

    def __init__(
        self,
        footprint: Polygon,
        obstacles: Sequence[Shape],
        drivable: Polygon,
        *,
        margin: float = 0.0,
        resolution: float = 0.1,
        exact_range: float = 3.0,
    ) -> None:
        if margin < 0.0:
            raise ValueError(f"margin must be >= 0, got {margin}")
        if resolution <= 0.0:
            raise ValueError(f"resolution must be > 0, got {resolution}")
        self.footprint = footprint
        self.obstacles = tuple(obstacles)
        self.drivable = drivable
        self.margin = float(margin)
        body = np.asarray(footprint.vertices, dtype=float)
        self._body: list[_Pt] = [(float(vx), float(vy)) for vx, vy in body]
        self._body_planes = half_planes(footprint)
        #: largest distance (m) from the reference point (body origin) to the footprint
        self.circumradius = float(np.max(np.hypot(body[:, 0], body[:, 1])))
        inside = all(b > 0.0 for _, _, b in self._body_planes)
        #: radius (m) of the largest disk about the reference point inside the footprint
        #: (-inf when the reference point is not inside the footprint)
        self.inradius = min(b for _, _, b in self._body_planes) if inside else -math.inf
        self._drv = half_planes(drivable)
        self._obs = [_prepare(s) for s in self.obstacles]

        dv = np.asarray(drivable.vertices, dtype=float)
        pad = self.circumradius + 2.0 * resolution
        self.x0 = float(dv[:, 0].min()) - pad
        self.y0 = float(dv[:, 1].min()) - pad
        self.nx = math.ceil((float(dv[:, 0].max()) + pad - self.x0) / resolution) + 1
        self.ny = math.ceil((float(dv[:, 1].max()) + pad - self.y0) / resolution) + 1
        self.resolution = float(resolution)
        self._inv = 1.0 / resolution
        #: bound (m) on |clearance(p) - clearance(nearest cell centre)|
        self.grid_error = resolution * math.sqrt(0.5)
        gx = self.x0 + resolution * np.arange(self.nx)
        gy = self.y0 + resolution * np.arange(self.ny)
        xx, yy = np.meshgrid(gx, gy)  # row = iy, column = ix
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        exact = self.circumradius + self.margin + exact_range
        n_cells = len(pts)
        first = np.full(n_cells, math.inf)
        second = np.full(n_cells, math.inf)
        nearest = np.zeros(n_cells, dtype=np.int32)
        for i, shape in enumerate(self.obstacles):
            d = distance_field(shape, pts, exact)
            closer = d < first
            second = np.where(closer, first, np.minimum(second, d))
            nearest = np.where(closer, i, nearest)
            first = np.where(closer, d, first)
        #: clearance (m) of each cell centre to the nearest obstacle, (ny, nx); exact up to
        #: ``circumradius + margin + exact_range``, a lower bound beyond
        self.clearance_grid = first.reshape(self.ny, self.nx)
        # flat arrays indexed iy * nx + ix: the nearest clearance, the second nearest and
        # which obstacle is nearest
        self._clear = array("d", first.tobytes())
        self._second = array("d", second.tobytes())
        self._nearest = array("i", nearest.astype(np.int32).tobytes())

    # -- cheap parts ---------------------------------------------------------------------

    def _cell(self, x: float, y: float) -> int:
        fx = (x - self.x0) * self._inv + 0.5
        fy = (y - self.y0) * self._inv + 0.5
        if fx < 0.0 or fy < 0.0:
            return -1
        ix, iy = int(fx), int(fy)
        if ix >= self.nx or iy >= self.ny:
            return -1
        return iy * self.nx + ix

    def interior_distance(self, x: float, y: float) -> float:
        """``min_j (b_j − a_j·p)`` over the drivable faces: the distance from ``p`` to the
        boundary when ``p`` is inside, negative outside."""
        return min(b - ax * x - ay * y for ax, ay, b in self._drv)

    def clearance(self, x: float, y: float) -> float:
        """Grid clearance (m) of the nearest cell centre (``-inf`` off the grid)."""
        idx = self._cell(x, y)
        return self._clear[idx] if idx >= 0 else -math.inf

    def disk_free(self, x: float, y: float, radius: float) -> bool:
        """Conservative test: True only if every point within ``radius`` of ``(x, y)`` keeps
        more than ``margin`` from the obstacles and lies inside the drivable area."""
        idx = self._cell(x, y)
        if idx < 0:
            return False
        if self._clear[idx] - self.grid_error <= radius + self.margin:
            return False
        return min(b - ax * x - ay * y for ax, ay, b in self._drv) >= radius

    # -- the exact test ------------------------------------------------------------------

    def placed(self, x: float, y: float, th: float) -> tuple[list[_Pt], list[_HalfPlane]]:
        """World corners (CCW) and unit face half-planes of the footprint at ``(x, y, th)``."""
        c, s = math.cos(th), math.sin(th)
        corners = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in self._body]
        planes = []
        for ax, ay, b in self._body_planes:
            wx, wy = c * ax - s * ay, s * ax + c * ay
            planes.append((wx, wy, b + wx * x + wy * y))
        return corners, planes

    def free(self, x: float, y: float, th: float, extra: float = 0.0) -> bool:
        """Whether the footprint at ``(x, y, th)`` keeps more than ``margin + extra`` from
        every obstacle and has its corners at least ``extra`` inside the drivable area."""
        fx = (x - self.x0) * self._inv + 0.5
        fy = (y - self.y0) * self._inv + 0.5
        if fx < 0.0 or fy < 0.0:
            return False
        ix, iy = int(fx), int(fy)
        if ix >= self.nx or iy >= self.ny:
            return False
        idx = iy * self.nx + ix
        m = self.margin + extra
        err = self.grid_error
        rc = self.circumradius
        cl = self._clear[idx]
        if cl + err <= self.inradius + m:
            return False
        corners: list[_Pt] | None = None
        c = s = 0.0
        inner = math.inf
        for ax, ay, b in self._drv:
            t = b - ax * x - ay * y
            if t < inner:
                inner = t
        if inner < rc + extra:
            c, s = math.cos(th), math.sin(th)
            corners = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in self._body]
            for ax, ay, b in self._drv:
                lim = b - extra
                for cx, cy in corners:
                    if ax * cx + ay * cy > lim:
                        return False
        if cl - err > rc + m:
            return True
        if corners is None:
            c, s = math.cos(th), math.sin(th)
            corners = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in self._body]
        planes = []
        for ax, ay, b in self._body_planes:
            wx, wy = c * ax - s * ay, s * ax + c * ay
            planes.append((wx, wy, b + wx * x + wy * y))
        if self._second[idx] - err > rc + m:  # only the nearest obstacle can be within reach
            return not self._obs[self._nearest[idx]].collides(corners, planes, m)
        reach = rc + m
        for ob in self._obs:
            if math.hypot(x - ob.bx, y - ob.by) - ob.br > reach:
                continue
            if ob.collides(corners, planes, m):
                return False
        return True

    def pose_free(self, pose: PoseLike) -> bool:
        """:meth:`free` for a pose ``(x, y, θ)``, without extra margin."""
        return self.free(float(pose[0]), float(pose[1]), float(pose[2]))

    def motion_free(
        self,
        x: float,
        y: float,
        th: float,
        kappa: float,
        length: float,
        step: float,
        swept: bool = True,
        quick_chunk: float = 1.0,
    ) -> bool:
        """Whether driving signed arc ``length`` at curvature ``kappa`` from ``(x, y, th)`` is
        free, checked at the midpoints of sub-steps of at most ``step`` (m); with ``swept`` the
        margin is raised so that the continuous motion is free (start pose excluded)."""
        total = abs(length)
        if total == 0.0:
            return True
        d = 1.0 if length > 0.0 else -1.0
        n_chunks = max(1, math.ceil(total / quick_chunk))
        chunk = total / n_chunks
        n_sub = max(1, math.ceil(chunk / step))
        ds = chunk / n_sub
        extra = 0.5 * ds * (1.0 + abs(kappa) * self.circumradius) if swept else 0.0
        quick_r = self.circumradius + 0.5 * chunk
        px, py, pth = x, y, th
        for _ in range(n_chunks):
            mx, my, _mth = advance(px, py, pth, kappa, d * 0.5 * chunk)
            if not self.disk_free(mx, my, quick_r):
                for k in range(n_sub):
                    sx, sy, sth = advance(px, py, pth, kappa, d * (k + 0.5) * ds)
                    if not self.free(sx, sy, sth, extra):
                        return False
            px, py, pth = advance(px, py, pth, kappa, d * chunk)
        return True

    def pieces_free(
        self,
        start: PoseLike,
        pieces: Sequence[PathPiece],
        step: float,
        swept: bool = True,
        quick_chunk: float = 1.0,
    ) -> bool:
        """:meth:`motion_free` along a sequence of pieces driven from ``start``."""
        x, y, th = float(start[0]), float(start[1]), float(start[2])
        for kappa, s in pieces:
            if not self.motion_free(x, y, th, kappa, s, step, swept, quick_chunk):
                return False
            x, y, th = advance(x, y, th, kappa, s)
        return True
