"""Policy names, as ``raltper evaluate --policy NAME`` takes them, to policy objects.

The one table of names: :data:`MPC_POLICIES` maps a name to its policy class (the class
declares the fields that define it); the other names are built by :func:`make_policy` too:
``astar``, ``random`` and the agent names :func:`planners.rl.parse_agent_name` reads
(``ppo``, ``sac``, ``ppo-lag``, ``ALGO:PATH``, ``shielded:ALGO``, ``shielded:ALGO:PATH``).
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
from planners.rl.names import RL_ALGOS, SHIELD_PREFIX, parse_agent_name

__all__ = ["MPC_POLICIES", "POLICY_NAMES", "RL_ALGOS", "SHIELDED_NAMES", "make_policy"]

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
#: the shielded shipped agents (``shielded:ALGO:PATH`` shields a saved one)
SHIELDED_NAMES = tuple(f"{SHIELD_PREFIX}{algo}" for algo in RL_ALGOS)
#: names accepted by :func:`make_policy` (plus ``ALGO:PATH`` and ``shielded:ALGO:PATH``)
POLICY_NAMES = (*MPC_POLICIES, "astar", "random", *RL_ALGOS, *SHIELDED_NAMES)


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
    planner preset for the MPC names (:data:`MPC_POLICIES`) and for the shield of the
    ``shielded:`` names; the name's defining fields are fixed on top. The other policies take
    no MPC settings (``config`` is not used by them). ``ppo`` / ``sac`` / ``ppo-lag`` load the
    model shipped for the env and its layout (:func:`planners.rl.pretrained_path`);
    ``ALGO:PATH`` a saved model (``MultiInputPolicy`` or flattened ``MlpPolicy``);
    ``shielded:ALGO[:PATH]`` that agent filtered by RALTPER
    (:class:`planners.rl.ShieldedPolicy`). The env must produce the agent's observation
    (:func:`planners.rl.observation_config`). Raises ``ValueError`` for an unknown name or
    setting, ``FileNotFoundError`` for a missing model.
    """
    if not isinstance(name, str):
        raise TypeError(
            f"policy name must be a string (one of {', '.join(POLICY_NAMES)}), got {name!r}"
        )
    if name in MPC_POLICIES:
        return MPC_POLICIES[name].from_env(env, config)
    if name == "astar":
        return PathFollowerPolicy.from_env(env)
    if name == "random":
        return RandomPolicy.from_env(env, seed=seed)
    agent = parse_agent_name(name)
    if agent is not None:
        from planners.rl import SB3Policy, ShieldedPolicy, pretrained_path

        path = agent.path
        if path is None:
            view = env_view(env)
            env_id = view.env_id
            if env_id is None:
                raise ValueError(
                    f"cannot tell the env id (env.spec is None) to find the shipped "
                    f"{agent.algo} model; pass {agent.algo}:PATH instead"
                )
            path = str(pretrained_path(agent.algo, env_id, view.config))
        if agent.shielded:
            return ShieldedPolicy.from_env(env, agent.algo, path, config)
        return SB3Policy.from_env(env, agent.algo, path)
    raise ValueError(
        f"unknown policy {name!r}; choose from {', '.join(POLICY_NAMES)}, or ALGO:PATH / "
        "shielded:ALGO:PATH with ALGO one of " + ", ".join(RL_ALGOS)
    )
