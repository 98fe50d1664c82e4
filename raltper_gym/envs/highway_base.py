"""What the two highway-env wrappers share: :class:`HighwayEnvBase` (used by
:mod:`raltper_gym.envs.highway` and :mod:`raltper_gym.envs.parking`), the mapping between the
planner's physical action ``(a, δ)`` and highway-env's normalised ``ContinuousAction``
(:func:`to_highway_action`, :func:`from_highway_action`), :func:`vehicle_rectangle` and the
pygame drawing of the planner overlay.

highway-env is the optional ``[highway]`` extra: it is imported when an env is constructed,
never when :mod:`raltper_gym` registers the ids.
"""

from __future__ import annotations

import copy
import math
from abc import abstractmethod
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from raltper_gym.dynamics import KinematicBicycle
from raltper_gym.envs.common import CommonEnvMixin, check_action, check_finite
from raltper_gym.envs.observation import (
    EGO,
    GOAL,
    OBSTACLES,
    OBSTACLES_HEADING,
    OBSTACLES_ID,
    OBSTACLES_MASK,
    OBSTACLES_SIZE,
    OBSTACLES_SPEED,
    goal_ego_bound,
    obstacle_speed_bound,
    position_box,
    vehicle_ego_box,
    vehicle_observation_space,
)
from raltper_gym.geometry import Polygon, boundary, distance, wrap_angle
from raltper_gym.scenarios import Scenario

__all__ = [
    "ACCELERATION_RANGE",
    "STEERING_RANGE",
    "HighwayEnvBase",
    "from_highway_action",
    "import_highway_env",
    "to_highway_action",
    "vehicle_rectangle",
]

#: highway-env's default ``ContinuousAction.ACCELERATION_RANGE`` (m/s²)
ACCELERATION_RANGE: tuple[float, float] = (-5.0, 5.0)
#: highway-env's default ``ContinuousAction.STEERING_RANGE`` (rad)
STEERING_RANGE: tuple[float, float] = (-math.pi / 4, math.pi / 4)

#: config keys for which inf is meaningful (every other float must be finite): no detection
#: or perception limit, no top speed; highway_config is highway-env's to check
_MAY_BE_INF = frozenset({"detection_range", "perception_distance", "speed_range", "highway_config"})

#: highway-env config keys that the wrappers set themselves (own keys or fixed choices)
_MANAGED_KEYS = frozenset(
    {
        "action",
        "observation",
        "policy_frequency",
        "simulation_frequency",
        "controlled_vehicles",
        "vehicles_count",
        "lanes_count",
        "vehicles_density",
        "duration",
        "add_walls",
        "manual_control",
        "offscreen_rendering",
    }
)


def import_highway_env() -> Any:
    """Import and return the ``highway_env`` package, or raise an ``ImportError`` naming the fix."""
    try:
        import highway_env
    except ImportError as err:  # pragma: no cover - depends on the installed extras
        raise ImportError(
            "RaltperHighway-v0 and RaltperParking-v0 need highway-env, the [highway] extra: "
            "pip install 'raltper-gym[highway]'"
        ) from err
    return highway_env


# ------------------------------------------------------------------------------- action mapping
def to_highway_action(
    a: float | np.ndarray,
    delta: float | np.ndarray,
    *,
    acceleration_range: Sequence[float] = ACCELERATION_RANGE,
    steering_range: Sequence[float] = STEERING_RANGE,
) -> np.ndarray:
    """Physical ``(a [m/s²], δ [rad])`` to highway-env's normalised ``ContinuousAction``.

    highway-env maps ``u ∈ [-1, 1]²`` affinely, ``a = lmap(u[0], [-1, 1], acceleration_range)``
    and ``δ = lmap(u[1], [-1, 1], steering_range)`` (``ContinuousAction.get_action``, after
    clipping ``u`` to ``[-1, 1]``); this is the inverse,
    ``u = 2 (x - lo) / (hi - lo) - 1`` per component. No clipping here: a value outside the range
    maps outside ``[-1, 1]`` (highway-env would clip it). Array inputs broadcast; the result has a
    trailing axis of 2 ``(u_acceleration, u_steering)``.
    """
    a_lo, a_hi = (float(v) for v in acceleration_range)
    d_lo, d_hi = (float(v) for v in steering_range)
    u0 = 2.0 * (np.asarray(a, dtype=float) - a_lo) / (a_hi - a_lo) - 1.0
    u1 = 2.0 * (np.asarray(delta, dtype=float) - d_lo) / (d_hi - d_lo) - 1.0
    u0, u1 = np.broadcast_arrays(u0, u1)
    return np.stack([u0, u1], axis=-1)


