"""The one boundary to environments: a plain env, Gymnasium vector envs and SB3 VecEnvs.

Policies built on an SB3 ``SubprocVecEnv`` (2 workers) and on Gymnasium's ``AsyncVectorEnv``
ask only for attributes every raltper_gym env defines (a missing one would kill a
``SubprocVecEnv`` worker), and run whole episodes there.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the ids)
from planners import DiskPolicy, NominalMPCPolicy, RaltperPolicy
from planners.env_view import env_view

#: a short lane (goal 12 m ahead) so that two episodes per policy stay quick
CONFIG = {"goal_distance": 12.0}
POLICIES = (RaltperPolicy, DiskPolicy, NominalMPCPolicy)


def _make() -> gym.Env[Any, Any]:
    return gym.make("RaltperLane-v0", config=CONFIG)


def test_view_of_a_plain_env() -> None:
    env = _make()
    view = env_view(env)
    assert (view.num_envs, view.is_vector, view.env_id) == (1, False, "RaltperLane-v0")
    assert view.preset_name == "paper" and view.config["goal_distance"] == 12.0
    env.reset(seed=3)
    assert view.scenario(0) is env.unwrapped.scenario  # type: ignore[attr-defined]
    with pytest.raises(IndexError):
        view.scenario(1)


def test_view_refuses_what_is_not_a_raltper_env() -> None:
    with pytest.raises(TypeError, match="raltper_gym environment"):
        env_view(gym.make("CartPole-v1"))
    with pytest.raises(TypeError, match="Gymnasium env"):
        env_view(object())


def test_sb3_subproc_vec_env_evaluates_every_mpc_policy() -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([lambda: Monitor(_make()) for _ in range(2)], start_method="fork")
    try:
        view = env_view(venv)
        assert (view.num_envs, view.is_vector, view.env_id) == (2, True, "RaltperLane-v0")
        for cls in POLICIES:
            policy = cls.from_env(venv)
            assert policy.n_envs == 2
            rewards, lengths = evaluate_policy(
                policy, venv, n_eval_episodes=2, return_episode_rewards=True
            )
            assert len(rewards) == 2 and all(n > 10 for n in lengths), cls.__name__
            assert all(np.isfinite(rewards))
            assert all(info for info in policy.last_info)
        # the workers survived every call above
        assert venv.get_attr("planner_preset") == ["paper", "paper"]
    finally:
        venv.close()


def test_gymnasium_async_vector_env_runs_episodes() -> None:
    venv = gym.vector.AsyncVectorEnv([_make, _make])
    try:
        view = env_view(venv)
        assert (view.num_envs, view.is_vector) == (2, True)
        for cls in POLICIES:
            policy = cls.from_env(venv)
            obs, _ = venv.reset(seed=[0, 1])
            start = np.ones(2, dtype=bool)
            finished = np.zeros(2, dtype=int)
            for _ in range(2 * 300 + 10):  # the disk does not fit the lane: it waits
                action, _ = policy.predict(obs, episode_start=start)
                obs, _, term, trunc, _ = venv.step(action)
                done = np.logical_or(term, trunc)
                # next-step autoreset: the step after `done` returns the reset observation
                start = done.copy()
                finished += done
                assert all(info["plan"].shape[1] == 3 for info in policy.last_info)
                if np.all(finished >= 2):
                    break
            assert np.all(finished >= 2), (cls.__name__, finished)
    finally:
        venv.close()


def test_a_deep_copied_policy_acts_in_the_same_env() -> None:
    """The view is shared by a copy of a policy, not copied with it: after the env's next
    reset (a new random layout) the copy plans on the env's scenario as the original does,
    not on the one of the episode it was copied in."""
    import copy

    env = gym.make("RaltperOpenArea-v0", config={"layout": "random"})
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs, episode_start=np.array([True]))
    twin = copy.deepcopy(policy)
    assert twin._view is policy._view and twin._planners[0] is not policy._planners[0]
    obs, _ = env.reset(seed=1)
    a, _ = policy.predict(obs, episode_start=np.array([True]))
    b, _ = twin.predict(obs, episode_start=np.array([True]))
    assert twin.planners[0].scenario is env.unwrapped.scenario  # type: ignore[union-attr]
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_a_policy_of_an_env_that_does_not_pickle_says_so() -> None:
    """A pickled policy carries its env; where the env cannot be pickled (an env holding a
    module, as highway-env's do) the error names the ways out, and a deep copy works."""
    import copy
    import pickle
    import types

    env = _make()
    env.unwrapped.not_picklable = types  # type: ignore[attr-defined]
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs)
    with pytest.raises(TypeError, match=r"cannot be pickled .*deep-copy it.*from_env"):
        pickle.dumps(policy)
    twin = copy.deepcopy(policy)
    np.testing.assert_allclose(twin.predict(obs)[0], policy.predict(obs)[0], atol=1e-9)


@pytest.mark.parametrize("policy", ["raltper", "nominal-margin", "astar"])
def test_an_action_wrapper_that_changes_the_controls_is_refused(policy: str) -> None:
    """The planners output the vehicle's own controls: on an env whose actions a wrapper
    rescales they would be scaled wrongly, so building the policy says so; wrappers that
    keep the action space (ClipAction, RecordEpisodeStatistics, TimeLimit) are fine."""
    from planners import make_policy

    rescaled = gym.wrappers.RescaleAction(_make(), -1.0, 1.0)
    with pytest.raises(TypeError, match=r"RescaleAction\) changes them"):
        make_policy(policy, rescaled)
    for env in (
        gym.wrappers.ClipAction(_make()),
        gym.wrappers.RecordEpisodeStatistics(_make()),
        gym.make("RaltperLane-v0", max_episode_steps=20),
    ):
        make_policy(policy, env)
    with pytest.raises(TypeError, match="changes them"):
        make_policy(
            policy,
            gym.vector.SyncVectorEnv([lambda: gym.wrappers.RescaleAction(_make(), -1.0, 1.0)]),
        )


def test_a_vec_env_that_normalises_observations_is_refused() -> None:
    """``VecNormalize(norm_obs=True)`` would hand the planners normalised positions: building
    the policy says so and names the fix; normalising rewards only is fine."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    keys = ["ego", "goal", "obstacles"]
    normalised = VecNormalize(DummyVecEnv([_make]), norm_obs=True, norm_obs_keys=keys)
    with pytest.raises(TypeError, match=r"VecNormalize\(norm_obs=True\).*vec_normalize.venv"):
        RaltperPolicy.from_env(normalised)
    rewards_only = VecNormalize(DummyVecEnv([_make]), norm_obs=False, norm_reward=True)
    policy = RaltperPolicy.from_env(rewards_only)
    action, _ = policy.predict(rewards_only.reset())
    assert action.shape == (1, 2)


def test_a_wrapper_that_stacks_observations_is_refused() -> None:
    """``FrameStackObservation`` used to be accepted, and ``predict`` then read the stack as
    a batch of envs ("policy was built for 1 envs, got 2 observations")."""
    stacked = gym.wrappers.FrameStackObservation(_make(), 2)
    with pytest.raises(TypeError, match=r"'ego' \(3,\) -> \(2, 3\).*inside it"):
        RaltperPolicy.from_env(stacked)
    plain = gym.wrappers.RecordEpisodeStatistics(_make())  # same observation: fine
    obs, _ = plain.reset(seed=0)
    assert RaltperPolicy.from_env(plain).predict(obs)[0].shape == (2,)
