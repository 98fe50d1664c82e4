"""Exact, vectorised ray casting against segments and quadrics (the range sensor's kernels).

A ray is ``o + t d`` for ``t >= 0`` with ``o`` a point (m) and ``d`` a unit direction ``(R, 2)``
for ``R`` rays. The functions return, per ray, the smallest ``t`` (m) at which the ray meets
the given set, ``inf`` where it meets none:

* :func:`segment_distances`: line segments ``v + s e``, ``s ∈ [0, 1]`` (the edges of convex
  polygons, from :func:`polygon_edges` or :func:`rectangle_edges`, or of a drivable area seen
  from inside), solved in closed form: ``t = (w × e) / (d × e)``, ``s = (w × d) / (d × e)``
  with ``w = v - o`` and ``a × b = a_x b_y - a_y b_x``; a ray parallel to a segment does not
  meet it (a closed polygon's other edges catch such a ray at the shared vertices);
* :func:`exit_distances`: the boundary of a convex region ``{p : A p <= b}`` seen from a
  point inside it: ``min`` over the half-planes that the ray leaves (``a_i · d > 0``) of
  ``(b_i - a_i · o) / (a_i · d)``;
* :func:`quadric_distances`: ellipses and disks ``{p : (p - c)^T M (p - c) <= 1}`` (``M`` the
  inverse of the ellipse's ``shape``, ``I / r²`` for a disk; :func:`quadrics`), the smaller
  root of ``α t² + 2 β t + γ = 0`` with ``q = o - c``, ``α = d^T M d``, ``β = q^T M d``,
  ``γ = q^T M q - 1``; ``0`` where ``o`` lies in one (``γ <= 0``); :func:`disk_distances`
  is the same for disks given as ``(cx, cy, r)`` rows.

A ray that starts inside a polygon meets its boundary on the way out; callers that want 0
there test containment first (:func:`inside_any`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from raltper_gym.geometry.shapes import Disk, Ellipse, Polygon

__all__ = [
    "disk_distances",
    "exit_distances",
    "inside_any",
    "polygon_edges",
    "quadric_distances",
    "quadrics",
    "rectangle_edges",
    "segment_distances",
]


def polygon_edges(polygons: Sequence[Polygon]) -> tuple[np.ndarray, np.ndarray]:
    """The edges of ``polygons`` as ``starts (H, 2)`` and ``vectors (H, 2)`` (m), ``H`` the
    total number of edges; edge ``i`` of a polygon runs from vertex ``i`` to vertex ``i + 1``."""
    if not polygons:
        return np.zeros((0, 2)), np.zeros((0, 2))
    starts = np.concatenate([np.asarray(p.vertices, dtype=float) for p in polygons])
    ends = np.concatenate([np.roll(np.asarray(p.vertices, dtype=float), -1, 0) for p in polygons])
    return starts, ends - starts


def rectangle_edges(
    centers: np.ndarray, headings: np.ndarray, sizes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The edges ``starts (4n, 2)``, ``vectors (4n, 2)`` of ``n`` rectangles with centres
    ``(n, 2)`` (m), headings ``(n,)`` (rad) and ``(length, width)`` sizes ``(n, 2)`` (m),
    length along the heading."""
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    h = np.asarray(headings, dtype=float).reshape(-1)
    sz = np.asarray(sizes, dtype=float).reshape(-1, 2)
    cos, sin = np.cos(h)[:, None], np.sin(h)[:, None]
    u = np.concatenate([cos, sin], axis=1) * sz[:, :1]  # the length side, along the heading
    v = np.concatenate([-sin, cos], axis=1) * sz[:, 1:]  # the width side, to its left
    p0 = c - 0.5 * u - 0.5 * v  # rear right corner, then counter-clockwise
    corners = np.stack([p0, p0 + u, p0 + u + v, p0 + v], axis=1)  # (n, 4, 2)
    vectors = np.stack([u, v, -u, -v], axis=1)
    return corners.reshape(-1, 2), vectors.reshape(-1, 2)


