"""The cost-to-go estimate of the Hybrid A* search: a holonomic distance with obstacles.

The footprint is relaxed to the disk of its inradius about the reference point, free to move
in any direction: the cells of a grid where that disk fits (with the collision margin) form an
8-connected graph, built once per map, and a 2-D Dijkstra from the goal's cell gives every cell
its distance to the goal around the obstacles (one table per goal, a few kept in a cache). The
estimate is the larger of the Euclidean distance and that table's distance less twice the
grid's error (a cell's centre is within that error of any point of the cell).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from planners.hybrid_astar.footprint import FootprintChecker, distance_field, half_planes

__all__ = ["GoalTable", "HolonomicHeuristic"]


@dataclass
class GoalTable:
    """Holonomic distances (m) of every heuristic cell to one goal's cell."""

    dist: list[float]  #: per cell (flat index ``iy * nx + ix``); inf where unreachable
    time_s: float  #: wall-clock time (s) of building it (0 when it came from the cache)


class HolonomicHeuristic:
    """The holonomic-with-obstacles distance on a grid of cell ``resolution`` (m) over the
    drivable area of ``checker``, for a footprint that must keep ``margin`` (m) from the
    obstacles.

    Construction builds the free-cell graph (once per map); :meth:`table` runs the goal's
    Dijkstra (cached per goal cell, least recently used dropped first).
    """

    def __init__(
        self,
        checker: FootprintChecker,
        margin: float,
        resolution: float,
        max_cached_goals: int = 8,
    ) -> None:
        self._tables: dict[int, GoalTable] = {}
        #: how many goals' tables are kept (least recently used dropped first)
        self.max_cached_goals = max_cached_goals
        chk = checker
        h = resolution
        dv = np.asarray(chk.drivable.vertices, dtype=float)
        # a reference point inside the footprint stays in the drivable area; one outside it
        # can be up to the circumradius beyond
        pad = 0.0 if chk.inradius >= 0.0 else chk.circumradius + h
        self._hx0 = float(dv[:, 0].min()) - pad
        self._hy0 = float(dv[:, 1].min()) - pad
        self._hnx = math.ceil((float(dv[:, 0].max()) + pad - self._hx0) / h) + 1
        self._hny = math.ceil((float(dv[:, 1].max()) + pad - self._hy0) / h) + 1
        self._hinv = 1.0 / h
        #: bound (m) on the distance from any point of a cell to the cell's centre
        self.grid_error = h * math.sqrt(0.5)
        herr = self.grid_error
        gx = self._hx0 + h * np.arange(self._hnx)
        gy = self._hy0 + h * np.arange(self._hny)
        xx, yy = np.meshgrid(gx, gy)
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        r_in = max(chk.inradius, 0.0)
        need = r_in + margin + 1.0  # only "clearance >= r_in + margin - herr"
        clear = np.full(len(pts), np.inf)
        for shape in chk.obstacles:
            clear = np.minimum(clear, distance_field(shape, pts, need))
        # a valid pose has its reference point's clearance > inradius + margin and, the
        # reference point being inside the footprint, at least the inradius inside the
        # drivable area; a cell centre is within herr of any point of its cell
        free = clear >= r_in + margin - herr
        if chk.inradius >= 0.0:
            drv = half_planes(chk.drivable)
            a = np.array([[ax, ay] for ax, ay, _ in drv])
            b = np.array([bb for _, _, bb in drv])
            free &= np.min(b - pts @ a.T, axis=1) >= r_in - herr
        self._hfree = free
        nx, ny = self._hnx, self._hny
        idx = np.arange(nx * ny).reshape(ny, nx)
        rows, cols, wts = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            lo, hi = max(0, -dx), nx - max(0, dx)
            a_idx = idx[0 : ny - dy, lo:hi]
            b_idx = idx[dy:ny, lo + dx : hi + dx]
            ok = free[a_idx] & free[b_idx]
            rows.append(a_idx[ok])
            cols.append(b_idx[ok])
            wts.append(np.full(int(ok.sum()), h * math.hypot(dx, dy)))
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        w_all = np.concatenate(wts)
        n = nx * ny
        self._hgraph = coo_matrix(
            (np.concatenate([w_all, w_all]), (np.concatenate([r, c]), np.concatenate([c, r]))),
            shape=(n, n),
        ).tocsr()

    def cell(self, x: float, y: float) -> int:
        """Flat index of the cell whose centre is nearest ``(x, y)`` (-1 off the grid)."""
        fx = (x - self._hx0) * self._hinv + 0.5
        fy = (y - self._hy0) * self._hinv + 0.5
        if fx < 0.0 or fy < 0.0:
            return -1
        ix, iy = int(fx), int(fy)
        if ix >= self._hnx or iy >= self._hny:
            return -1
        return iy * self._hnx + ix

    def table(self, gx: float, gy: float) -> GoalTable | None:
        """Holonomic distances (m) to the goal's cell, cached per goal cell; ``None`` when the
        goal's cell is not free (then :meth:`estimate` falls back to the Euclidean distance)."""
        cell = self.cell(gx, gy)
        if cell < 0 or not self._hfree[cell]:
            return None
        cached = self._tables.pop(cell, None)
        if cached is not None:
            self._tables[cell] = cached  # most recently used last
            return GoalTable(cached.dist, 0.0)
        t0 = time.perf_counter()
        dist = dijkstra(self._hgraph, directed=True, indices=cell)
        table = GoalTable(np.asarray(dist, dtype=float).tolist(), time.perf_counter() - t0)
        self._tables[cell] = table
        while len(self._tables) > self.max_cached_goals:
            del self._tables[next(iter(self._tables))]  # least recently used
        return table

    def estimate(self, x: float, y: float, gx: float, gy: float, table: GoalTable | None) -> float:
        """Cost-to-go estimate (m) from ``(x, y)`` to the goal ``(gx, gy)`` whose table is
        ``table`` (inf: unreachable even for the relaxation)."""
        e = math.hypot(x - gx, y - gy)
        if table is None:
            return e
        cell = self.cell(x, y)
        if cell < 0:
            return math.inf
        return max(e, table.dist[cell] - 2.0 * self.grid_error)
