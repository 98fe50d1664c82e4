"""stable-baselines3 agents (the ``[rl]`` extra): names, loading, training, safe RL, a shield.

    planners.rl.names       the agent names (``ppo``, ``sac:PATH``, ``shielded:ppo``, ...)
    planners.rl.loading     finding and loading saved models; SB3Policy, the adapter
    planners.rl.training    train(): the model, its JSON record and Monitor logs
    planners.rl.features    the per-key scaling features extractor (imports torch)
    planners.rl.lagrangian  PPO-Lagrangian on info["cost"] (imports torch)
    planners.rl.shield      ShieldedPolicy: an agent with RALTPER as a safety filter
    planners.rl.zoo         rl_zoo3 hyperparameter files for the raltper_gym ids

Nothing here imports torch or SB3 at module import (``features`` and ``lagrangian`` are
imported only when a model is trained or loaded).
"""

from __future__ import annotations

from planners.rl.loading import (
    SB3Policy,
    algo_class,
    load_agent,
    observation_config,
    pretrained_path,
    record_of,
    require_sb3,
    saved_algo,
)
from planners.rl.names import RL_ALGOS, SHIELD_PREFIX, AgentName, parse_agent_name
from planners.rl.shield import ShieldedPolicy
from planners.rl.training import (
    DEFAULT_HYPERPARAMETERS,
    TrainResult,
    make_training_env,
    monitor_dir,
    train,
)
from planners.rl.zoo import zoo_hyperparams_path

_require_sb3 = require_sb3  # the former name

__all__ = [
    "DEFAULT_HYPERPARAMETERS",
    "RL_ALGOS",
    "SHIELD_PREFIX",
    "AgentName",
    "SB3Policy",
    "ShieldedPolicy",
    "TrainResult",
    "algo_class",
    "load_agent",
    "make_training_env",
    "monitor_dir",
    "observation_config",
    "parse_agent_name",
    "pretrained_path",
    "record_of",
    "require_sb3",
    "saved_algo",
    "train",
    "zoo_hyperparams_path",
]
