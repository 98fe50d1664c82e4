"""The one place where a policy's configuration is resolved.

    preset (the env's ``planner_preset``, :mod:`planners.presets`)
      → the policy class's own defaults (``policy_defaults``, e.g. nominal-margin's margin)
      → the user's overrides (the fields their :class:`RaltperConfig` or dict set)
      → the fields that define the policy (``defining_fields``, e.g. the disk footprint)
      → α from the env's ``config["alpha"]`` when still unset

So every MPC policy of one comparison plans with the same configuration except its defining
fields, on every env, whether built by class or by name. A user override that contradicts a
defining field is an error (``DiskPolicy`` with ``footprint="polygon"`` is not a disk
baseline). Settings layer field by field, dicts key by key, except that a layer choosing
another ``tracker`` starts that tracker's ``tracker_options`` afresh (the ones below it
belong to the tracker it replaces).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from planners.env_view import EnvView
from planners.presets import preset
from planners.raltper.config import RaltperConfig
from raltper_gym.dynamics import VehicleModel

__all__ = ["ResolvedPlanner", "resolve"]


@dataclass(frozen=True)
class ResolvedPlanner:
    """A policy's resolved configuration and the vehicle model it plans with."""

    config: RaltperConfig
    model: VehicleModel
    preset: str


def _layer(top: RaltperConfig, base: RaltperConfig) -> RaltperConfig:
    """``top`` layered on ``base``; where ``top`` chooses another tracker, ``base``'s
    ``tracker_options`` (the keywords of its own tracker, e.g. the highway preset's CTRV
    noise for its EKF) are dropped and only ``top``'s apply: the KF takes no heading noise."""
    config = top.layered_on(base)
    if "tracker" in top.explicit_fields and top.tracker != base.tracker:
        config = config.replace(tracker_options=dict(top.tracker_options))
    return config


def resolve(
    view: EnvView,
    user: RaltperConfig | Mapping[str, Any] | None = None,
    *,
    policy_defaults: Mapping[str, Any] | None = None,
    defining: Mapping[str, Any] | None = None,
    policy_name: str = "raltper",
) -> ResolvedPlanner:
    """Resolve the configuration of policy ``policy_name`` on the env(s) behind ``view``.

    ``user`` is a :class:`RaltperConfig` (its explicitly set fields count) or a plain mapping
    of its fields (nested dicts for ``nmpc`` / ``astar``), checked. Raises ``ValueError`` for
    an unknown preset, an unknown setting, or a user override of a defining field.
    """
    chosen = preset(view.preset_name)
    config = RaltperConfig.from_dict(dict(chosen.settings), where=f"preset {view.preset_name!r}")
    if policy_defaults:
        config = _layer(RaltperConfig.from_dict(dict(policy_defaults)), config)
    if user is not None:
        mine = RaltperConfig.from_dict(user, where="policy")
        for name, value in (defining or {}).items():
            if name in mine.explicit_fields and getattr(mine, name) != value:
                raise ValueError(
                    f"policy {policy_name!r} is defined by {name}={value!r}; the settings ask "
                    f"for {name}={getattr(mine, name)!r} — drop {name!r} from them or choose "
                    "another policy"
                )
        config = _layer(mine, config)
    if defining:
        config = RaltperConfig.from_dict(dict(defining)).layered_on(config)
    if config.alpha is None:
        config = config.replace(alpha=float(view.config.get("alpha", 0.1)))
    model = view.model if chosen.model is None else chosen.model(view.model)
    return ResolvedPlanner(config, model, view.preset_name)
