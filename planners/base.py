"""The planner protocol: SB3's ``PolicyPredictor`` plus ``reset``.

Every planner, RL agent and baseline speaks ``predict(obs, state, episode_start,
deterministic) -> (action, state)`` (stable-baselines3 ``common/type_aliases.py``), so one
evaluation loop treats them all alike.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Planner", "split_observation"]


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
    if not isinstance(observation, dict) or "ego" not in observation:
        raise TypeError(
            "expected the Dict observation of a raltper_gym env (keys 'ego', 'goal', "
            "'obstacles', 'obstacles_mask'); do not flatten it"
        )
    batched = np.asarray(observation["ego"]).ndim == 2
    if not batched:
        return [{k: np.asarray(v) for k, v in observation.items()}], False
    n = np.asarray(observation["ego"]).shape[0]
    return [{k: np.asarray(v)[i] for k, v in observation.items()} for i in range(n)], True
