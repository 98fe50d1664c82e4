"""The planner protocol (SB3's ``PolicyPredictor`` plus ``reset``) and the policies' input check.

Every planner, RL agent and baseline speaks ``predict(obs, state, episode_start,
deterministic) -> (action, state)`` (stable-baselines3 ``common/type_aliases.py``), so one
evaluation loop treats them all alike.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from raltper_gym.envs.observation import BASE_KEYS, EGO

__all__ = ["Planner", "check_observation", "split_observation"]


@runtime_checkable
class Planner(Protocol):
    """What the evaluation harness needs of a policy."""

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The action for ``observation`` (batched or not), and the recurrent state."""
        ...

    def reset(self) -> None:
        """Forget everything about the current episode(s)."""
        ...

    @property
    def last_info(self) -> list[dict[str, Any]]:
        """Per-env diagnostics of the last ``predict``."""
        ...


def split_observation(observation: dict[str, Any]) -> tuple[list[dict[str, np.ndarray]], bool]:
    """One Dict observation per env, and whether the input was batched (a VecEnv's).

    A batched observation has a leading env axis on every key (``obs["ego"]`` is 2-D).
    Raises ``TypeError`` for anything but a raltper_gym Dict observation.
    """
    if not isinstance(observation, dict) or EGO not in observation:
        raise TypeError(
            "expected the Dict observation of a raltper_gym env (keys "
            f"{', '.join(map(repr, BASE_KEYS))}); do not flatten it"
        )
    batched = np.asarray(observation[EGO]).ndim == 2
    if not batched:
        return [{k: np.asarray(v) for k, v in observation.items()}], False
    n = np.asarray(observation[EGO]).shape[0]
    return [{k: np.asarray(v)[i] for k, v in observation.items()} for i in range(n)], True


def check_observation(obs: dict[str, np.ndarray], space: gym.spaces.Dict) -> None:
    """Raise ``ValueError`` unless the (unbatched) ``obs`` has every key of ``space`` with
    its shape: an observation of another env, or one with keys missing, names them."""
    missing = [key for key in space.spaces if key not in obs]
    if missing:
        raise ValueError(
            f"observation lacks key(s) {', '.join(map(repr, missing))} of the env this policy "
            f"was built for (expected {', '.join(map(repr, space.spaces))})"
        )
    wrong = [
        f"{key!r} has shape {np.shape(obs[key])}, expected {sub.shape}"
        for key, sub in space.spaces.items()
        if sub.shape is not None and np.shape(obs[key]) != sub.shape
    ]
    if wrong:
        raise ValueError(
            "the observation does not match the env this policy was built for: " + "; ".join(wrong)
        )
