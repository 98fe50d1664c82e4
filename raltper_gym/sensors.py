"""A planar range sensor (a 2-D lidar) for learning agents: :class:`RangeSensor`.

Plain numpy, no Gym: the envs build one per episode from the scenario and call
:meth:`RangeSensor.measure` once per observation (``config["observation"]["ranges"]``, see
:mod:`raltper_gym.envs.observation`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from raltper_gym.geometry import (
    Disk,
    Ellipse,
    Polygon,
    Shape,
    disk_distances,
    exit_distances,
    inside_any,
    polygon_edges,
    quadric_distances,
    quadrics,
    rectangle_edges,
    segment_distances,
)

__all__ = ["RangeSensor"]


class RangeSensor:
    """``n_rays`` range readings (m) from a point, at evenly spaced angles in its frame.

    Ray ``j`` leaves the sensor pose ``(x, y, θ)`` at angle ``θ + 2π j / n_rays`` (ray 0 looks
    along the heading, ray ``n_rays / 4`` to the left) and returns the distance to the first
    point of: the boundary of ``area`` (the convex region the sensor moves in: walls, lane
    edges), the ``obstacles`` (convex polygons, ellipses, disks), and the per-call ``disks``
    and ``boxes`` (dynamic obstacles), clipped to ``[0, max_range]``. The intersections are
    exact (closed form, :mod:`raltper_gym.geometry.rays`). Every reading is ``0.0`` when the
    sensor point lies inside an obstacle or outside ``area``.
    """

    def __init__(
        self,
        n_rays: int,
        max_range: float,
        area: Polygon | None = None,
        obstacles: Sequence[Shape] = (),
    ) -> None:
        if int(n_rays) < 1:
            raise ValueError(f"n_rays must be >= 1, got {n_rays!r}")
        if not 0.0 < float(max_range) < math.inf:
            raise ValueError(f"max_range must be a finite number > 0 (m), got {max_range!r}")
        self.n_rays = int(n_rays)
        self.max_range = float(max_range)
        #: ray angles in the sensor frame (rad), ``2π j / n_rays``
        self.angles = 2.0 * math.pi * np.arange(self.n_rays) / self.n_rays
        self._cos = np.cos(self.angles)
        self._sin = np.sin(self.angles)
        self._unit = np.column_stack([self._cos, self._sin])  # (n_rays, 2), sensor frame
        polys = [s for s in obstacles if isinstance(s, Polygon)]
        quads = [s for s in obstacles if isinstance(s, (Ellipse, Disk))]
        # the polygons' edges in one list; containment is tested on their half-planes
        self._starts, self._vectors = polygon_edges(polys)
        self._area = None if area is None else (np.asarray(area.A), np.asarray(area.b))
        self._poly_A = np.concatenate([p.A for p in polys]) if polys else np.zeros((0, 2))
        self._poly_b = np.concatenate([p.b for p in polys]) if polys else np.zeros(0)
        self._poly_first = np.cumsum([0] + [len(p.b) for p in polys[:-1]]).astype(np.intp)
        self._quad = quadrics(quads) if quads else None

    def directions(self, heading: float) -> np.ndarray:
        """World-frame unit directions ``(n_rays, 2)`` of the rays at sensor ``heading``."""
        c, s = math.cos(heading), math.sin(heading)
        return self._unit @ np.array([[c, s], [-s, c]])

    def measure(
        self,
        pose: Sequence[float] | np.ndarray,
        disks: np.ndarray | None = None,
        boxes: np.ndarray | None = None,
    ) -> np.ndarray:
        """Readings ``(n_rays,)`` float64 (m, in ``[0, max_range]``) from ``pose = (x, y, θ)``.

        ``disks``: ``(n, 3)`` rows ``(cx, cy, r)`` (m); ``boxes``: ``(n, 5)`` rows
        ``(cx, cy, heading, length, width)`` (m, rad), e.g. measured dynamic obstacles.
        """
        o = np.array([float(pose[0]), float(pose[1])])
        if self._area is not None and np.any(self._area[1] - self._area[0] @ o < 0.0):
            return np.zeros(self.n_rays)
        if inside_any(o, self._poly_A, self._poly_b, self._poly_first):
            return np.zeros(self.n_rays)
        d = self.directions(float(pose[2]))
        best = np.full(self.n_rays, self.max_range)
        if self._area is not None:
            best = np.minimum(best, exit_distances(o, d, *self._area))
        starts, vectors = self._starts, self._vectors
        if boxes is not None and len(boxes):
            boxes = np.asarray(boxes, dtype=float).reshape(-1, 5)
            bs, bv = rectangle_edges(boxes[:, :2], boxes[:, 2], boxes[:, 3:5])
            if _inside_rectangles(o, boxes):
                return np.zeros(self.n_rays)
            starts, vectors = np.concatenate([starts, bs]), np.concatenate([vectors, bv])
        if starts.shape[0]:
            best = np.minimum(best, segment_distances(o, d, starts, vectors))
        if self._quad is not None:
            best = np.minimum(best, quadric_distances(o, d, *self._quad))
        if disks is not None and len(disks):
            disks = np.asarray(disks, dtype=float).reshape(-1, 3)
            best = np.minimum(best, disk_distances(o, d, disks))
        return np.minimum(best, self.max_range)


def _inside_rectangles(point: np.ndarray, boxes: np.ndarray) -> bool:
    rel = point - boxes[:, :2]
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    along = np.abs(c * rel[:, 0] + s * rel[:, 1])
    across = np.abs(-s * rel[:, 0] + c * rel[:, 1])
    return bool(np.any((along <= 0.5 * boxes[:, 3]) & (across <= 0.5 * boxes[:, 4])))
