"""Vertex lists of convex polygons, before they become a :class:`~raltper_gym.geometry.Polygon`.

:func:`_clean_ccw` validates an ordered outline and normalises it to a strictly convex
counter-clockwise list, :func:`_convex_hull` takes the hull of a point set and
:func:`_edges_from_ccw` computes the half-space form ``a . p <= b`` of the edges. All work on
plain float tuples (metres).
"""

from __future__ import annotations

import math

import numpy as np

from raltper_gym.geometry.type_aliases import _Edges, _Verts

_hypot = math.hypot

# Relative tolerances (dimensionless) used when validating user input.
_COLLINEAR_RTOL = 1e-12
_DEGENERATE_RTOL = 1e-12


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
