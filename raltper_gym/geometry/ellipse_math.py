"""The ellipse's cached parameter tuple and the point-to-ellipse distance computed from it.

:class:`~raltper_gym.geometry.Ellipse` stores ``_ellipse_params(...)`` once; its ``contains``
and every ellipse pair kernel (:mod:`raltper_gym.geometry.ellipse_kernels`) evaluate
:func:`_pt_ellipse` on that tuple, so this module depends on nothing else in the package.
"""

from __future__ import annotations

import math

import numpy as np

_hypot = math.hypot
_sqrt = math.sqrt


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
