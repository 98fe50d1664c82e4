"""The differential-drive base of the lane and open-area environments: :class:`RaltperEnv`."""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.envs.common import CommonEnvMixin, check_action, check_finite
from raltper_gym.envs.observation import (
    EGO,
    GOAL,
    OBSTACLES,
    OBSTACLES_MASK,
    goal_ego_bound,
    position_box,
    walker_observation_space,
)
from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, distance, wrap_angle
from raltper_gym.obstacles import PedestrianWorld
from raltper_gym.scenarios import Scenario

__all__ = ["RaltperEnv"]

#: float config keys for which inf is meaningful (every other float must be finite)
_MAY_BE_INF = frozenset({"detection_range"})


#: the names of ``info["reward_terms"]``, in ``step``'s order (all 0.0 in ``reset``'s info)
REWARD_TERMS = ("progress", "time", "control", "collision", "offroad", "goal")


class RaltperEnv(CommonEnvMixin, gym.Env[dict[str, np.ndarray], np.ndarray]):
    """Base class: a differential-drive ego among static shapes and walking pedestrians.

    Subclasses provide :meth:`default_config`, :meth:`_validate` and :meth:`_make_scenario`.
    """

    #: number of dynamic-obstacle slots (K) in the observation (zero-padded)
    max_obstacles: int = 1

    def __init__(self, config: dict[str, Any] | None = None, render_mode: str | None = None):
        super().__init__()
        self._configure(config, render_mode)
        cfg = self.config
        self.dt = float(cfg["dt"])
        self.model = DifferentialDrive(
            v_max=float(cfg["v_max"]), v_min=-float(cfg["v_max"]), omega_max=float(cfg["omega_max"])
        )
        self._action_box = spaces.Box(
            self.model.control_lower.astype(np.float32),
            self.model.control_upper.astype(np.float32),
            dtype=np.float32,
        )
        self.action_space = self._action_box
        self.scenario: Scenario = self._make_scenario(np.random.default_rng(0))
        self._obs_low, self._obs_high = position_box(self.scenario.bounds)
        self.observation_space = self._with_sensor_spaces(  # type: ignore[assignment]
            walker_observation_space(self.scenario.bounds, self.max_obstacles),
            self.scenario.bounds,
        )
        self._goal_bound = goal_ego_bound(self.scenario.bounds)
        self._state = np.asarray(self.scenario.start, dtype=float).copy()
        self._world: PedestrianWorld | None = None
        self._k = 0
        self._renderer: Any = None
        self._overlay: dict[str, Any] = {}
        self._trail: list[np.ndarray] = []
        self._prepare_static()

    # ---------------------------------------------------------------- configuration
    @classmethod
    @abstractmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration; ``config=`` is merged into it with checked keys."""

    @classmethod
    def _common_config(cls) -> dict[str, Any]:
        return {
            "dt": 0.1,  # s, control period
            "max_steps": 300,  # steps before truncation (TimeLimit)
            "v_max": 2.0,  # m/s, |v| bound
            "omega_max": math.pi / 6,  # rad/s, |ω| bound
            "ego_length": 3.0,  # m
            "ego_width": 2.0,  # m
            "goal_tolerance": 0.5,  # m
            "alpha": 0.1,  # acceptable collision probability, drawn in the risk overlay
            # optional range sensor (RANGES, GOAL_EGO keys; raltper_gym.envs.observation)
            "observation": cls._observation_config(max_range=10.0),
            "reward": {
                "progress": 1.0,  # per metre of progress toward the goal
                "time": 0.01,  # per step
                "control": 0.001,  # per unit of |u|² per step
                "collision": 10.0,  # once, on collision
                "offroad": 10.0,  # once, on leaving the drivable area
                "goal": 10.0,  # once, on reaching the goal
            },
        }

    def _validate(self, cfg: dict[str, Any]) -> None:
        check_finite(cfg, may_be_inf=_MAY_BE_INF)
        positive = ("dt", "v_max", "omega_max", "ego_length", "ego_width", "goal_tolerance")
        for key in positive:
            if not float(cfg[key]) > 0:
                raise ValueError(f"config[{key!r}] must be > 0, got {cfg[key]!r}")
        if int(cfg["max_steps"]) < 1:
            raise ValueError(f"config['max_steps'] must be >= 1, got {cfg['max_steps']!r}")
        if not 0.0 < float(cfg["alpha"]) < 1.0:
            raise ValueError(f"config['alpha'] must lie in (0, 1), got {cfg['alpha']!r}")
        self._validate_observation(cfg)

    @classmethod
    def _walker_config(cls) -> dict[str, Any]:
        """The keys of every env with walkers: their noise and late detection."""
        return {
            "process_noise_std": 0.05,  # m per step and coordinate
            "measurement_noise_std": 0.1,  # m per coordinate
            "detection_range": None,  # m: a walker is observed within it; None: always
        }

    @classmethod
    def optional_config_types(cls) -> dict[str, type]:
        defaults = cls.default_config()
        return {"detection_range": float} if "detection_range" in defaults else {}

    def _validate_walkers(self, cfg: dict[str, Any]) -> None:
        """Check the :meth:`_walker_config` keys: noise stds >= 0, ``detection_range`` > 0."""
        for key in ("process_noise_std", "measurement_noise_std"):
            if float(cfg[key]) < 0:
                raise ValueError(f"config[{key!r}] must be >= 0, got {cfg[key]!r}")
        r = cfg.get("detection_range")
        if r is not None and not float(r) > 0:
            raise ValueError(
                f"config['detection_range'] must be > 0 (m), or None (always observed), got {r!r}"
            )

    @abstractmethod
    def _make_scenario(self, rng: np.random.Generator) -> Scenario:
        """Build the episode's scenario (random layouts draw from ``rng``)."""

    # ---------------------------------------------------------------- static map caches
    def _prepare_static(self) -> None:
        sc = self.scenario
        self._footprint = sc.footprint
        self._fp_vertices = np.asarray(sc.footprint.vertices, dtype=float)
        self._fp_radius = float(np.max(np.hypot(self._fp_vertices[:, 0], self._fp_vertices[:, 1])))
        self._static: list[tuple[Shape, np.ndarray, float]] = []
        for shape in sc.static_obstacles:
            self._static.append((shape, *_bounding_circle(shape)))
        self._fp_list = [(float(a), float(b)) for a, b in self._fp_vertices]
        self._area_list = [
            (float(a[0]), float(a[1]), float(b))
            for a, b in zip(sc.drivable.A, sc.drivable.b, strict=True)
        ]
        self._ped_radii = [p.radius for p in sc.pedestrians]
        self._goal_xy = (float(sc.goal[0]), float(sc.goal[1]))
        self._goal_obs = np.asarray(sc.goal, dtype=np.float32)
        self._goal_tol = float(self.config["goal_tolerance"])
        self._reward_w = {k: float(v) for k, v in self.config["reward"].items()}
        self._max_steps = int(self.config["max_steps"])
        self._u_lo = [float(v) for v in self.model.control_lower]
        self._u_hi = [float(v) for v in self.model.control_upper]
        self._sensor = self._make_sensor(sc)
        det = self.config.get("detection_range")
        self._detection_range = None if det is None else float(det)
        self._sensor_dynamic = bool(self.config["observation"]["dynamic"])

    # ---------------------------------------------------------------- episode
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._check_reset_options(options)
        super().reset(seed=seed)
        self._begin_episode()
        self.scenario = self._make_scenario(self.np_random)
        self._prepare_static()
        self._state = np.asarray(self.scenario.start, dtype=float).copy()
        world_rng = np.random.default_rng(int(self.np_random.integers(0, 2**63 - 1)))
        self._world = PedestrianWorld(self.scenario.pedestrians, self.dt, world_rng)
        self._k = 0
        self._overlay = {}
        self._trail = [self._state.copy()]
        self._prev_goal_dist = self._goal_distance()
        info = self._evaluate()
        info["reward_terms"] = dict.fromkeys(REWARD_TERMS, 0.0)  # step's keys, no step yet
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._world is None:
            raise RuntimeError("call env.reset() before env.step()")
        a = check_action(action, self._action_box)
        lo, hi = self._u_lo, self._u_hi
        u = [min(max(float(a[0]), lo[0]), hi[0]), min(max(float(a[1]), lo[1]), hi[1])]
        s = self.model.step(self._state, np.asarray(u), self.dt)
        s[2] = wrap_angle(float(s[2]))
        self._state = s
        self._k += 1
        self._trail.append(s)
        info = self._evaluate()
        w = self._reward_w
        goal_dist = info["distance_to_goal"]
        terms = {
            "progress": w["progress"] * (self._prev_goal_dist - goal_dist),
            "time": -w["time"],
            "control": -w["control"] * (u[0] * u[0] + u[1] * u[1]),
            "collision": -w["collision"] if info["collision"] else 0.0,
            "offroad": -w["offroad"] if info["offroad"] else 0.0,
            "goal": w["goal"] if info["is_success"] else 0.0,
        }
        self._prev_goal_dist = goal_dist
        reward = sum(terms.values())
        terminated = bool(info["is_success"] or info["collision"] or info["offroad"])
        truncated = not terminated and self._k >= self._max_steps
        self._end_step(terminated, truncated)
        info["reward_terms"] = terms
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, truncated, info

    # ---------------------------------------------------------------- quantities
    def _goal_distance(self) -> float:
        g = self.scenario.goal
        return math.hypot(self._state[0] - g[0], self._state[1] - g[1])

    def ego_polygon(self) -> Polygon:
        """The ego footprint at the current pose (world frame)."""
        return self._footprint.transformed(self._state[:3])

    def _slots(self, true: np.ndarray) -> np.ndarray:
        """``info["true_obstacles"]``: the true centres in ``max_obstacles`` rows, inf past the
        episode's walkers (no walker there: infinitely far), so that every episode's info has
        one shape (Gymnasium's vector envs merge info arrays by shape, and the walker count may
        be drawn per seed); inf, not NaN, so that equal infos compare equal (Gymnasium's
        ``check_env``)."""
        out = np.full((self.max_obstacles, 2), np.inf)
        n = min(self.max_obstacles, true.shape[0])
        out[:n] = true[:n]
        return out

    def pedestrian_positions(self) -> np.ndarray:
        """True pedestrian centres now, ``(n, 2)`` (m). For plotting and tests, not policies."""
        if self._world is None or self._world.n == 0:
            return np.zeros((0, 2))
        return self._world.true(self._k).copy()

    def _offroad(self, x: float, y: float, c: float, s: float) -> bool:
        for vx, vy in self._fp_list:
            px, py = x + c * vx - s * vy, y + s * vx + c * vy
            for ax, ay, b in self._area_list:
                if ax * px + ay * py > b + 1e-6:
                    return True
        return False

    def _evaluate(self) -> dict[str, Any]:
        x, y, th = float(self._state[0]), float(self._state[1]), float(self._state[2])
        offroad = self._offroad(x, y, math.cos(th), math.sin(th))
        ego = self._footprint.transformed((x, y, th))
        # exact distances, nearest-first by a bounding-circle lower bound; stop once no other
        # obstacle can be closer than the best found so far
        bounds: list[tuple[float, Shape]] = []
        for shape, oc, orad in self._static:
            bounds.append((math.hypot(oc[0] - x, oc[1] - y) - self._fp_radius - orad, shape))
        true = self.pedestrian_positions()
        for p, r in zip(true, self._ped_radii, strict=True):
            lb = math.hypot(p[0] - x, p[1] - y) - self._fp_radius - r
            bounds.append((lb, Disk(p, r)))
        bounds.sort(key=lambda t: t[0])
        clearance = math.inf
        for lb, shape in bounds:
            if lb >= clearance:
                break
            clearance = min(clearance, distance(ego, shape))
        collision = clearance <= 0.0
        goal_dist = math.hypot(x - self._goal_xy[0], y - self._goal_xy[1])
        success = goal_dist <= self._goal_tol and not collision
        return {
            "is_success": bool(success),
            "collision": bool(collision),
            "offroad": offroad,
            "cost": 1.0 if (collision or offroad) else 0.0,
            "clearance": float(clearance),
            "distance_to_goal": goal_dist,
            "true_obstacles": self._slots(true),
            "time": self._k * self.dt,
        }

    def _observation(self) -> dict[str, np.ndarray]:
        k = self.max_obstacles
        obstacles = np.zeros((k, 2), dtype=np.float32)
        mask = np.zeros(k, dtype=np.int8)
        s = self._state
        if self._world is not None and self._world.n:
            meas = self._world.measured(self._k)
            n = min(k, meas.shape[0])
            obstacles[:n] = meas[:n]
            mask[:n] = 1
            lo, hi = self._obs_low, self._obs_high
            # per axis: the box is not square (the lane's y range is far narrower than its x's)
            if (obstacles[:n] < lo).any() or (obstacles[:n] > hi).any():
                obstacles[:n] = np.clip(meas[:n], lo, hi)
            if self._detection_range is not None:
                true = self._world.true(self._k)[:n]
                hidden = np.hypot(true[:, 0] - s[0], true[:, 1] - s[1]) > self._detection_range
                obstacles[:n][hidden] = 0.0
                mask[:n][hidden] = 0
        ego = np.array((s[0], s[1], s[2]), dtype=np.float32)
        lo, hi = self._obs_low, self._obs_high
        if not (lo[0] <= s[0] <= hi[0] and lo[1] <= s[1] <= hi[1]):
            # driven off beyond the box (after its episode ended, or v_max * dt beyond the
            # box's margin): the position is clipped into it, as the measurements are
            ego[:2] = np.clip(s[:2], lo, hi)
        out: dict[str, np.ndarray] = {
            EGO: ego,
            GOAL: self._goal_obs.copy(),
            OBSTACLES: obstacles,
            OBSTACLES_MASK: mask,
        }
        if self._sensor is not None:
            disks = None
            if self._sensor_dynamic and mask.any():
                seen = np.flatnonzero(mask)
                radii = np.array([self._ped_radii[i] for i in seen])
                disks = np.column_stack([obstacles[seen].astype(float), radii])
            out.update(
                self._sensor_observation(
                    self._sensor, s, self.scenario.goal, self._goal_bound, disks=disks
                )
            )
        return out

    # ---------------------------------------------------------------- rendering
    def render(self) -> np.ndarray | None:
        if self._render_disabled():
            return None
        from raltper_gym.rendering import Renderer

        obs = self._observation()
        if self._renderer is None:
            self._renderer = Renderer(self.scenario, human=self.render_mode == "human")
        frame = self._renderer.draw(
            scenario=self.scenario,
            ego=self.ego_polygon(),
            trail=np.array(self._trail),
            pedestrians_true=self.pedestrian_positions(),
            pedestrians_measured=obs[OBSTACLES][obs[OBSTACLES_MASK].astype(bool)],
            radii=[m.radius for m in self.scenario.pedestrians],
            overlay=self._overlay,
            title=f"t = {self._k * self.dt:4.1f} s",
        )
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _bounding_circle(shape: Shape) -> tuple[np.ndarray, float]:
    if isinstance(shape, Disk):
        return np.asarray(shape.center, dtype=float), float(shape.radius)
    if isinstance(shape, Ellipse):
        return np.asarray(shape.center, dtype=float), float(np.max(shape.semi_axes))
    c = np.asarray(shape.centroid, dtype=float)
    return c, float(shape.circumradius(c))
