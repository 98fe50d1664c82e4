"""RALTPER behind SB3's ``predict``: one :class:`RaltperPlanner` per environment index.

:meth:`RaltperPolicy.from_env` takes a Gymnasium env, a Gymnasium vector env or an SB3
``VecEnv`` (through :func:`planners.env_view.env_view`) and resolves its configuration in
one place (:func:`planners.raltper.resolve.resolve`): the env's preset, then the user's
overrides. The MPC baselines are subclasses that only declare the fields that define them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np

from planners.base import check_observation, split_observation
from planners.env_view import EnvView, Overlay, env_view
from planners.raltper.config import RaltperConfig
from planners.raltper.planner import RaltperPlanner
from planners.raltper.resolve import ResolvedPlanner, resolve
from raltper_gym.dynamics import VehicleModel
from raltper_gym.envs.observation import OBSTACLES, VEHICLE_KEYS

__all__ = ["EnvFacts", "RaltperPolicy"]


@dataclass(frozen=True)
class EnvFacts:
    """What a planner needs to know of the env it acts in, read once from the view."""

    observation_space: gym.spaces.Dict
    n_dynamic: int  #: dynamic-obstacle slots in the observation (K)
    dynamic_shape: Literal["disk", "box"]  #: walkers (disks) or vehicles (rectangles)
    measurement_noise_std: float | None  #: the env's measurement noise (m), when it says

    @classmethod
    def of(cls, view: EnvView) -> EnvFacts:
        space = view.single_observation_space
        if not isinstance(space, gym.spaces.Dict):
            raise TypeError(
                "RALTPER needs the Dict observation of a raltper_gym env; do not flatten it "
                f"(got {type(space).__name__})"
            )
        shape = space[OBSTACLES].shape if OBSTACLES in space.spaces else None
        k = int(shape[0]) if shape else 0
        boxes = all(key in space.spaces for key in VEHICLE_KEYS)
        cfg = view.config
        noise = cfg.get("position_noise_std", cfg.get("measurement_noise_std"))
        return cls(space, k, "box" if boxes else "disk", None if noise is None else float(noise))


class RaltperPolicy:
    """RALTPER behind SB3's ``predict``: one :class:`RaltperPlanner` per environment index.

    Build it with :meth:`from_env`. It reads the current ``scenario`` at each episode start
    (``episode_start``, or a pose jump when the caller passes none). ``last_info`` holds one
    diagnostics dict per env after each ``predict``; :meth:`stats` the per-env counts.
    """

    #: the name ``make_policy`` and ``raltper evaluate --policy`` know this policy by
    policy_name: ClassVar[str] = "raltper"
    #: fields that define this policy, fixed on top of the resolved configuration
    defining_fields: ClassVar[Mapping[str, Any]] = MappingProxyType({})
    #: this policy's defaults, layered between the env's preset and the user's settings
    policy_defaults: ClassVar[Mapping[str, Any]] = MappingProxyType({})

    def __init__(self, view: EnvView, resolved: ResolvedPlanner) -> None:
        self._view = view
        self._resolved = resolved
        self.facts = EnvFacts.of(view)
        self.n_envs = view.num_envs
        self._overlays = view.render_mode is not None
        self._planners: list[RaltperPlanner | None] = [None] * self.n_envs
        self._last_pose: list[np.ndarray | None] = [None] * self.n_envs
        self.last_info: list[dict[str, Any]] = [{} for _ in range(self.n_envs)]

    @classmethod
    def from_env(
        cls, env: Any, config: RaltperConfig | Mapping[str, Any] | None = None
    ) -> RaltperPolicy:
        """A policy for ``env`` (a Gymnasium env, a Gymnasium vector env or an SB3 VecEnv).

        Its configuration is the env's planner preset with the fields ``config`` sets on top
        (a :class:`RaltperConfig` — only the fields passed to its constructor count — or a
        plain dict of its fields); the policy's defining fields are fixed last.
        ``RaltperPolicy.from_env(parking_env, RaltperConfig(alpha=0.05))`` is the parking
        preset with α = 0.05.
        """
        view = env_view(env)
        resolved = resolve(
            view,
            config,
            policy_defaults=cls.policy_defaults,
            defining=cls.defining_fields,
            policy_name=cls.policy_name,
        )
        return cls(view, resolved)

    # ------------------------------------------------------------------ resolved settings
    @property
    def config(self) -> RaltperConfig:
        """The resolved configuration the planners use."""
        return self._resolved.config

    @property
    def model(self) -> VehicleModel:
        """The vehicle model the planners plan with (the preset may adapt the env's)."""
        return self._resolved.model

    @property
    def preset(self) -> str:
        """The name of the env preset the configuration was resolved from."""
        return self._resolved.preset

    # ------------------------------------------------------------------ SB3 interface
    def reset(self) -> None:
        """Forget all episodes; the next ``predict`` starts fresh ones."""
        self._planners = [None] * self.n_envs
        self._last_pose = [None] * self.n_envs

    def _planner(self, i: int, new_episode: bool) -> RaltperPlanner:
        planner = self._planners[i]
        if planner is None:
            facts = self.facts
            planner = RaltperPlanner(
                self.model,
                self._view.scenario(i),
                self.config,
                n_dynamic=facts.n_dynamic,
                dynamic_shape=facts.dynamic_shape,
                measurement_noise_std=facts.measurement_noise_std,
            )
            self._planners[i] = planner
        elif new_episode:
            planner.reset(self._view.scenario(i))
        return planner

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3-style ``predict``: actions for a (batched or single) Dict observation.

        Raises ``TypeError`` for a flattened observation and ``ValueError`` naming the keys
        that are missing or do not match the env the policy was built for.
        """
        per_env, batched = split_observation(observation)
        if len(per_env) != self.n_envs:
            raise ValueError(
                f"policy was built for {self.n_envs} envs, got {len(per_env)} observations"
            )
        actions, overlays = [], []
        for i, obs_i in enumerate(per_env):
            check_observation(obs_i, self.facts.observation_space)
            start = bool(episode_start[i]) if episode_start is not None else False
            pose = np.asarray(obs_i["ego"], dtype=float)
            last = self._last_pose[i]
            if last is not None and episode_start is None:
                v_max = float(np.max(np.abs(self.model.control_upper)))
                if np.hypot(*(pose[:2] - last[:2])) > 3 * v_max * self.config.nmpc.dt + 0.5:
                    start = True  # the caller reset the env without telling us
            planner = self._planner(i, start)
            u, info = planner.act(obs_i)
            self._last_pose[i] = pose
            self.last_info[i] = info
            overlays.append(Overlay(info["plan"], info["risk_ellipses"], self.policy_name))
            actions.append(u.astype(np.float32))
        if self._overlays:
            self._view.set_overlays(overlays)
        return (np.stack(actions) if batched else actions[0]), state

    def stats(self) -> list[dict[str, int]]:
        """Counts per env: solves, solver failures, fallbacks, stalls, Hybrid A* searches,
        CPU-cap hits, contingencies run."""
        return [dict(p.stats) if p is not None else {} for p in self._planners]
