"""PPO-Lagrangian: SB3's PPO with a cost critic and a Lagrange multiplier on ``info["cost"]``.

The constrained problem is ``max_π J_r(π)`` subject to ``J_c(π) <= d``, with ``J_c`` the
expected episode cost (the sum of ``info["cost"]``: 1.0 on a step with a collision or a
lane departure, so on the lane ``J_c`` is the collision-or-departure rate) and ``d`` the
``cost_limit``. Its Lagrangian ``J_r − λ (J_c − d)`` is optimised by alternating, once per
rollout (Ray et al. 2019, "Benchmarking Safe Exploration"; OmniSafe's ``PPOLag``):

1. **multiplier** — gradient ascent on ``λ`` with the mean cost ``Ĵ_c`` of the episodes that
   ended in the rollout (the last 100 episodes when none ended)::

       λ ← max(0, λ + η_λ (Ĵ_c − d))

2. **policy** — PPO's clipped update on the combined advantage::

       A = (A_r − λ A_c) / (1 + λ)

   where ``A_r`` is PPO's usual GAE of the rewards and ``A_c`` the GAE(γ, λ_GAE) of the
   costs with the cost critic ``V_c`` (truncated episodes bootstrap ``γ V_c(s_T)``, as SB3
   does for rewards);

3. **cost critic** — ``V_c`` (an MLP on the value features, detached: a separate critic with
   its own Adam) regresses the cost returns ``A_c + V_c`` for ``n_epochs`` passes of
   minibatches, like the value function.

``η_λ`` is ``lagrange_lr``, ``d`` is ``cost_limit``, the start value of ``λ`` is
``lagrange_init``. The costs are read in :meth:`PPOLagrangian._update_info_buffer`, the hook
SB3 calls with every step's ``infos``. The cost critic lives in the policy
(:class:`CostMultiInputPolicy`, :class:`CostMlpPolicy`), so a saved model loads with
``PPOLagrangian.load`` (or ``PPO.load``: it acts like any PPO model).

Imports torch: import this module only where SB3 is needed.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.policies import (
    ActorCriticPolicy,
    BasePolicy,
    MultiInputActorCriticPolicy,
)
from stable_baselines3.common.utils import obs_as_tensor
from torch import nn
from torch.nn import functional as F

__all__ = ["CostMlpPolicy", "CostMultiInputPolicy", "PPOLagrangian", "cost_policy", "gae"]

#: width of the cost critic's two hidden layers
COST_CRITIC_UNITS = 64


class _CostCriticMixin:
    """Adds ``cost_net`` (the cost critic, on the detached value features) and its own
    optimizer to an ``ActorCriticPolicy``."""

    cost_net: nn.Module
    cost_optimizer: th.optim.Optimizer

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        dim = int(self.features_dim)  # type: ignore[attr-defined]
        self.cost_net = nn.Sequential(
            nn.Linear(dim, COST_CRITIC_UNITS),
            nn.Tanh(),
            nn.Linear(COST_CRITIC_UNITS, COST_CRITIC_UNITS),
            nn.Tanh(),
            nn.Linear(COST_CRITIC_UNITS, 1),
        )
        # the policy's optimizer covers the actor and the value function only
        policy_params = [p for n, p in self.named_parameters() if not n.startswith("cost_net")]  # type: ignore[attr-defined]
        self.optimizer = self.optimizer_class(  # type: ignore[attr-defined]
            policy_params,
            lr=lr_schedule(1),
            **self.optimizer_kwargs,  # type: ignore[attr-defined]
        )
        self.cost_optimizer = th.optim.Adam(self.cost_net.parameters(), lr=lr_schedule(1))

    def predict_cost_values(self, obs: Any) -> th.Tensor:
        """``V_c(obs)``: the expected discounted cost to go, ``(batch, 1)``."""
        features = BasePolicy.extract_features(
            self,  # type: ignore[arg-type]
            obs,
            self.vf_features_extractor,  # type: ignore[attr-defined]
        )
        return self.cost_net(features.detach())  # type: ignore[no-any-return]


class CostMultiInputPolicy(_CostCriticMixin, MultiInputActorCriticPolicy):
    """``MultiInputPolicy`` (Dict observations) with a cost critic."""


class CostMlpPolicy(_CostCriticMixin, ActorCriticPolicy):
    """``MlpPolicy`` (flat observations) with a cost critic."""


def cost_policy(policy: str) -> type[ActorCriticPolicy]:
    """The cost-critic policy class of SB3's policy name ``policy``."""
    classes = {"MultiInputPolicy": CostMultiInputPolicy, "MlpPolicy": CostMlpPolicy}
    if policy not in classes:
        raise ValueError(f"ppo-lag takes policy MultiInputPolicy or MlpPolicy, got {policy!r}")
    return classes[policy]


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    episode_starts: np.ndarray,
    last_values: np.ndarray,
    last_dones: np.ndarray,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """Generalised advantage estimates, ``(n_steps, n_envs)``, as SB3's
    ``RolloutBuffer.compute_returns_and_advantage`` (``episode_starts[t]``: step ``t`` starts
    an episode; ``last_*``: the values and dones after the last step)."""
    n = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float32)
    last = np.zeros(rewards.shape[1], dtype=np.float32)
    for t in reversed(range(n)):
        if t == n - 1:
            non_terminal = 1.0 - last_dones.astype(np.float32)
            next_values = last_values
        else:
            non_terminal = 1.0 - episode_starts[t + 1]
            next_values = values[t + 1]
        delta = rewards[t] + gamma * next_values * non_terminal - values[t]
        last = delta + gamma * lam * non_terminal * last
        adv[t] = last
    return adv


