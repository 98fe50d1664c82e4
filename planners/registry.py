"""Policy names, as ``raltper evaluate --policy NAME`` takes them, to policy objects."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from planners.baselines import DiskPolicy, NominalMPCPolicy, PathFollowerPolicy, RandomPolicy
from planners.presets import preset_for
from planners.raltper import RaltperConfig, RaltperPolicy

__all__ = ["POLICY_NAMES", "make_policy"]

#: names accepted by :func:`make_policy` (plus ``ppo:PATH`` and ``sac:PATH``)
POLICY_NAMES = ("raltper", "raltper-halfspace", "disk", "nominal", "astar", "random", "ppo", "sac")


def make_policy(name: str, env: Any, *, config: RaltperConfig | None = None, seed: int = 0) -> Any:
    """Build the policy called ``name`` for ``env`` (a Gymnasium env or a VecEnv).

    ``ppo`` / ``sac`` load the pretrained model shipped for the env; ``ppo:PATH`` /
    ``sac:PATH`` load a saved model. ``config`` overrides the MPC settings (its risk fields
    are set by the name); without it the RALTPER names use the env's preset
    (:mod:`planners.presets`, the highway and the parking lot) or the default configuration.
    Raises ``ValueError`` for an unknown name.
    """
    base = config or RaltperConfig()
    if name == "raltper":
        return RaltperPolicy.from_env(env, config)
    if name == "raltper-halfspace":
        if config is None:
            preset = preset_for(env)
            if preset is not None:
                policy = RaltperPolicy.from_env(env)
                policy.config = replace(preset.config, risk_bound="halfspace")
                return policy
        return RaltperPolicy.from_env(env, replace(base, risk_bound="halfspace"))
    if name == "disk":
        return DiskPolicy.from_env(env, base)
    if name == "nominal":
        return NominalMPCPolicy.from_env(env, base)
    if name == "astar":
        return PathFollowerPolicy.from_env(env)
    if name == "random":
        return RandomPolicy.from_env(env, seed=seed)
    algo, _, path = name.partition(":")
    if algo in ("ppo", "sac"):
        from planners.rl import SB3Policy, pretrained_path

        env_id = _env_id(env)
        model_path = path or str(pretrained_path(algo, env_id))
        return SB3Policy.from_env(env, algo, model_path)
    raise ValueError(
        f"unknown policy {name!r}; choose from {', '.join(POLICY_NAMES)}, or ppo:PATH / sac:PATH"
    )


def _env_id(env: Any) -> str:
    spec = getattr(env, "spec", None)
    if spec is None and hasattr(env, "get_attr"):
        spec = env.get_attr("spec", indices=[0])[0]
    if spec is None:
        raise ValueError("cannot tell the env id (env.spec is None); pass ppo:PATH instead")
    return str(spec.id)
