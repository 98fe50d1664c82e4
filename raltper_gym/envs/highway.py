"""RaltperHighway-v0: highway-env's multi-lane highway, continuous control, noisy car sensing.

The machinery it shares with RaltperParking-v0 (the highway-env wrapper, the action mapping)
is in :mod:`raltper_gym.envs.highway_base`. highway-env is the optional ``[highway]`` extra:
it is imported when the env is constructed, never when :mod:`raltper_gym` registers the ids.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from raltper_gym.envs.highway_base import HighwayEnvBase
from raltper_gym.geometry import Polygon
from raltper_gym.scenarios import Scenario

__all__ = ["HighwayEnv"]


class HighwayEnv(HighwayEnvBase):
    """
    ## Description

    highway-env's multi-lane highway (``highway-fast-v0``: ``HighwayEnvFast``, 3 lanes of
    4 m along +x, 20 IDM cars at density 1) driven with continuous acceleration and steering
    at 10 Hz. The ego (highway-env's 5 m × 2 m car, starting at 25 m/s behind the traffic)
    must drive ``goal_distance`` metres, or survive ``max_steps`` steps, without touching a
    car or leaving the road. The other cars are sensed with Gaussian position noise.

    ## Action Space

    ``Box([a_min, -δ_max], [a_max, δ_max], (2,), float32)`` in physical units: acceleration
    ``a`` (m/s², default ``[-5, 5]``) and front-wheel steering angle ``δ`` (rad, default
    ``±π/4``), held for ``dt`` (0.1 s). Out-of-range actions are clipped; NaN/inf or a wrong
    shape raise ``ValueError``. highway-env receives ``u = to_highway_action(a, δ)``
    (:func:`~raltper_gym.envs.highway_base.to_highway_action`) in
    ``[-1, 1]²`` (its ``ContinuousAction`` with ``acceleration_range = [a_min, a_max]`` and
    ``steering_range = [-δ_max, δ_max]``, ``u_i = 2 (x_i - lo_i) / (hi_i - lo_i) - 1``);
    :func:`~raltper_gym.envs.highway_base.from_highway_action` is the inverse.
    ``speed_range`` (default ``[0, 40]`` m/s) is highway-env's soft speed limit on the ego (it
    cancels acceleration beyond it).

    ## Observation Space

    ``Dict`` with the ``BASE_KEYS`` and ``VEHICLE_KEYS`` of :mod:`raltper_gym.envs.observation`
    (which defines the keys and spaces); world frame: x along the road, y across it, lane
    ``i`` centred at ``y = 4 i``, angles counter-clockwise from +x:

    | key | shape | meaning |
    |-----|-------|---------|
    | ``ego`` | (4,) | true ego centre ``x, y`` (m), ``θ`` (rad, in [-π, π)), ``v`` (m/s) |
    | ``goal`` | (3,) | ``(x0 + goal_distance, centre y of the ego's current lane, 0)`` |
    | ``obstacles`` | (K, 2) | *measured* centres (m) of up to K = 5 cars, true + N(0, σ² I) |
    | ``obstacles_mask`` | (K,) | 1 where a slot holds a car |
    | ``obstacles_heading`` | (K,) | true heading (rad) of each car |
    | ``obstacles_size`` | (K, 2) | length, width (m) of each car's rectangle |
    | ``obstacles_speed`` | (K,) | true speed (m/s) of each car, along its heading |
    | ``obstacles_id`` | (K,) | identity of the car in each slot (-1: empty) |
    | ``ranges`` | (n,) | optional: ranges (m) from the ego centre, ray ``j`` at ``θ + 2πj/n`` |
    | ``goal_ego`` | (3,) | optional: goal in the ego frame ``dx, dy`` (m), ``dθ`` (rad) |

    ``ranges`` and ``goal_ego`` are present only with ``config["observation"]["ranges"] = n``
    ``>= 1`` (default 0): the rays stop at the road's edges, clipped to ``max_range`` (50 m by
    default); with ``dynamic=True`` also at the observed cars' rectangles (measured centre,
    true size and heading; :mod:`raltper_gym.envs.observation` gives the exact rules).

    Slots hold the K nearest cars (centre distance) within ``perception_distance`` (and within
    ``detection_range`` when set: a car is masked until its true centre is that close to the ego
    centre, and masked again when it leaves that range) and are *sticky*: a car keeps its slot
    while it stays among them, a car joining takes the slot that has been free longest, and
    ``obstacles_id`` changes whenever a slot's car does (so a tracker keyed by slot restarts
    there). Each car is the rectangle ``obstacles_size`` centred at its (true) position with
    heading ``obstacles_heading`` (``docs/math.md`` section 3: a polygon with a Gaussian centre
    ``N(obstacles, σ² I)``).

    ## Rewards

    highway-env's own highway reward (speed in [20, 30] m/s, right lane, collision,
    normalised to [0, 1] and zero off-road), passed through.

    ## Starting State

    highway-env's random start: the ego in a random lane at 25 m/s, the cars ahead of it
    with random lanes, speeds and IDM/MOBIL parameters.

    ## Episode End

    Terminated on a collision, on a footprint corner leaving the road, or when the ego has
    driven ``goal_distance`` (500 m) from its start (success). Truncated after ``max_steps``
    (300 = 30 s) by the TimeLimit wrapper; with ``success_on_survival`` (default) that last
    step counts as a success when the episode had no collision or road departure.

    ## Uncertainty

    Measured car centres are ``true + σ z`` with ``σ = position_noise_std`` (0.3 m) and
    ``z ~ N(0, I)``, drawn for *every* car at every step (``(n_cars, 2)`` per step) from a
    generator seeded from ``self.np_random`` at ``reset``: for one seed the noise of car ``i``
    at step ``k`` is the same whatever the actions. Headings, speeds and sizes are exact.
    The traffic's randomness comes from highway-env, seeded at ``reset`` from
    ``self.np_random``; unlike the paper's pedestrians, the IDM cars *react* to the ego
    (they brake for it), so the cars' true motion depends on the actions.

    ## Vehicle model

    highway-env moves the ego's centre with the slip-angle bicycle
    ``β = atan(tan δ / 2)``, ``ṗ = v (cos(θ + β), sin(θ + β))``, ``θ̇ = v sin β / (L / 2)``,
    ``v̇ = a`` (forward Euler at ``simulation_frequency``), with ``L = 5`` m its length. This is
    exactly a rear-axle kinematic bicycle of wheelbase ``L`` whose rear axle is the rear
    bumper, observed at the centre (speed ``v = v_rear / cos β``). ``env.unwrapped.model``
    is :class:`KinematicBicycle` with ``wheelbase = L``, applied to the observed *centre*
    state: its yaw rate ``v tan δ / L`` equals highway-env's ``v sin β / (L / 2)`` to first
    order in δ (ratio ``cos β``), but it moves the centre along θ instead of ``θ + β``. Over
    one step (RK4 of the model against highway-env's one Euler step at the default 10 Hz
    simulation) the lateral position error is ``v dt (sin β - v dt tan δ / (2 L))``: 0.031 m
    at 25 m/s and δ = 0.05 rad (highway steering), 0.085 m at 2 m/s and δ = π/4 (parking);
    longitudinally ``|a| dt² / 2`` (0.01 m per m/s²) plus ``v dt (1 - cos β)``; the heading
    error is second order (4e-3 rad at δ = π/4, 2 m/s).
    ``tests/raltper_gym/envs/test_highway_base.py`` checks these bounds.

    ## Info

    ``is_success``, ``collision`` (highway-env's ``crashed`` flag or an exact overlap of the
    ego rectangle with a car rectangle), ``crashed``, ``offroad`` (a footprint corner off the
    road), ``cost`` (1.0 on a step with a collision or a road departure), ``clearance``
    (m, exact distance from the ego rectangle to the nearest car rectangle, all cars),
    ``distance_to_goal`` (m, longitudinal, ≥ 0), ``true_obstacles`` (K × 2 true centres of
    the slots), ``time`` (s), ``applied_action`` (the clipped ``(a, δ)``; zeros in
    ``reset``'s info).

    ## Scenario

    ``env.unwrapped.scenario``: ``drivable`` is the rectangle of all lanes
    (``x ∈ [0, 10000]``, ``y ∈ [-2, 4 n_lanes - 2]``), no static obstacles, ``start`` the
    ego pose at reset, ``goal`` ``(x0 + goal_distance, y0, 0)`` on the start lane,
    ``footprint`` the 5 m × 2 m rectangle centred on the reference point, ``goal_tolerance``
    half a lane width; ``extras`` hold ``lane_width``, ``lanes_count``, ``goal_distance``.

    ## Arguments

    ``gym.make("RaltperHighway-v0", render_mode=None | "rgb_array" | "human", config={...})``
    with keys of :meth:`default_config`: ``dt`` (s), ``simulation_frequency`` (Hz),
    ``max_steps``, ``lanes_count``, ``vehicles_count``, ``vehicles_density``,
    ``obstacles_count`` (K), ``perception_distance`` (m), ``detection_range`` (m or None,
    default None: the late-detection key of every env with dynamic obstacles; here the smaller
    of it and ``perception_distance`` applies), ``position_noise_std`` (m), ``goal_distance``
    (m), ``success_on_survival``, ``acceleration_range`` (m/s²), ``steering_max`` (rad),
    ``speed_range`` (m/s), ``alpha``, ``highway_config`` (a dict of further highway-env keys,
    e.g. ``{"other_vehicles_type": ...}``), ``observation`` (the optional sensor keys,
    ``{"ranges": 0, "max_range": 50.0, "dynamic": False}``). Unknown keys and impossible values
    raise ``ValueError``; a value of the wrong type raises ``TypeError`` naming the key and the
    expected type (:mod:`raltper_gym.config`). ``reset(options=...)`` accepts no options: any
    key raises ``ValueError``. Requires ``pip install 'raltper-gym[highway]'``. The class
    attribute ``planner_preset = "highway"`` names the preset that ``planners.presets`` applies
    to this env.

    ## Version History

    * v0: initial version (highway-env 1.12).
    * v0, later: the optional range-sensor keys ``ranges`` and ``goal_ego``
      (``config["observation"]``); the default observation is unchanged.
    * v0, later: ``detection_range`` (default None: unchanged behaviour).

    """

    planner_preset = "highway"

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = cls._common_config()
        cfg.update(
            {
                "lanes_count": 3,  # highway-fast-v0
                "vehicles_count": 20,  # other cars, highway-fast-v0
                "vehicles_density": 1.0,  # highway-env spacing factor (higher: denser)
                "perception_distance": 200.0,  # m, cars further away are not observed
                "detection_range": None,  # m: as perception_distance, the smaller wins; None: off
                "position_noise_std": 0.3,  # m, per coordinate, measured car centres
                "goal_distance": 500.0,  # m ahead of the start
                "success_on_survival": True,  # reaching max_steps without a crash is success
            }
        )
        return cfg

    @classmethod
    def optional_config_types(cls) -> dict[str, type]:
        return {**super().optional_config_types(), "detection_range": float}

    @classmethod
    def has_dynamic_obstacles(cls, config: Mapping[str, Any] | None = None) -> bool:
        return int(cls.merged_config(config)["vehicles_count"]) > 0

    def _validate(self, cfg: dict[str, Any]) -> None:
        super()._validate(cfg)
        detection = cfg["detection_range"]
        if detection is not None and not float(detection) > 0:
            raise ValueError(
                f"config['detection_range'] must be > 0 (m), or None (off), got {detection!r}"
            )
        if int(cfg["lanes_count"]) < 1:
            raise ValueError(f"config['lanes_count'] must be >= 1, got {cfg['lanes_count']!r}")
        if int(cfg["vehicles_count"]) < 0:
            raise ValueError(
                f"config['vehicles_count'] must be >= 0, got {cfg['vehicles_count']!r}"
            )
        for key in ("vehicles_density", "perception_distance", "goal_distance"):
            if not float(cfg[key]) > 0:
                raise ValueError(f"config[{key!r}] must be > 0, got {cfg[key]!r}")
        if float(cfg["position_noise_std"]) < 0:
            raise ValueError(
                f"config['position_noise_std'] must be >= 0, got {cfg['position_noise_std']!r}"
            )

    def _highway_env_class(self) -> Any:
        from highway_env.envs.highway_env import HighwayEnvFast

        return HighwayEnvFast

    def _highway_config(self) -> dict[str, Any]:
        cfg = self.config
        return {
            "lanes_count": int(cfg["lanes_count"]),
            "vehicles_count": int(cfg["vehicles_count"]),
            "vehicles_density": float(cfg["vehicles_density"]),
        }

    def _max_others(self) -> int:
        return int(self.config["vehicles_count"])

    def _lanes(self) -> list[Any]:
        return list(self._inner.road.network.lanes_list())

    def _make_scenario(self) -> Scenario:
        lanes = self._lanes()
        xs: list[float] = []
        ys: list[float] = []
        for lane in lanes:
            half = 0.5 * float(lane.width_at(0.0))
            for p in (lane.start, lane.end):
                xs.append(float(p[0]))
                ys.extend((float(p[1]) - half, float(p[1]) + half))
        x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        lane_width = float(lanes[0].width_at(0.0))
        start = self._start_pose
        goal_x = float(start[0]) + float(self.config["goal_distance"])
        if goal_x > x1:
            raise ValueError(
                f"goal_distance = {self.config['goal_distance']} m runs past the road's end "
                f"(x = {x1:g} m); reduce goal_distance"
            )
        self._goal_x = goal_x
        lane = self._inner.road.network.get_lane(self._inner.vehicle.lane_index)
        goal_y = float(lane.position(lane.local_coordinates(np.array([goal_x, start[1]]))[0], 0)[1])
        return Scenario(
            name="highway",
            drivable=Polygon.rectangle(x1 - x0, y1 - y0, center=((x0 + x1) / 2, (y0 + y1) / 2)),
            static_obstacles=(),
            start=start.copy(),
            goal=np.array([goal_x, goal_y, 0.0]),
            footprint=self._footprint,
            dt=self.dt,
            goal_tolerance=lane_width / 2,
            extras={
                "lane_width": lane_width,
                "lanes_count": float(len(lanes)),
                "goal_distance": float(self.config["goal_distance"]),
            },
        )

    def _goal_observation(self) -> np.ndarray:
        lane = self._inner.road.network.get_lane(self._inner.vehicle.lane_index)
        s = lane.local_coordinates(np.array([self._goal_x, self._inner.vehicle.position[1]]))[0]
        y = float(lane.position(s, 0.0)[1])
        return np.array([self._goal_x, y, 0.0])

    def _goal_status(self, at_limit: bool) -> tuple[bool, bool, float]:
        remaining = max(0.0, self._goal_x - float(self._inner.vehicle.position[0]))
        reached = remaining <= 0.0
        survived = at_limit and bool(self.config["success_on_survival"])
        return reached or survived, reached, remaining
