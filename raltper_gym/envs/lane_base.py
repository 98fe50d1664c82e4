"""What the lane envs share (RaltperLane-v0 and the lane stress envs): :class:`LaneBaseEnv`.

The paper's 3 m lane (:func:`~raltper_gym.scenarios.lane_scenario`), its configuration keys
and their checks; each concrete env adds its pedestrians (:meth:`LaneBaseEnv._pedestrians`).
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np

from raltper_gym.envs.base import RaltperEnv
from raltper_gym.scenarios import PedestrianModel, Scenario, lane_scenario

__all__ = ["LaneBaseEnv"]


class LaneBaseEnv(RaltperEnv):
    """A straight one-way lane ``|y| <= lane_width / 2`` from ``x = -5`` m to ``lane_length``,
    the ego at ``(0, 0, 0)`` and the goal ``goal_distance`` ahead, with walking pedestrians.

    Subclasses provide :meth:`default_config` (from :meth:`_lane_config`) and
    :meth:`_pedestrians`.
    """

    @classmethod
    def _lane_config(cls) -> dict[str, Any]:
        """The common keys plus the lane's and its pedestrians' shared keys."""
        cfg = cls._common_config()
        cfg.update(
            {
                "lane_width": 3.0,  # m
                "lane_length": 40.0,  # m, lane runs from x = -5 to lane_length
                "goal_distance": 30.0,  # m ahead of the start
                "pedestrian_radius": 0.3,  # m
                **cls._walker_config(),
            }
        )
        return cfg

    def _validate(self, cfg: dict[str, Any]) -> None:
        super()._validate(cfg)
        self._validate_walkers(cfg)
        if float(cfg["pedestrian_radius"]) <= 0:
            raise ValueError("config['pedestrian_radius'] must be > 0")
        if 2 * float(cfg["pedestrian_radius"]) >= float(cfg["lane_width"]):
            raise ValueError(
                f"config['pedestrian_radius'] = {cfg['pedestrian_radius']} m must be < "
                f"lane_width / 2 = {float(cfg['lane_width']) / 2:g} m: the pedestrian's disk "
                "must fit in the lane"
            )
        if float(cfg["lane_width"]) <= float(cfg["ego_width"]):
            raise ValueError(
                f"lane_width ({cfg['lane_width']} m) must exceed ego_width "
                f"({cfg['ego_width']} m): the ego could not fit in the lane"
            )
        self._validate_pedestrians(cfg)
        g = float(cfg["goal_distance"])
        if not 0 < g <= float(cfg["lane_length"]) - float(cfg["ego_length"]) / 2:
            raise ValueError(
                f"goal_distance = {g} m lies outside the lane (0, lane_length - ego_length/2]; "
                "increase lane_length or reduce goal_distance"
            )

    def _validate_pedestrians(self, cfg: dict[str, Any]) -> None:
        """Checks of the env's own pedestrian keys (between the lane's and the goal's)."""

    @abstractmethod
    def _pedestrians(self, rng: np.random.Generator) -> tuple[PedestrianModel, ...]:
        """The episode's pedestrians (random ones draw from ``rng``)."""

    def _make_scenario(self, rng: np.random.Generator) -> Scenario:
        cfg = self.config
        return lane_scenario(
            dt=float(cfg["dt"]),
            lane_width=float(cfg["lane_width"]),
            lane_length=float(cfg["lane_length"]),
            goal_distance=float(cfg["goal_distance"]),
            length=float(cfg["ego_length"]),
            width=float(cfg["ego_width"]),
            pedestrians=self._pedestrians(rng),
        )
