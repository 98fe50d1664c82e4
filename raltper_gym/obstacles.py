"""Dynamic obstacles: pedestrians with Gaussian motion and measurement noise.

:class:`PedestrianWorld` simulates the :class:`~raltper_gym.scenarios.PedestrianModel` s of a
scenario: the paper's lane pedestrian (a drift along x, an AR(1) lateral wander) and its
generalisations (any heading, a standing start, hard lateral bands, a route end, a
Markov-switching walk). The whole noise sequence of an episode comes from one generator
seeded at ``reset``, and the pedestrians never react to the ego. So for one seed their true
motion and the measurement noise are identical whatever actions are taken ("identical
worlds").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.signal import lfilter

from raltper_gym.scenarios import PedestrianModel

#: a step count no episode reaches (the cap of the set-off steps)
_NEVER = float(2**62)

__all__ = ["PedestrianWorld"]


class PedestrianWorld:
    """True and measured centres of ``n`` pedestrians at integer time steps.

    ``true(k)`` and ``measured(k)`` are ``(n, 2)`` arrays (m); step 0 is the reset state.
    Trajectories are generated in chunks of ``chunk`` steps and extended on demand, so long
    episodes stay cheap and the sequence for a seed does not depend on how far it is read.

    Per chunk of ``m`` steps the generator gives, in this order: the process noise
    ``(m, n, 2)``, the measurement noise ``(m, n, 2)`` and, when some pedestrian has a
    :class:`~raltper_gym.scenarios.SwitchingMotion`, one uniform ``(m, n_switching)`` for the
    mode switches; so the paper's lane pedestrian (a "plain" model) draws exactly what it
    always did. Plain models are simulated in closed form (cumulative sums and a linear
    filter), the others step by step in their track frame.
    """

    def __init__(
        self,
        models: Sequence[PedestrianModel],
        dt: float,
        rng: np.random.Generator,
        chunk: int = 128,
    ) -> None:
        self.models = tuple(models)
        self.dt = float(dt)
        self._rng = rng
        self._chunk = int(chunk)
        n = len(self.models)
        self._speed = np.array([m.speed for m in self.models], dtype=float)
        self._yref = np.array([m.lateral_reference for m in self.models], dtype=float)
        self._beta = np.array([m.lateral_reversion for m in self.models], dtype=float)
        self._q = np.array([m.process_noise_std for m in self.models], dtype=float)
        self._r = np.array([m.measurement_noise_std for m in self.models], dtype=float)
        start = np.array([m.start for m in self.models], dtype=float).reshape(n, 2)
        self._true = start[None].copy()
        self._meas = (start + self._r[:, None] * self._rng.standard_normal((n, 2)))[None]
        self._plain = [i for i, m in enumerate(self.models) if m.is_plain]
        self._general = [i for i, m in enumerate(self.models) if not m.is_plain]
        self._switching = [i for i, m in enumerate(self.models) if m.switching is not None]
        self._prepare_general(start)

    def _prepare_general(self, start: np.ndarray) -> None:
        g = self._general
        models = [self.models[i] for i in g]
        h = np.array([m.heading for m in models], dtype=float)
        self._along = np.stack([np.cos(h), np.sin(h)], axis=-1).reshape(len(g), 2)
        self._cross = np.stack([-np.sin(h), np.cos(h)], axis=-1).reshape(len(g), 2)
        s0 = np.sum(start[g] * self._along, axis=1)
        self._s = s0.copy()  # along-track coordinate now (m)
        self._c = np.sum(start[g] * self._cross, axis=1)  # cross-track coordinate now (m)
        #: the last step at which each general model still stands at its start
        # (capped: a set-off time beyond 2**62 steps, e.g. with a tiny dt, is never, and does
        # not overflow the int array)
        self._wait = np.array(
            [max(0, round(min(m.start_time / self.dt, _NEVER))) for m in models], dtype=np.int64
        )
        length = np.array(
            [np.inf if m.route_length is None else m.route_length for m in models], dtype=float
        )
        self._s_lo = np.where(np.isfinite(length), s0, -np.inf)
        self._s_hi = s0 + length
        self._s_nom = s0.copy()  # nominal progress s_start + speed · t_walked (m)
        self._s_dev = np.array(
            [np.inf if m.progress_band is None else m.progress_band for m in models], dtype=float
        )
        band = [(-np.inf, np.inf) if m.lateral_band is None else m.lateral_band for m in models]
        self._c_lo = np.array([b[0] for b in band], dtype=float)
        self._c_hi = np.array([b[1] for b in band], dtype=float)
        # the switching models: cumulative transition rows, velocity tables, current modes
        motions = [self.models[i].switching for i in self._switching]
        self._cum = [
            np.cumsum(np.asarray(sm.transition, dtype=float), axis=1) for sm in motions if sm
        ]
        self._vel = [np.asarray(sm.velocities, dtype=float) for sm in motions if sm]
        self._mode = np.array([sm.initial for sm in motions if sm], dtype=int)
        self._modes = self._mode[None].copy()  # (steps, n_switching): the mode at each step

    @property
    def n(self) -> int:
        """Number of pedestrians."""
        return len(self.models)

    def _extend(self, upto: int) -> None:
        n = self.n
        while self._true.shape[0] <= upto:
            m = self._chunk
            w = self._q[None, :, None] * self._rng.standard_normal((m, n, 2))
            v = self._r[None, :, None] * self._rng.standard_normal((m, n, 2))
            u = self._rng.random((m, len(self._switching))) if self._switching else None
            prev = self._true[-1]
            new = np.empty((m, n, 2))
            # plain: x a random walk with drift; y the AR(1) y' = (1 - β) y + β y_ref + w
            p = self._plain
            if p:
                new[:, p, 0] = prev[p, 0] + np.cumsum(self._speed[p] * self.dt + w[:, p, 0], axis=0)
                for i in p:
                    a = 1.0 - self._beta[i]
                    drive = self._beta[i] * self._yref[i] + w[:, i, 1]
                    y, _ = lfilter([1.0], [1.0, -a], drive, zi=[a * prev[i, 1]])
                    new[:, i, 1] = y
            if self._general:
                new[:, self._general] = self._step_general(w, u, first=self._true.shape[0])
            self._true = np.concatenate([self._true, new])
            self._meas = np.concatenate([self._meas, new + v])

    def _step_general(self, w: np.ndarray, u: np.ndarray | None, first: int) -> np.ndarray:
        """Steps ``first .. first + m - 1`` of the general models, in their track frames."""
        g = self._general
        m = w.shape[0]
        wg = w[:, g]  # (m, G, 2)
        ws = np.sum(wg * self._along, axis=-1)  # (m, G): along-track noise
        wc = np.sum(wg * self._cross, axis=-1)  # cross-track noise
        beta, cref, speed = self._beta[g], self._yref[g], self._speed[g]
        col = [g.index(i) for i in self._switching]  # switching model j is general column col[j]
        out = np.empty((m, len(g), 2))
        modes = np.empty((m, len(self._switching)), dtype=int)
        s, c, s_nom = self._s, self._c, self._s_nom
        for k in range(m):
            v_along = speed.copy()
            v_cross = np.zeros(len(g))
            for j, cum in enumerate(self._cum):
                assert u is not None
                mode = min(int(np.searchsorted(cum[self._mode[j]], u[k, j], "right")), len(cum) - 1)
                self._mode[j] = mode
                v_along[col[j]], v_cross[col[j]] = self._vel[j][mode]
            modes[k] = self._mode
            moving = first + k > self._wait
            s = np.where(moving, s + v_along * self.dt + ws[k], s)
            c = np.where(moving, (1.0 - beta) * c + beta * cref + v_cross * self.dt + wc[k], c)
            s_nom = np.where(moving, s_nom + speed * self.dt, s_nom)
            s = np.clip(s, s_nom - self._s_dev, s_nom + self._s_dev)
            s = np.clip(s, self._s_lo, self._s_hi)
            c = np.clip(c, self._c_lo, self._c_hi)
            out[k] = s[:, None] * self._along + c[:, None] * self._cross
        self._s, self._c, self._s_nom = s, c, s_nom
        self._modes = np.concatenate([self._modes, modes])
        return out

    def true(self, k: int) -> np.ndarray:
        """True centres at step ``k``, shape ``(n, 2)``."""
        if k >= self._true.shape[0]:
            self._extend(k)
        return self._true[k]

    def measured(self, k: int) -> np.ndarray:
        """Measured centres at step ``k`` (true + Gaussian noise), shape ``(n, 2)``."""
        if k >= self._meas.shape[0]:
            self._extend(k)
        return self._meas[k]

    def mode(self, k: int) -> np.ndarray:
        """Mode index at step ``k`` of each pedestrian, ``(n,)`` int: its
        :class:`~raltper_gym.scenarios.SwitchingMotion` mode, -1 for the others."""
        if k >= self._true.shape[0]:
            self._extend(k)
        out = np.full(self.n, -1, dtype=int)
        if self._switching:
            out[self._switching] = self._modes[k]
        return out
