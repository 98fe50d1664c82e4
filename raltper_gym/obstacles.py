"""Dynamic obstacles: pedestrians with Gaussian motion and measurement noise.

The whole noise sequence of an episode comes from one generator seeded at ``reset``, and the
pedestrians never react to the ego. So for one seed their true motion and the measurement
noise are identical whatever actions are taken ("identical worlds").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.signal import lfilter

from raltper_gym.scenarios import PedestrianModel

__all__ = ["PedestrianWorld"]


class PedestrianWorld:
    """True and measured centres of ``n`` pedestrians at integer time steps.

    ``true(k)`` and ``measured(k)`` are ``(n, 2)`` arrays (m); step 0 is the reset state.
    Trajectories are generated in chunks of ``chunk`` steps and extended on demand, so long
    episodes stay cheap and the sequence for a seed does not depend on how far it is read.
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
            prev = self._true[-1]
            new = np.empty((m, n, 2))
            # x: a random walk with drift; y: the AR(1) y' = (1 - β) y + β y_ref + w
            new[:, :, 0] = prev[:, 0] + np.cumsum(self._speed * self.dt + w[:, :, 0], axis=0)
            for i in range(n):
                a = 1.0 - self._beta[i]
                drive = self._beta[i] * self._yref[i] + w[:, i, 1]
                y, _ = lfilter([1.0], [1.0, -a], drive, zi=[a * prev[i, 1]])
                new[:, i, 1] = y
            self._true = np.concatenate([self._true, new])
            self._meas = np.concatenate([self._meas, new + v])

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
