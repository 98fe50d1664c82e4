"""RaltperCrossing-v0: a pedestrian crosses the lane ahead of the ego (stress suite)."""

from __future__ import annotations

from typing import Any

import numpy as np

from raltper_gym.envs.lane_base import LaneBaseEnv
from raltper_gym.scenarios import PedestrianModel, crossing_pedestrian

__all__ = ["CrossingEnv"]


class CrossingEnv(LaneBaseEnv):
    """
    ## Description

    The 3 m lane of RaltperLane-v0 (``|y| <= 1.5`` m, x from -5 m to 40 m) and a pedestrian
    waiting at one kerb who, at a drawn time, walks straight across the lane ahead of the
    ego and leaves it at the other kerb. The 3 m × 2 m differential-drive ego starts at
    ``(0, 0, 0)`` and must reach a goal 30 m ahead: it has to yield (slow down or stop until
    the pedestrian has crossed) or pass before the pedestrian steps in, without touching it.
    The lane is blocked for at most ``(lane_width + 2 · 0.3) / speed`` ≤ 4.5 s (at the
    slowest 0.8 m/s), after which the pedestrian is gone for good: every episode can be
    solved by waiting.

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

    The pedestrian is outside the lane before and after crossing; its measured centre stays
    in the observation box (the lane's bounding box widened by 50 m: it walks at most
    1.6 m/s × 30 s = 48 m from a start 2 m off the centre line, and a measurement beyond
    the box is clipped into it). Sensor keys: ``config["observation"]["ranges"] = n >= 1``.

    ## Rewards

    As RaltperLane-v0: per step ``progress · Δ(distance to goal) − time − control · |u|²``;
    ``− collision``, ``− offroad``, ``+ goal`` once (defaults 1, 0.01, 0.001, 10, 10, 10).

    ## Starting State

    Ego at ``(0, 0, 0)``. The pedestrian is drawn from ``self.np_random`` at every reset
    (:func:`~raltper_gym.scenarios.crossing_pedestrian`), in this order: the side it enters
    from (fair coin: ``y > 0`` or ``y < 0``), the crossing line ``x_c ~ U(8, 20)`` m
    (``crossing_x``), its speed ``U(0.8, 1.6)`` m/s (``crossing_speed``) and the time it sets
    off ``t_0 ~ U(0, 8)`` s (``crossing_time``). It stands at
    ``(x_c, ±(1.5 + 0.3 + 0.2)) = (x_c, ±2.0)`` m, its disk 0.2 m beyond the kerb.

    ## Episode End

    Terminated on reaching the goal (centre within 0.5 m), a collision with the pedestrian
    (true geometry) or a footprint corner leaving the lane. Truncated after ``max_steps``
    (300 = 30 s) by the TimeLimit wrapper.

    ## Uncertainty

    The pedestrian stands still (no process noise) until ``t_0`` (rounded to whole steps of
    0.1 s), then walks across at constant velocity, heading ``∓π/2``: per step its centre
    moves ``speed · dt`` across the lane plus ``w ~ N(0, 0.05²)`` per coordinate
    (``process_noise_std``), without lateral reversion, so its x wanders as a random walk
    (0.35 m after 5 s). Measurements add ``N(0, 0.1²)`` per coordinate
    (``measurement_noise_std``), also while it waits. ``scenario.pedestrians[0]`` holds the
    model: ``speed``, ``heading``, ``start_time``, ``lateral_reversion = 0`` and its
    ``velocity`` property ``speed · (cos, sin)(heading)``. All draws come from
    ``self.np_random`` at ``reset``: for one seed the pedestrian's true motion and the
    measurement noise are identical whatever the actions. The pedestrian does not react to
    the ego.

    ``detection_range`` (m, default None: always observed): the slot holds the measurement
    (mask 1) on the steps the pedestrian's true centre is within that distance of the ego
    centre, zeros (mask 0) on the others: masked until first in range, masked again when it
    leaves range (e.g. after crossing), observed again if it comes back within range.

    ## Info

    ``is_success``, ``collision``, ``offroad``, ``cost`` (1.0 on a step with a collision or a
    lane departure), ``clearance`` (m, true distance from the footprint to the pedestrian),
    ``distance_to_goal`` (m), ``true_obstacles`` (true centre, never masked), ``time`` (s),
    ``reward_terms`` (all 0.0 in ``reset``'s info).

    ## Arguments

    ``gym.make("RaltperCrossing-v0", render_mode=None | "rgb_array" | "human", config={...})``
    with keys of :meth:`default_config`: ``dt``, ``max_steps``, ``lane_width``,
    ``lane_length``, ``goal_distance``, ``crossing_x`` (``[8, 20]`` m), ``crossing_speed``
    (``[0.8, 1.6]`` m/s), ``crossing_time`` (``[0, 8]`` s), ``pedestrian_radius``,
    ``process_noise_std``, ``measurement_noise_std``, ``detection_range``, ``v_max``,
    ``omega_max``, ``ego_length``, ``ego_width``, ``goal_tolerance``, ``alpha``, ``reward``,
    ``observation``. Unknown keys and impossible values raise ``ValueError``, values of the
    wrong type ``TypeError``; ``reset(options=...)`` accepts no options.
    ``planner_preset = "paper"``.

    ## Version History

    * v0: initial version.
    """

    max_obstacles = 1

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._lane_config()
        cfg.update(
            {
                "crossing_x": [8.0, 20.0],  # m ahead of the start, the crossing line's range
                "crossing_speed": [0.8, 1.6],  # m/s, walking speed's range
                "crossing_time": [0.0, 8.0],  # s, the set-off time's range
            }
        )
        return cfg

    def _validate_pedestrians(self, cfg: dict[str, Any]) -> None:
        for key, low in (("crossing_x", -5.0), ("crossing_speed", 0.0), ("crossing_time", 0.0)):
            value = cfg[key]
            if len(value) != 2 or not low <= float(value[0]) <= float(value[1]):
                raise ValueError(
                    f"config[{key!r}] must be [low, high] with {low:g} <= low <= high, got "
                    f"{value!r}"
                )
        if float(cfg["crossing_speed"][0]) <= 0.0:
            raise ValueError("config['crossing_speed'] must be > 0 (m/s): the pedestrian crosses")
        if float(cfg["crossing_x"][1]) > float(cfg["lane_length"]):
            raise ValueError("config['crossing_x'] must lie within the lane (<= lane_length)")

    def _pedestrians(self, rng: np.random.Generator) -> tuple[PedestrianModel, ...]:
        cfg = self.config
        return (
            crossing_pedestrian(
                rng,
                lane_width=float(cfg["lane_width"]),
                radius=float(cfg["pedestrian_radius"]),
                crossing_x=(float(cfg["crossing_x"][0]), float(cfg["crossing_x"][1])),
                speed=(float(cfg["crossing_speed"][0]), float(cfg["crossing_speed"][1])),
                start_time=(float(cfg["crossing_time"][0]), float(cfg["crossing_time"][1])),
                process_noise_std=float(cfg["process_noise_std"]),
                measurement_noise_std=float(cfg["measurement_noise_std"]),
            ),
        )
