"""World ids: which seeds of a run draw the same world.

Seeds are not independent trials when they draw the same world: the paper's static open area
is one world whatever the seed, so ten seeds there are one trial repeated. The ``world``
column of ``episodes.csv`` is :class:`WorldHash` of the episode; the summary counts distinct
worlds and bases its intervals on them when they are fewer than the episodes.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np

__all__ = ["WORLD_STEPS", "WorldHash", "true_centres"]

#: steps of the obstacle stream (after the reset) that identify an episode's world
WORLD_STEPS = 20


def _canonical(x: Any, out: list[bytes]) -> None:
    """Append a byte representation of ``x`` that equal values share (floats to 1e-9)."""
    if is_dataclass(x) and not isinstance(x, type):
        out.append(type(x).__name__.encode())
        for f in fields(x):
            out.append(f.name.encode())
            _canonical(getattr(x, f.name), out)
    elif isinstance(x, np.ndarray) or isinstance(x, float | np.floating):
        a = np.asarray(x)
        if a.dtype.kind in "fc" or a.dtype.kind in "iub":
            a = np.round(a.astype(float), 9) + 0.0  # + 0.0: -0.0 -> 0.0
        out.append(repr(a.shape).encode() + a.tobytes())
    elif isinstance(x, Mapping):
        for k in sorted(x, key=str):
            out.append(str(k).encode())
            _canonical(x[k], out)
    elif isinstance(x, list | tuple):
        out.append(b"[%d" % len(x))
        for v in x:
            _canonical(v, out)
    else:
        out.append(repr(x).encode())


def true_centres(info: Mapping[str, Any]) -> np.ndarray:
    """The true obstacle centres of a step's ``info``, ``(n, 2)``: ``true_obstacles`` without
    its non-finite rows (the walker envs' slots past the episode's walkers are inf)."""
    true = np.asarray(info.get("true_obstacles", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    return true[np.all(np.isfinite(true), axis=1)]


class WorldHash:
    """The id of an episode's world: its scenario and the first :data:`WORLD_STEPS` steps of
    its obstacle stream (true centres ``info["true_obstacles"]`` and the measured, masked
    ``obs["obstacles"]``; an episode that ends sooner is completed past its end by
    :meth:`complete`). Two seeds share an id when they draw the same world (a static map
    without noise, e.g. the paper's open area, is one world whatever the seed)."""

    def __init__(self, scenario: Any) -> None:
        parts: list[bytes] = []
        _canonical(scenario, parts)
        self._h = hashlib.sha256(b"".join(parts))
        self._steps = 0

    def add(self, obs: Mapping[str, Any], info: Mapping[str, Any]) -> None:
        if self._steps > WORLD_STEPS:
            return
        self._steps += 1
        parts: list[bytes] = []
        _canonical(true_centres(info), parts)
        if isinstance(obs, Mapping) and "obstacles" in obs:
            meas = np.asarray(obs["obstacles"], dtype=float)
            mask = np.asarray(obs.get("obstacles_mask", np.ones(len(meas))), bool)
            _canonical(meas[mask], parts)
        self._h.update(b"".join(parts))

    @property
    def missing(self) -> int:
        """Steps still to add before the id is complete (0 once it covers the reset and
        :data:`WORLD_STEPS` steps)."""
        return max(0, WORLD_STEPS + 1 - self._steps)

    def complete(self, env: Any, action: Any) -> None:
        """Add the :attr:`missing` steps of an episode that ended (or was cut) before
        :data:`WORLD_STEPS` steps by stepping its ``env`` on past the end with ``action``
        held (the zero action). The obstacle stream does not wait for the ego, so the id
        stays that of the seed's world, whenever the episode ended; without this an episode
        that ended early had an id of its own. An env that refuses to step leaves the id
        as it is."""
        try:
            while self.missing:
                obs, _, _, _, info = env.step(action)
                self.add(obs, info)
        except Exception:  # the id stays partial, deterministically
            return

    def hexdigest(self) -> str:
        return self._h.hexdigest()[:16]
