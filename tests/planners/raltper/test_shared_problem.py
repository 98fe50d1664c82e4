"""Planners that share a built NLP do not share the state of its solver."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401
from planners import RaltperPolicy

SQP_RTI = {"nmpc": {"backend": "sqp-rti"}}


def _run(env: Any, seed: Any, steps: int) -> tuple[np.ndarray, RaltperPolicy]:
    """``steps`` actions of an sqp-rti policy on ``env`` (an env or a vector env) from
    ``seed``, and the policy."""
    obs, _ = env.reset(seed=seed)
    policy = RaltperPolicy.from_env(env, SQP_RTI)
    actions = []
    for _ in range(steps):
        action, _ = policy.predict(obs)
        actions.append(action)
        obs, *_ = env.step(action)
    return np.array(actions), policy


def test_sqp_rti_planners_of_a_vector_env_act_as_alone() -> None:
    """sqp-rti's PIQP solver keeps state between QPs (its set-up, the far blocks and row
    pattern of the previous QP): the planners of a vector env had solved with one shared
    solver, so env 1 acted differently (by 1e-7) than the same seed alone."""
    steps = 20
    venv = gym.vector.SyncVectorEnv([lambda: gym.make("RaltperLaneCrowd-v0") for _ in range(2)])
    both, policy = _run(venv, [0, 1], steps)
    for i in (1, 0):
        alone, _ = _run(gym.make("RaltperLaneCrowd-v0"), i, steps)
        np.testing.assert_array_equal(both[:, i], alone)
    first, second = policy.planners
    assert first is not None and second is not None and first.problem is not second.problem
