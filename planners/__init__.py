"""Everything that decides an action: trackers, risk regions, the RALTPER NMPC, baselines.

from planners import RaltperConfig, RaltperPolicy
policy = RaltperPolicy.from_env(env, RaltperConfig(horizon=20, alpha=0.1))
action, state = policy.predict(obs, deterministic=True)
"""

from __future__ import annotations

from planners.baselines import (
    DiskPolicy,
    NominalMPCPolicy,
    PathFollowerConfig,
    PathFollowerPolicy,
    RandomPolicy,
)
from planners.raltper import RaltperConfig, RaltperPlanner, RaltperPolicy
from planners.registry import POLICY_NAMES, make_policy

__all__ = [
    "POLICY_NAMES",
    "DiskPolicy",
    "NominalMPCPolicy",
    "PathFollowerConfig",
    "PathFollowerPolicy",
    "RaltperConfig",
    "RaltperPlanner",
    "RaltperPolicy",
    "RandomPolicy",
    "make_policy",
]
