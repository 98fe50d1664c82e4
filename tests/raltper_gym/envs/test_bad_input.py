"""Bad input at the env API is refused with a message that names it: config values of the
wrong type, non-real actions, unknown reset options; and what is accepted on purpose (an
oncoming pedestrian, high noise levels)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym
from raltper_gym.envs.lane import LaneEnv

ENV_IDS = sorted(raltper_gym.ENV_IDS)
VEHICLE_IDS = {"RaltperHighway-v0", "RaltperParking-v0"}


def _make(env_id: str, **kw: object) -> gym.Env:
    if env_id in VEHICLE_IDS:
        pytest.importorskip("highway_env")
    return gym.make(env_id, **kw)


# ------------------------------------------------------------------------------- the table rows
def test_a_string_for_a_number_names_the_key_and_type() -> None:
    with pytest.raises(TypeError, match=r"config\['dt'\] must be a number \(int or float\)"):
        gym.make("RaltperLane-v0", config={"dt": "fast"})


def test_a_fractional_max_steps_is_refused() -> None:
    with pytest.raises(TypeError, match=r"config\['max_steps'\] must be an integer"):
        gym.make("RaltperLane-v0", config={"max_steps": 2.5})
    with pytest.raises(TypeError, match=r"config\['max_steps'\]"):  # 3.0 too: write 3
        gym.make("RaltperLane-v0", config={"max_steps": 3.0})
    with pytest.raises(ValueError, match=r"config\['max_steps'\] must be >= 1"):
        gym.make("RaltperLane-v0", config={"max_steps": 0})
    assert (
        gym.make("RaltperLane-v0", config={"max_steps": np.int64(3)}).unwrapped.config["max_steps"]
        == 3
    )


def test_a_number_for_the_reward_mapping() -> None:
    with pytest.raises(TypeError, match=r"config\['reward'\] must be a mapping \(dict\) with keys"):
        gym.make("RaltperLane-v0", config={"reward": 5})
    with pytest.raises(TypeError, match=r"config\['reward'\]\['goal'\] must be a number"):
        gym.make("RaltperLane-v0", config={"reward": {"goal": "lots"}})


@pytest.mark.parametrize(
    "bad",
    [
        np.array([1.0 + 0.0j, 0.0]),
        np.array([True, False]),
        [True, False],
        np.array([0.5, 0.0], dtype=object),
        "go",
    ],
)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_non_real_actions_are_refused(env_id: str, bad: object) -> None:
    env = _make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be numeric"):
        env.step(bad)
    # ints are real numbers: accepted
    env.step(np.zeros(2, dtype=np.int64))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_reset_options_are_refused(env_id: str) -> None:
    env = _make(env_id)
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) 'bogus'.*accepts no options"):
        env.reset(options={"bogus": 1})
    with pytest.raises(TypeError, match="reset"):
        env.reset(options=[("bogus", 1)])  # type: ignore[arg-type]
    obs, _ = env.reset(seed=0, options={})  # empty and None are fine
    assert env.observation_space.contains(obs)
    env.reset(seed=0, options=None)
    env.close()


def test_negative_pedestrian_speed_is_an_oncoming_pedestrian() -> None:
    """Kept on purpose (documented): the pedestrian walks along -x, towards the ego."""
    assert "oncoming" in (LaneEnv.__doc__ or "")
    env = gym.make("RaltperLane-v0", config={"pedestrian_speed": -1.0})
    _, info = env.reset(seed=0)
    assert env.unwrapped.scenario.pedestrians[0].speed == -1.0
    x0 = float(info["true_obstacles"][0, 0])
    hit_at = None
    for k in range(1, 100):  # the ego stands still at the lane centre
        _, _, term, _, info = env.step(np.zeros(2, dtype=np.float32))
        if term:
            hit_at = k
            break
    assert hit_at is not None and info["collision"]
    dx = float(info["true_obstacles"][0, 0]) - x0
    assert dx / (hit_at * 0.1) == pytest.approx(-1.0, abs=0.1)  # -1 m/s on average
    assert 3.0 < hit_at * 0.1 < 5.0  # 6 m - 1.5 m (ego front) - 0.3 m (radius), ≈ 4.2 s


# ------------------------------------------------------------------------------- in general
@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("dt", True, r"config\['dt'\] must be a number"),
        ("dt", None, r"config\['dt'\] must be a number"),
        ("alpha", "0.1", r"config\['alpha'\] must be a number"),
        ("max_steps", "300", r"config\['max_steps'\] must be an integer"),
        ("max_steps", True, r"config\['max_steps'\] must be an integer"),
        ("reward", [1.0], r"config\['reward'\] must be a mapping"),
        ("observation", 8, r"config\['observation'\] must be a mapping"),
    ],
)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_wrong_types_on_every_env(env_id: str, key: str, value: object, match: str) -> None:
    if env_id in VEHICLE_IDS:
        pytest.importorskip("highway_env")
    if key not in _make(env_id).unwrapped.config:
        pytest.skip(f"{env_id} has no {key!r}")
    with pytest.raises(TypeError, match=match):
        gym.make(env_id, config={key: value})


@pytest.mark.parametrize(
    ("env_id", "config", "error", "match"),
    [
        ("RaltperLane-v0", {"observation": {"ranges": 4.0}}, TypeError, r"\['ranges'\].*integer"),
        ("RaltperLane-v0", {"observation": {"dynamic": 1}}, TypeError, r"\['dynamic'\].*bool"),
        ("RaltperLane-v0", {"pedestrian_speed": float("nan")}, ValueError, "pedestrian_speed"),
        ("RaltperLane-v0", {"pedestrian_x": math.inf}, ValueError, "pedestrian_x.*finite"),
        ("RaltperOpenArea-v0", {"layout": 1}, TypeError, r"\['layout'\] must be a string"),
        ("RaltperOpenArea-v0", {"n_random_obstacles": 2.0}, TypeError, "n_random_obstacles"),
        ("RaltperHighway-v0", {"success_on_survival": "yes"}, TypeError, "success_on_survival"),
        ("RaltperHighway-v0", {"speed_range": "fast"}, TypeError, r"speed_range.*list of numbers"),
        ("RaltperHighway-v0", {"speed_range": [0.0, "40"]}, TypeError, r"speed_range'\]\[1\]"),
        ("RaltperHighway-v0", {"highway_config": 3}, TypeError, "highway_config.*None or a map"),
        ("RaltperParking-v0", {"add_walls": 0}, TypeError, "add_walls.*bool"),
    ],
)
def test_wrong_types_by_key(env_id: str, config: dict, error: type, match: str) -> None:
    if env_id in VEHICLE_IDS:
        pytest.importorskip("highway_env")
    with pytest.raises(error, match=match):
        gym.make(env_id, config=config)


def test_right_types_are_normalised() -> None:
    env = gym.make(
        "RaltperLane-v0",
        config={"lane_width": 4, "dt": np.float32(0.05), "max_steps": np.int32(50)},
    )
    cfg = env.unwrapped.config
    assert type(cfg["lane_width"]) is float and cfg["lane_width"] == 4.0
    assert type(cfg["dt"]) is float and type(cfg["max_steps"]) is int
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


# ------------------------------------------------------------------------------- noise levels
#: envs with dynamic obstacles and their noise keys (measurement σ 0.25 m, process σ 0.1 m)
WALKER_NOISE = {"measurement_noise_std": 0.25, "process_noise_std": 0.1}
HIGH_NOISE = {
    **dict.fromkeys(
        (
            "RaltperLane-v0",
            "RaltperLaneCrowd-v0",
            "RaltperCrossing-v0",
            "RaltperLaneErratic-v0",
            "RaltperOpenAreaDynamic-v0",
        ),
        WALKER_NOISE,
    ),
    "RaltperHighway-v0": {"position_noise_std": 0.25},
}


@pytest.mark.parametrize("env_id", sorted(HIGH_NOISE))
def test_high_noise_levels_are_accepted(env_id: str) -> None:
    env = _make(
        env_id, config={**HIGH_NOISE[env_id], "observation": {"ranges": 8, "dynamic": True}}
    )
    obs, info = env.reset(seed=0)
    noise = []
    for _ in range(60):
        assert env.observation_space.contains(obs)
        mask = obs["obstacles_mask"].astype(bool)
        noise.append(obs["obstacles"][mask] - info["true_obstacles"][mask])
        obs, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        if term or trunc:
            break
    err = np.concatenate(noise)
    assert err.size and np.std(err) == pytest.approx(0.25, rel=0.35)
