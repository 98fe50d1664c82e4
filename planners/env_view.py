"""The one boundary between the planners and environments (as SB3's ``_wrap_env``).

A policy is built from a Gymnasium env, a Gymnasium vector env (``SyncVectorEnv`` /
``AsyncVectorEnv``) or an SB3 ``VecEnv`` (``DummyVecEnv`` / ``SubprocVecEnv``, possibly
wrapped). :func:`env_view` decides which, once, and returns an :class:`EnvView` that answers
what a policy needs — the number of envs, the vehicle model, each index's scenario, the env
config, the env id, the planner preset's name and the render-overlay call — using only calls
that work across processes: SB3's ``has_attr`` / ``get_attr`` / ``env_method`` (a missing
attribute would kill a ``SubprocVecEnv`` worker, so every attribute is asked with
``has_attr`` first) and Gymnasium's ``get_attr`` / ``set_attr`` / ``call``.

    view = env_view(env)
    view.num_envs, view.model, view.scenario(0), view.config, view.env_id, view.preset_name
"""

from __future__ import annotations

import pickle
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from raltper_gym.dynamics import VehicleModel
from raltper_gym.scenarios import Scenario

__all__ = ["EnvView", "Overlay", "env_view"]

#: what every raltper_gym env defines (so asking for it never kills a remote worker)
_REQUIRED = ("scenario", "model", "config", "planner_preset")


@dataclass
class Overlay:
    """What a planner draws on an env's next frames: its plan and risk ellipses."""

    plan: np.ndarray | None = None
    ellipses: Sequence[Any] = field(default_factory=tuple)
    label: str | None = None


