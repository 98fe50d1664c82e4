"""RaltperLane-v0 (:mod:`raltper_gym.envs.lane`): a seeded rollout pinned to the numbers of
the original implementation (before the lane base and the stress suite)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the ids)

# recorded with raltper_gym at 1e9ed78 (seed 2024, v = 1.5 m/s, ω = 0.05 sin(0.3 k) rad/s)
GOLDEN = {
    9: {
        "true": [6.77372744464036, 1.0041154912184693],
        "measured": [6.727200508117676, 0.8309552669525146],
        "ego": [1.499755859375, 0.02118290215730667, 0.032564617693424225],
        "clearance": 3.503178650901213,
    },
    59: {
        "true": [11.480122305374216, 1.1194705685306006],
        "measured": [11.713589668273926, 1.2082711458206177],
        "ego": [8.998064041137695, 0.15459860861301422, 0.007496332284063101],
        "clearance": 0.6892214153363649,
    },
}
GOLDEN_RETURN = 8.262418780188645


def test_seeded_lane_rollout_is_pinned() -> None:
    env = gym.make("RaltperLane-v0")
    env.reset(seed=2024)
    k = np.arange(60)
    actions = np.column_stack([np.full(60, 1.5), 0.05 * np.sin(0.3 * k)]).astype(np.float32)
    total = 0.0
    for step, a in enumerate(actions):
        obs, r, term, trunc, info = env.step(a)
        total += r
        assert not (term or trunc)
        if step in GOLDEN:
            g = GOLDEN[step]
            np.testing.assert_allclose(info["true_obstacles"][0], g["true"], rtol=1e-12)
            np.testing.assert_allclose(obs["obstacles"][0], g["measured"], rtol=1e-6)
            np.testing.assert_allclose(obs["ego"], g["ego"], rtol=1e-6)
            assert info["clearance"] == pytest.approx(g["clearance"], rel=1e-12)
    assert total == pytest.approx(GOLDEN_RETURN, rel=1e-12)