def segment_distances(
    origin: np.ndarray, dirs: np.ndarray, starts: np.ndarray, vectors: np.ndarray
) -> np.ndarray:
    """``(R,)`` distance along each ray from ``origin`` to the nearest of the segments
    ``starts + s · vectors``, ``s ∈ [0, 1]`` (``inf`` where it meets none)."""
    if starts.shape[0] == 0:
        return np.full(dirs.shape[0], np.inf)
    w = starts - origin  # (H, 2)
    ex, ey = vectors[:, 0], vectors[:, 1]
    dx, dy = dirs[:, 0:1], dirs[:, 1:2]  # (R, 1)
    denom = dx * ey - dy * ex  # (R, H): d × e
    w_e = w[:, 0] * ey - w[:, 1] * ex  # (H,): w × e
    w_d = w[:, 0] * dy - w[:, 1] * dx  # (R, H): w × d
    ok = denom != 0.0
    t = np.divide(w_e, denom, out=np.full(denom.shape, np.inf), where=ok)
    s = np.divide(w_d, denom, out=np.full(denom.shape, -1.0), where=ok)
    hit = (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
    return np.where(hit, t, np.inf).min(axis=1)


def exit_distances(
    origin: np.ndarray, dirs: np.ndarray, A: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """``(R,)`` distance along each ray from ``origin``, inside the convex region
    ``{p : A p <= b}`` (``A (E, 2)``, ``b (E,)``), to its boundary (``inf`` along directions in
    which the region is unbounded; meaningless for an ``origin`` outside: test first)."""
    den = dirs @ A.T  # (R, E)
    out = np.full(den.shape, np.inf)
    np.divide(b - A @ origin, den, out=out, where=den > 0.0)
    return out.min(axis=1)


def quadrics(shapes: Sequence[Ellipse | Disk]) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(Q, 2)`` (m) and matrices ``M (Q, 2, 2)`` (1/m²) of ellipses and disks."""
    if not shapes:
        return np.zeros((0, 2)), np.zeros((0, 2, 2))
    centers = np.array([np.asarray(s.center, dtype=float) for s in shapes])
    mats = np.array(
        [np.eye(2) / s.radius**2 if isinstance(s, Disk) else np.linalg.inv(s.shape) for s in shapes]
    )
    return centers, mats


def quadric_distances(
    origin: np.ndarray, dirs: np.ndarray, centers: np.ndarray, mats: np.ndarray
) -> np.ndarray:
    """``(R,)`` distance along each ray from ``origin`` to the nearest of ``Q`` quadrics
    (centres ``(Q, 2)``, matrices ``(Q, 2, 2)``); 0 on every ray when ``origin`` is in one."""
    if centers.shape[0] == 0:
        return np.full(dirs.shape[0], np.inf)
    q = origin - centers  # (Q, 2)
    m00, m01, m11 = mats[:, 0, 0], mats[:, 0, 1], mats[:, 1, 1]
    mq0 = m00 * q[:, 0] + m01 * q[:, 1]  # (Q,): M q
    mq1 = m01 * q[:, 0] + m11 * q[:, 1]
    gamma = q[:, 0] * mq0 + q[:, 1] * mq1 - 1.0  # (Q,)
    if np.any(gamma <= 0.0):
        return np.zeros(dirs.shape[0])
    dx, dy = dirs[:, 0:1], dirs[:, 1:2]  # (R, 1)
    alpha = m00 * dx * dx + 2.0 * m01 * dx * dy + m11 * dy * dy  # (R, Q), > 0
    beta = mq0 * dx + mq1 * dy  # (R, Q)
    return _first_roots(alpha, beta, beta * beta - alpha * gamma)


def disk_distances(origin: np.ndarray, dirs: np.ndarray, disks: np.ndarray) -> np.ndarray:
    """``(R,)`` distance along each ray from ``origin`` to the nearest of the disks
    ``(n, 3)`` rows ``(cx, cy, r)`` (m): :func:`quadric_distances` with ``M = I / r²``, scaled
    by ``r²`` (``α = 1``); 0 on every ray when ``origin`` is in one."""
    if disks.shape[0] == 0:
        return np.full(dirs.shape[0], np.inf)
    q = origin - disks[:, :2]  # (n, 2)
    gamma = np.sum(q * q, axis=1) - disks[:, 2] * disks[:, 2]  # (n,)
    if np.any(gamma <= 0.0):
        return np.zeros(dirs.shape[0])
    beta = dirs @ q.T  # (R, n)
    return _first_roots(1.0, beta, beta * beta - gamma)


def _first_roots(alpha: np.ndarray | float, beta: np.ndarray, disc: np.ndarray) -> np.ndarray:
    # γ > 0 (outside): both roots have the sign of -β, so the ray (t >= 0) meets the quadric
    # iff β < 0 and the discriminant is >= 0; the first meeting is the smaller root
    hit = (disc >= 0.0) & (beta < 0.0)
    t = np.where(hit, (-beta - np.sqrt(np.where(hit, disc, 0.0))) / alpha, np.inf)
    return t.min(axis=1)


def inside_any(point: np.ndarray, A: np.ndarray, b: np.ndarray, starts: np.ndarray) -> bool:
    """Whether ``point`` lies in any of several convex polygons stacked as half-planes
    ``A (H, 2)``, ``b (H,)``, polygon ``k`` owning rows ``starts[k]`` to ``starts[k + 1] - 1``
    (``starts`` the first row of each polygon, ascending, ``starts[0] = 0``)."""
    if A.shape[0] == 0:
        return False
    slack = b - A @ point  # >= 0 on the inner side of each half-plane
    return bool(np.any(np.minimum.reduceat(slack, starts) >= 0.0))
