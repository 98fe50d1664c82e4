"""An RL agent with RALTPER as a safety filter: :class:`ShieldedPolicy` (``shielded:ppo``).

Each step the agent proposes an action; :meth:`planners.RaltperPolicy.filter` keeps it when
a risk-feasible continuation starts with it and otherwise replaces it by the NMPC's plan
solved with the proposal as the reference of ``u₀``. ``last_info[i]`` is the filter's
diagnostics for env ``i`` plus ``"proposal"`` (the agent's action); ``"intervened"`` says
whether it was replaced, and :meth:`stats` counts ``interventions`` with the planner's other
counts, which the evaluation harness reads like any MPC policy's.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from planners.env_view import env_view
from planners.raltper import RaltperConfig, RaltperPolicy
from planners.rl.loading import SB3Policy

__all__ = ["ShieldedPolicy"]


class ShieldedPolicy:
    """``agent`` proposes, ``shield`` (a :class:`RaltperPolicy` on the same env) disposes."""

    def __init__(self, agent: Any, shield: RaltperPolicy) -> None:
        if int(getattr(agent, "n_envs", shield.n_envs)) != shield.n_envs:
            raise ValueError("the agent and the shield must be built for the same envs")
        self.agent = agent
        self.shield = shield
        self.n_envs = shield.n_envs
        self.last_info: list[dict[str, Any]] = [{} for _ in range(self.n_envs)]

    @classmethod
    def from_env(
        cls,
        env: Any,
        algo: str,
        path: str | Path,
        config: RaltperConfig | Mapping[str, Any] | None = None,
    ) -> ShieldedPolicy:
        """The ``algo`` model at ``path`` shielded by RALTPER with the env's preset (and
        ``config`` on top), for ``env`` (a Gymnasium env, vector env or SB3 VecEnv)."""
        view = env_view(env)
        return cls(SB3Policy.from_env(view.env, algo, path), RaltperPolicy.from_env(env, config))

    def reset(self) -> None:
        """Forget the episodes (the agent's and the shield's)."""
        self.agent.reset()
        self.shield.reset()

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The agent's action where RALTPER verifies it, else RALTPER's (batched like
        ``observation``)."""
        proposal, _ = self.agent.predict(observation, None, episode_start, deterministic)
        actions = self.shield.filter(observation, proposal, episode_start)
        props = np.asarray(proposal, dtype=float).reshape(self.n_envs, -1)
        self.last_info = [
            {**info, "proposal": props[i]} for i, info in enumerate(self.shield.last_info)
        ]
        return actions, state

    def stats(self) -> list[dict[str, int]]:
        """The shield's counts per env (``interventions``, solves, failures, ...)."""
        return self.shield.stats()
