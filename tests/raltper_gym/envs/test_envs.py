"""Every registered environment: API conformance, determinism, identical worlds, rendering."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raltper_gym

ENV_IDS = sorted(raltper_gym.ENV_IDS)
CORE_IDS = ["RaltperLane-v0", "RaltperOpenArea-v0"]
INFO_KEYS = {"is_success", "collision", "cost", "clearance", "offroad"}


def _registered() -> list[str]:
    return [i for i in ENV_IDS if i in gym.registry]


@pytest.mark.parametrize("env_id", _registered())
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", _registered())
def test_sb3_check_env(env_id: str) -> None:
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id)
    sb3_env_checker.check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", _registered())
def test_flatten_observation(env_id: str) -> None:
    env = gym.wrappers.FlattenObservation(gym.make(env_id))
    obs, _ = env.reset(seed=1)
    assert obs.ndim == 1 and env.observation_space.contains(obs)
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)


def _rollout(env_id: str, seed: int, actions: np.ndarray, **kw: object) -> list[tuple]:
    env = gym.make(env_id, **kw)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            break
    env.close()
    return out


def _assert_same(a: object, b: object) -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys()
        for k in a:
            _assert_same(a[k], b[k])
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b


@pytest.mark.parametrize("env_id", CORE_IDS)
def test_determinism_same_seed_same_actions(env_id: str) -> None:
    rng = np.random.default_rng(3)
    env = gym.make(env_id)
    actions = rng.uniform(env.action_space.low, env.action_space.high, size=(60, 2)).astype(
        np.float32
    )
    a, b = _rollout(env_id, 7, actions), _rollout(env_id, 7, actions)
    assert len(a) == len(b)
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b, strict=True):
        _assert_same(oa, ob)
        assert ra == rb
        _assert_same(ia, ib)


def test_identical_worlds_whatever_the_actions() -> None:
    """One seed, two different action sequences: same pedestrian truth and same noise."""
    n = 40
    slow = np.tile(np.array([0.2, 0.0], dtype=np.float32), (n, 1))
    weave = np.column_stack([np.full(n, 1.0), 0.3 * np.sin(np.arange(n))]).astype(np.float32)
    a = _rollout("RaltperLane-v0", 11, slow)
    b = _rollout("RaltperLane-v0", 11, weave)
    steps = min(len(a), len(b))
    assert steps > 20
    for k in range(steps):
        ta, tb = a[k][2]["true_obstacles"], b[k][2]["true_obstacles"]
        np.testing.assert_array_equal(ta, tb)
        noise_a = a[k][0]["obstacles"] - ta.astype(np.float32)
        noise_b = b[k][0]["obstacles"] - tb.astype(np.float32)
        np.testing.assert_array_equal(noise_a, noise_b)
    # and the world differs between seeds
    c = _rollout("RaltperLane-v0", 12, slow)
    assert not np.array_equal(a[5][2]["true_obstacles"], c[5][2]["true_obstacles"])


def test_lane_noise_statistics_match_config() -> None:
    """Measurement noise has the configured σ; lateral wander is the documented AR(1)."""
    env = gym.make(
        "RaltperLane-v0", config={"max_steps": 2000, "lane_length": 2100.0, "goal_distance": 2000.0}
    )
    env.reset(seed=0)
    base = env.unwrapped
    world = base._world
    true = np.array([world.true(k) for k in range(2000)])[:, 0]
    meas = np.array([world.measured(k) for k in range(2000)])[:, 0]
    noise = meas - true
    assert np.std(noise) == pytest.approx(0.1, rel=0.1)
    lateral = true[200:, 1]
    beta, q = 0.3, 0.05
    assert np.mean(lateral) == pytest.approx(1.15, abs=0.02)
    assert np.std(lateral) == pytest.approx(q / math.sqrt(1 - (1 - beta) ** 2), rel=0.15)
    steps = np.diff(true[:, 0])
    assert np.mean(steps) == pytest.approx(0.1, abs=0.01)  # 1 m/s at dt = 0.1 s


@pytest.mark.parametrize("env_id", CORE_IDS)
def test_info_keys_and_types(env_id: str) -> None:
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    assert INFO_KEYS <= info.keys()
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert INFO_KEYS <= info.keys()
    assert isinstance(info["is_success"], bool) and isinstance(info["collision"], bool)
    assert info["cost"] in (0.0, 1.0) and info["clearance"] > 0


@pytest.mark.parametrize("env_id", _registered())
def test_reset_info_has_the_step_info_keys(env_id: str) -> None:
    """Every key of step's info is in reset's too, so that a logger built from the first info
    finds them all: the reward terms are 0.0 and the applied action zeros before any step
    (reset's info lacked ``reward_terms`` / ``applied_action``)."""
    env = gym.make(env_id)
    _, first = env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert set(info) <= set(first), set(info) - set(first)
    if "reward_terms" in info:
        assert first["reward_terms"].keys() == info["reward_terms"].keys()
        assert all(v == 0.0 for v in first["reward_terms"].values())
    if "applied_action" in info:
        assert np.array_equal(first["applied_action"], np.zeros(2))
        assert np.shape(first["applied_action"]) == np.shape(info["applied_action"])


@pytest.mark.parametrize("env_id", CORE_IDS)
def test_rendering_returns_nonblank_frame(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.unwrapped.set_render_overlay(plan=np.array([[2.0, 2.0, 0.0], [3.0, 2.5, 0.0]]))
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 100
    assert frame.std() > 10  # not blank: obstacles, ego and background differ
    env.close()


@pytest.mark.parametrize("env_id", CORE_IDS)
@pytest.mark.parametrize(
    "bad", [np.array([np.nan, 0.0]), np.array([np.inf, 0.0]), np.zeros(3), np.zeros((1, 2))]
)
def test_bad_action_raises_value_error(env_id: str, bad: np.ndarray) -> None:
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


@pytest.mark.parametrize(
    ("env_id", "config", "match"),
    [
        ("RaltperLane-v0", {"spead": 1.0}, "valid keys are"),
        ("RaltperLane-v0", {"process_noise_std": -0.1}, "process_noise_std"),
        ("RaltperLane-v0", {"measurement_noise_std": -1.0}, "measurement_noise_std"),
        ("RaltperLane-v0", {"lane_width": 1.9}, "lane_width"),
        ("RaltperLane-v0", {"goal_distance": 80.0}, "goal_distance"),
        ("RaltperLane-v0", {"pedestrian_y": 1.4}, "pedestrian_y"),
        ("RaltperLane-v0", {"alpha": 1.5}, "alpha"),
        ("RaltperOpenArea-v0", {"layout": "maze"}, "layout"),
        ("RaltperOpenArea-v0", {"dt": 0.0}, "dt"),
    ],
)
def test_bad_config_raises(env_id: str, config: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, config=config)


def test_api_example_config_alpha() -> None:
    env = gym.make("RaltperLane-v0", render_mode="rgb_array", config={"alpha": 0.05})
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(env.action_space.sample())
    assert env.unwrapped.config["alpha"] == 0.05


def test_random_layout_is_seeded_and_keeps_corridor_free() -> None:
    env = gym.make("RaltperOpenArea-v0", config={"layout": "random"})
    env.reset(seed=5)
    a = env.unwrapped.scenario
    env.reset(seed=5)
    b = env.unwrapped.scenario
    env.reset(seed=6)
    c = env.unwrapped.scenario
    assert len(a.static_obstacles) == 4
    for sa, sb in zip(a.static_obstacles, b.static_obstacles, strict=True):
        assert type(sa) is type(sb)
    assert a.extras == b.extras and a.extras != c.extras
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert not info["collision"]


def test_collision_and_offroad_end_the_episode() -> None:
    env = gym.make("RaltperLane-v0")
    env.reset(seed=0)
    for _ in range(50):  # turn into the kerb
        _, _, term, _, info = env.step(np.array([2.0, 0.5], dtype=np.float32))
        if term:
            break
    assert term and info["offroad"] and info["cost"] == 1.0
    env = gym.make(
        "RaltperLane-v0", config={"pedestrian_y": 0.0, "pedestrian_x": 4.0, "pedestrian_speed": 0.0}
    )
    env.reset(seed=0)
    for _ in range(50):  # drive straight into a standing pedestrian
        _, _, term, _, info = env.step(np.array([2.0, 0.0], dtype=np.float32))
        if term:
            break
    assert term and info["collision"] and info["clearance"] == 0.0 and info["cost"] == 1.0


def test_goal_reached_is_success() -> None:
    env = gym.make("RaltperLane-v0", config={"pedestrian_y": -1.1, "goal_distance": 3.0})
    env.reset(seed=0)
    for _ in range(30):
        _, r, term, _trunc, info = env.step(np.array([2.0, 0.0], dtype=np.float32))
        if term:
            break
    assert term and info["is_success"] and r > 5.0


def test_human_render_mode_steps_headless() -> None:
    """``render_mode="human"`` draws on every step; headless (Agg) it must not fail."""
    env = gym.make("RaltperLane-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(2):
        assert env.step(np.zeros(2, dtype=np.float32))[0]["ego"].shape == (3,)
    assert env.unwrapped._renderer is not None
    env.close()
    assert env.unwrapped._renderer is None
