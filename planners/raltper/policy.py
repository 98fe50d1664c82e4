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

from planners.base import PerEnvPolicy, check_observation
from planners.env_view import EnvView, Overlay, env_view
from planners.raltper.config import RaltperConfig
from planners.raltper.planner import STATS_KEYS, RaltperPlanner
from planners.raltper.resolve import ResolvedPlanner, resolve
from raltper_gym.dynamics import VehicleModel
from raltper_gym.envs.observation import EGO, OBSTACLES, VEHICLE_KEYS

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
        view.check_native_actions()
        view.check_native_observations()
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


class RaltperPolicy(PerEnvPolicy):
    """RALTPER behind SB3's ``predict``: one :class:`RaltperPlanner` per environment index.

    Build it with :meth:`from_env`. ``predict`` (SB3's, from :class:`PerEnvPolicy`) takes a
    batched or single Dict observation; an observation of another env, or with keys missing,
    raises ``ValueError`` naming what does not match. It reads the current ``scenario`` at
    each episode start: ``episode_start``, or, when the caller passes none, a change of the
    env's ``episode_count`` (:class:`~planners.base.PerEnvPolicy`) or a pose jump.
    ``last_info`` holds one diagnostics dict per env after each ``predict``; :meth:`stats`
    the per-env counts.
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
        self._proposals: np.ndarray | None = None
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
    def planners(self) -> tuple[RaltperPlanner | None, ...]:
        """The planner of each env index (None before its first ``predict``)."""
        return tuple(self._planners)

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

    def _act(self, index: int, obs: dict[str, np.ndarray], episode_start: bool) -> np.ndarray:
        check_observation(obs, self.facts.observation_space)
        pose = np.asarray(obs[EGO], dtype=float)
        last = self._last_pose[index]
        planner = self._planners[index]
        if last is not None and planner is not None and not episode_start:
            # (the model's speed bound: a bicycle's controls are an acceleration and a steering
            # angle, no speed) over the env's step, the planner's dt (the NMPC's default dt is
            # not the env's where its config sets another)
            reach = 3 * self.model.max_speed * planner.dt + 0.5
            if np.hypot(*(pose[:2] - last[:2])) > reach:
                episode_start = True  # the caller reset the env without telling us
        proposal = None if self._proposals is None else self._proposals[index]
        u, info = self._planner(index, episode_start).act(obs, proposal)
        self._last_pose[index] = pose
        self.last_info[index] = info
        return u

    def filter(
        self,
        observation: dict[str, np.ndarray],
        proposals: np.ndarray,
        episode_start: np.ndarray | None = None,
    ) -> np.ndarray:
        """RALTPER as a safety filter: each env's proposed action (e.g. an RL agent's) is kept
        when a risk-feasible continuation starts with it, else replaced by the NMPC's plan with
        the proposal as the reference of ``u₀`` (:meth:`RaltperPlanner.act`). Returns the
        actions (batched like ``observation``); ``last_info[i]["intervened"]`` says which
        were replaced. ``proposals``: one finite action per env (``(n_envs, nu)``, or
        ``(nu,)`` for one env), else ``ValueError``; a proposal outside the action space is
        clipped to it first, as the env clips actions (not counted as an intervention).
        """
        nu = self.model.nu
        try:
            given = np.asarray(proposals, dtype=float)
        except (TypeError, ValueError) as err:
            raise ValueError(f"proposals must be numeric actions, got {proposals!r}") from err
        if given.size != self.n_envs * nu or given.shape[-1:] != (nu,):
            raise ValueError(
                f"proposals must hold one action of {nu} controls per env ({self.n_envs}): "
                f"shape ({self.n_envs}, {nu}) (or ({nu},) for one env), got {given.shape}"
            )
        if not np.all(np.isfinite(given)):
            raise ValueError(f"proposals must be finite, got {given.tolist()}")
        self._proposals = given.reshape(self.n_envs, nu)
        try:
            actions, _ = self.predict(observation, None, episode_start)
        finally:
            self._proposals = None
        return actions

    def _after_predict(self) -> None:
        if self._overlays:
            self._view.set_overlays(
                [
                    Overlay(info["plan"], info["risk_ellipses"], self.policy_name)
                    for info in self.last_info
                ]
            )

    def stats(self) -> list[dict[str, int]]:
        """Counts per env (:data:`~planners.raltper.planner.STATS_KEYS`): solves, solver
        failures, fallbacks and what they ran, stalls, Hybrid A* searches, CPU-cap hits."""
        return [
            dict(p.stats) if p is not None else dict.fromkeys(STATS_KEYS, 0) for p in self._planners
        ]
