"""Planners that share a built NLP do not share the state of its solver."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401
from planners import RaltperPolicy

SQP_RTI = {"nmpc": {"backend": "sqp-rti"}}


def _alone(seed: int, steps: int) -> np.ndarray:
    env = gym.make("RaltperLaneCrowd-v0")
    obs, _ = env.reset(seed=seed)
    policy = RaltperPolicy.from_env(env, SQP_RTI)
    actions = []
    for _ in range(steps):
        action, _ = policy.predict(obs)
        actions.append(action)
        obs, *_ = env.step(action)
    return np.array(actions)


def test_sqp_rti_planners_of_a_vector_env_act_as_alone() -> None:
    """sqp-rti's PIQP solver keeps state between QPs (its set-up, the far blocks and row
    pattern of the previous QP): the planners of a vector env had solved with one shared
    solver, so env 1 acted differently (by 1e-7) than the same seed alone."""
    steps = 20
    venv = gym.vector.SyncVectorEnv([lambda: gym.make("RaltperLaneCrowd-v0") for _ in range(2)])
    obs, _ = venv.reset(seed=[0, 1])
    policy = RaltperPolicy.from_env(venv, SQP_RTI)
    actions = []
    for _ in range(steps):
        action, _ = policy.predict(obs)
        actions.append(action)
        obs, *_ = venv.step(action)
    both = np.array(actions)
    np.testing.assert_array_equal(both[:, 1], _alone(1, steps))
    np.testing.assert_array_equal(both[:, 0], _alone(0, steps))
    first, second = policy.planners
    assert first is not None and second is not None and first.problem is not second.problem
