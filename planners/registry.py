"""Policy names, as ``raltper evaluate --policy NAME`` takes them, to policy objects.

The one table of names: :data:`MPC_POLICIES` maps a name to its policy class (the class
declares the fields that define it); the other names are built by :func:`make_policy` too.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from planners.baselines import (
    DiskPolicy,
    NominalMarginPolicy,
    NominalMPCPolicy,
    PathFollowerPolicy,
    RaltperHalfspacePolicy,
    RandomPolicy,
)
from planners.env_view import env_view
from planners.raltper import RaltperConfig, RaltperPolicy

__all__ = ["MPC_POLICIES", "POLICY_NAMES", "RL_ALGOS", "make_policy"]

#: the policies built on the RALTPER NMPC, by name (their configuration layers on the preset)
MPC_POLICIES: Mapping[str, type[RaltperPolicy]] = MappingProxyType(
    {
        cls.policy_name: cls
        for cls in (
            RaltperPolicy,
            RaltperHalfspacePolicy,
            DiskPolicy,
            NominalMPCPolicy,
            NominalMarginPolicy,
        )
    }
)
#: RL algorithms of ``ALGO`` (the shipped model) and ``ALGO:PATH``
RL_ALGOS = ("ppo", "sac")
#: names accepted by :func:`make_policy` (plus ``ppo:PATH`` and ``sac:PATH``)
POLICY_NAMES = (*MPC_POLICIES, "astar", "random", *RL_ALGOS)


def make_policy(
    name: str,
    env: Any,
    *,
    config: RaltperConfig | Mapping[str, Any] | None = None,
    seed: int = 0,
) -> Any:
    """Build the policy called ``name`` for ``env`` (a Gymnasium env or vector env, or an SB3
    VecEnv).

    ``config`` — a :class:`RaltperConfig` or a plain dict of its fields — overrides the env's
    planner preset for the MPC names (:data:`MPC_POLICIES`); the name's defining fields are
    fixed on top. The other policies take no MPC settings (``config`` is not used by them).
    ``ppo`` / ``sac`` load the model shipped for the env; ``ppo:PATH`` / ``sac:PATH`` a saved
    model. Raises ``ValueError`` for an unknown name or setting.
    """
    if name in MPC_POLICIES:
        return MPC_POLICIES[name].from_env(env, config)
    if name == "astar":
        return PathFollowerPolicy.from_env(env)
    if name == "random":
        return RandomPolicy.from_env(env, seed=seed)
    algo, sep, path = name.partition(":")
    if algo in RL_ALGOS and (path or not sep):
        from planners.rl import SB3Policy, pretrained_path

        if not path:
            env_id = env_view(env).env_id
            if env_id is None:
                raise ValueError(
                    f"cannot tell the env id (env.spec is None) to find the shipped {algo} "
                    f"model; pass {algo}:PATH instead"
                )
            path = str(pretrained_path(algo, env_id))
        return SB3Policy.from_env(env, algo, path)
    raise ValueError(
        f"unknown policy {name!r}; choose from {', '.join(POLICY_NAMES)}, or ppo:PATH / sac:PATH"
    )
