"""RaltperLane-v0: the paper's narrow single lane with a walking pedestrian (section IV-B)."""

from __future__ import annotations

from typing import Any

import numpy as np

from raltper_gym.envs.lane_base import LaneBaseEnv
from raltper_gym.scenarios import PedestrianModel

__all__ = ["LaneEnv"]


class LaneEnv(LaneBaseEnv):
    """
    ## Description

    A 3 m wide straight one-way lane (``|y| <= 1.5`` m), "analogous to an old parking lot"
    (paper, section IV-B). The 3 m × 2 m differential-drive ego starts at the lane centre and
    must overtake a pedestrian walking ahead of it and reach a goal 30 m ahead, without
    touching the pedestrian and with all four footprint corners inside the lane.

    Lateral room: beside the pedestrian's mean line (``pedestrian_y = 1.15`` m, disk of radius
    0.3 m, so its edge is at 0.85 m and 5 cm from the kerb) the ego, hugging the other kerb
    (centre at ``y = -0.5`` m), has ``1.15 - 0.3 - 0.5 = 0.35`` m of free space: 5 stationary
    standard deviations of the pedestrian's lateral wander (0.07 m, see Uncertainty).
    Overtaking is therefore physically possible with a margin, and risky enough that the risk
    bound matters.

    ## Action Space

    ``Box([-2, -π/6], [2, π/6], (2,), float32)``: linear speed ``v`` (m/s) and yaw rate ``ω``
    (rad/s). Out-of-range actions are clipped; NaN/inf or a wrong shape raise ``ValueError``.

    ## Observation Space

    ``Dict`` with the :data:`~raltper_gym.envs.observation.BASE_KEYS`
    (:mod:`raltper_gym.envs.observation` defines the keys and spaces):

    | key | shape | meaning |
    |-----|-------|---------|
    | ``ego`` | (3,) | ego pose ``x, y`` (m), ``θ`` (rad, in [-π, π)) |
    | ``goal`` | (3,) | goal pose |
    | ``obstacles`` | (1, 2) | *measured* pedestrian centre (m), true + N(0, 0.1²) noise |
    | ``obstacles_mask`` | (1,) | 1 where a slot holds a pedestrian |
    | ``ranges`` | (n,) | optional: ranges (m) from the ego centre, ray ``j`` at ``θ + 2πj/n`` |
    | ``goal_ego`` | (3,) | optional: goal in the ego frame ``dx, dy`` (m), ``dθ`` (rad) |

    ``ranges`` and ``goal_ego`` are present only with ``config["observation"]["ranges"] = n``
    ``>= 1`` (default 0): the rays stop at the lane's kerbs and ends, clipped to ``max_range``
    (10 m by default); with ``dynamic=True`` also at the measured pedestrian disk
    (:mod:`raltper_gym.envs.observation` gives the exact rules).

    ## Rewards

    Per step: ``progress · Δ(distance to goal) − time − control · |u|²``; ``− collision`` on
    touching the pedestrian, ``− offroad`` on leaving the lane, ``+ goal`` on arrival. Weights
    under ``config["reward"]`` (defaults 1, 0.01, 0.001, 10, 10, 10).

    ## Starting State

    Ego at ``(0, 0, 0)``; pedestrian at ``(pedestrian_x, pedestrian_y) = (6, 1.15)`` m.

    ## Episode End

    Terminated on reaching the goal (centre within 0.5 m), a collision (true geometry) or a
    footprint corner leaving the lane. Truncated after ``max_steps`` (300 = 30 s) by the
    TimeLimit wrapper.

    ## Uncertainty

    The pedestrian walks along +x at ``pedestrian_speed`` (1 m/s). Each step its centre moves
    ``x += v dt + w_x`` and ``y += β (pedestrian_y − y) + w_y`` with ``w ~ N(0, 0.05²)`` (the
    paper's process noise) and ``β = pedestrian_lateral_reversion = 0.3``: a pedestrian keeps to
    their side of the lane, so the lateral wander is stationary with standard deviation ``0.05 /
    sqrt(1 − (1 − β)²) ≈ 0.07`` m instead of a random walk that would, within the episode, carry
    them into the ego's path. Measurements add ``N(0, 0.1²)`` per coordinate. A negative
    ``pedestrian_speed`` is allowed and makes an *oncoming* pedestrian: they walk along −x,
    towards the ego, at ``|pedestrian_speed|`` (on the default line the ego must move over to
    let them pass: standing still at the lane centre it is hit after ≈ 4 s);
    ``scenario.pedestrians[0].speed`` is then negative too (signed speed along +x). All of it is
    drawn at ``reset`` from ``self.np_random``: for one seed the pedestrian's true motion and
    the measurement noise are identical whatever the actions.

    ## Info

    ``is_success``, ``collision``, ``offroad``, ``cost`` (1.0 on a step with a collision or a
    lane departure), ``clearance`` (m, true distance from the footprint to the pedestrian),
    ``distance_to_goal`` (m), ``true_obstacles`` (true centres), ``time`` (s),
    ``reward_terms`` (all 0.0 in ``reset``'s info).

    ## Arguments

    ``gym.make("RaltperLane-v0", render_mode=None | "rgb_array" | "human", config={...})`` with
    keys of :meth:`default_config`: ``dt``, ``max_steps``, ``lane_width``, ``lane_length``,
    ``goal_distance``, ``pedestrian_speed``, ``pedestrian_x``, ``pedestrian_y``,
    ``pedestrian_radius``, ``pedestrian_lateral_reversion``, ``process_noise_std``,
    ``measurement_noise_std``, ``v_max``, ``omega_max``, ``ego_length``, ``ego_width``,
    ``goal_tolerance``, ``alpha``, ``reward``, ``observation`` (``{"ranges": 0, "max_range":
    10.0, "dynamic": False}``, the optional sensor keys), ``detection_range`` (m, default None:
    the pedestrian is always observed; else its slot holds the measurement on the steps its true
    centre is within that distance of the ego centre and zeros, mask 0, on the others: masked
    until first in range, masked again when it leaves range; ``info`` always uses the true
    position). Unknown keys and impossible values raise ``ValueError``; a value of the wrong
    type (``"dt": "fast"``, ``"max_steps": 2.5``, ``"reward": 5``) raises ``TypeError`` naming
    the key and the expected type (the rules of :mod:`raltper_gym.config`: int keys take
    integers only, ``3.0`` included among the refused). ``reset(options=...)`` accepts no
    options: any key raises ``ValueError``. The class attribute ``planner_preset`` (``"paper"``)
    names the preset that ``planners.presets`` applies to this env.

    ## Version History

    * v0: initial version.
    * v0, later: the optional range-sensor keys ``ranges`` and ``goal_ego``
      (``config["observation"]``); the default observation is unchanged.
    * v0, later: ``detection_range`` (default None: unchanged behaviour).

    """

    max_obstacles = 1

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._lane_config()
        cfg.update(
            {
                "pedestrian_speed": 1.0,  # m/s along +x (negative: oncoming)
                "pedestrian_x": 6.0,  # m ahead of the ego's centre at reset
                "pedestrian_y": 1.15,  # m, lateral line the pedestrian keeps to
                "pedestrian_lateral_reversion": 0.3,  # per step, in [0, 1)
            }
        )
        return cfg

    def _validate_pedestrians(self, cfg: dict[str, Any]) -> None:
        half = float(cfg["lane_width"]) / 2
        if abs(float(cfg["pedestrian_y"])) + float(cfg["pedestrian_radius"]) > half:
            raise ValueError(
                f"pedestrian_y = {cfg['pedestrian_y']} m puts the pedestrian outside the lane; "
                f"use |pedestrian_y| <= {half - float(cfg['pedestrian_radius']):.2f}"
            )
        if not 0.0 <= float(cfg["pedestrian_lateral_reversion"]) < 1.0:
            raise ValueError("config['pedestrian_lateral_reversion'] must lie in [0, 1)")

    def _pedestrians(self, rng: np.random.Generator) -> tuple[PedestrianModel, ...]:
        cfg = self.config
        ped = PedestrianModel(
            start=(float(cfg["pedestrian_x"]), float(cfg["pedestrian_y"])),
            radius=float(cfg["pedestrian_radius"]),
            speed=float(cfg["pedestrian_speed"]),
            lateral_reference=float(cfg["pedestrian_y"]),
            lateral_reversion=float(cfg["pedestrian_lateral_reversion"]),
            process_noise_std=float(cfg["process_noise_std"]),
            measurement_noise_std=float(cfg["measurement_noise_std"]),
        )
        return (ped,)
