"""RaltperLaneCrowd-v0: the paper's lane with 2–3 pedestrians on either side (stress suite)."""

from __future__ import annotations

from typing import Any

import numpy as np

from raltper_gym.envs.lane_base import LaneBaseEnv
from raltper_gym.scenarios import PASSING_MARGIN, PedestrianModel, crowd_pedestrians

__all__ = ["LaneCrowdEnv"]


class LaneCrowdEnv(LaneBaseEnv):
    """
    ## Description

    The 3 m lane of RaltperLane-v0 (``|y| <= 1.5`` m, x from -5 m to 40 m) with a small crowd:
    2 or 3 pedestrians walking along +x, each keeping to the left or the right kerb. The
    3 m × 2 m differential-drive ego starts at ``(0, 0, 0)`` and must pass them and reach a
    goal 30 m ahead. Pedestrians on the same side walk in file (1.5–4 m apart), so the ego
    passes them in one go on the other side; pedestrians on opposite sides are 12–16 m
    apart (at least 8 m at all times), so the ego weaves: it passes one hugging one kerb,
    then moves over to pass the next. Every episode is physically passable (see
    Uncertainty).

    ## Action Space

    ``Box([-2, -π/6], [2, π/6], (2,), float32)``: linear speed ``v`` (m/s) and yaw rate ``ω``
    (rad/s). Out-of-range actions are clipped; NaN/inf, a wrong shape or a non-real dtype
    raise ``ValueError``.

    ## Observation Space

    ``Dict`` with the :data:`~raltper_gym.envs.observation.BASE_KEYS`
    (:mod:`raltper_gym.envs.observation` defines the keys and spaces), K = 3 slots:

    | key | shape | meaning |
    |-----|-------|---------|
    | ``ego`` | (3,) | ego pose ``x, y`` (m), ``θ`` (rad, in [-π, π)) |
    | ``goal`` | (3,) | goal pose ``(30, 0, 0)`` |
    | ``obstacles`` | (3, 2) | *measured* centres (m), true + N(0, 0.1²); slot i = pedestrian i |
    | ``obstacles_mask`` | (3,) | 1 where a slot holds an observed pedestrian |
    | ``ranges`` | (n,) | optional: ranges (m) from the ego centre, ray ``j`` at ``θ + 2πj/n`` |
    | ``goal_ego`` | (3,) | optional: goal in the ego frame ``dx, dy`` (m), ``dθ`` (rad) |

    Pedestrian ``i`` is the ``i``-th from the rear at reset (slot 2 is empty with two). The
    sensor keys come with ``config["observation"]["ranges"] = n >= 1`` (rays to the kerbs,
    the lane's ends and, with ``dynamic=True``, the measured pedestrian disks; 10 m range).

    ## Rewards

    As RaltperLane-v0: per step ``progress · Δ(distance to goal) − time − control · |u|²``;
    ``− collision``, ``− offroad``, ``+ goal`` once (defaults 1, 0.01, 0.001, 10, 10, 10).

    ## Starting State

    Ego at ``(0, 0, 0)``. The crowd is drawn from ``self.np_random`` at every reset
    (:func:`~raltper_gym.scenarios.crowd_pedestrians`), in this order: the count
    ``n ~ U{2, 3}`` (``pedestrian_count``); for each pedestrian from the rear: its side
    (fair coin: left ``y > 0`` or right), its lateral line ``|y_ref| ~ U(1.05, 1.15)`` m, its
    position ``x ~ U(5, 8)`` m (the rearmost) or its gap to the one behind it,
    ``U(1.5, 4)`` m on the same side or ``U(12, 16)`` m on the other; then the ``n`` speeds,
    ``U(0.6, 1.2)`` m/s (``pedestrian_speed_range``) sorted so that the front pedestrian is
    the fastest. Each starts at ``(x, y_ref)``.

    ## Episode End

    Terminated on reaching the goal (centre within 0.5 m), a collision with a pedestrian
    (true geometry) or a footprint corner leaving the lane. Truncated after ``max_steps``
    (300 = 30 s) by the TimeLimit wrapper.

    ## Uncertainty

    Each pedestrian moves like the lane's: ``x += v dt + w_x``, ``y += 0.3 (y_ref − y) + w_y``,
    ``w ~ N(0, 0.05²)`` (``process_noise_std``), measured with ``N(0, 0.1²)`` per coordinate
    (``measurement_noise_std``), within two hard limits: a lateral band (its centre never
    comes closer to the lane centre than 0.85 m, ``|y| ∈ [0.85, 1.5]`` on its side; the inner
    edge is ``-1.5 + ego_width + 0.05 + radius``, 2.9 stationary standard deviations of 0.07 m
    inside the innermost possible line, 1.05 m, so rarely active) and a pace band (``x``
    stays within 2 m of its nominal ``x_0 + v t``; the along-x random walk reaches a standard
    deviation of 0.87 m after 300 steps, so the band is active on 0.3 % of the steps of the
    last 5 s of an episode and on none of the first 15 s, measured over 300 seeds; the
    lateral band on 0.03 % of all steps).

    Passability, guaranteed by these limits: (1) beside any pedestrian at least
    ``ego_width + 0.05 = 2.05`` m of the lane stay free; (2) two pedestrians on opposite sides
    start 12–16 m apart along x, the one in front is the faster, so their nominal gap never
    shrinks, and with the pace bands their true gap is never below ``12 − 2 · 2 = 8`` m. So
    at every x at most one pedestrian (or a file of them on one side) is beside the ego,
    leaving it a free lateral interval ≥ 2.05 m, and between two opposite-side pedestrians it
    has ≥ 8 m (ego length 3 m plus 5 m) to change sides. The tests check both over 50 seeds
    and 300 steps.

    All draws come from ``self.np_random`` at ``reset``: for one seed the crowd, its true
    motion and the measurement noise are identical whatever the actions. The pedestrians
    do not react to the ego nor to each other.

    ``detection_range`` (m, default None: always observed): a pedestrian's slot holds its
    measurement (mask 1) on the steps its true centre is within that distance of the ego
    centre, and zeros (mask 0) on the others: it is masked until it first comes within
    range, masked again whenever it leaves range, observed again when it comes back.

    ## Info

    ``is_success``, ``collision``, ``offroad``, ``cost`` (1.0 on a step with a collision or a
    lane departure), ``clearance`` (m, true distance from the footprint to the nearest
    pedestrian), ``distance_to_goal`` (m), ``true_obstacles`` (true centres, ``(3, 2)``:
    inf rows past the episode's pedestrians; never masked), ``time`` (s), ``reward_terms``
    (all 0.0 in ``reset``'s info).

    ## Arguments

    ``gym.make("RaltperLaneCrowd-v0", render_mode=None | "rgb_array" | "human", config={...})``
    with keys of :meth:`default_config`: ``dt``, ``max_steps``, ``lane_width``,
    ``lane_length``, ``goal_distance``, ``pedestrian_count`` (``[2, 3]``, inclusive, at most
    3), ``pedestrian_speed_range`` (``[0.6, 1.2]`` m/s), ``pedestrian_radius`` (0.3 m),
    ``pedestrian_lateral_reversion`` (0.3), ``process_noise_std``, ``measurement_noise_std``,
    ``detection_range``, ``v_max``, ``omega_max``, ``ego_length``, ``ego_width``,
    ``goal_tolerance``, ``alpha``, ``reward``, ``observation``. The lane must be at least
    ``ego_width + 2 · pedestrian_radius + 0.3`` m wide (2.9 m by default) for the bands to
    exist. Unknown keys and impossible values raise ``ValueError``, values of the wrong type
    ``TypeError``; ``reset(options=...)`` accepts no options. ``env.unwrapped.scenario``
    lists the episode's :class:`~raltper_gym.scenarios.PedestrianModel` s (start, radius,
    speed, ``lateral_reference``, ``lateral_reversion``, noise stds, ``lateral_band``).
    ``planner_preset = "paper"``.

    ## Version History

    * v0: initial version.
    """

    max_obstacles = 3

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._lane_config()
        cfg.update(
            {
                "pedestrian_count": [2, 3],  # inclusive range of the drawn count
                "pedestrian_speed_range": [0.6, 1.2],  # m/s, speeds drawn uniformly
                "pedestrian_lateral_reversion": 0.3,  # per step, in [0, 1)
            }
        )
        return cfg

    def _validate_pedestrians(self, cfg: dict[str, Any]) -> None:
        lo, hi = _pair(cfg, "pedestrian_count")
        if not 1 <= lo <= hi <= self.max_obstacles:
            raise ValueError(
                f"config['pedestrian_count'] must be [low, high] with 1 <= low <= high <= "
                f"{self.max_obstacles}, got {cfg['pedestrian_count']!r}"
            )
        v_lo, v_hi = _pair(cfg, "pedestrian_speed_range")
        if not 0.0 <= v_lo <= v_hi:
            raise ValueError(
                f"config['pedestrian_speed_range'] must be [low, high] with 0 <= low <= high "
                f"(m/s), got {cfg['pedestrian_speed_range']!r}"
            )
        if not 0.0 <= float(cfg["pedestrian_lateral_reversion"]) < 1.0:
            raise ValueError("config['pedestrian_lateral_reversion'] must lie in [0, 1)")
        need = float(cfg["ego_width"]) + 2 * float(cfg["pedestrian_radius"]) + 0.3
        if float(cfg["lane_width"]) < need - 1e-9:
            raise ValueError(
                f"lane_width = {cfg['lane_width']} m leaves no room for the crowd's lateral "
                f"bands (ego width + {PASSING_MARGIN} m free beside each pedestrian); use "
                f"lane_width >= ego_width + 2 * pedestrian_radius + 0.3 = {need:.2f} m"
            )

    def _pedestrians(self, rng: np.random.Generator) -> tuple[PedestrianModel, ...]:
        cfg = self.config
        lo, hi = _pair(cfg, "pedestrian_count")
        return crowd_pedestrians(
            rng,
            lane_width=float(cfg["lane_width"]),
            ego_width=float(cfg["ego_width"]),
            radius=float(cfg["pedestrian_radius"]),
            count=(int(lo), int(hi)),
            speed=_pair(cfg, "pedestrian_speed_range"),
            lateral_reversion=float(cfg["pedestrian_lateral_reversion"]),
            process_noise_std=float(cfg["process_noise_std"]),
            measurement_noise_std=float(cfg["measurement_noise_std"]),
        )


def _pair(cfg: dict[str, Any], key: str) -> tuple[float, float]:
    value = cfg[key]
    if len(value) != 2:
        raise ValueError(f"config[{key!r}] must be [low, high], got {value!r}")
    return value[0], value[1]
