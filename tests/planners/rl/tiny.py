"""What the RL tests share: the env and the tiny agents (a few dozen training steps)."""

from __future__ import annotations

from pathlib import Path

LANE = "RaltperLane-v0"
#: the observation of the tiny agents: 8 rays (the shipped agents use 32)
OBS = {"ranges": 8, "max_range": 10.0, "dynamic": True}
#: PPO settings of a tiny agent: one 64-step rollout, one epoch
TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}


def train_tiny_models(out: Path) -> dict[str, Path]:
    """``{"dict": PPO MultiInputPolicy with ranges, "flat": PPO MlpPolicy without ranges,
    "sac": SAC MultiInputPolicy with ranges}`` under ``out``, each with its JSON record."""
    from planners.rl import train

    cfg = {"max_steps": 20, "observation": OBS}
    return {
        "dict": train(
            "ppo",
            LANE,
            64,
            0,
            out / "dict.zip",
            env_config=cfg,
            hyperparameters=TINY_PPO,
            progress_bar=False,
        ).model_path,
        "flat": train(
            "ppo",
            LANE,
            64,
            0,
            out / "flat.zip",
            env_config={"max_steps": 20},
            policy="MlpPolicy",
            hyperparameters=TINY_PPO,
            progress_bar=False,
        ).model_path,
        "sac": train(
            "sac",
            LANE,
            40,
            0,
            out / "sac.zip",
            env_config=cfg,
            hyperparameters={"learning_starts": 20, "batch_size": 16},
            progress_bar=False,
        ).model_path,
    }
