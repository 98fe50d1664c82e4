"""Many obstacles: one tracker per obstacle, with association, births, deaths and dropouts."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from planners.prediction.base import FloatArray, ObstaclePrediction, Tracker, _positive, _steps


@dataclass
class Track:
    """One obstacle track kept by :class:`MultiObstacleTracker`.

    Attributes:
        track_id: the track's id (the given id / slot index, or an automatic counter).
        tracker: its single-obstacle tracker.
        hits: number of measurements fused, including the one it was born from.
        missed: consecutive updates without a measurement (masked out, not associated, or a
            sensor dropout).
    """

    track_id: int
    tracker: Tracker
    hits: int = 1
    missed: int = 0


_FAR = 1e12


class MultiObstacleTracker:
    """One :class:`Tracker` per obstacle, with association, births, deaths and dropouts.

    Association per :meth:`update`:

    * by id when ``ids`` are given (or, with ``by_index=True`` and ``ids=None``, by the row
      index: the envs give each obstacle a fixed slot);
    * otherwise gated nearest neighbour: the optimal assignment
      (``scipy.optimize.linear_sum_assignment``) on the Euclidean distances between each
      track's one-step predicted centre and the measurements; pairs farther than ``gate`` are
      not associated.

    A measurement left unassociated starts a new track (``factory(measurement)``). A track
    without a measurement is predicted only (``update(None)``); it is removed at the update
    that brings its consecutive misses to ``max_missed``, or at once by :meth:`drop`.

    Sensor dropouts: a row marked valid by ``mask`` whose centre is not finite (NaN or inf in
    either coordinate) means "not observed this step". It is treated like a masked-out row --
    its track, if any, is predicted only and counts a miss; it is not associated and never
    starts a track -- and it is counted in :attr:`last_dropouts`.

    Args:
        factory: builds a tracker from a first measured centre ``(2,)`` (m), e.g. a
            :class:`TrackerConfig`.
        gate: association gate (m), > 0, for nearest-neighbour association.
        max_missed: consecutive misses at which a track is deleted, >= 1.
        by_index: associate by row index when ``ids`` is None.
        factory_takes_id: call ``factory(measurement, track_id)`` instead, so that a new
            track can take the prior of its own obstacle (e.g. a slot's noise model).
    """

    def __init__(
        self,
        factory: Callable[..., Tracker],
        *,
        gate: float = 2.0,
        max_missed: int = 5,
        by_index: bool = False,
        factory_takes_id: bool = False,
    ) -> None:
        if not callable(factory):
            raise ValueError("factory must be callable: measurement (2,) -> Tracker")
        self._factory = factory
        self._gate = _positive("gate", gate)
        if isinstance(max_missed, bool) or not isinstance(max_missed, (int, np.integer)):
            raise ValueError(f"max_missed must be an int >= 1, got {max_missed!r}")
        if max_missed < 1:
            raise ValueError(f"max_missed must be an int >= 1, got {max_missed!r}")
        self._max_missed = int(max_missed)
        self._by_index = bool(by_index)
        self._factory_takes_id = bool(factory_takes_id)
        self._tracks: dict[int, Track] = {}
        self._next_id = 0
        self._last_dropouts = 0

    def reset(self) -> None:
        """Forget every track, restart automatic ids at 0 and set :attr:`last_dropouts` to 0."""
        self._tracks = {}
        self._next_id = 0
        self._last_dropouts = 0

    def drop(self, track_id: int) -> None:
        """Remove the track ``track_id`` if there is one; no error if there is none.

        Use it to restart a track, e.g. when the obstacle in a slot changed: the next valid
        measurement with that id (or slot index) is a birth with a fresh tracker. Automatic
        ids are not reused.

        Raises:
            ValueError: if ``track_id`` is not an int.
        """
        if isinstance(track_id, bool) or not isinstance(track_id, (int, np.integer)):
            raise ValueError(f"track_id must be an int, got {track_id!r}")
        self._tracks.pop(int(track_id), None)

    @property
    def last_dropouts(self) -> int:
        """Number of sensor dropouts in the last :meth:`update`: rows marked valid by ``mask``
        whose centre was not finite (0 before the first update and after :meth:`reset`)."""
        return self._last_dropouts

    @property
    def tracks(self) -> dict[int, Track]:
        """Live tracks by id (a new dict; the :class:`Track` objects are the live ones)."""
        return dict(sorted(self._tracks.items()))

    def __len__(self) -> int:
        return len(self._tracks)

    def update(
        self,
        measurements: ArrayLike,
        mask: ArrayLike | None = None,
        ids: ArrayLike | None = None,
    ) -> None:
        """Advance every track by one step and fuse this step's measurements.

        Args:
            measurements: ``(K, 2)`` measured centres (m); rows with ``mask`` False are
                ignored (they may hold padding or NaN). A row with ``mask`` True and a NaN or
                inf is a sensor dropout: not observed this step (see the class docstring),
                counted in :attr:`last_dropouts`.
            mask: ``(K,)`` bool, True where the row is a real measurement (default: all).
            ids: ``(K,)`` int obstacle ids for association by id (unique among valid rows,
                dropouts included).

        Raises:
            ValueError: for a wrong shape or dtype of ``measurements``, ``mask`` or ``ids``,
                or repeated ids; the tracks are then left unchanged.
        """
        z, valid, id_arr = self._check_inputs(measurements, mask, ids)
        dropout = valid & ~np.all(np.isfinite(z), axis=1)
        rows = np.flatnonzero(valid & ~dropout)
        self._last_dropouts = int(np.count_nonzero(dropout))
        assigned: dict[int, int] = {}  # track id -> row
        births: list[tuple[int | None, int]] = []  # (id or None for automatic, row)
        if id_arr is not None:
            for r in rows.tolist():
                tid = int(id_arr[r])
                if tid in self._tracks:
                    assigned[tid] = r
                else:
                    births.append((tid, r))
        else:
            assigned, unmatched = self._associate_nearest(z, rows)
            births.extend((None, row) for row in unmatched)

        for tid in list(self._tracks):
            track = self._tracks[tid]
            if tid in assigned:
                track.tracker.update(z[assigned[tid]])
                track.hits += 1
                track.missed = 0
            else:
                track.tracker.update(None)
                track.missed += 1
                if track.missed >= self._max_missed:
                    del self._tracks[tid]

        for given, row in births:
            tid = self._next_id if given is None else given
            self._next_id = max(self._next_id, tid + 1)
            first = z[row].copy()
            tracker = self._factory(first, tid) if self._factory_takes_id else self._factory(first)
            self._tracks[tid] = Track(tid, tracker)

    def predict(self, n: int, dt: float | None = None) -> list[tuple[int, ObstaclePrediction]]:
        """``(track id, prediction of steps 1..n)`` for every live track, sorted by id."""
        n = _steps(n)
        return [(tid, self._tracks[tid].tracker.predict(n, dt)) for tid in sorted(self._tracks)]

    def _check_inputs(
        self, measurements: ArrayLike, mask: ArrayLike | None, ids: ArrayLike | None
    ) -> tuple[FloatArray, NDArray[np.bool_], NDArray[np.int64] | None]:
        z = np.asarray(measurements, dtype=float)
        if z.size == 0:
            z = z.reshape(0, 2)
        if z.ndim != 2 or z.shape[1] != 2:
            raise ValueError(f"measurements must have shape (K, 2), got {z.shape}")
        k = z.shape[0]
        if mask is None:
            valid = np.ones(k, dtype=bool)
        else:
            m = np.asarray(mask)
            if m.shape != (k,) or m.dtype != np.bool_:
                raise ValueError(
                    f"mask must be a bool array of shape ({k},), got dtype {m.dtype} shape "
                    f"{m.shape}; use np.asarray(mask, dtype=bool)"
                )
            valid = m.copy()
        id_arr: NDArray[np.int64] | None = None
        if ids is not None:
            a = np.asarray(ids)
            if a.shape != (k,) or not np.issubdtype(a.dtype, np.integer):
                raise ValueError(
                    f"ids must be an integer array of shape ({k},), got dtype {a.dtype} shape "
                    f"{a.shape}"
                )
            id_arr = a.astype(np.int64)
        elif self._by_index:
            id_arr = np.arange(k, dtype=np.int64)
        if id_arr is not None:
            used = id_arr[valid]
            if np.unique(used).size != used.size:
                raise ValueError("ids must be unique among the valid (mask True) rows")
        return z, valid, id_arr

    def _associate_nearest(
        self, z: FloatArray, rows: NDArray[np.intp]
    ) -> tuple[dict[int, int], list[int]]:
        tids = sorted(self._tracks)
        if not tids or rows.size == 0:
            return {}, [int(r) for r in rows]
        predicted = np.array([self._tracks[t].tracker.predict(1).means[0] for t in tids])
        dist = np.linalg.norm(predicted[:, None, :] - z[rows][None, :, :], axis=2)
        cost = np.where(dist <= self._gate, dist, _FAR)
        ti, ri = linear_sum_assignment(cost)
        assigned: dict[int, int] = {}
        for t, r in zip(ti, ri, strict=True):
            if dist[t, r] <= self._gate:
                assigned[tids[t]] = int(rows[r])
        used = set(assigned.values())
        return assigned, [int(r) for r in rows if int(r) not in used]
