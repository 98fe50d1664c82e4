"""What every raltper_gym env shares, whatever it simulates: :class:`CommonEnvMixin` and
:func:`check_action`.

The differential-drive base (:mod:`raltper_gym.envs.base`) and the highway-env base
(:mod:`raltper_gym.envs.highway_base`) both build on these; the observation keys and spaces
are in :mod:`raltper_gym.envs.observation`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from raltper_gym.config import merge_config
from raltper_gym.geometry import Ellipse

__all__ = ["CommonEnvMixin", "check_action"]


def check_action(action: Any, space: spaces.Box) -> np.ndarray:
    """Validate an action for ``space``: right shape, finite; returns it as float array.

    Raises ``ValueError`` naming the expected shape, or the offending non-finite values.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"action must be numeric with shape {space.shape}, got {action!r}"
        ) from err
    if a.shape != space.shape:
        raise ValueError(
            f"action must have shape {space.shape} (e.g. env.action_space.sample()), "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()} (NaN or inf)")
    return a


class CommonEnvMixin:
    """What every raltper_gym env shares: render modes, the checked config merge, the planners'
    drawing hook and the missing-render-mode warning."""

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}  # noqa: RUF012

    #: the name of the planner preset that ``planners.presets`` applies to this env (the world
    #: never imports the planners)
    planner_preset: ClassVar[str] = "paper"

    render_mode: str | None
    config: dict[str, Any]
    _overlay: dict[str, Any]

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration; ``config=`` is merged into it with checked keys."""
        raise NotImplementedError

    def _validate(self, cfg: dict[str, Any]) -> None:
        """Raise ``ValueError`` for impossible values in the merged ``cfg``."""

    def _configure(self, config: dict[str, Any] | None, render_mode: str | None) -> None:
        """Merge ``config`` into :meth:`default_config` (unknown keys raise), validate it, and
        check ``render_mode``."""
        self.config = merge_config(self.default_config(), config)
        self._validate(self.config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode

    def set_render_overlay(
        self,
        plan: np.ndarray | None = None,
        ellipses: Sequence[Ellipse] = (),
        label: str | None = None,
    ) -> None:
        """Hook for planners: draw ``plan`` (``(M, ≥2)`` planned states, m) and risk ``ellipses``
        (world frame) on the next frames.

        The overlay stays until the next call or ``reset``; pass nothing to clear it.
        """
        self._overlay = {
            "plan": None if plan is None else np.asarray(plan, dtype=float),
            "ellipses": tuple(ellipses),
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
