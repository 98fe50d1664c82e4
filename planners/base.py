"""The planner protocol: SB3's ``PolicyPredictor`` plus ``reset``.

Every planner, RL agent and baseline speaks ``predict(obs, state, episode_start,
deterministic) -> (action, state)`` (stable-baselines3 ``common/type_aliases.py``), so one
evaluation loop treats them all alike.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Planner"]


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
