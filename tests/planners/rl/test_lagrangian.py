"""PPO-Lagrangian: the cost GAE, the multiplier's update rule, a short training run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import raltper_gym  # noqa: F401

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.buffers import RolloutBuffer

from planners import make_policy
from planners.rl import train
from planners.rl.lagrangian import PPOLagrangian, gae
from tests.planners.rl.tiny import LANE, OBS


def test_gae_matches_sb3s_rollout_buffer() -> None:
    rng = np.random.default_rng(0)
    n, e = 17, 3
    import gymnasium as gym

    buf = RolloutBuffer(
        n,
        gym.spaces.Box(-1, 1, (1,)),
        gym.spaces.Box(-1, 1, (1,)),
        gamma=0.97,
        gae_lambda=0.9,
        n_envs=e,
    )
    import torch as th

    starts = (rng.random((n, e)) < 0.2).astype(np.float32)
    for t in range(n):
        buf.add(
            np.zeros((e, 1)),
            np.zeros((e, 1)),
            rng.normal(size=e),
            starts[t],
            th.as_tensor(rng.normal(size=e)),
            th.zeros(e),
        )
    last_v = rng.normal(size=e).astype(np.float32)
    dones = np.array([True, False, True])
    buf.compute_returns_and_advantage(th.as_tensor(last_v), dones)
    ours = gae(buf.rewards, buf.values, buf.episode_starts, last_v, dones, 0.97, 0.9)
    np.testing.assert_allclose(ours, buf.advantages, rtol=1e-5, atol=1e-6)


def test_a_short_run_follows_the_multiplier_update_rule(tmp_path: Path) -> None:
    hp = {
        "n_steps": 128,
        "batch_size": 64,
        "n_epochs": 2,
        "cost_limit": 0.1,
        "lagrange_lr": 0.5,
        "lagrange_init": 0.2,
    }
    res = train(
        "ppo-lag",
        LANE,
        512,
        0,
        tmp_path / "lag.zip",
        n_envs=2,
        hyperparameters=hp,
        env_config={"max_steps": 30, "observation": OBS},
        progress_bar=False,
    )
    lag = res.record["lagrangian"]
    assert lag["cost_limit"] == 0.1 and len(lag["history"]) == 2  # 512 / (128 * 2) rollouts
    lam = 0.2
    for h in lag["history"]:  # λ ← max(0, λ + η (Ĵc − d)), one step per rollout
        assert h["mean_episode_cost"] is not None
        lam = max(0.0, lam + 0.5 * (h["mean_episode_cost"] - 0.1))
        assert h["multiplier"] == pytest.approx(lam, abs=1e-4)
    assert lag["final_multiplier"] == pytest.approx(lam, abs=1e-4)
    # a random policy leaves the lane in most 30-step episodes: cost above the limit, λ grows
    assert lag["final_multiplier"] > 0.2
    model = PPOLagrangian.load(res.model_path)
    assert model.cost_limit == 0.1 and model.lagrange_multiplier == pytest.approx(lam, abs=1e-4)
    saved = json.loads(res.record_path.read_text())
    assert saved["hyperparameters"]["cost_limit"] == 0.1


def test_the_cost_critic_learns_the_cost_returns(tmp_path: Path) -> None:
    """Costs of 1 on every step: the cost critic's values move towards the discounted
    return 1 / (1 − γ) = 10 (γ = 0.9) from their start near 0."""
    import gymnasium as gym
    import torch as th

    class AlwaysCost(gym.Wrapper):
        def step(self, action):  # type: ignore[no-untyped-def]
            obs, r, _, trunc, info = self.env.step(action)
            return obs, r, False, trunc, {**info, "cost": 1.0}

    from stable_baselines3.common.vec_env import DummyVecEnv

    from planners.rl.lagrangian import CostMultiInputPolicy

    env = DummyVecEnv(
        [lambda: AlwaysCost(gym.make(LANE, config={"observation": OBS}, max_episode_steps=1000))]
    )
    model = PPOLagrangian(
        CostMultiInputPolicy,
        env,
        n_steps=256,
        batch_size=64,
        n_epochs=10,
        gamma=0.9,
        seed=0,
        learning_rate=3e-3,
    )
    obs = model.policy.obs_to_tensor(env.reset())[0]
    with th.no_grad():
        before = float(model.policy.predict_cost_values(obs))
    model.learn(1024)
    with th.no_grad():
        after = float(model.policy.predict_cost_values(model.policy.obs_to_tensor(env.reset())[0]))
    assert abs(before) < 2.0 and after > 5.0


def test_a_ppo_lag_model_acts_as_policy_ppo_lag_and_as_ppo(tmp_path: Path) -> None:
    import gymnasium as gym

    res = train(
        "ppo-lag",
        LANE,
        64,
        0,
        tmp_path / "lag.zip",
        progress_bar=False,
        env_config={"max_steps": 20, "observation": OBS},
        hyperparameters={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    )
    env = gym.make(LANE, config={"observation": OBS})
    obs, _ = env.reset(seed=0)
    a, _ = make_policy(f"ppo-lag:{res.model_path}", env).predict(obs)
    b, _ = make_policy(f"ppo:{res.model_path}", env).predict(obs)
    np.testing.assert_array_equal(a, b)
