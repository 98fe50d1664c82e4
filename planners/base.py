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

    An episode starts where ``episode_start`` says so, and, for a policy that knows its env
    (``_view``), where the env's ``episode_count`` changed since the last ``predict``: a
    caller that resets the env without passing ``episode_start`` (a plain Gymnasium loop)
    does not leave the policy on the previous episode's map.
    """

    n_envs: int
    last_info: list[dict[str, Any]]
    #: the env(s) acted in (an :class:`~planners.env_view.EnvView`), or None
    _view: Any = None
    #: each env's ``episode_count`` at the last ``predict`` (None: not yet, or not counted)
    _seen_counts: list[int | None] | None = None

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3-style ``predict``: actions for a (batched or single) Dict observation.

        Raises ``TypeError`` for a flattened observation and ``ValueError`` for a batch of
        another size than the policy was built for. ``episode_start`` is one flag per env
        (SB3's array), or one bool for a single env.
        """
        per_env, batched = split_observation(observation)
        if len(per_env) != self.n_envs:
            raise ValueError(
                f"policy was built for {self.n_envs} envs, got {len(per_env)} observations"
            )
        starts = _episode_starts(episode_start, self.n_envs)
        if self._view is not None:
            counts = [self._view.episode_count(i) for i in range(self.n_envs)]
            seen = self._seen_counts or [None] * self.n_envs
            starts = [
                start or (count is not None and last is not None and count != last)
                for start, count, last in zip(starts, counts, seen, strict=True)
            ]
            self._seen_counts = counts
        actions = [
            np.asarray(self._act(i, obs, start), dtype=np.float32)
            for i, (obs, start) in enumerate(zip(per_env, starts, strict=True))
        ]
        self._after_predict()
        return (np.stack(actions) if batched else actions[0]), state

    @abstractmethod
    def _act(self, index: int, obs: dict[str, np.ndarray], episode_start: bool) -> np.ndarray:
        """The action of env ``index`` for its (unbatched) observation."""

    def _after_predict(self) -> None:  # noqa: B027 - an optional hook, not abstract
        """Called once per ``predict`` after every env acted (e.g. to draw overlays)."""


def _episode_starts(episode_start: Any, n_envs: int) -> list[bool]:
    """``episode_start`` as one flag per env: None (none), one bool (a single env), or a
    sequence of ``n_envs`` flags; ``ValueError`` for another count."""
    if episode_start is None:
        return [False] * n_envs
    flags = np.asarray(episode_start)
    if flags.dtype == object or not (flags.dtype == bool or np.issubdtype(flags.dtype, np.number)):
        raise TypeError(f"episode_start must be bools (one per env) or None, got {episode_start!r}")
    flags = flags.reshape(-1) if flags.ndim else flags.reshape(1)
    if flags.size != n_envs:
        raise ValueError(
            f"episode_start has {flags.size} flags for a policy of {n_envs} envs: give one per env"
        )
    return [bool(f) for f in flags]
