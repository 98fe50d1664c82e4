"""Presets as layered defaults, resolved in one place (:mod:`planners.raltper.resolve`).

The matrix test: every MPC policy name on every registered env id plans with the same
resolved configuration as ``raltper`` except its defining fields, whether built by class or
by ``make_policy``, with and without user overrides.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym
from planners import MPC_POLICIES, RaltperConfig, RaltperPolicy, make_policy
from planners.nmpc import NMPCConfig
from planners.presets import HIGHWAY_STEERING_MAX, PRESETS, CentreBicycle

ENV_IDS = sorted(raltper_gym.ENV_IDS)


def _make(env_id: str) -> gym.Env[Any, Any]:
    if env_id in ("RaltperHighway-v0", "RaltperParking-v0"):
        pytest.importorskip("highway_env")
    return gym.make(env_id)


@pytest.fixture(scope="module", params=ENV_IDS)
def env(request: pytest.FixtureRequest) -> Any:
    e = _make(request.param)
    yield e
    e.close()


def test_every_env_declares_a_known_preset(env: gym.Env[Any, Any]) -> None:
    assert env.unwrapped.planner_preset in PRESETS  # type: ignore[attr-defined]


@pytest.mark.parametrize("user", [None, {"alpha": 0.05, "horizon": 12, "nmpc": {"w_u": 0.1}}])
def test_every_mpc_policy_is_the_resolved_config_with_only_its_fields(
    env: gym.Env[Any, Any], user: dict[str, Any] | None
) -> None:
    reference = make_policy("raltper", env, config=user)
    for name, cls in MPC_POLICIES.items():
        by_name = make_policy(name, env, config=user)
        by_class = cls.from_env(env, None if user is None else RaltperConfig.from_dict(user))
        expected = reference.config.replace(**cls.policy_defaults, **cls.defining_fields)
        assert by_name.config == expected, name
        assert by_class.config == expected, name
        assert by_name.model == reference.model, name
        assert type(by_name) is cls
    if user is not None:
        assert reference.config.alpha == 0.05 and reference.config.horizon == 12
        assert reference.config.nmpc.w_u == 0.1


def test_disk_baseline_is_a_disk_on_every_env(env: gym.Env[Any, Any]) -> None:
    assert make_policy("disk", env).config.footprint == "disk"


def test_user_override_layers_on_the_parking_preset() -> None:
    env = _make("RaltperParking-v0")
    try:
        preset = RaltperPolicy.from_env(env)
        mine = RaltperPolicy.from_env(env, RaltperConfig(alpha=0.05))
        assert mine.config == preset.config.replace(alpha=0.05)
        assert mine.config.horizon == 20 and mine.config.reference == "path"
        assert mine.config.astar.allow_reverse
        assert isinstance(mine.model, CentreBicycle)
        # an empty override is the preset; a dict means the same as the dataclass
        assert RaltperPolicy.from_env(env, RaltperConfig()).config == preset.config
        assert RaltperPolicy.from_env(env, {"alpha": 0.05}).config == mine.config
        # a nested override keeps the preset's other nested fields
        nested = RaltperPolicy.from_env(env, RaltperConfig(nmpc=NMPCConfig(w_u=0.2)))
        assert nested.config.nmpc == preset.config.nmpc.replace(w_u=0.2)
        # the Hybrid A* circle is at least highway-env's centre turning circle (5.59 m)
        assert preset.config.astar.min_turn_radius >= 5.59
    finally:
        env.close()


def test_highway_preset_local_target_and_capped_steering() -> None:
    env = _make("RaltperHighway-v0")
    try:
        policy = RaltperPolicy.from_env(env)
        assert policy.config.local_target_distance == 30.0 and policy.config.tracker == "ekf"
        assert policy.model.delta_max == pytest.approx(HIGHWAY_STEERING_MAX)  # type: ignore[attr-defined]
        assert env.unwrapped.model.delta_max > HIGHWAY_STEERING_MAX  # type: ignore[attr-defined]
    finally:
        env.close()


@pytest.mark.parametrize("tracker", ["kf", "ukf", "imm"])
def test_another_tracker_on_the_highway_drops_the_presets_tracker_options(tracker: str) -> None:
    """The highway preset's tracker options are its CTRV EKF's keywords: with another tracker
    they made every first ``predict`` fail (``calibrate --env RaltperHighway-v0`` with the
    default ``--tracker kf`` wrote an error into every row)."""
    env = _make("RaltperHighway-v0")
    try:
        ekf = RaltperPolicy.from_env(env, {"tracker_options": {"speed_std": 0.3}})
        assert ekf.config.tracker_options["speed_std"] == 0.3  # merged key by key
        assert ekf.config.tracker_options["heading_std"] == 5e-4  # the preset's others
        policy = RaltperPolicy.from_env(env, {"tracker": tracker})
        assert policy.config.tracker == tracker and policy.config.tracker_options == {}
        obs, _ = env.reset(seed=0)
        for k in range(3):
            action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
            obs, *_ = env.step(action)
        assert policy.last_info[0]["solve_ms"] > 0
    finally:
        env.close()


def test_paper_envs_plan_with_the_defaults_and_the_env_alpha() -> None:
    env = gym.make("RaltperLane-v0", config={"alpha": 0.05})
    assert RaltperPolicy.from_env(env).config == RaltperConfig(alpha=0.05)
    assert make_policy("raltper", env).config == RaltperConfig(alpha=0.05)


def test_a_user_setting_against_a_defining_field_is_refused() -> None:
    env = gym.make("RaltperLane-v0")
    with pytest.raises(ValueError, match="footprint"):
        make_policy("disk", env, config={"footprint": "polygon"})
    with pytest.raises(ValueError, match="unknown policy setting"):
        make_policy("raltper", env, config={"horizn": 20})


def test_explicit_fields_and_dataclasses_replace() -> None:
    cfg = RaltperConfig(alpha=0.05)
    assert cfg.explicit_fields == {"alpha"}
    assert cfg.replace(horizon=10).explicit_fields == {"alpha", "horizon"}
    # dataclasses.replace passes every field to the constructor: all count as set
    assert dataclasses.replace(cfg, horizon=10).explicit_fields == {
        f.name for f in dataclasses.fields(RaltperConfig)
    }


def test_every_preset_is_a_valid_config() -> None:
    for name, p in PRESETS.items():
        cfg = RaltperConfig.from_dict(dict(p.settings), where=name)
        assert cfg.explicit_fields == set(p.settings)
