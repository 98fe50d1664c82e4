"""Baselines behind the same ``predict`` as :class:`~planners.raltper.RaltperPolicy`.

* :class:`DiskPolicy` — the paper's RAFTER comparison: the same risk-aware NMPC with the ego
  covered by its minimal enclosing disk (radius ``sqrt(L² + W²) / 2``).
* :class:`NominalMPCPolicy` — the same NMPC without risk awareness: mean obstacle positions
  only, ``d_min = r``.
* :class:`NominalMarginPolicy` — the nominal NMPC with a fixed safety buffer added to d_min.
* :class:`RaltperHalfspacePolicy` — RALTPER with the half-space risk bound.

The MPC baselines differ from :class:`~planners.raltper.RaltperPolicy` only by the fields
they declare in ``defining_fields`` (and ``policy_defaults``); their configuration is resolved
in the same place (:mod:`planners.raltper.resolve`).
* :class:`PathFollowerPolicy` — the Hybrid A* path tracked by pure pursuit, no replanning
  around dynamic obstacles.
* :class:`RandomPolicy` — uniform random actions (seeded).
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from planners.base import PerEnvPolicy
from planners.env_view import env_view
from planners.hybrid_astar import HybridAStar, HybridAStarConfig
from planners.layered import LayeredConfig
from planners.presets import CentreBicycle, preset
from planners.raltper import RaltperPolicy
from raltper_gym.dynamics import DifferentialDrive, KinematicBicycle, VehicleModel
from raltper_gym.geometry import wrap_angle
from raltper_gym.scenarios import Scenario

__all__ = [
    "NOMINAL_MARGIN_M",
    "DiskPolicy",
    "NominalMPCPolicy",
    "NominalMarginPolicy",
    "PathFollowerConfig",
    "PathFollowerPolicy",
    "RaltperHalfspacePolicy",
    "RandomPolicy",
]


class RaltperHalfspacePolicy(RaltperPolicy):
    """RALTPER with the half-space risk bound κ = Φ⁻¹(1 − α) (docs/math.md 2, extension)."""

    policy_name = "raltper-halfspace"
    defining_fields = MappingProxyType({"risk_bound": "halfspace"})


class DiskPolicy(RaltperPolicy):
    """RALTPER with the ego covered by its minimal enclosing disk (paper's RAFTER baseline)."""

    policy_name = "disk"
    defining_fields = MappingProxyType({"footprint": "disk"})


class NominalMPCPolicy(RaltperPolicy):
    """The same NMPC without risk awareness: obstacle means only, ``d_min = r``."""

    policy_name = "nominal"
    defining_fields = MappingProxyType({"risk_aware": False, "nominal_margin": 0.0})


#: the default fixed inflation (m) of :class:`NominalMarginPolicy`: the smallest buffer with
#: no collision in ``benchmarks/nominal_margin_sweep.py`` on the paper lane (seeds 0-29:
#: 0 m collided 30/30, 0.1 m 8/30, 0.2 m 0/30 with 30/30 successes in 15.2 s on average,
#: 0.3 m and 0.4 m 0/30 but slower, 18.6 s and 26.1 s)
NOMINAL_MARGIN_M = 0.2


class NominalMarginPolicy(RaltperPolicy):
    """The same NMPC on mean predictions with a fixed safety buffer: ``d_min = r + margin``.

    The common practice a reviewer asks for: deterministic inflation instead of a risk
    bound. The buffer is ``RaltperConfig.nominal_margin`` (default :data:`NOMINAL_MARGIN_M`,
    a user setting may change it).
    """

    policy_name = "nominal-margin"
    defining_fields = MappingProxyType({"risk_aware": False})
    policy_defaults = MappingProxyType({"nominal_margin": NOMINAL_MARGIN_M})


@dataclass
class PathFollowerConfig(LayeredConfig):
    """Pure pursuit along the Hybrid A* path (every field checked at construction, naming
    it; :meth:`from_dict` builds one from plain data)."""

    lookahead: float = 1.5  #: look-ahead distance (m)
    speed: float = 1.5  #: cruise speed (m/s)
    slow_radius: float = 2.0  #: slow down linearly within this distance of the goal (m)
    astar: HybridAStarConfig = field(default_factory=HybridAStarConfig)

    def __post_init__(self) -> None:
        self._check_types()
        for name in ("lookahead", "speed", "slow_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(
                    f"PathFollowerConfig.{name} must be > 0, got {getattr(self, name)!r}"
                )


class PathFollowerPolicy(PerEnvPolicy):
    """Hybrid A* once per episode, then pure pursuit; blind to dynamic obstacles."""

    def __init__(
        self,
        get_scenario: Any,
        model: VehicleModel,
        n_envs: int = 1,
        config: PathFollowerConfig | Mapping[str, Any] | None = None,
    ) -> None:
        if isinstance(config, Mapping):
            config = PathFollowerConfig.from_dict(config)
        elif config is not None and not isinstance(config, PathFollowerConfig):
            raise TypeError(
                f"config must be a PathFollowerConfig, a dict of its fields or None, got "
                f"{type(config).__name__}"
            )
        self.config = config or PathFollowerConfig()
        self._get_scenario = get_scenario
        self.model = model
        self.n_envs = n_envs
        self._paths: list[np.ndarray | None] = [None] * n_envs
        self._index = [0] * n_envs
        self.last_info: list[dict[str, Any]] = [{} for _ in range(n_envs)]

    @classmethod
    def from_env(
        cls, env: Any, config: PathFollowerConfig | Mapping[str, Any] | None = None
    ) -> PathFollowerPolicy:
        """A path follower for ``env`` (Gymnasium env or VecEnv), searching with the Hybrid A*
        settings of the env's planner preset (:mod:`planners.presets`: the parking lot's
        turning radius and reverse gear), as RALTPER's path search does, under the fields
        ``config`` sets."""
        view = env_view(env).check_native_actions()
        if isinstance(config, Mapping):
            config = PathFollowerConfig.from_dict(config)
        chosen = preset(view.preset_name)
        astar = chosen.settings.get("astar")
        if astar and (config is None or isinstance(config, PathFollowerConfig)):
            base = PathFollowerConfig.from_dict({"astar": dict(astar)})
            config = base if config is None else config.layered_on(base)
        # the model RALTPER plans with (the parking lot's: highway-env's centre bicycle)
        model = view.model if chosen.model is None else chosen.model(view.model)
        policy = cls(view.scenario, model, view.num_envs, config)
        policy._view = view  # episode starts the caller does not pass (PerEnvPolicy)
        return policy

    def reset(self) -> None:
        """Forget the paths; the next ``predict`` searches again."""
        self._paths = [None] * self.n_envs
        self._index = [0] * self.n_envs

    def _plan(self, i: int, pose: np.ndarray) -> np.ndarray:
        sc: Scenario = self._get_scenario(i)
        res = HybridAStar.from_scenario(sc, self.config.astar).plan(
            [float(v) for v in pose[:3]], [float(v) for v in sc.goal]
        )
        self.last_info[i] = {"status": res.message, "success": bool(res.success)}
        if res.success:
            return np.column_stack((res.path, res.directions))
        return np.array([[*pose[:3], 1.0], [*sc.goal[:3], 1.0]])

    def _pursuit(self, i: int, x: np.ndarray) -> np.ndarray:
        path = self._paths[i]
        assert path is not None
        cfg = self.config
        d = np.hypot(path[:, 0] - x[0], path[:, 1] - x[1])
        j0 = self._index[i]
        window = slice(j0, min(len(path), j0 + 200))
        j = j0 + int(np.argmin(d[window]))
        self._index[i] = j
        ahead = np.nonzero(d[j:] >= cfg.lookahead)[0]
        target = path[j + int(ahead[0])] if len(ahead) else path[-1]
        direction = float(path[j, 3])
        heading = float(x[2]) + (0.0 if direction > 0 else math.pi)
        dx, dy = target[0] - x[0], target[1] - x[1]
        alpha = wrap_angle(math.atan2(dy, dx) - heading)
        dist = max(math.hypot(dx, dy), 1e-6)
        curvature = 2.0 * math.sin(alpha) / dist
        goal_dist = math.hypot(path[-1, 0] - x[0], path[-1, 1] - x[1])
        speed = cfg.speed * min(1.0, max(0.2, goal_dist / cfg.slow_radius))
        lo, hi = self.model.control_lower, self.model.control_upper
        if isinstance(self.model, DifferentialDrive):
            v = speed
            omega = v * curvature
            if abs(omega) > hi[1]:  # too tight at this speed: slow down along the arc
                v = hi[1] / abs(curvature)
                omega = math.copysign(hi[1], omega)
            return np.clip(np.array([direction * v, direction * omega]), lo, hi)
        if isinstance(self.model, KinematicBicycle):
            v = float(x[3])
            a = (direction * speed - v) / 1.0
            lw = self.model.wheelbase * curvature
            if isinstance(self.model, CentreBicycle):  # θ̇ = 2 v sin β / L, tan δ = 2 tan β
                delta = math.atan(2.0 * math.tan(math.asin(max(-1.0, min(1.0, lw / 2.0)))))
            else:  # the rear axle's: θ̇ = v tan δ / L
                delta = math.atan(lw)
            return np.clip(np.array([a, direction * delta]), lo, hi)
        raise TypeError(f"unsupported vehicle model {type(self.model).__name__}")

    def _act(self, index: int, obs: dict[str, np.ndarray], episode_start: bool) -> np.ndarray:
        """Pure pursuit along the path of env ``index`` (searched at an episode start)."""
        pose = np.asarray(obs["ego"], dtype=float)
        if not np.all(np.isfinite(pose)):
            raise ValueError("observation 'ego' must be finite")
        if self._paths[index] is None or episode_start:
            self._paths[index] = self._plan(index, pose)
            self._index[index] = 0
        return self._pursuit(index, pose)


class RandomPolicy(PerEnvPolicy):
    """Uniform random actions from the env's action space (seeded)."""

    def __init__(self, action_space: Any, n_envs: int = 1, seed: int | None = 0) -> None:
        if seed is not None:
            if isinstance(seed, bool | np.bool_) or not isinstance(seed, numbers.Integral):
                raise TypeError(f"RandomPolicy seed must be an int or None, got {seed!r}")
            if seed < 0:
                raise ValueError(f"RandomPolicy seed must be >= 0, got {seed}")
            seed = int(seed)
        # a copy: seeding and sampling the env's own space would re-seed every other policy
        # drawing from it (and the caller's env.action_space.sample())
        self.action_space = copy.deepcopy(action_space)
        self.n_envs = n_envs
        self.seed = seed
        self.action_space.seed(seed)
        self.last_info: list[dict[str, Any]] = [{} for _ in range(n_envs)]

    @classmethod
    def from_env(cls, env: Any, seed: int | None = 0) -> RandomPolicy:
        """A random policy over ``env``'s (single) action space."""
        view = env_view(env)
        return cls(view.single_action_space, view.num_envs, seed)

    def reset(self) -> None:
        """Re-seed the action sampler."""
        self.action_space.seed(self.seed)

    def _act(self, index: int, obs: dict[str, np.ndarray], episode_start: bool) -> np.ndarray:
        """A random action (one draw per env, in env order)."""
        return np.asarray(self.action_space.sample())
