"""The planner protocol (SB3's ``PolicyPredictor`` plus ``reset``) and the policies' input check.

Every planner, RL agent and baseline speaks ``predict(obs, state, episode_start,
deterministic) -> (action, state)`` (stable-baselines3 ``common/type_aliases.py``), so one
evaluation loop treats them all alike.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from raltper_gym.envs.observation import BASE_KEYS, EGO

__all__ = ["PerEnvPolicy", "Planner", "check_observation", "split_observation"]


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


class PerEnvPolicy(ABC):
    """A policy that decides env by env behind SB3's ``predict``.

    :meth:`predict` splits a (batched or single) Dict observation, calls :meth:`_act` for
    each env index with whether an episode starts there, and stacks the actions (float32);
    subclasses set ``n_envs`` and ``last_info`` and implement :meth:`_act`.
    """

    n_envs: int
    last_info: list[dict[str, Any]]

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3-style ``predict``: actions for a (batched or single) Dict observation.

        Raises ``TypeError`` for a flattened observation and ``ValueError`` for a batch of
        another size than the policy was built for.
        """
        per_env, batched = split_observation(observation)
        if len(per_env) != self.n_envs:
            raise ValueError(
                f"policy was built for {self.n_envs} envs, got {len(per_env)} observations"
            )
        actions = [
            np.asarray(
                self._act(i, obs, episode_start is not None and bool(episode_start[i])),
                dtype=np.float32,
            )
            for i, obs in enumerate(per_env)
        ]
        self._after_predict()
        return (np.stack(actions) if batched else actions[0]), state

    @abstractmethod
    def _act(self, index: int, obs: dict[str, np.ndarray], episode_start: bool) -> np.ndarray:
        """The action of env ``index`` for its (unbatched) observation."""

    def _after_predict(self) -> None:  # noqa: B027 - an optional hook, not abstract
        """Called once per ``predict`` after every env acted (e.g. to draw overlays)."""
