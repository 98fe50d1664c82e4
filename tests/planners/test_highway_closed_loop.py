"""Seeded closed loops of RALTPER on the highway-env variants (issue 6, item 3).

``make_policy("raltper", env)`` picks the env's preset (:mod:`planners.presets`); these runs
check that the preset drives the default-density highway without a collision and that it
parks in the parking lot, also when a user setting changes α only. Closed loops are ``slow``
(about 10 s per highway episode, 3 to 10 s per parking episode).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("highway_env")

import raltper_gym  # noqa: F401  (registers the env ids)
from planners import RaltperConfig, make_policy

HIGHWAY_SEEDS = (0, 1, 2)
PARKING_SEEDS = (0, 1, 2)


def _episode(
    env: gym.Env[Any, Any], seed: int, max_steps: int, config: RaltperConfig | None = None
) -> dict[str, Any]:
    """One closed-loop episode; the last info plus solve counts."""
    obs, info = env.reset(seed=seed)
    policy = make_policy("raltper", env, config=config)
    solve_ms: list[float] = []
    for _ in range(max_steps):
        action, _ = policy.predict(obs, deterministic=True)
        solve_ms.append(float(policy.last_info[0]["solve_ms"]))
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    out = dict(info)
    out["stats"] = policy.stats()[0]
    out["solve_ms_median"] = float(np.median(solve_ms))
    return out


@pytest.mark.slow
def test_highway_closed_loop_has_no_collision() -> None:
    """A few seeded episodes at the default density: none collides or leaves the road."""
    env = gym.make("RaltperHighway-v0")
    results = []
    try:
        for seed in HIGHWAY_SEEDS:
            results.append(_episode(env, seed, max_steps=300))
    finally:
        env.close()
    for seed, info in zip(HIGHWAY_SEEDS, results, strict=True):
        assert not info["collision"], (seed, info)
        assert not info["offroad"], (seed, info)
        assert info["is_success"], (seed, info)
        stats = info["stats"]
        # most control cycles are solved (the rest fall back to the shifted plan or braking)
        assert stats["failures"] <= 0.2 * stats["solves"], (seed, stats)


@pytest.mark.slow
def test_parking_closed_loop_parks() -> None:
    """A few seeded episodes: the ego reaches the spot (≤ 0.5 m, ≤ 0.25 rad) without a crash."""
    env = gym.make("RaltperParking-v0")
    results = []
    try:
        for seed in PARKING_SEEDS:
            results.append(_episode(env, seed, max_steps=400))
    finally:
        env.close()
    for seed, info in zip(PARKING_SEEDS, results, strict=True):
        assert not info["collision"], (seed, info)
        assert info["is_success"], (seed, info)
        assert info["distance_to_goal"] <= 0.5 and info["heading_error"] <= 0.25, (seed, info)


@pytest.mark.slow
def test_parking_with_a_user_alpha_still_parks() -> None:
    """A user config that changes only α keeps the parking preset: it parks, no collision."""
    env = gym.make("RaltperParking-v0")
    try:
        info = _episode(env, 1, max_steps=400, config=RaltperConfig(alpha=0.05))
    finally:
        env.close()
    assert not info["collision"], info
    assert info["is_success"], info


def test_highway_episode_keeps_one_planner() -> None:
    """At highway speed (≈ 25 m/s, 2.5 m a step) consecutive steps are one episode: the
    reset-detection bound is the model's speed bound, not its control bound (a bicycle's
    controls are an acceleration and a steering angle), so the tracker and the warm start
    survive from step to step and the reference is searched once."""
    env = gym.make("RaltperHighway-v0")
    try:
        obs, _ = env.reset(seed=0)
        policy = make_policy("raltper", env)
        for _ in range(5):
            action, _ = policy.predict(obs, deterministic=True)
            obs, *_ = env.step(action)
        stats = policy.stats()[0]
    finally:
        env.close()
    assert stats["solves"] == 5
    assert stats["replans"] == 1
