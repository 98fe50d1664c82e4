"""RaltperParking-v0: highway-env's parking lot, parked cars as static rectangles, a goal spot."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from raltper_gym.envs.highway_base import HighwayEnvBase, vehicle_rectangle
from raltper_gym.geometry import Polygon, wrap_angle
from raltper_gym.scenarios import Scenario

__all__ = ["LOT_BOUNDS", "ParkingEnv"]

#: ``(xmin, xmax, ymin, ymax)`` (m) of highway-env's lot inside its walls: the walls are 1 m
#: thick rectangles centred on ``x = ±35`` and ``y = ±21`` (``ParkingEnv._create_vehicles``)
LOT_BOUNDS: tuple[float, float, float, float] = (-34.5, 34.5, -20.5, 20.5)


class ParkingEnv(HighwayEnvBase):
    """
    ## Description

    highway-env's parking lot (``parking-v0``): two rows of 14 spots (4 m wide, 8 m deep,
    ``y ∈ [10, 18]`` and ``y ∈ [-18, -10]``) on either side of an aisle, inside walls. The
    ego (highway-env's 5 m × 2 m car) starts at rest at the origin with a random heading and
    must park in a goal spot — position and heading — with continuous acceleration and
    steering at 10 Hz, among ``vehicles_count`` parked cars (default 10; a car parked in the
    next spot is 2 m from the side of an ego centred in its spot, 1 m from the spot line).
    The paper's narrow-manoeuvre use case.

    ## Action Space

    ``Box([a_min, -δ_max], [a_max, δ_max], (2,), float32)``: acceleration ``a`` (m/s²,
    default ``[-5, 5]``) and steering angle ``δ`` (rad, default ``±π/4``, highway-env's
    parking range), mapped to highway-env's ``ContinuousAction`` by
    :func:`raltper_gym.envs.highway_base.to_highway_action` (see RaltperHighway-v0). Speed is
    limited to ``speed_range`` (default ``[-5, 5]`` m/s; negative is reverse). Out-of-range
    actions are clipped; NaN/inf or a wrong shape raise ``ValueError``.

    ## Observation Space

    The same ``Dict`` as RaltperHighway-v0: ``ego`` ``(x, y, θ, v)`` (m, rad, m/s; vehicle
    centre), ``goal`` the goal pose ``(x, y, θ)`` (centre of the goal spot, heading into the
    spot), and the obstacle keys ``obstacles`` (K × 2), ``obstacles_mask``,
    ``obstacles_heading``, ``obstacles_size``, ``obstacles_speed``, ``obstacles_id`` with
    K = ``obstacles_count`` (default 1). The parked cars do not move and are known exactly:
    they are the static rectangles of ``scenario.static_obstacles``, so the obstacle slots
    stay empty (``obstacles_mask`` all zero). With ``config["observation"]["ranges"] = n``
    ``>= 1`` (default 0) two keys are added: ``ranges`` (n,), range readings (m) from the ego
    centre, ray ``j`` at ``θ + 2πj/n``, to the lot's walls (:data:`LOT_BOUNDS`) and the parked
    cars' rectangles (exact), clipped to ``max_range`` (20 m by default; ``dynamic`` has
    nothing to add here), and ``goal_ego`` (3,), the goal in the ego frame (m, m, rad).

    ## Rewards

    highway-env's parking reward, passed through: ``-(Σ w |achieved - desired|)^0.5`` over
    ``(x/100, y/100, vx/5, vy/5, cos θ, sin θ)`` with ``w = (1, 0.3, 0, 0, 0.02, 0.02)``,
    and ``-5`` on a crash.

    ## Starting State

    Ego at ``(0, 0)`` at rest with heading uniform in ``[0, 2π)``; the goal spot and the
    parked cars' spots drawn at random among the free spots.

    ## Episode End

    Terminated on success (centre within ``goal_tolerance`` = 0.5 m of the goal and heading
    within ``heading_tolerance`` = 0.25 rad of the goal heading, with no collision), on a
    collision (a parked car or a wall) or a footprint corner leaving the lot. Truncated
    after ``max_steps`` (400 = 40 s) by the TimeLimit wrapper. highway-env's own, looser
    criterion (weighted distance < 0.12², which accepts e.g. 1.4 m of lateral offset) is
    reported as ``info["highway_env_success"]``.

    ## Uncertainty

    None in the parked cars (static, exact). highway-env's randomness (start heading, goal
    and parked spots) is seeded at ``reset`` from ``self.np_random``.

    ## Info

    As RaltperHighway-v0: ``is_success``, ``collision``, ``crashed``, ``offroad``, ``cost``,
    ``clearance`` (m, exact distance from the ego rectangle to the nearest parked car),
    ``distance_to_goal`` (m, centre to goal centre), ``true_obstacles``, ``time``,
    ``applied_action`` (zeros in ``reset``'s info), plus ``heading_error`` (rad) and
    ``highway_env_success``.

    ## Scenario

    ``drivable``: the lot inside the walls, :data:`LOT_BOUNDS` (69 m × 41 m, the same with
    ``add_walls=False``); ``static_obstacles``: the parked cars' rectangles (Polygon, 5 m ×
    2 m); ``start``: the ego pose at reset; ``goal``: the goal landmark's position and
    heading; ``goal_tolerance``: ``config["goal_tolerance"]``; ``extras``:
    ``heading_tolerance``, ``spot_width``, ``spot_length``. The vehicle model is the one of
    RaltperHighway-v0 (``KinematicBicycle`` with wheelbase 5 m at the centre; at parking
    steering, δ = π/4, the centre's velocity is ``β = 26.6°`` off its heading in
    highway-env, which the model ignores).

    ## Arguments

    ``gym.make("RaltperParking-v0", render_mode=None | "rgb_array" | "human", config={...})``
    with keys of :meth:`default_config`: ``dt`` (s), ``simulation_frequency`` (Hz),
    ``max_steps``, ``vehicles_count`` (parked cars), ``add_walls``, ``goal_tolerance`` (m),
    ``heading_tolerance`` (rad), ``obstacles_count``, ``acceleration_range`` (m/s²),
    ``steering_max`` (rad), ``speed_range`` (m/s), ``alpha``, ``highway_config``,
    ``observation`` (``{"ranges": 0, "max_range": 20.0, "dynamic": False}``). Unknown keys and
    impossible values raise ``ValueError``; a value of the wrong type raises ``TypeError``
    naming the key and the expected type (:mod:`raltper_gym.config`). ``reset(options=...)``
    accepts no options: any key raises ``ValueError``. Requires ``pip install
    'raltper-gym[highway]'``. The class attribute ``planner_preset = "parking"`` names the
    preset that ``planners.presets`` applies to this env.

    ## Version History

    * v0: initial version (highway-env 1.12).
    * v0, later: the optional range-sensor keys ``ranges`` and ``goal_ego``
      (``config["observation"]``); the default observation is unchanged.

    """

    dynamic_obstacles = False
    planner_preset = "parking"

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._common_config()
        cfg.update(
            {
                "max_steps": 400,
                "obstacles_count": 1,
                "speed_range": [-5.0, 5.0],  # m/s, reverse allowed
                "vehicles_count": 10,  # parked cars (highway-env's ParkingEnvParkedVehicles)
                "add_walls": True,
                "goal_tolerance": 0.5,  # m, centre to goal centre
                "heading_tolerance": 0.25,  # rad, |θ - θ_goal|
                "observation": cls._observation_config(max_range=20.0),
            }
        )
        return cfg

    def _validate(self, cfg: dict[str, Any]) -> None:
        super()._validate(cfg)
        if int(cfg["vehicles_count"]) < 0:
            raise ValueError(
                f"config['vehicles_count'] must be >= 0, got {cfg['vehicles_count']!r}"
            )
        for key in ("goal_tolerance", "heading_tolerance"):
            if not float(cfg[key]) > 0:
                raise ValueError(f"config[{key!r}] must be > 0, got {cfg[key]!r}")

    def _highway_env_class(self) -> Any:
        from highway_env.envs.parking_env import ParkingEnv as HighwayParkingEnv

        return HighwayParkingEnv

    def _highway_config(self) -> dict[str, Any]:
        cfg = self.config
        return {"vehicles_count": int(cfg["vehicles_count"]), "add_walls": bool(cfg["add_walls"])}

    def _max_others(self) -> int:
        return int(self.config["vehicles_count"])

    def _make_scenario(self) -> Scenario:
        xmin, xmax, ymin, ymax = LOT_BOUNDS
        goal = self._inner.vehicle.goal
        spot = self._inner.road.network.get_lane(goal.lane_index)
        return Scenario(
            name="parking",
            drivable=Polygon.rectangle(
                xmax - xmin, ymax - ymin, center=((xmin + xmax) / 2, (ymin + ymax) / 2)
            ),
            static_obstacles=tuple(vehicle_rectangle(v) for v in self._others),
            start=self._start_pose.copy(),
            goal=np.array(
                [float(goal.position[0]), float(goal.position[1]), wrap_angle(float(goal.heading))]
            ),
            footprint=self._footprint,
            dt=self.dt,
            goal_tolerance=float(self.config["goal_tolerance"]),
            extras={
                "heading_tolerance": float(self.config["heading_tolerance"]),
                "spot_width": float(spot.width_at(0.0)),
                "spot_length": float(spot.length),
            },
        )

    def _goal_observation(self) -> np.ndarray:
        return np.asarray(self.scenario.goal, dtype=float)

    def _heading_error(self) -> float:
        return abs(wrap_angle(float(self._inner.vehicle.heading) - float(self.scenario.goal[2])))

    def _goal_status(self, at_limit: bool) -> tuple[bool, bool, float]:
        g = self.scenario.goal
        p = self._inner.vehicle.position
        d = math.hypot(float(p[0]) - float(g[0]), float(p[1]) - float(g[1]))
        ok = d <= float(self.config["goal_tolerance"]) and self._heading_error() <= float(
            self.config["heading_tolerance"]
        )
        return ok, ok, d

    def _evaluate(
        self, *, at_limit: bool, inner_info: dict[str, Any]
    ) -> tuple[dict[str, Any], bool]:
        info, terminate = super()._evaluate(at_limit=at_limit, inner_info=inner_info)
        info["heading_error"] = self._heading_error()
        info.setdefault("highway_env_success", False)
        return info, terminate
