"""Everything that decides an action: trackers, risk regions, the RALTPER NMPC, baselines.

from planners import RaltperConfig, RaltperPolicy
policy = RaltperPolicy.from_env(env, RaltperConfig(horizon=20, alpha=0.1))
action, state = policy.predict(obs, deterministic=True)
"""

from __future__ import annotations

from planners.baselines import (
    DiskPolicy,
    NominalMarginPolicy,
    NominalMPCPolicy,
    PathFollowerConfig,
    PathFollowerPolicy,
    RaltperHalfspacePolicy,
    RandomPolicy,
)
from planners.env_view import EnvView, env_view
from planners.nmpc import NMPCConfig
from planners.raltper import RaltperConfig, RaltperPlanner, RaltperPolicy
from planners.registry import MPC_POLICIES, POLICY_NAMES, make_policy

__all__ = [
    "MPC_POLICIES",
    "POLICY_NAMES",
    "DiskPolicy",
    "EnvView",
    "NMPCConfig",
    "NominalMPCPolicy",
    "NominalMarginPolicy",
    "PathFollowerConfig",
    "PathFollowerPolicy",
    "RaltperConfig",
    "RaltperHalfspacePolicy",
    "RaltperPlanner",
    "RaltperPolicy",
    "RandomPolicy",
    "env_view",
    "make_policy",
]
