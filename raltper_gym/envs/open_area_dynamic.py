"""RaltperOpenAreaDynamic-v0: the paper's open area plus 1–3 walkers crossing it (stress
suite)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from raltper_gym.envs.open_area_base import OpenAreaBaseEnv
from raltper_gym.scenarios import Scenario, crossing_walkers

__all__ = ["OpenAreaDynamicEnv"]


class OpenAreaDynamicEnv(OpenAreaBaseEnv):
    """
    ## Description

    The walled 12 m × 12 m area of RaltperOpenArea-v0 (by default the paper's layout: a
    rectangle, a triangle, a pentagon and an ellipse, the narrowest gap 2.6 m) with 1–3
    walkers whose straight routes cross the start → goal corridor. The 3 m × 2 m
    differential-drive ego drives from ``(2, 2, π/4)`` to ``(10, 10, π/4)`` among the static
    obstacles (known exactly, in ``env.unwrapped.scenario``) and the walkers (observed with
    noise). Each walker waits at the start of its route, sets off at a drawn time, walks
    the route at a drawn speed and stands at its end; the routes keep clear of the static
    obstacles, the walls, and the ego's footprint at the start and at the goal.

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
    | ``goal`` | (3,) | goal pose ``(10, 10, π/4)`` |
    | ``obstacles`` | (3, 2) | *measured* walker centres (m), true + N(0, 0.1²); slot i = walker i |
    | ``obstacles_mask`` | (3,) | 1 where a slot holds an observed walker |
    | ``ranges`` | (n,) | optional: ranges (m) from the ego centre, ray ``j`` at ``θ + 2πj/n`` |
    | ``goal_ego`` | (3,) | optional: goal in the ego frame ``dx, dy`` (m), ``dθ`` (rad) |

    Sensor keys with ``config["observation"]["ranges"] = n >= 1``: rays to the walls and the
    static obstacles (exact) and, with ``dynamic=True``, the measured walker disks (10 m
    range).

    ## Rewards

    As RaltperOpenArea-v0: per step ``progress · Δ(distance to goal) − time − control ·
    |u|²``; ``− collision``, ``− offroad``, ``+ goal`` once (defaults 1, 0.01, 0.001, 10, 10,
    10).

    ## Starting State

    Ego at ``(2, 2, π/4)`` (``start_jitter``, default ``[0, 0]``, moves it by ``U(-a, a)`` m per
    coordinate and turns it by ``U(-b, b)`` rad, redrawn until its footprint is free). The
    walkers are drawn from ``self.np_random`` at every reset, after the layout
    (:func:`~raltper_gym.scenarios.crossing_walkers`): the count ``n ~ U{1, 2, 3}``
    (``walker_count``); per walker, until its route fits (at most 200 draws, else the walker is
    dropped; none was over 500 seeds of the paper layout and 200 of the random one): the point
    where the route crosses the start → goal line at ``U(0.2, 0.8)`` of its length, the route
    heading ``π/4 ± π/2`` (fair coin) ``+ U(-π/6, π/6)``, the lengths ``U(2.5, 4)`` m before and
    after the crossing point; then its speed ``U(0.5, 1.2)`` m/s (``walker_speed``) and its
    set-off time ``U(0, 4)`` s (``walker_start_time``). A route fits when the area its walker
    can occupy (the route ± 0.7 m: a 0.4 m band plus the 0.3 m radius, and 0.3 m beyond either
    end) is inside the walls, ≥ 0.1 m from every static obstacle and ≥ 0.5 m from the ego's
    footprint at the start and at the goal.

    ## Episode End

    Terminated on reaching the goal (centre within 0.5 m), a collision (exact geometry, with
    a static obstacle or a walker) or a footprint corner leaving the area. Truncated after
    ``max_steps`` (300 = 30 s) by the TimeLimit wrapper.

    ## Uncertainty

    A walker stands still (no process noise) until its set-off time (rounded to whole
    steps of 0.1 s), then walks its route at constant velocity: per step ``speed · dt``
    along the route heading plus ``w ~ N(0, 0.05²)`` per coordinate (``process_noise_std``),
    without lateral reversion, with two hard limits: its centre stays within 0.4 m of the
    route line, and it stops at the route's end (so it never walks into a static obstacle
    or a wall). Measurements add ``N(0, 0.1²)`` per coordinate (``measurement_noise_std``).
    ``scenario.pedestrians`` holds each walker's model (start, radius 0.3 m, ``speed``,
    ``heading``, ``velocity``, ``start_time``, ``lateral_band``, ``route_length``,
    ``lateral_reversion = 0``, noise stds). Walkers ignore each other and the ego. All draws
    come from ``self.np_random`` at ``reset``: for one seed the walkers' true motion and the
    measurement noise are identical whatever the actions.

    ``detection_range`` (m, default None: always observed): a walker's slot holds its
    measurement (mask 1) on the steps its true centre is within that distance of the ego
    centre, zeros (mask 0) on the others: masked until first in range, masked again when it
    leaves range, observed again when it comes back.

    The layout: with ``layout="paper"`` and the default ``start_jitter = [0, 0]`` the static
    world is the same on every seed (only the walkers differ); ``layout="random"`` draws the
    obstacles as RaltperOpenArea-v0 does (the walkers' routes then cross the corridor
    through its waypoint).

    ## Info

    ``is_success``, ``collision``, ``offroad``, ``cost`` (1.0 on a step with a collision or
    leaving the area), ``clearance`` (m, exact distance from the footprint to the nearest
    static obstacle or walker), ``distance_to_goal`` (m), ``true_obstacles`` (true walker
    centres, ``(3, 2)``: inf rows past the episode's walkers; never masked), ``time`` (s),
    ``reward_terms`` (all 0.0 in ``reset``'s info).

    ## Arguments

    ``gym.make("RaltperOpenAreaDynamic-v0", render_mode=None | "rgb_array" | "human",
    config={...})`` with keys of :meth:`default_config`: ``layout`` (``"paper"`` or
    ``"random"``), ``n_random_obstacles``, ``start_jitter`` (``[m, rad]``), ``walker_count``
    (``[1, 3]``, inclusive, at most 3), ``walker_speed`` (``[0.5, 1.2]`` m/s),
    ``walker_start_time`` (``[0, 4]`` s), ``walker_radius`` (0.3 m), ``process_noise_std``,
    ``measurement_noise_std``, ``detection_range``, ``dt``, ``max_steps``, ``v_max``,
    ``omega_max``, ``ego_length``, ``ego_width``, ``goal_tolerance``, ``alpha``, ``reward``,
    ``observation``. Unknown keys and impossible values raise ``ValueError``, values of the
    wrong type ``TypeError``; ``reset(options=...)`` accepts no options.
    ``planner_preset = "paper"``.

    ## Version History

    * v0: initial version.
    """

    max_obstacles = 3

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._open_area_config()
        cfg.update(
            {
                "walker_count": [1, 3],  # inclusive range of the drawn count
                "walker_speed": [0.5, 1.2],  # m/s, speeds drawn uniformly
                "walker_start_time": [0.0, 4.0],  # s, set-off times drawn uniformly
                "walker_radius": 0.3,  # m
                **cls._walker_config(),
            }
        )
        return cfg

    def _validate(self, cfg: dict[str, Any]) -> None:
        super()._validate(cfg)
        lo, hi = cfg["walker_count"] if len(cfg["walker_count"]) == 2 else (-1, -1)
        if not 1 <= lo <= hi <= self.max_obstacles:
            raise ValueError(
                f"config['walker_count'] must be [low, high] with 1 <= low <= high <= "
                f"{self.max_obstacles}, got {cfg['walker_count']!r}"
            )
        for key in ("walker_speed", "walker_start_time"):
            value = cfg[key]
            if len(value) != 2 or not 0.0 <= float(value[0]) <= float(value[1]):
                raise ValueError(
                    f"config[{key!r}] must be [low, high] with 0 <= low <= high, got {value!r}"
                )
        if float(cfg["walker_radius"]) <= 0:
            raise ValueError("config['walker_radius'] must be > 0")
        self._validate_walkers(cfg)

    def _make_scenario(self, rng: np.random.Generator) -> Scenario:
        cfg = self.config
        sc = self._layout(rng)
        walkers = crossing_walkers(
            rng,
            sc,
            count=(int(cfg["walker_count"][0]), int(cfg["walker_count"][1])),
            speed=(float(cfg["walker_speed"][0]), float(cfg["walker_speed"][1])),
            start_time=(float(cfg["walker_start_time"][0]), float(cfg["walker_start_time"][1])),
            radius=float(cfg["walker_radius"]),
            process_noise_std=float(cfg["process_noise_std"]),
            measurement_noise_std=float(cfg["measurement_noise_std"]),
        )
        return replace(sc, name=f"{sc.name}_dynamic", pedestrians=walkers)