def from_highway_action(
    u: Sequence[float] | np.ndarray,
    *,
    acceleration_range: Sequence[float] = ACCELERATION_RANGE,
    steering_range: Sequence[float] = STEERING_RANGE,
) -> np.ndarray:
    """highway-env's normalised action ``u`` (trailing axis 2) to physical ``(a [m/s²], δ [rad])``.

    Exactly highway-env's ``lmap(u, [-1, 1], range)`` per component, without its clipping; the
    inverse of :func:`to_highway_action`.
    """
    arr = np.asarray(u, dtype=float)
    if arr.shape[-1:] != (2,):
        raise ValueError(f"u must have a trailing axis of length 2, got shape {arr.shape}")
    a_lo, a_hi = (float(v) for v in acceleration_range)
    d_lo, d_hi = (float(v) for v in steering_range)
    a = a_lo + (arr[..., 0] + 1.0) * (a_hi - a_lo) / 2.0
    delta = d_lo + (arr[..., 1] + 1.0) * (d_hi - d_lo) / 2.0
    return np.stack([a, delta], axis=-1)


# ------------------------------------------------------------------------------- shared base
class HighwayEnvBase(CommonEnvMixin, gym.Env[dict[str, np.ndarray], np.ndarray]):
    """A highway-env env driven in physical units, observed and checked the raltper way.

    The wrapped highway-env env (:attr:`highway_env`) simulates; this class maps the action,
    builds the observation and the :class:`Scenario`, measures clearance with
    :mod:`raltper_gym.geometry` and adds the measurement noise. Subclasses provide
    :meth:`default_config`, :meth:`_highway_env_class`, :meth:`_highway_config`,
    :meth:`_make_scenario`, :meth:`_goal_observation` and :meth:`_goal_status`.
    """

    #: whether the other vehicles are dynamic obstacles listed in the observation
    dynamic_obstacles: bool = True

    def __init__(self, config: dict[str, Any] | None = None, render_mode: str | None = None):
        super().__init__()
        self._configure(config, render_mode)
        cfg = self.config
        self.dt = float(cfg["dt"])
        self.acceleration_range = (
            float(cfg["acceleration_range"][0]),
            float(cfg["acceleration_range"][1]),
        )
        self.steering_range = (-float(cfg["steering_max"]), float(cfg["steering_max"]))
        import_highway_env()  # an ImportError naming the fix when highway-env is missing
        inner_cls = self._highway_env_class()
        extra = cfg["highway_config"] or {}
        valid = set(inner_cls.default_config()) - _MANAGED_KEYS
        for key in extra:
            if key not in valid:
                raise ValueError(
                    f"unknown or managed config['highway_config'] key {key!r}; valid highway-env "
                    f"keys are: {', '.join(sorted(valid))}"
                )
        hw_cfg = self._highway_config()
        hw_cfg.update(
            {
                "action": {
                    "type": "ContinuousAction",
                    "acceleration_range": self.acceleration_range,
                    "steering_range": self.steering_range,
                    "speed_range": (float(cfg["speed_range"][0]), float(cfg["speed_range"][1])),
                    "clip": True,
                },
                # the wrapper builds its own observation; highway-env's is not used
                "observation": {"type": "AttributesObservation", "attributes": []},
                "policy_frequency": 1.0 / self.dt,
                "simulation_frequency": float(cfg["simulation_frequency"]),
                "duration": 10.0 * int(cfg["max_steps"]) * self.dt,  # truncation is ours
            }
        )
        hw_cfg.update(extra)
        self._inner: Any = inner_cls(config=hw_cfg, render_mode=render_mode)
        ego = self._inner.vehicle
        self.ego_length = float(ego.LENGTH)
        self.ego_width = float(ego.WIDTH)
        self.model = KinematicBicycle(
            wheelbase=self.ego_length,
            a_min=self.acceleration_range[0],
            a_max=self.acceleration_range[1],
            delta_max=float(cfg["steering_max"]),
            v_max=float(cfg["speed_range"][1]),
            v_min=float(cfg["speed_range"][0]),
        )
        self._action_box = spaces.Box(
            self.model.control_lower.astype(np.float32),
            self.model.control_upper.astype(np.float32),
            dtype=np.float32,
        )
        self.action_space = self._action_box
        self._footprint = Polygon.rectangle(self.ego_length, self.ego_width)
        self._ego_radius = 0.5 * math.hypot(self.ego_length, self.ego_width)
        self._bind_episode()
        self.scenario: Scenario = self._make_scenario()
        self._sensor = self._make_sensor(self.scenario)
        self._build_observation_space()
        self._ready = False
        self._overlay: dict[str, Any] = {}

    # ---------------------------------------------------------------- configuration
    @classmethod
    @abstractmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration; ``config=`` is merged into it with checked keys."""

    @classmethod
    def _common_config(cls) -> dict[str, Any]:
        return {
            "dt": 0.1,  # s, control period (highway-env policy_frequency = 1 / dt)
            "simulation_frequency": 10.0,  # Hz, highway-env integration; a multiple of 1 / dt
            "max_steps": 300,  # steps before truncation (TimeLimit)
            "obstacles_count": 5,  # K, observation slots for other vehicles
            "acceleration_range": [-5.0, 5.0],  # m/s², [a_min, a_max] of the action
            "steering_max": math.pi / 4,  # rad, |δ| bound of the action
            "speed_range": [0.0, 40.0],  # m/s, [v_min, v_max] enforced by highway-env
            "alpha": 0.1,  # acceptable collision probability (planners, risk overlay)
            "highway_config": None,  # dict of further highway-env config keys, or None
            # optional range sensor (RANGES, GOAL_EGO keys; raltper_gym.envs.observation)
            "observation": cls._observation_config(max_range=50.0),
        }

    @classmethod
    def optional_config_types(cls) -> dict[str, type]:
        return {"highway_config": dict}

    def _validate(self, cfg: dict[str, Any]) -> None:
        check_finite(cfg, may_be_inf=_MAY_BE_INF)
        for key in ("dt", "simulation_frequency", "steering_max"):
            if not float(cfg[key]) > 0:
                raise ValueError(f"config[{key!r}] must be > 0, got {cfg[key]!r}")
        ratio = float(cfg["simulation_frequency"]) * float(cfg["dt"])
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"config['simulation_frequency'] * config['dt'] must be a whole number >= 1 "
                f"(simulation steps per action), got {ratio:g}; e.g. simulation_frequency = "
                f"{1.0 / float(cfg['dt']):g}"
            )
        if int(cfg["max_steps"]) < 1:
            raise ValueError(f"config['max_steps'] must be >= 1, got {cfg['max_steps']!r}")
        if int(cfg["obstacles_count"]) < 1:
            raise ValueError(
                f"config['obstacles_count'] must be >= 1, got {cfg['obstacles_count']!r}"
            )
        if float(cfg["steering_max"]) >= math.pi / 2:
            raise ValueError(f"config['steering_max'] must be < π/2 rad, got {cfg['steering_max']}")
        for key in ("acceleration_range", "speed_range"):
            if len(cfg[key]) != 2:
                raise ValueError(f"config[{key!r}] must be [low, high], got {cfg[key]!r}")
            lo, hi = (float(v) for v in cfg[key])
            if not lo < hi:
                raise ValueError(
                    f"config[{key!r}] must be [low, high] with low < high, got {cfg[key]}"
                )
        if not 0.0 < float(cfg["alpha"]) < 1.0:
            raise ValueError(f"config['alpha'] must lie in (0, 1), got {cfg['alpha']!r}")
        extra = cfg["highway_config"]
        if extra is not None and not isinstance(extra, dict):
            raise ValueError(f"config['highway_config'] must be a dict or None, got {extra!r}")
        self._validate_observation(cfg)

    @abstractmethod
    def _highway_env_class(self) -> Any:
        """The highway-env env class to wrap."""

    @abstractmethod
    def _highway_config(self) -> dict[str, Any]:
        """Subclass-specific highway-env config (action, frequencies are set by the base)."""

    @abstractmethod
    def _make_scenario(self) -> Scenario:
        """The scenario of the episode that highway-env has just reset."""

    @abstractmethod
    def _goal_observation(self) -> np.ndarray:
        """The goal pose ``(x, y, θ)`` of the observation now (key ``GOAL``)."""

    @abstractmethod
    def _goal_status(self, at_limit: bool) -> tuple[bool, bool, float]:
        """``(success, terminate, distance_to_goal [m])``, ignoring collisions."""

    # ---------------------------------------------------------------- spaces
    def _build_observation_space(self) -> None:
        cfg = self.config
        k = int(cfg["obstacles_count"])
        bounds = self.scenario.bounds
        speed_range = (float(cfg["speed_range"][0]), float(cfg["speed_range"][1]))
        # the boxes of the observation contract; measurements are clipped into them
        self._pos_low, self._pos_high = position_box(bounds)
        self._ego_low, self._ego_high = vehicle_ego_box(bounds, speed_range)
        self._speed_bound = obstacle_speed_bound(speed_range)
        self._id_high = max(1, self._max_others())
        self.observation_space = self._with_sensor_spaces(  # type: ignore[assignment]
            vehicle_observation_space(bounds, k, speed_range, self._id_high), bounds
        )
        self._goal_bound = goal_ego_bound(bounds)

    def _max_others(self) -> int:
        """An upper bound on the number of other vehicles (for the id box)."""
        return int(self._inner.config.get("vehicles_count", 0)) + 1

    # ---------------------------------------------------------------- action mapping
    def to_highway_action(self, a: float | np.ndarray, delta: float | np.ndarray) -> np.ndarray:
        """:func:`to_highway_action` with this env's acceleration and steering ranges."""
        return to_highway_action(
            a, delta, acceleration_range=self.acceleration_range, steering_range=self.steering_range
        )

    def from_highway_action(self, u: Sequence[float] | np.ndarray) -> np.ndarray:
        """:func:`from_highway_action` with this env's acceleration and steering ranges."""
        return from_highway_action(
            u, acceleration_range=self.acceleration_range, steering_range=self.steering_range
        )

    # ---------------------------------------------------------------- episode
    @property
    def highway_env(self) -> Any:
        """The wrapped highway-env env (its ``road``, ``vehicle``, ``config``)."""
        return self._inner

    def _bind_episode(self) -> None:
        ego = self._inner.vehicle
        self._ego = ego
        self._others: list[Any] = [v for v in self._inner.road.vehicles if v is not ego]
        self._start_pose = self.ego_state()[:3].copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._check_reset_options(options)
        super().reset(seed=seed)
        self._begin_episode()
        traffic_seed = int(self.np_random.integers(0, 2**31 - 1))
        noise_seed = int(self.np_random.integers(0, 2**63 - 1))
        _, inner_info = self._inner.reset(seed=traffic_seed)
        self._noise_rng = np.random.default_rng(noise_seed)
        self._bind_episode()
        self.scenario = self._make_scenario()
        self._sensor = self._make_sensor(self.scenario)
        k = int(self.config["obstacles_count"])
        self._slot_ids = np.full(k, -1, dtype=np.int64)
        self._slot_free_since = np.full(k, -1, dtype=np.int64)
        self._k = 0
        self._overlay = {}
        self._ready = True
        self._draw_noise()
        self._update_slots()
        info = self._evaluate(at_limit=False, inner_info=inner_info)[0]
        info["applied_action"] = np.zeros(2)  # step's keys: no action applied yet
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if not self._ready:
            raise RuntimeError("call env.reset() before env.step()")
        a = check_action(action, self._action_box)
        u = self.model.clip_control(a)
        hw_action = self.to_highway_action(u[0], u[1]).astype(np.float32)
        _, reward, _, _, inner_info = self._inner.step(hw_action)
        self._k += 1
        self._draw_noise()
        self._update_slots()
        at_limit = self._k >= int(self.config["max_steps"])
        info, terminate = self._evaluate(at_limit=at_limit, inner_info=inner_info)
        terminated = bool(terminate or info["collision"] or info["offroad"])
        truncated = bool(not terminated and at_limit)
        self._end_step(terminated, truncated)
        info["applied_action"] = u
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, truncated, info

    # ---------------------------------------------------------------- quantities
    def ego_state(self) -> np.ndarray:
        """True ego state ``(x [m], y [m], θ [rad] in [-π, π), v [m/s])`` at its centre."""
        ego = self._inner.vehicle
        return np.array(
            [ego.position[0], ego.position[1], wrap_angle(float(ego.heading)), ego.speed],
            dtype=float,
        )

    def ego_polygon(self) -> Polygon:
        """The ego footprint at the current pose (world frame)."""
        return self._footprint.transformed(self.ego_state()[:3])

    def vehicle_polygons(self) -> list[Polygon]:
        """True rectangles of the other vehicles now (world frame, m). For plots and tests."""
        return [vehicle_rectangle(v) for v in self._others]

    def _positions(self) -> np.ndarray:
        if not self._others:
            return np.zeros((0, 2))
        return np.array([v.position for v in self._others], dtype=float)

    def _draw_noise(self) -> None:
        """One ``(n_others, 2)`` draw per step, whatever the actions: identical noise worlds."""
        n = len(self._others) if self.dynamic_obstacles else 0
        std = float(self.config.get("position_noise_std", 0.0))
        self._noise = std * self._noise_rng.standard_normal((n, 2))

    def _update_slots(self) -> None:
        """Sticky slots: a car keeps its slot while it stays among the K nearest in range."""
        k = self._slot_ids.shape[0]
        if not self.dynamic_obstacles or not self._others:
            self._slot_ids[:] = -1
            return
        ego = self._inner.vehicle.position
        d = np.hypot(*(self._positions() - ego).T)
        order = np.argsort(d, kind="stable")
        reach = float(self.config.get("perception_distance", math.inf))
        detection = self.config.get("detection_range")
        if detection is not None:
            reach = min(reach, float(detection))
        chosen = [int(i) for i in order[:k] if d[i] <= reach]
        keep = set(chosen)
        for s in range(k):
            if self._slot_ids[s] >= 0 and int(self._slot_ids[s]) not in keep:
                self._slot_ids[s] = -1
                self._slot_free_since[s] = self._k
        held = {int(i) for i in self._slot_ids if i >= 0}
        free = sorted((s for s in range(k) if self._slot_ids[s] < 0), key=self._free_key)
        for i in chosen:
            if i not in held:
                self._slot_ids[free.pop(0)] = i

    def _free_key(self, s: int) -> tuple[int, int]:
        # longest-free slots first, so that a slot just vacated is refilled last
        return int(self._slot_free_since[s]), s

    def _evaluate(
        self, *, at_limit: bool, inner_info: dict[str, Any]
    ) -> tuple[dict[str, Any], bool]:
        state = self.ego_state()
        ego = self._footprint.transformed(state[:3])
        corners = ego.vertices
        area = self.scenario.drivable
        offroad = bool(np.any(corners @ area.A.T > area.b + 1e-6))
        clearance = math.inf
        if self._others:
            d = np.hypot(*(self._positions() - state[:2]).T)
            radii = np.array([0.5 * math.hypot(v.LENGTH, v.WIDTH) for v in self._others])
            lower = d - radii - self._ego_radius
            for i in np.argsort(lower):
                if lower[i] >= clearance:
                    break
                clearance = min(clearance, distance(ego, vehicle_rectangle(self._others[int(i)])))
        crashed = bool(self._inner.vehicle.crashed)
        collision = crashed or clearance <= 0.0
        success, terminate, goal_dist = self._goal_status(at_limit)
        success = success and not (collision or offroad)
        mask = self._slot_ids >= 0
        true = np.zeros((mask.shape[0], 2))
        for s in np.flatnonzero(mask):
            true[s] = self._others[int(self._slot_ids[s])].position
        info: dict[str, Any] = {
            "is_success": bool(success),
            "collision": bool(collision),
            "crashed": crashed,
            "offroad": offroad,
            "cost": 1.0 if (collision or offroad) else 0.0,
            "clearance": float(clearance),
            "distance_to_goal": float(goal_dist),
            "true_obstacles": true,
            "time": self._k * self.dt,
        }
        if "is_success" in inner_info:
            info["highway_env_success"] = bool(inner_info["is_success"])
        return info, terminate

    def _observation(self) -> dict[str, np.ndarray]:
        k = self._slot_ids.shape[0]
        obstacles = np.zeros((k, 2), dtype=np.float32)
        heading = np.zeros(k, dtype=np.float32)
        size = np.zeros((k, 2), dtype=np.float32)
        speed = np.zeros(k, dtype=np.float32)
        for s in np.flatnonzero(self._slot_ids >= 0):
            i = int(self._slot_ids[s])
            v = self._others[i]
            meas = np.clip(v.position + self._noise[i], self._pos_low, self._pos_high)
            obstacles[s] = meas
            heading[s] = wrap_angle(float(v.heading))
            size[s] = (v.LENGTH, v.WIDTH)
            speed[s] = np.clip(v.speed, -self._speed_bound, self._speed_bound)
        state = self.ego_state()
        ego = np.clip(state, self._ego_low, self._ego_high)
        goal = self._goal_observation()
        mask = (self._slot_ids >= 0).astype(np.int8)
        out = {
            EGO: ego.astype(np.float32),
            GOAL: goal.astype(np.float32),
            OBSTACLES: obstacles,
            OBSTACLES_MASK: mask,
            OBSTACLES_HEADING: heading,
            OBSTACLES_SIZE: size,
            OBSTACLES_SPEED: speed,
            OBSTACLES_ID: self._slot_ids.copy(),
        }
        if self._sensor is not None:
            boxes = None
            if self.config["observation"]["dynamic"] and mask.any():
                seen = np.flatnonzero(mask)
                boxes = np.column_stack([obstacles[seen], heading[seen], size[seen]])
            out.update(
                self._sensor_observation(self._sensor, state, goal, self._goal_bound, boxes=boxes)
            )
        return out

    # ---------------------------------------------------------------- rendering
    # set_render_overlay (CommonEnvMixin): drawn over highway-env's frame in world coordinates
    def render(self) -> np.ndarray | None:
        if self._render_disabled():
            return None
        frame = self._inner.render()
        viewer = getattr(self._inner, "viewer", None)
        overlay = self._overlay
        has_overlay = (
            overlay.get("plan") is not None or overlay.get("ellipses") or overlay.get("label")
        )
        if viewer is not None and has_overlay:
            import pygame

            surface = viewer.sim_surface
            _draw_overlay(pygame, surface, overlay)
            if self.render_mode == "rgb_array":
                frame = viewer.get_image()
            elif not viewer.offscreen:
                viewer.screen.blit(surface, (0, 0))
                pygame.display.flip()
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self._inner.close()

    def __getstate__(self) -> dict[str, Any]:
        # highway-env's viewer holds pygame surfaces, which do not pickle: once the env has
        # rendered, the state is a deep copy, in which the inner env is viewer-less
        # (highway-env's own __deepcopy__), so that a copy draws its own frames, as the walker
        # envs' copies do; one copy of the whole state, so that the slots' vehicles stay the
        # copied road's
        state = super().__getstate__()
        if getattr(state.get("_inner"), "viewer", None) is not None:
            state = copy.deepcopy(state)
        return state