class PPOLagrangian(PPO):
    """PPO on ``r`` subject to the mean episode cost ``<= cost_limit`` (module docstring).

    Args (on top of PPO's):
        cost_limit: ``d``, the allowed mean episode cost (a rate on the lane).
        lagrange_lr: ``η_λ``, the multiplier's step size.
        lagrange_init: the multiplier's start value ``λ₀ >= 0``.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *,
        cost_limit: float = 0.02,
        lagrange_lr: float = 0.05,
        lagrange_init: float = 0.0,
        **kwargs: Any,
    ) -> None:
        if not cost_limit >= 0:
            raise ValueError(f"cost_limit must be >= 0, got {cost_limit}")
        if not lagrange_lr > 0 or not lagrange_init >= 0:
            raise ValueError("lagrange_lr must be > 0 and lagrange_init >= 0")
        self.cost_limit = float(cost_limit)
        self.lagrange_lr = float(lagrange_lr)
        self.lagrange_multiplier = float(lagrange_init)
        #: (timesteps, mean episode cost of the rollout, λ after the update), per rollout
        self.lagrangian_history: list[tuple[int, float, float]] = []
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if not hasattr(self.policy, "predict_cost_values"):
            raise ValueError(
                "PPOLagrangian needs a policy with a cost critic: CostMultiInputPolicy or "
                "CostMlpPolicy (planners.rl.lagrangian.cost_policy)"
            )
        shape = (self.n_steps, self.n_envs)
        self._costs = np.zeros(shape, dtype=np.float32)
        self._cost_values = np.zeros(shape, dtype=np.float32)
        self._episode_cost = np.zeros(self.n_envs, dtype=np.float64)
        self._ended_costs: list[float] = []
        self._recent_costs: deque[float] = deque(maxlen=100)

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "_costs",
            "_cost_values",
            "_episode_cost",
            "_ended_costs",
            "_recent_costs",
        ]

    # ------------------------------------------------------------------ collection
    def _update_info_buffer(
        self, infos: list[dict[str, Any]], dones: np.ndarray | None = None
    ) -> None:
        """SB3 calls this after every env step of a rollout, before adding the step to the
        buffer: record the step's costs and ``V_c`` of the observation it acted on."""
        super()._update_info_buffer(infos, dones)
        buf = self.rollout_buffer
        if buf is None or buf.full or self._last_obs is None:
            return
        t = buf.pos
        with th.no_grad():
            obs = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
            values = self.policy.predict_cost_values(obs)  # type: ignore[operator]
        self._cost_values[t] = values.cpu().numpy().ravel()
        costs = np.array([float(i.get("cost", 0.0)) for i in infos], dtype=np.float32)
        self._episode_cost += costs
        done = np.zeros(len(infos), bool) if dones is None else np.asarray(dones, bool)
        for i, info in enumerate(infos):
            if not done[i]:
                continue
            self._ended_costs.append(float(self._episode_cost[i]))
            self._recent_costs.append(float(self._episode_cost[i]))
            self._episode_cost[i] = 0.0
            terminal = info.get("terminal_observation")
            if terminal is not None and info.get("TimeLimit.truncated", False):
                with th.no_grad():
                    term = self.policy.obs_to_tensor(terminal)[0]
                    v = self.policy.predict_cost_values(term)  # type: ignore[operator]
                costs[i] += self.gamma * float(v.cpu().numpy().ravel()[0])
        self._costs[t] = costs

    # ------------------------------------------------------------------ update
    def _update_multiplier(self) -> float:
        """Step 1 of the module docstring; returns the ``Ĵ_c`` used."""
        ended = self._ended_costs or list(self._recent_costs)
        self._ended_costs = []
        if not ended:
            return float("nan")
        mean_cost = float(np.mean(ended))
        self.lagrange_multiplier = max(
            0.0, self.lagrange_multiplier + self.lagrange_lr * (mean_cost - self.cost_limit)
        )
        return mean_cost

    def train(self) -> None:
        buf = self.rollout_buffer
        with th.no_grad():
            last_obs = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
            last_cost = self.policy.predict_cost_values(last_obs).cpu().numpy().ravel()  # type: ignore[operator]
        cost_adv = gae(
            self._costs,
            self._cost_values,
            np.asarray(buf.episode_starts, dtype=np.float32),
            last_cost,
            np.asarray(self._last_episode_starts),
            self.gamma,
            self.gae_lambda,
        )
        cost_returns = cost_adv + self._cost_values
        mean_cost = self._update_multiplier()
        lam = self.lagrange_multiplier
        buf.advantages = ((buf.advantages - lam * cost_adv) / (1.0 + lam)).astype(np.float32)
        super().train()  # PPO's clipped update on the combined advantage
        self._train_cost_critic(buf.swap_and_flatten(cost_returns))
        self.lagrangian_history.append((int(self.num_timesteps), mean_cost, lam))
        self.logger.record("lagrangian/multiplier", lam)
        self.logger.record("lagrangian/mean_episode_cost", mean_cost)

    def _train_cost_critic(self, cost_returns: np.ndarray) -> None:
        """Step 3: regress ``V_c`` on the cost returns (the buffer is flattened by now)."""
        buf = self.rollout_buffer
        saved = buf.returns
        buf.returns = cost_returns  # get() yields them as `returns`, aligned with the obs
        opt: th.optim.Optimizer = self.policy.cost_optimizer  # type: ignore[assignment]
        losses = []
        try:
            for _ in range(self.n_epochs):
                for batch in buf.get(self.batch_size):
                    pred = self.policy.predict_cost_values(batch.observations).flatten()  # type: ignore[operator]
                    loss = F.mse_loss(pred, batch.returns)
                    opt.zero_grad()
                    loss.backward()
                    opt.step()
                    losses.append(float(loss.item()))
        finally:
            buf.returns = saved
        self.logger.record("lagrangian/cost_value_loss", float(np.mean(losses)))

    def lagrangian_record(self) -> dict[str, Any]:
        """What the JSON record keeps: the limit, the step size, the final λ and its history
        (one entry per rollout: timesteps, mean episode cost, λ)."""
        hist = self.lagrangian_history
        return {
            "cost_limit": self.cost_limit,
            "lagrange_lr": self.lagrange_lr,
            "final_multiplier": self.lagrange_multiplier,
            "history": [
                {
                    "timesteps": t,
                    "mean_episode_cost": None if np.isnan(c) else round(c, 4),
                    "multiplier": round(m, 5),
                }
                for t, c, m in hist
            ],
        }