class EnvView(ABC):
    """What a policy may ask of the env(s) it acts in; see :func:`env_view`."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self._model: VehicleModel | None = None
        self._config: dict[str, Any] | None = None
        self._counts: bool | None = None  #: whether the env(s) count their episodes

    # a copy of a policy acts in the same env(s): the view is shared, not copied (a copied env
    # would keep the scenario of the episode it was copied in, and SB3's subprocess VecEnvs
    # do not copy at all)
    def __deepcopy__(self, memo: dict[int, Any]) -> EnvView:
        memo[id(self)] = self
        return self

    # a pickled policy carries its env (pickle the two together, e.g. ``(env, policy)``, to
    # keep them bound); an env that does not pickle is named, with the ways out
    def __getstate__(self) -> dict[str, Any]:
        try:
            pickle.dumps(self.env)
        except Exception as err:
            raise TypeError(
                f"this policy's env ({type(self.env).__name__}) cannot be pickled ({err}), so "
                "neither can the policy: deep-copy it (the copy shares the env), or build one "
                "in the other process with from_env(env, policy.config)"
            ) from err
        return self.__dict__

    # ---------------------------------------------------------------- per kind
    @property
    @abstractmethod
    def num_envs(self) -> int:
        """Number of environments (1 for a plain Gymnasium env)."""

    @property
    @abstractmethod
    def is_vector(self) -> bool:
        """Whether observations come batched (a leading env axis)."""

    @abstractmethod
    def _get(self, name: str, index: int = 0) -> Any:
        """Attribute ``name`` of the base env at ``index``."""

    @abstractmethod
    def _has(self, name: str) -> bool:
        """Whether every env has attribute ``name`` (asked safely)."""

    @abstractmethod
    def set_overlays(self, overlays: Sequence[Overlay | None]) -> None:
        """Draw ``overlays[i]`` on env ``i`` (``None``: leave that env as it is)."""

    #: the attributes of ``env`` that hold one env's observation and action spaces
    _space_attrs: tuple[str, str] = ("observation_space", "action_space")

    @property
    def single_observation_space(self) -> gym.spaces.Space[Any]:
        """The observation space of one env (unbatched)."""
        return getattr(self.env, self._space_attrs[0])  # type: ignore[no-any-return]

    @property
    def single_action_space(self) -> gym.spaces.Space[Any]:
        """The action space of one env (unbatched)."""
        return getattr(self.env, self._space_attrs[1])  # type: ignore[no-any-return]

    @property
    @abstractmethod
    def _spec(self) -> Any:
        """The ``EnvSpec`` of the (first) env, or None."""

    # ---------------------------------------------------------------- shared
    def check(self) -> EnvView:
        """Raise ``TypeError`` unless the env(s) are raltper_gym envs; returns ``self``."""
        missing = [name for name in _REQUIRED if not self._has(name)]
        if missing:
            raise TypeError(
                f"need a raltper_gym environment (with {', '.join(_REQUIRED)}); "
                f"{type(self.env).__name__} lacks {', '.join(missing)}"
            )
        return self

    def check_native_actions(self) -> EnvView:
        """Raise ``TypeError`` unless the env(s) take the vehicle model's own controls (the
        action space of every raltper_gym env, or an unbounded one: ``ClipAction``'s): the
        planners output those, so an action wrapper that changes them (``RescaleAction``, …)
        would scale every command. Returns ``self``."""
        space, model = self.single_action_space, self.model
        lo = np.asarray(model.control_lower, dtype=float)
        hi = np.asarray(model.control_upper, dtype=float)

        def same(bound: np.ndarray, native: np.ndarray, unbounded: float) -> bool:
            close = np.isclose(bound, native, rtol=1e-6, atol=1e-6)
            return bool(np.all(close | (bound == unbounded)))

        if not (
            isinstance(space, gym.spaces.Box)
            and space.shape == lo.shape
            and same(np.asarray(space.low, dtype=float), lo, -np.inf)
            and same(np.asarray(space.high, dtype=float), hi, np.inf)
        ):
            raise TypeError(
                f"the planners act with the vehicle's own controls, in [{np.round(lo, 4)}, "
                f"{np.round(hi, 4)}], but this env takes {space}: an action wrapper (e.g. "
                "RescaleAction) changes them; build the policy on the env without it"
            )
        return self

    def check_native_observations(self) -> EnvView:
        """Raise ``TypeError`` when an observation wrapper changes the shape of a key of the
        env's own observation (``FrameStackObservation``, …): the planners read one
        observation of the env itself (a stack would be read as a batch of envs). Keys a
        wrapper adds (``TimeAwareObservation``) are fine. Only a single env is checked (the
        envs inside a vector env are not reachable). Returns ``self``."""
        return self

    @property
    def model(self) -> VehicleModel:
        """The vehicle model of the envs (asked once)."""
        if self._model is None:
            self._model = self._get("model")
        return self._model

    @property
    def config(self) -> dict[str, Any]:
        """The env's merged ``config`` (asked once, of env 0)."""
        if self._config is None:
            self._config = dict(self._get("config"))
        return self._config

    @property
    def preset_name(self) -> str:
        """The name of the planner preset the env declares (``planner_preset``)."""
        return str(self._get("planner_preset"))

    @property
    def render_mode(self) -> str | None:
        """The render mode of env 0 (None: no overlays are sent)."""
        mode = self._get("render_mode") if self._has("render_mode") else None
        return None if mode is None else str(mode)

    @property
    def env_id(self) -> str | None:
        """The registered id of the env(s), or None for an env made without ``gym.make``."""
        spec = self._spec
        return None if spec is None else str(spec.id)

    def episode_count(self, index: int) -> int | None:
        """How many times env ``index`` has been reset (``episode_count``, which every
        raltper_gym env defines), or None for an env without the counter."""
        if self._counts is None:  # asked once: SB3's get_attr of a missing name kills a worker
            self._counts = self._has("episode_count")
        return int(self._get("episode_count", index)) if self._counts else None

    def scenario(self, index: int) -> Scenario:
        """The current scenario of env ``index`` (read at every episode start)."""
        if not 0 <= index < self.num_envs:
            raise IndexError(f"env index {index} out of range for {self.num_envs} envs")
        return self._get("scenario", index)  # type: ignore[no-any-return]