def vehicle_rectangle(vehicle: Any) -> Polygon:
    """The world-frame rectangle (m) of a highway-env vehicle or obstacle: ``LENGTH`` ×
    ``WIDTH`` centred at its ``position`` with its ``heading``."""
    return Polygon.rectangle(
        float(vehicle.LENGTH),
        float(vehicle.WIDTH),
        center=(float(vehicle.position[0]), float(vehicle.position[1])),
        heading=float(vehicle.heading),
    )


def _draw_overlay(pygame: Any, surface: Any, overlay: dict[str, Any]) -> None:
    """Draw the planner overlay on a highway-env ``WorldSurface`` (world → pixel via vec2pix)."""
    plan = overlay.get("plan")
    if plan is not None and plan.ndim == 2 and plan.shape[0] >= 2:
        pts = [surface.vec2pix(p[:2]) for p in plan]
        pygame.draw.lines(surface, (0, 90, 255), False, pts, 2)
    for ell in overlay.get("ellipses", ()):
        pts = [surface.vec2pix(p) for p in boundary(ell, 24)]
        pygame.draw.polygon(surface, (255, 120, 0), pts, 1)
    label = overlay.get("label")
    if label:
        if not pygame.font.get_init():
            pygame.font.init()
        text = pygame.font.Font(None, 18).render(str(label), True, (20, 20, 20))
        surface.blit(text, (4, 4))
