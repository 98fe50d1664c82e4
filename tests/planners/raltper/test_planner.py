"""RALTPER as a policy: closed loops, the constraints hold, bad input, SB3 compatibility."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import DiskPolicy, RaltperConfig, RaltperPolicy
from planners.baselines import PathFollowerPolicy
from raltper_gym.geometry import Ellipse, distance


def _episode(policy: RaltperPolicy, env: gym.Env, seed: int, max_steps: int = 400) -> dict:
    obs, info = env.reset(seed=seed)
    policy.reset()
    poses, peds, infos, plans = [obs["ego"].copy()], [], [], []
    for _ in range(max_steps):
        action, _ = policy.predict(obs, deterministic=True)
        plans.append(policy.last_info[0])
        obs, _, term, trunc, info = env.step(action)
        poses.append(obs["ego"].copy())
        peds.append(info["true_obstacles"].copy())
        infos.append(info)
        if term or trunc:
            break
    xy = np.array(poses)[:, :2]
    return {
        "info": info,
        "poses": np.array(poses),
        "peds": peds,
        "infos": infos,
        "plans": plans,
        "path_length": float(np.sum(np.hypot(*np.diff(xy, axis=0).T))),
        "min_clearance": min(i["clearance"] for i in infos),
    }


def _assert_plan_constraints(policy: RaltperPolicy, diag: dict, scenario) -> int:
    """Exact distance from every planned footprint to every risk ellipse ≥ d_min − 1e-3."""
    checked = 0
    if not diag["success"]:
        return 0
    plan = diag["plan"]
    means, covs = diag["predictions"]["means"], diag["predictions"]["covs"]
    for i in range(means.shape[0]):
        for k in range(means.shape[1]):
            ego = scenario.footprint.transformed(plan[k + 1, :3])
            region = Ellipse(means[i, k], diag["kappa"] ** 2 * covs[i, k] + 1e-12 * np.eye(2))
            assert distance(ego, region) >= diag["d_min"][i] - 1e-3
            checked += 1
    for k in range(1, plan.shape[0]):
        ego = scenario.footprint.transformed(plan[k, :3])
        for shape in scenario.static_obstacles:
            assert distance(ego, shape) >= policy.config.static_margin - 1e-3
        corners = ego.vertices
        assert np.all(corners @ scenario.drivable.A.T <= scenario.drivable.b + 1e-3)
    return checked


def test_constraints_hold_on_solved_lane_plans() -> None:
    env = gym.make("RaltperLane-v0", config={"max_steps": 90})
    policy = RaltperPolicy.from_env(env, RaltperConfig(alpha=0.1))
    ep = _episode(policy, env, seed=3)
    sc = env.unwrapped.scenario
    checked = sum(_assert_plan_constraints(policy, d, sc) for d in ep["plans"])
    assert checked > 2000  # 30 steps × ~90 cycles of one pedestrian
    d = ep["plans"][10]
    assert d["kappa"] == pytest.approx(math.sqrt(-2 * math.log(0.1)))
    assert d["d_min"][0] == pytest.approx(0.3 + policy.config.margin)
    n = policy.config.horizon
    assert d["plan"].shape == (n + 1, 3) and d["controls"].shape == (n, 2)
    assert d["predictions"]["means"].shape == (1, n, 2)
    assert d["predictions"]["covs"].shape == (1, n, 2, 2)


def test_constraints_hold_on_solved_open_area_plans() -> None:
    env = gym.make("RaltperOpenArea-v0", config={"max_steps": 40})
    policy = RaltperPolicy.from_env(env)
    ep = _episode(policy, env, seed=0)
    sc = env.unwrapped.scenario
    for d in ep["plans"]:
        _assert_plan_constraints(policy, d, sc)
    assert sum(d["success"] for d in ep["plans"]) >= 0.9 * len(ep["plans"])


def test_halfspace_bound_uses_normal_quantile() -> None:
    env = gym.make("RaltperLane-v0", config={"max_steps": 3})
    policy = RaltperPolicy.from_env(env, RaltperConfig(alpha=0.05, risk_bound="halfspace"))
    obs, _ = env.reset(seed=0)
    policy.predict(obs)
    assert policy.last_info[0]["kappa"] == pytest.approx(1.6448536, abs=1e-6)


@pytest.mark.parametrize(
    "kwargs", [{"alpha": 0.0}, {"alpha": 1.0}, {"alpha": -0.2}, {"horizon": 0}, {"horizon": -3}]
)
def test_bad_config_raises(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        RaltperConfig(**kwargs)


def test_nan_obstacle_measurement_is_a_dropout() -> None:
    """A non-finite obstacle measurement mid-episode is "not observed this step": the track is
    predicted through it, the obstacle stays constrained, and the dropout is counted."""
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    bad = {k: v.copy() for k, v in obs.items()}
    bad["obstacles"][0, 0] = np.nan
    action, _ = policy.predict(bad)
    diag = policy.last_info[0]
    assert np.all(np.isfinite(action)) and diag["dropouts"] == 1
    assert diag["predictions"]["means"].shape[0] == 1  # still constrained
    assert policy.stats()[0]["dropouts"] == 1
    obs, *_ = env.step(action)
    policy.predict(obs)
    assert policy.last_info[0]["dropouts"] == 0 and policy.stats()[0]["dropouts"] == 1


def test_nan_ego_and_flattened_observations_raise() -> None:
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    bad = {k: v.copy() for k, v in obs.items()}
    bad["ego"][1] = np.nan
    with pytest.raises(ValueError, match="ego"):
        policy.predict(bad)
    with pytest.raises(TypeError, match="Dict observation"):
        policy.predict(np.zeros(9))  # type: ignore[arg-type]


def test_infeasible_start_brakes_and_reports() -> None:
    """Ego starts inside the (standing) pedestrian: no crash, a braking fallback."""
    env = gym.make(
        "RaltperLane-v0",
        config={"pedestrian_x": 1.0, "pedestrian_y": 0.0, "pedestrian_speed": 0.0},
    )
    policy = RaltperPolicy.from_env(env)
    obs, info = env.reset(seed=0)
    assert info["collision"]
    action, _ = policy.predict(obs)
    diag = policy.last_info[0]
    assert diag["fallback"] and diag["status"] == "fallback" and diag["fallback_kind"] == "brake"
    # the soft NLP is feasible by construction; no plan meets the constraints: slack > 0
    assert not diag["success"] and diag["slack"] > 0.0
    np.testing.assert_allclose(action, [0.0, 0.0])
    assert policy.stats()[0]["fallbacks"] == 1


def test_sb3_evaluate_policy_runs_unchanged() -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = gym.make("RaltperLane-v0", config={"max_steps": 25})
    policy = RaltperPolicy.from_env(env)
    mean, std = evaluate_policy(policy, env, n_eval_episodes=2)  # type: ignore[arg-type]
    assert np.isfinite(mean) and np.isfinite(std)

    venv = DummyVecEnv(
        [lambda: gym.make("RaltperLane-v0", config={"max_steps": 25}) for _ in range(2)]
    )
    vpolicy = RaltperPolicy.from_env(venv)
    rewards, lengths = evaluate_policy(
        vpolicy,  # type: ignore[arg-type]
        venv,
        n_eval_episodes=4,
        return_episode_rewards=True,
    )
    assert len(rewards) == 4 and all(n >= 1 for n in lengths)  # type: ignore[arg-type]
    assert len(vpolicy.last_info) == 2 and all("solve_ms" in d for d in vpolicy.last_info)


def test_new_episode_detected_without_episode_start() -> None:
    env = gym.make("RaltperOpenArea-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    obs, _ = env.reset(seed=0)  # the caller resets without telling the policy
    policy.predict(obs)
    assert policy.stats()[0]["replans"] == 2  # a fresh Hybrid A* search for the new episode


@pytest.mark.parametrize("make", [RaltperPolicy.from_env, PathFollowerPolicy.from_env])
def test_new_episode_ending_near_its_start_is_detected_without_episode_start(
    make: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    # an episode cut short near the start: the next starts where it ended (no pose jump), so
    # the policies used to keep the previous episode's map (here another random layout)
    env = gym.make("RaltperOpenArea-v0", config={"layout": "random", "max_steps": 2})
    policy = make(env)
    searched: list[object] = []  # the scenario each path search read
    if isinstance(policy, PathFollowerPolicy):
        real = policy._plan

        def spy(i: int, pose: np.ndarray) -> np.ndarray:
            searched.append(env.unwrapped.scenario)
            return real(i, pose)

        monkeypatch.setattr(policy, "_plan", spy)
    maps = []
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        maps.append(env.unwrapped.scenario)
        done = False
        while not done:
            action, _ = policy.predict(obs)  # no episode_start, as in a plain Gymnasium loop
            if isinstance(policy, RaltperPolicy):
                assert policy.planners[0] is not None
                assert policy.planners[0].scenario is env.unwrapped.scenario
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    assert [str(o) for o in maps[0].static_obstacles] != [str(o) for o in maps[1].static_obstacles]
    if isinstance(policy, PathFollowerPolicy):  # one search per episode, on its own map
        assert searched == maps


# ------------------------------------------------------------------------ closed loops (slow)
@pytest.mark.slow
def test_lane_paper_setting_seeds_0_to_9() -> None:
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env, RaltperConfig(alpha=0.1))  # default horizon: 30
    clearances = []
    for seed in range(10):
        ep = _episode(policy, env, seed)
        info = ep["info"]
        assert info["is_success"], f"seed {seed}: {info}"
        assert not any(i["collision"] for i in ep["infos"])
        assert not any(i["offroad"] for i in ep["infos"])
        ped_x = ep["peds"][-1][0, 0]
        assert ep["poses"][-1, 0] > ped_x + 1.5 + 0.3, f"seed {seed}: did not overtake"
        clearances.append(ep["min_clearance"])
    print("lane min clearance per seed (m):", np.round(clearances, 3))
    assert min(clearances) > 0.0


@pytest.mark.slow
def test_open_area_passes_the_gap_and_beats_the_disk() -> None:
    env = gym.make("RaltperOpenArea-v0")
    ours = _episode(RaltperPolicy.from_env(env), env, seed=0)
    disk = _episode(DiskPolicy.from_env(env), env, seed=0)
    assert ours["info"]["is_success"] and not any(i["collision"] for i in ours["infos"])
    gap_centre = np.array([7.0, 5.0])
    assert np.min(np.hypot(*(ours["poses"][:, :2] - gap_centre).T)) < 0.6  # through the gap
    assert disk["info"]["is_success"]
    assert np.min(np.hypot(*(disk["poses"][:, :2] - gap_centre).T)) > 1.0  # detours
    assert ours["path_length"] < disk["path_length"]
    print(f"path length: raltper {ours['path_length']:.2f} m, disk {disk['path_length']:.2f} m")
