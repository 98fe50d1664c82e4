"""RaltperLaneErratic-v0: the lane with a stop-and-go pedestrian, off the CV model (stress suite).

The pedestrian stops, goes and switches direction: its motion is not the tracker's
constant-velocity model."""

from __future__ import annotations

from typing import Any

import numpy as np

from raltper_gym.envs.lane_base import LaneBaseEnv
from raltper_gym.scenarios import PedestrianModel, erratic_motion, lane_band

__all__ = ["LaneErraticEnv"]


class LaneErraticEnv(LaneBaseEnv):
    """
    ## Description

    The 3 m lane of RaltperLane-v0 (``|y| <= 1.5`` m, x from -5 m to 40 m) with its
    pedestrian starting 6 m ahead at ``y = 1.15`` m, who does not keep walking: they stop,
    turn back, step aside and walk on, switching at random (a Markov-switching walk). A
    planner whose tracker predicts constant velocity (the nominal model in
    ``env.unwrapped.scenario``) is wrong in a realistic way: a pedestrian it expects to
    move on stops in front of it or walks back towards it. The 3 m × 2 m differential-drive
    ego starts at ``(0, 0, 0)`` and must overtake and reach a goal 30 m ahead.

    ## Action Space

    ``Box([-2, -π/6], [2, π/6], (2,), float32)``: linear speed ``v`` (m/s) and yaw rate ``ω``
    (rad/s). Out-of-range actions are clipped; NaN/inf, a wrong shape or a non-real dtype
    raise ``ValueError``.

    ## Observation Space

    ``Dict`` with the :data:`~raltper_gym.envs.observation.BASE_KEYS`
    (:mod:`raltper_gym.envs.observation` defines the keys and spaces), K = 1:

    | key | shape | meaning |
    |-----|-------|---------|
    | ``ego`` | (3,) | ego pose ``x, y`` (m), ``θ`` (rad, in [-π, π)) |
    | ``goal`` | (3,) | goal pose ``(30, 0, 0)`` |
    | ``obstacles`` | (1, 2) | *measured* pedestrian centre (m), true + N(0, 0.1²) |
    | ``obstacles_mask`` | (1,) | 1 while the pedestrian is observed |
    | ``ranges`` | (n,) | optional: ranges (m) from the ego centre, ray ``j`` at ``θ + 2πj/n`` |
    | ``goal_ego`` | (3,) | optional: goal in the ego frame ``dx, dy`` (m), ``dθ`` (rad) |

    The mode is not observed. Sensor keys: ``config["observation"]["ranges"] = n >= 1``.

    ## Rewards

    As RaltperLane-v0: per step ``progress · Δ(distance to goal) − time − control · |u|²``;
    ``− collision``, ``− offroad``, ``+ goal`` once (defaults 1, 0.01, 0.001, 10, 10, 10).

    ## Starting State

    Ego at ``(0, 0, 0)``; pedestrian at ``(pedestrian_x, pedestrian_y) = (6, 1.15)`` m in
    mode ``walk``.

    ## Episode End

    Terminated on reaching the goal (centre within 0.5 m), a collision with the pedestrian
    (true geometry) or a footprint corner leaving the lane. Truncated after ``max_steps``
    (300 = 30 s) by the TimeLimit wrapper.

    ## Uncertainty

    Each step (``dt`` = 0.1 s) the mode switches with the probabilities of
    :data:`~raltper_gym.scenarios.ERRATIC_TRANSITION` (row: from, column: to):

    | from \\\\ to | walk | stop | reverse | step_left | step_right |
    |---|---|---|---|---|---|
    | walk | 0.96 | 0.02 | 0.01 | 0.005 | 0.005 |
    | stop | 0.05 | 0.93 | 0.01 | 0.005 | 0.005 |
    | reverse | 0.05 | 0.03 | 0.92 | 0 | 0 |
    | step_left | 0.10 | 0.02 | 0 | 0.88 | 0 |
    | step_right | 0.10 | 0.02 | 0 | 0 | 0.88 |

    (mean dwell times 2.5, 1.43, 1.25, 0.83, 0.83 s; stationary shares 59 %, 23 %, 10 %,
    3.5 %, 3.5 %; the probabilities are per step, so another ``dt`` scales the dwell times)
    and the pedestrian then moves with that mode's velocity ``(along x, across)``: walk
    ``(v, 0)``, stop ``(0, 0)``, reverse ``(-0.5 v, 0)``, step_left ``(0.3 v, +0.4)``,
    step_right ``(0.3 v, -0.4)`` m/s with ``v = pedestrian_speed`` (1 m/s): mean progress
    0.56 v along x. On top: ``x += w_x``, ``y += 0.3 (1.15 − y) + w_y``,
    ``w ~ N(0, 0.05²)`` (``process_noise_std``), so a sidestep saturates 0.13 m off the
    line, and a hard lateral band: the centre never comes closer to the lane centre than
    0.85 m (``-1.5 + ego_width + 0.05 + radius``) nor beyond the kerb line (1.5 m). So the
    lane stays passable: beside the pedestrian at least ``ego_width + 0.05 = 2.05`` m are
    always free. Measurements add ``N(0, 0.1²)`` per coordinate. The nominal model in
    ``scenario.pedestrians[0]`` is the lane's (``speed = v``, ``lateral_reference = 1.15``,
    ``lateral_reversion = 0.3``) and its ``switching`` field holds the true mode model
    (:class:`~raltper_gym.scenarios.SwitchingMotion`). All draws, the mode switches
    included, come from ``self.np_random`` at ``reset``: for one seed the pedestrian's true
    motion and the measurement noise are identical whatever the actions; the pedestrian
    does not react to the ego.

    ``detection_range`` (m, default None: always observed): the slot holds the measurement
    (mask 1) on the steps the pedestrian's true centre is within that distance of the ego
    centre, zeros (mask 0) on the others: masked until first in range, masked again when it
    leaves range, observed again when it comes back.

    ## Info

    ``is_success``, ``collision``, ``offroad``, ``cost`` (1.0 on a step with a collision or a
    lane departure), ``clearance`` (m, true distance from the footprint to the pedestrian),
    ``distance_to_goal`` (m), ``true_obstacles`` (true centre, never masked), ``time`` (s),
    ``reward_terms`` (all 0.0 in ``reset``'s info).

    ## Arguments

    ``gym.make("RaltperLaneErratic-v0", render_mode=None | "rgb_array" | "human",
    config={...})`` with keys of :meth:`default_config`: ``dt``, ``max_steps``,
    ``lane_width``, ``lane_length``, ``goal_distance``, ``pedestrian_speed`` (v, 1 m/s),
    ``pedestrian_x`` (6 m), ``pedestrian_y`` (1.15 m; its sign picks the side, and
    ``|pedestrian_y|`` must lie in the band), ``pedestrian_radius``,
    ``pedestrian_lateral_reversion`` (0.3), ``process_noise_std``,
    ``measurement_noise_std``, ``detection_range``, ``v_max``, ``omega_max``, ``ego_length``,
    ``ego_width``, ``goal_tolerance``, ``alpha``, ``reward``, ``observation``. Unknown keys
    and impossible values raise ``ValueError``, values of the wrong type ``TypeError``;
    ``reset(options=...)`` accepts no options. ``planner_preset = "paper"``.

    ## Version History

    * v0: initial version.
    """

    max_obstacles = 1

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._lane_config()
        cfg.update(
            {
                "pedestrian_speed": 1.0,  # m/s, the walk mode's speed v
                "pedestrian_x": 6.0,  # m ahead of the ego's centre at reset
                "pedestrian_y": 1.15,  # m, lateral line the pedestrian keeps to
                "pedestrian_lateral_reversion": 0.3,  # per step, in [0, 1)
            }
        )
        return cfg

    def _band(self, cfg: dict[str, Any]) -> tuple[float, float]:
        side = 1.0 if float(cfg["pedestrian_y"]) >= 0 else -1.0
        return lane_band(
            side, float(cfg["lane_width"]), float(cfg["ego_width"]), float(cfg["pedestrian_radius"])
        )

    def _validate_pedestrians(self, cfg: dict[str, Any]) -> None:
        lo, hi = self._band(cfg)
        y = float(cfg["pedestrian_y"])
        if not lo <= y <= hi:
            raise ValueError(
                f"pedestrian_y = {y} m lies outside the erratic pedestrian's band, so the lane "
                f"would not stay passable beside it; use pedestrian_y in [{lo:.2f}, {hi:.2f}] m "
                f"(or its mirror image)"
            )
        if float(cfg["pedestrian_speed"]) < 0:
            raise ValueError("config['pedestrian_speed'] must be >= 0 (m/s); 'reverse' walks back")
        if not 0.0 <= float(cfg["pedestrian_lateral_reversion"]) < 1.0:
            raise ValueError("config['pedestrian_lateral_reversion'] must lie in [0, 1)")

    def _pedestrians(self, rng: np.random.Generator) -> tuple[PedestrianModel, ...]:
        cfg = self.config
        v = float(cfg["pedestrian_speed"])
        return (
            PedestrianModel(
                start=(float(cfg["pedestrian_x"]), float(cfg["pedestrian_y"])),
                radius=float(cfg["pedestrian_radius"]),
                speed=v,
                lateral_reference=float(cfg["pedestrian_y"]),
                lateral_reversion=float(cfg["pedestrian_lateral_reversion"]),
                process_noise_std=float(cfg["process_noise_std"]),
                measurement_noise_std=float(cfg["measurement_noise_std"]),
                lateral_band=self._band(cfg),
                switching=erratic_motion(v),
            ),
        )
