"""stable-baselines3 agents: training, loading, and a policy adapter (the ``[rl]`` extra).

Nothing here imports torch or SB3 at module import; each function does so when called and
names the ``pip install`` that brings them when they are missing.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from planners.base import split_observation

__all__ = [
    "SB3Policy",
    "TrainResult",
    "load_agent",
    "make_training_env",
    "pretrained_path",
    "record_of",
    "train",
]

Algo = Literal["ppo", "sac"]
_ALGOS = ("ppo", "sac")


def _require_sb3() -> Any:
    try:
        import stable_baselines3
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError(
            "stable-baselines3 is missing: pip install 'raltper-gym[rl]' "
            "(install torch==2.13.0 first for the CPU build)"
        ) from err
    return stable_baselines3


def _algo_class(algo: str) -> Any:
    if algo not in _ALGOS:
        raise ValueError(f"algo must be one of {_ALGOS}, got {algo!r}")
    sb3 = _require_sb3()
    return sb3.PPO if algo == "ppo" else sb3.SAC


def make_training_env(env_id: str, seed: int, max_episode_steps: int | None = None) -> gym.Env:
    """The env an agent is trained and evaluated on: ``FlattenObservation`` + ``Monitor``."""
    from stable_baselines3.common.monitor import Monitor

    import raltper_gym  # noqa: F401  (registers the ids)

    kwargs: dict[str, Any] = {}
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    flat = gym.wrappers.FlattenObservation(gym.make(env_id, **kwargs))
    env: gym.Env = Monitor(flat)
    env.reset(seed=seed)
    return env


@dataclass
class TrainResult:
    """What :func:`train` wrote: the model and its JSON record."""

    model_path: Path
    record_path: Path
    record: dict[str, Any]


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("raltper_gym", "stable_baselines3", "torch", "gymnasium", "numpy", "casadi"):
        try:
            mod = __import__(name)
            out[name] = str(getattr(mod, "__version__", "?"))
        except ImportError:
            out[name] = "missing"
    return out


def train(
    algo: Algo,
    env_id: str,
    timesteps: int,
    seed: int,
    out: str | Path,
    *,
    tensorboard: str | None = None,
    progress_bar: bool = True,
    torch_threads: int = 1,
    command: list[str] | None = None,
) -> TrainResult:
    """Train ``algo`` on ``env_id`` and save ``out`` (``.zip``) and ``out.json``.

    The JSON records the exact command, seed, timesteps, wall time and package versions.
    (``raltper train`` adds the metrics of deterministic rollouts with
    ``raltper_eval.agents.record_evaluation``; the planners do not depend on the evaluation.)
    """
    if int(timesteps) < 1:
        raise ValueError(f"timesteps must be >= 1, got {timesteps}")
    cls = _algo_class(algo)
    import torch

    torch.set_num_threads(int(torch_threads))
    from stable_baselines3.common.utils import set_random_seed

    set_random_seed(seed)
    env = make_training_env(env_id, seed)
    kwargs: dict[str, Any] = {"seed": seed, "verbose": 0, "tensorboard_log": tensorboard}
    if algo == "ppo":
        kwargs.update(n_steps=1024, batch_size=256, learning_rate=3e-4, gamma=0.99)
    else:
        kwargs.update(learning_starts=1000, buffer_size=200_000, batch_size=256, gamma=0.99)
    model = cls("MlpPolicy", env, **kwargs)
    t0 = time.perf_counter()
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401

        bar = progress_bar
    except ImportError:
        bar = False
    model.learn(total_timesteps=int(timesteps), progress_bar=bar)
    wall = time.perf_counter() - t0
    out = Path(out)
    if out.suffix != ".zip":
        out = out.with_suffix(".zip")
    out.parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    record = {
        "algo": algo,
        "env": env_id,
        "timesteps": int(timesteps),
        "seed": int(seed),
        "command": command if command is not None else sys.argv,
        "wall_time_s": round(wall, 1),
        "observation": "FlattenObservation(Dict)",
        "policy": "MlpPolicy",
        "hyperparameters": {k: v for k, v in kwargs.items() if k not in ("tensorboard_log",)},
        "versions": _versions(),
    }
    record_path = out.with_suffix(".json")
    record_path.write_text(json.dumps(record, indent=2, default=str))
    env.close()
    return TrainResult(out, record_path, record)


def pretrained_path(algo: str, env_id: str) -> Path:
    """The shipped model of ``algo`` for ``env_id`` (package data)."""
    if algo not in _ALGOS:
        raise ValueError(f"algo must be one of {_ALGOS}, got {algo!r}")
    path = Path(str(resources.files("planners") / "models" / f"{algo}_{env_id}.zip"))
    if not path.exists():
        raise FileNotFoundError(
            f"no pretrained {algo} model for {env_id} ships with this package; train one with "
            f"`raltper train --algo {algo} --env {env_id} --timesteps 200000 --seed 0 --out "
            f"{algo}.zip` and pass --policy {algo}:{algo}.zip"
        )
    return path


def load_agent(algo: str, path: str | Path) -> Any:
    """Load a saved SB3 model; clear errors for a missing file or a wrong algorithm."""
    cls = _algo_class(algo)
    p = Path(path)
    if not p.exists() and not p.with_suffix(".zip").exists():
        raise FileNotFoundError(f"model file not found: {p}")
    return cls.load(p if p.exists() else p.with_suffix(".zip"), device="cpu")


class SB3Policy:
    """An SB3 model trained on the flattened observation, behind the Dict-observation
    ``predict`` the other policies share."""

    def __init__(self, model: Any, observation_space: gym.spaces.Dict, n_envs: int = 1) -> None:
        self.model = model
        self.observation_space = observation_space
        self.n_envs = n_envs
        self.last_info: list[dict[str, Any]] = [{} for _ in range(n_envs)]

    @classmethod
    def from_env(cls, env: Any, algo: str, path: str | Path) -> SB3Policy:
        """Load ``path`` for ``env`` (a Gymnasium env or a VecEnv with Dict observations)."""
        space = env.observation_space
        if not isinstance(space, gym.spaces.Dict):
            raise TypeError("SB3Policy expects an env with the Dict observation of raltper_gym")
        return cls(load_agent(algo, path), space, int(getattr(env, "num_envs", 1)))

    def reset(self) -> None:
        """Stateless (MLP policies); nothing to forget."""

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Flatten the Dict observation and ask the model."""
        per_env, batched = split_observation(observation)
        rows = [gym.spaces.flatten(self.observation_space, o) for o in per_env]
        flat: Any = np.stack(rows) if batched else rows[0]  # type: ignore[arg-type]
        action, _ = self.model.predict(flat, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32), state


def record_of(path: str | Path) -> dict[str, Any]:
    """The JSON record saved beside a model by :func:`train`."""
    return dict(json.loads(Path(path).with_suffix(".json").read_text()))