class _SingleEnv(EnvView):
    """A plain Gymnasium env (possibly wrapped)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self._base = getattr(env, "unwrapped", env)

    num_envs = property(lambda self: 1)  # type: ignore[assignment]
    is_vector = property(lambda self: False)  # type: ignore[assignment]

    def _get(self, name: str, index: int = 0) -> Any:
        return getattr(self._base, name)

    def check_native_observations(self) -> EnvView:
        outer, own = self.env.observation_space, getattr(self._base, "observation_space", None)
        if not isinstance(own, gym.spaces.Dict) or not isinstance(outer, gym.spaces.Dict):
            return self  # a flattened observation: EnvFacts names that
        changed = [
            f"{key!r} {sub.shape} -> "
            + (str(outer[key].shape) if key in outer.spaces else "missing")
            for key, sub in own.spaces.items()
            if key not in outer.spaces or outer[key].shape != sub.shape
        ]
        if changed:
            raise TypeError(
                "the planners read the env's own observation, but a wrapper changes it ("
                + "; ".join(changed)
                + ", e.g. FrameStackObservation): build the policy on the env inside it"
            )
        return self

    def _has(self, name: str) -> bool:
        return hasattr(self._base, name)

    def set_overlays(self, overlays: Sequence[Overlay | None]) -> None:
        o = overlays[0]
        if o is not None:
            self._base.set_render_overlay(o.plan, o.ellipses, o.label)

    @property
    def _spec(self) -> Any:
        return getattr(self.env, "spec", None)


class _GymVector(EnvView):
    """Gymnasium's ``SyncVectorEnv`` / ``AsyncVectorEnv``: ``get_attr`` returns every env's
    value; ``call`` runs a method on every env."""

    num_envs = property(lambda self: int(self.env.num_envs))  # type: ignore[assignment]
    is_vector = property(lambda self: True)  # type: ignore[assignment]
    _space_attrs = ("single_observation_space", "single_action_space")

    def _get(self, name: str, index: int = 0) -> Any:
        return self.env.get_attr(name)[index]

    def _has(self, name: str) -> bool:
        try:
            self.env.get_attr(name)
        except AttributeError:
            return False
        return True

    def set_overlays(self, overlays: Sequence[Overlay | None]) -> None:
        if all(o is None for o in overlays):
            return
        # `call` would draw one plan on every env: set each env's own (None clears it)
        self.env.set_attr("render_overlay", [_plain(o) for o in overlays])

    @property
    def _spec(self) -> Any:
        spec = getattr(self.env, "spec", None)
        if spec is not None and getattr(spec, "id", None) and "Raltper" in str(spec.id):
            return spec
        try:
            return self.env.get_attr("spec")[0]
        except AttributeError:
            return spec


class _SB3Vec(EnvView):
    """An SB3 ``VecEnv`` (Dummy or Subproc, possibly wrapped by ``VecNormalize`` & co.)."""

    def check(self) -> EnvView:
        """:meth:`EnvView.check`, and ``TypeError`` when a wrapper normalises the
        observations (``VecNormalize(norm_obs=True)``): the planners need the measured
        positions themselves."""
        venv = self.env
        while venv is not None:
            if type(venv).__name__ == "VecNormalize" and getattr(venv, "norm_obs", False):
                raise TypeError(
                    "the planners need the env's own observations (positions in m), but "
                    "VecNormalize(norm_obs=True) normalises them: build the policy on the "
                    "VecEnv inside it (vec_normalize.venv) and step that one, or pass "
                    "norm_obs=False"
                )
            venv = getattr(venv, "venv", None)
        return super().check()

    num_envs = property(lambda self: int(self.env.num_envs))  # type: ignore[assignment]
    is_vector = property(lambda self: True)  # type: ignore[assignment]

    def _get(self, name: str, index: int = 0) -> Any:
        return self.env.get_attr(name, indices=[index])[0]

    def _has(self, name: str) -> bool:
        has_attr = getattr(self.env, "has_attr", None)
        if has_attr is None:  # SB3 before 2.3: a missing attribute would kill the worker
            raise TypeError(
                "this stable-baselines3 VecEnv has no has_attr(); upgrade: "
                "pip install 'stable-baselines3>=2.3'"
            )
        return bool(has_attr(name))

    def set_overlays(self, overlays: Sequence[Overlay | None]) -> None:
        for i, o in enumerate(overlays):
            if o is not None:
                self.env.env_method("set_render_overlay", o.plan, o.ellipses, o.label, indices=[i])

    @property
    def _spec(self) -> Any:
        return self.env.get_attr("spec", indices=[0])[0]


def _plain(o: Overlay | None) -> tuple[Any, ...] | None:
    return None if o is None else (o.plan, tuple(o.ellipses), o.label)


def _is_sb3_vec_env(env: Any) -> bool:
    return all(hasattr(env, a) for a in ("num_envs", "env_method", "get_attr", "step_async"))


def env_view(env: Any) -> EnvView:
    """The :class:`EnvView` of ``env``: the one place that tells Env from VecEnv.

    Raises ``TypeError`` naming what is missing when ``env`` is not a raltper_gym env (or a
    vector of them).
    """
    if isinstance(env, EnvView):
        return env
    view: EnvView
    if isinstance(env, gym.vector.VectorEnv):
        view = _GymVector(env)
    elif _is_sb3_vec_env(env):
        view = _SB3Vec(env)
    elif isinstance(env, gym.Env) or hasattr(env, "unwrapped"):
        view = _SingleEnv(env)
    else:
        raise TypeError(
            "expected a Gymnasium env, a Gymnasium vector env or a stable-baselines3 VecEnv, "
            f"got {type(env).__name__}"
        )
    return view.check()
