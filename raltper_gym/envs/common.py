"""What every raltper_gym env shares, whatever it simulates: :class:`CommonEnvMixin` and
:func:`check_action`.

The differential-drive base (:mod:`raltper_gym.envs.base`) and the highway-env base
(:mod:`raltper_gym.envs.highway_base`) both build on these; the observation keys and spaces
are in :mod:`raltper_gym.envs.observation`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from raltper_gym.config import merge_config
from raltper_gym.envs.observation import GOAL_EGO, RANGES, Bounds, add_sensor_spaces, to_ego_frame
from raltper_gym.geometry import Ellipse
from raltper_gym.scenarios import Scenario
from raltper_gym.sensors import RangeSensor

__all__ = ["CommonEnvMixin", "check_action", "check_finite"]


def check_action(action: Any, space: spaces.Box) -> np.ndarray:
    """Validate an action for ``space``: real numbers (ints or floats), right shape, finite;
    returns it as a float64 array.

    Raises ``ValueError`` naming the expected shape, a non-real dtype (bool, complex, object,
    strings) or the offending non-finite values.
    """
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"action must be numeric with shape {space.shape}, got {action!r}"
        ) from err
    if raw.dtype.kind not in "iuf":
        raise ValueError(
            f"action must be numeric (real ints or floats) with shape {space.shape}, got dtype "
            f"{raw.dtype} ({action!r}); e.g. env.action_space.sample()"
        )
    a = raw.astype(np.float64, copy=False)
    if a.shape != space.shape:
        raise ValueError(
            f"action must have shape {space.shape} (e.g. env.action_space.sample()), "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()} (NaN or inf)")
    return a


def check_finite(cfg: Mapping[str, Any], may_be_inf: Collection[str] = ()) -> None:
    """Raise ``ValueError`` naming the key (``config['dt']``, ``config['reward']['time']``,
    ``config['crossing_speed'][1]``) where a float of the merged ``cfg``, nested mappings'
    values and lists' items included, is inf; the top-level keys in ``may_be_inf`` are
    skipped (the merge has refused NaN already)."""
    for key, value in cfg.items():
        if key not in may_be_inf:
            _check_finite(value, f"config[{key!r}]")


def _check_finite(value: Any, name: str) -> None:
    """:func:`check_finite` of one value named ``name``."""
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    elif isinstance(value, dict):
        for key, item in value.items():
            _check_finite(item, f"{name}[{key!r}]")
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            _check_finite(item, f"{name}[{i}]")


class CommonEnvMixin:
    """What every raltper_gym env shares: render modes, the checked config merge, the planners'
    drawing hook and the missing-render-mode warning."""

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}  # noqa: RUF012

    #: the name of the planner preset that ``planners.presets`` applies to this env (the world
    #: never imports the planners)
    planner_preset: ClassVar[str] = "paper"

    #: the keys ``reset(options=...)`` accepts, with what each does; the shipped envs accept
    #: none (``options=None`` or ``{}``), and any other key raises ``ValueError``
    reset_options: ClassVar[Mapping[str, str]] = MappingProxyType({})

    #: how many times the env has been reset: a new value means a new episode (a policy
    #: that the caller does not tell of episode starts reads it to notice one)
    episode_count: int = 0

    render_mode: str | None
    config: dict[str, Any]
    spec: Any
    _overlay: dict[str, Any]
    _k: int  #: steps taken in the episode
    #: the env itself ended the episode's last step (terminated or truncated); no episode
    #: yet counts as ended
    _ended: bool = True
    _limit_warned: bool = False

    def _begin_episode(self) -> None:
        """Count a new episode (``reset`` calls it after seeding), and warn once when the
        previous one was cut from outside at the TimeLimit of the env's registration before
        ``config["max_steps"]``: Gymnasium's ``make`` wraps the env in that TimeLimit unless
        ``max_episode_steps`` is passed, and the env cannot see the wrapper, only that its
        episode stopped at exactly that step without it ending it."""
        registered = self._registered_limit()
        k, max_steps = int(getattr(self, "_k", 0)), int(self.config["max_steps"])
        if (
            not self._ended
            and not self._limit_warned
            and registered is not None
            and k == registered < max_steps
        ):
            self._limit_warned = True
            gym.logger.warn(
                f"the last episode stopped after {k} steps, the TimeLimit of "
                f"{self.spec.id}'s registration, before config['max_steps'] = {max_steps}: "
                f"pass max_episode_steps={max_steps} to gym.make for longer episodes"
            )
        self.episode_count += 1
        self._ended = False

    def _registered_limit(self) -> int | None:
        spec = getattr(self, "spec", None)
        if spec is None:
            return None
        registered = gym.envs.registration.registry.get(spec.id)
        return None if registered is None else registered.max_episode_steps

    def _end_step(self, terminated: bool, truncated: bool) -> None:
        """Note whether the env ended the episode with this step (``step`` calls it)."""
        self._ended = bool(terminated or truncated)

    def __getstate__(self) -> dict[str, Any]:
        # the renderer holds matplotlib's figure and module: a copy draws its own frames
        state = dict(self.__dict__)
        if "_renderer" in state:
            state["_renderer"] = None
        return state

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration; ``config=`` is merged into it with checked keys."""
        raise NotImplementedError

    @classmethod
    def has_dynamic_obstacles(cls, config: Mapping[str, Any] | None = None) -> bool:
        """Whether an env of this class built with ``config`` has dynamic obstacles (walkers
        or cars), without building it: the envs with dynamic obstacles take
        ``config["detection_range"]`` (late detection). The highway overrides it: no cars
        when ``vehicles_count`` is 0."""
        return "detection_range" in cls.merged_config(config)

    @classmethod
    def optional_config_types(cls) -> dict[str, type]:
        """For each config key whose default is ``None``, the type a value must otherwise have
        (``float``: a number, ``dict``: a mapping), checked by the merge."""
        return {}

    def _validate(self, cfg: dict[str, Any]) -> None:
        """Raise ``ValueError`` for impossible values in the merged ``cfg``."""

    @classmethod
    def merged_config(cls, config: Mapping[str, Any] | None) -> dict[str, Any]:
        """``config`` merged into :meth:`default_config`: unknown keys raise ``ValueError``,
        wrongly typed values ``TypeError`` (:func:`raltper_gym.config.merge_config`), as the
        constructor does, without building an env (the range checks need one)."""
        return merge_config(cls.default_config(), config, optional=cls.optional_config_types())

    def _configure(self, config: dict[str, Any] | None, render_mode: str | None) -> None:
        """:meth:`merged_config`, validated, and ``render_mode`` checked."""
        self.config = self.merged_config(config)
        self._validate(self.config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode

    def _check_reset_options(self, options: Any) -> None:
        """Refuse ``reset(options=...)`` keys outside :attr:`reset_options`, naming those."""
        if options is None:
            return
        if not isinstance(options, Mapping):
            raise TypeError(
                f"reset(options=...) must be a dict or None, got {type(options).__name__}"
            )
        unknown = [key for key in options if key not in self.reset_options]
        if unknown:
            accepted = (
                "accepts the options: " + ", ".join(sorted(self.reset_options))
                if self.reset_options
                else "accepts no options (pass options=None or {})"
            )
            raise ValueError(
                f"unknown reset option(s) {', '.join(map(repr, unknown))}: "
                f"{type(self).__name__}.reset {accepted}"
            )

    # ---------------------------------------------------------------- range sensor
    @staticmethod
    def _observation_config(max_range: float) -> dict[str, Any]:
        """The ``config["observation"]`` defaults: the optional sensor keys."""
        return {
            "ranges": 0,  # number of range readings (rays); 0: no sensor keys
            "max_range": max_range,  # m, readings are clipped to it
            "dynamic": False,  # whether the rays also stop at the observed dynamic obstacles
        }

    def _validate_observation(self, cfg: dict[str, Any]) -> None:
        obs = cfg["observation"]
        if int(obs["ranges"]) < 0:
            raise ValueError(
                f"config['observation']['ranges'] must be >= 0 (0: no range sensor), got "
                f"{obs['ranges']!r}"
            )
        if not 0.0 < float(obs["max_range"]) < math.inf:
            raise ValueError(
                f"config['observation']['max_range'] must be a finite number > 0 (m), got "
                f"{obs['max_range']!r}"
            )

    @property
    def n_ranges(self) -> int:
        """Number of range readings in the observation (``config["observation"]["ranges"]``)."""
        return int(self.config["observation"]["ranges"])

    def _with_sensor_spaces(self, space: spaces.Dict, bounds: Bounds) -> spaces.Dict:
        """``space`` plus the sensor keys when the range sensor is on."""
        if not self.n_ranges:
            return space
        return add_sensor_spaces(space, bounds, self.n_ranges, self._max_range())

    def _max_range(self) -> float:
        return float(self.config["observation"]["max_range"])

    def _make_sensor(self, scenario: Scenario) -> RangeSensor | None:
        """The episode's range sensor (drivable area + static obstacles), or None when off."""
        if not self.n_ranges:
            return None
        return RangeSensor(
            self.n_ranges, self._max_range(), scenario.drivable, scenario.static_obstacles
        )

    @staticmethod
    def _sensor_observation(
        sensor: RangeSensor,
        pose: np.ndarray,
        goal: np.ndarray,
        goal_bound: float,
        disks: np.ndarray | None = None,
        boxes: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        ge = to_ego_frame(pose, goal)
        ge[:2] = np.clip(ge[:2], -goal_bound, goal_bound)
        return {
            RANGES: sensor.measure(pose, disks=disks, boxes=boxes).astype(np.float32),
            GOAL_EGO: ge.astype(np.float32),
        }

    def set_render_overlay(
        self,
        plan: np.ndarray | None = None,
        ellipses: Sequence[Ellipse] | None = (),
        label: str | None = None,
    ) -> None:
        """Hook for planners: draw ``plan`` (``(M, ≥2)`` planned states, m) and risk ``ellipses``
        (world frame; None: none) on the next frames.

        The overlay stays until the next call or ``reset``; pass nothing to clear it.
        """
        self._overlay = {
            "plan": None if plan is None else np.asarray(plan, dtype=float),
            "ellipses": () if ellipses is None else tuple(ellipses),
            "label": label,
        }

    @property
    def render_overlay(self) -> tuple[Any, ...] | None:
        """The current overlay as ``(plan, ellipses, label)``, or None when there is none.

        Settable, so that a vector env's ``set_attr("render_overlay", [...])`` gives every
        sub-env its own overlay: assign a ``(plan, ellipses, label)`` tuple, or None to clear.
        """
        o = getattr(self, "_overlay", {})
        if not o:
            return None
        return (o.get("plan"), o.get("ellipses", ()), o.get("label"))

    @render_overlay.setter
    def render_overlay(self, value: tuple[Any, ...] | None) -> None:
        if value is None:
            self.set_render_overlay()
        else:
            self.set_render_overlay(*value)

    def _render_disabled(self) -> bool:
        """True (with Gymnasium's usual warning) when the env was made without a render_mode."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or "
                "'human' to gym.make"
            )
            return True
        return False
