"""Pair kernels involving an ellipse: disk-ellipse, polygon-ellipse, ellipse-ellipse (GJK).

Disk-ellipse is the point-to-ellipse distance of the centre. Polygon-ellipse is exact: the
closest pair either involves a polygon vertex (point-to-ellipse distance) or an edge interior,
in which case the ellipse point is its support point in the direction of the inward edge
normal. Ellipse-ellipse runs GJK on the Minkowski difference to find a separating direction,
then Newton on the (there strictly concave) 1-D dual
``g(theta) = u.(c2 - c1) - |u|_S1 - |u|_S2``. Each pair kernel returns
``(distance, ax, ay, bx, by)`` (see ``type_aliases._Result``).
"""

from __future__ import annotations

import math

from raltper_gym.geometry.ellipse_math import _pt_ellipse
from raltper_gym.geometry.shapes import Disk, Ellipse, Polygon
from raltper_gym.geometry.type_aliases import _Result

_INF = math.inf
_NAN = math.nan
_hypot = math.hypot
_sqrt = math.sqrt

# GJK (ellipse-ellipse) stops at this relative duality gap; Newton polishing does the rest.
_GJK_REL_GAP = 1e-2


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


def _ee_intersects(E1: Ellipse, E2: Ellipse) -> bool:
    """True if the closed ellipses share a point: GJK, stopped at the first separating axis."""
    return not _gjk(E1._p, E2._p, True)[0]
