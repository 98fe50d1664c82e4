"""RALTPER: the planner loop of paper Algorithm 1 and its SB3-style policy.

* :mod:`~planners.raltper.config` — :class:`RaltperConfig`, the settings;
* :mod:`~planners.raltper.resolve` — the one place a policy's configuration is resolved
  (env preset, then the user's overrides);
* :mod:`~planners.raltper.planner` — :class:`RaltperPlanner`, track → predict → risk regions
  → NMPC → u₀ for one env;
* :mod:`~planners.raltper.policy` — :class:`RaltperPolicy`, one planner per env index behind
  ``predict``.
"""

from __future__ import annotations

from planners.raltper.config import MAX_HORIZON, RaltperConfig
from planners.raltper.planner import RaltperPlanner
from planners.raltper.policy import RaltperPolicy
from planners.raltper.resolve import ResolvedPlanner, resolve

__all__ = [
    "MAX_HORIZON",
    "RaltperConfig",
    "RaltperPlanner",
    "RaltperPolicy",
    "ResolvedPlanner",
    "resolve",
]
