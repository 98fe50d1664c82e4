"""What the open-area envs share (RaltperOpenArea-v0, RaltperOpenAreaDynamic-v0):
:class:`OpenAreaBaseEnv`, the 12 m × 12 m area with the paper's or a random layout and an
optionally jittered start."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from raltper_gym.envs.base import RaltperEnv
from raltper_gym.scenarios import Scenario, jitter_start, open_area_paper, open_area_random

__all__ = ["LAYOUTS", "OpenAreaBaseEnv"]

#: the values of ``config["layout"]``
LAYOUTS = ("paper", "random")

#: the largest ``start_jitter`` accepted: (m, rad)
MAX_START_JITTER = (1.0, math.pi)


class OpenAreaBaseEnv(RaltperEnv):
    """The walled 12 m × 12 m area, start ``(2, 2, π/4)`` and goal ``(10, 10, π/4)`` (before
    ``start_jitter``). Subclasses provide :meth:`default_config` (from
    :meth:`_open_area_config`) and may add dynamic obstacles in :meth:`_make_scenario`."""

    @classmethod
    def _open_area_config(cls) -> dict[str, Any]:
        cfg = cls._common_config()
        cfg.update(
            {
                "layout": "paper",
                "n_random_obstacles": 4,
                # [m, rad]: the start is moved by U(-a, a) per coordinate and turned by
                # U(-b, b) (redrawn until it is free); [0, 0] = the exact start
                "start_jitter": [0.0, 0.0],
            }
        )
        return cfg

    def _validate(self, cfg: dict[str, Any]) -> None:
        super()._validate(cfg)
        if cfg["layout"] not in LAYOUTS:
            raise ValueError(f"config['layout'] must be one of {LAYOUTS}, got {cfg['layout']!r}")
        if int(cfg["n_random_obstacles"]) < 0:
            raise ValueError("config['n_random_obstacles'] must be >= 0")
        if float(cfg["ego_length"]) > 6 or float(cfg["ego_width"]) > 6:
            raise ValueError("the ego must be smaller than half the 12 m area (6 m)")
        jitter = cfg["start_jitter"]
        if len(jitter) != 2 or not all(
            0.0 <= float(j) <= top for j, top in zip(jitter, MAX_START_JITTER, strict=False)
        ):
            raise ValueError(
                f"config['start_jitter'] must be [position (m), heading (rad)] with "
                f"0 <= position <= {MAX_START_JITTER[0]:g} and 0 <= heading <= π, got {jitter!r}"
            )

    def _layout(self, rng: np.random.Generator) -> Scenario:
        """The static layout with its (jittered) start, drawn from ``rng``."""
        cfg = self.config
        length, width, dt = float(cfg["ego_length"]), float(cfg["ego_width"]), float(cfg["dt"])
        if cfg["layout"] == "paper":
            sc = open_area_paper(dt=dt, length=length, width=width)
        else:
            sc = open_area_random(
                rng, dt=dt, length=length, width=width, n_obstacles=int(cfg["n_random_obstacles"])
            )
        position, heading = (float(v) for v in cfg["start_jitter"])
        return jitter_start(rng, sc, position, heading)

    def _make_scenario(self, rng: np.random.Generator) -> Scenario:
        return self._layout(rng)
