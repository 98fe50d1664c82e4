"""Pair kernels of polygons and disks: point-polygon, polygon-polygon, polygon-disk, disk-disk.

All closed form: vertex-edge distances and the separating-axis theorem, in pure Python on the
cached float tuples (faster than numpy for a handful of vertices); polygon pairs with more than
:data:`_NUMPY_PAIRS` vertex-edge pairs switch to a vectorised numpy kernel. Each pair kernel
returns ``(distance, ax, ay, bx, by)`` (see ``type_aliases._Result``).
"""

from __future__ import annotations

import math

import numpy as np

from raltper_gym.geometry.shapes import Disk, Polygon
from raltper_gym.geometry.type_aliases import _Edges, _Result, _Verts

_INF = math.inf
_NAN = math.nan
_hypot = math.hypot

# Pairs of polygons with more than this many vertex-edge pairs use the numpy kernel.
_NUMPY_PAIRS = 80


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


def _pp_intersects(P: Polygon, Q: Polygon) -> bool:
    """True if the closed polygons share a point: SAT when small, else the distance kernel."""
    if len(P._data[0]) * len(Q._data[0]) <= _NUMPY_PAIRS:
        return not _pp_sat(P, Q)  # same floating-point tests as _pp_scan
    return _pp(P, Q, False)[0] == 0.0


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
