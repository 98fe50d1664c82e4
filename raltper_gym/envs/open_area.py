"""RaltperOpenArea-v0: the paper's complex, static, mixed environment (section IV-A)."""

from __future__ import annotations

from typing import Any

from raltper_gym.envs.open_area_base import OpenAreaBaseEnv

__all__ = ["OpenAreaEnv"]


class OpenAreaEnv(OpenAreaBaseEnv):
    """
    ## Description

    A walled 12 m × 12 m area (``x, y ∈ [0, 12]`` m) with a rectangle, a triangle, a pentagon
    (convex polygons) and an ellipse (paper, section IV-A). The 3 m × 2 m differential-drive
    ego drives from ``(2, 2, π/4)`` to ``(10, 10, π/4)``. With ``layout="paper"`` the
    narrowest free gap between two obstacles is 2.6 m, between the rectangle and the pentagon,
    and lies on the short route: the rectangular ego fits through it (0.3 m each side when
    aligned), a disk covering the ego (diameter √13 ≈ 3.61 m) does not and has to detour.
    With ``layout="random"`` each reset draws convex obstacles from ``self.np_random`` around
    a guaranteed free corridor (4 m wide) from start to goal.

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
    | ``obstacles`` | (1, 2) | measured centres of dynamic obstacles (none here: zeros) |
    | ``obstacles_mask`` | (1,) | all 0: the obstacles are static, in ``env.unwrapped.scenario`` |
    | ``ranges`` | (n,) | optional: ranges (m) from the ego centre, ray ``j`` at ``θ + 2πj/n`` |
    | ``goal_ego`` | (3,) | optional: goal in the ego frame ``dx, dy`` (m), ``dθ`` (rad) |

    ``ranges`` and ``goal_ego`` are present only with ``config["observation"]["ranges"] = n``
    ``>= 1`` (default 0): the rays stop at the walls and the static obstacles (exact
    ray–polygon and ray–ellipse intersections), clipped to ``max_range`` (10 m by default)
    (:mod:`raltper_gym.envs.observation` gives the exact rules).

    ## Rewards

    Per step: ``progress · Δ(distance to goal) − time − control · |u|²``; ``− collision`` on
    touching an obstacle, ``− offroad`` on leaving the area, ``+ goal`` on arrival. Weights
    under ``config["reward"]``.

    ## Starting State

    Ego at ``(2, 2, π/4)``, at rest. ``start_jitter = [a, b]`` (m, rad; default ``[0, 0]``,
    the paper's exact start) moves it by ``U(-a, a)`` per coordinate and turns it by
    ``U(-b, b)``, drawn from ``self.np_random`` at each reset and redrawn (at most 100 times,
    then the exact start) until the footprint is inside the area and ≥ 0.1 m from every
    obstacle; ``a <= 1`` m, ``b <= π``. With the defaults (``layout="paper"``,
    ``start_jitter=[0, 0]``) every seed of the paper layout is the same episode: nothing in it
    is random, so repeated episodes are one world, not independent samples (the evaluation
    reports the number of distinct worlds); pass a jitter or ``layout="random"`` for distinct
    worlds.

    ## Episode End

    Terminated on reaching the goal (centre within 0.5 m), a collision (exact geometry) or a
    footprint corner leaving the area. Truncated after ``max_steps`` (300 = 30 s) by the
    TimeLimit wrapper.

    ## Uncertainty

    None in the paper layout: the obstacles are known exactly (a planner treats the ellipse
    as a fixed ellipse, κ = 1).

    ## Info

    ``is_success``, ``collision``, ``offroad``, ``cost``, ``clearance`` (m, exact distance
    from the footprint to the nearest obstacle), ``distance_to_goal``, ``time``,
    ``true_obstacles`` (``(1, 2)``, inf: no walker), ``reward_terms`` (all 0.0 in
    ``reset``'s info).

    ## Arguments

    ``gym.make("RaltperOpenArea-v0", render_mode=None | "rgb_array" | "human", config={...})``
    with keys ``layout`` (``"paper"`` or ``"random"``), ``n_random_obstacles``, ``start_jitter``
    (``[m, rad]``, default ``[0, 0]``), ``dt``, ``max_steps``, ``v_max``, ``omega_max``,
    ``ego_length``, ``ego_width``, ``goal_tolerance``, ``alpha``, ``reward``, ``observation``
    (the optional sensor keys, ``{"ranges": 0, "max_range": 10.0, "dynamic": False}``). Unknown
    keys and impossible values raise ``ValueError``; a value of the wrong type raises
    ``TypeError`` naming the key and the expected type (:mod:`raltper_gym.config`).
    ``reset(options=...)`` accepts no options: any key raises ``ValueError``. The class
    attribute ``planner_preset`` (``"paper"``) names the preset that ``planners.presets``
    applies to this env.

    ## Version History

    * v0: initial version.
    * v0, later: the optional range-sensor keys ``ranges`` and ``goal_ego``
      (``config["observation"]``); the default observation is unchanged.
    * v0, later: ``start_jitter`` (default ``[0, 0]``: unchanged behaviour).

    """

    max_obstacles = 1

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return cls._open_area_config()
