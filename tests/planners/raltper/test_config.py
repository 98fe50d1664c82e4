"""RaltperConfig: every field type-checked and bounded at construction, with the field named."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import RaltperConfig, RaltperPolicy
from planners.nmpc import NMPCConfig
from planners.raltper import MAX_HORIZON


@pytest.mark.parametrize(
    ("kwargs", "error", "names"),
    [
        ({"horizon": 2.5}, TypeError, "RaltperConfig.horizon must be an int"),
        ({"horizon": True}, TypeError, "RaltperConfig.horizon must be an int"),
        ({"alpha": "0.1"}, TypeError, "RaltperConfig.alpha must be a number"),
        ({"alpha": float("nan")}, ValueError, "RaltperConfig.alpha must be finite"),
        ({"tracker": "nope"}, ValueError, "RaltperConfig.tracker must be one of 'kf'"),
        ({"risk_bound": "box"}, ValueError, "RaltperConfig.risk_bound must be one of"),
        ({"budget_split": "even"}, ValueError, "RaltperConfig.budget_split must be one of"),
        ({"footprint": 3}, ValueError, "RaltperConfig.footprint must be one of"),
        ({"risk_aware": 1}, TypeError, "RaltperConfig.risk_aware must be True or False"),
        ({"margin": -0.1}, ValueError, "RaltperConfig.margin must be >= 0"),
        ({"risk_budget": 1.5}, ValueError, r"RaltperConfig.risk_budget must lie in \(0, 1\)"),
        ({"alpha": 0.0}, ValueError, r"RaltperConfig.alpha must lie in \(0, 1\)"),
        ({"tracker_options": [1]}, TypeError, "RaltperConfig.tracker_options must be a dict"),
        ({"nmpc": {"w_u": 1.0}}, TypeError, "RaltperConfig.nmpc must be a NMPCConfig"),
        ({"horizon": MAX_HORIZON + 1}, ValueError, f"in \\[1, {MAX_HORIZON}\\]"),
        ({"stall_progress_m": -0.3}, ValueError, "RaltperConfig.stall_progress_m must be >= 0"),
    ],
)
def test_bad_values_are_refused_naming_the_field(
    kwargs: dict[str, Any], error: type[Exception], names: str
) -> None:
    with pytest.raises(error, match=names):
        RaltperConfig(**kwargs)


def test_numpy_numbers_are_accepted() -> None:
    cfg = RaltperConfig(horizon=np.int64(12), alpha=np.float32(0.05))
    assert cfg.horizon == 12 and cfg.alpha == pytest.approx(0.05)


def test_from_dict_is_checked_and_nested() -> None:
    cfg = RaltperConfig.from_dict({"alpha": 0.05, "nmpc": {"w_goal": 0.1}})
    assert cfg.explicit_fields == {"alpha", "nmpc"} and cfg.nmpc.explicit_fields == {"w_goal"}
    assert isinstance(cfg.nmpc, NMPCConfig) and cfg.nmpc.w_goal == 0.1
    with pytest.raises(ValueError, match=r"unknown RaltperConfig setting.*'alpah'.*valid"):
        RaltperConfig.from_dict({"alpah": 0.1})
    with pytest.raises(ValueError, match=r"unknown RaltperConfig.nmpc setting.*'w'"):
        RaltperConfig.from_dict({"nmpc": {"w": 1}})
    with pytest.raises(TypeError, match="mapping"):
        RaltperConfig.from_dict([("alpha", 0.1)])  # type: ignore[arg-type]


def test_solves_slower_than_the_control_period_warn_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """The first five warm-started solves are the speed test: when their median CPU time
    exceeds the control period, one warning names the horizon. (The CPU clock is made slow
    here: a horizon long enough for this, e.g. 200 steps, takes ~0.3 s of CPU per warm
    solve and over 20 s to test.)"""
    import planners.raltper.planner as planner_module

    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env, RaltperConfig(horizon=7))
    obs, _ = env.reset(seed=0)
    policy.predict(obs)  # a cold solve: not part of the test
    monkeypatch.setattr(planner_module, "_TEST_SOLVES", {})  # problems are shared per process
    clock = {"t": 0.0}
    monkeypatch.setattr(planner_module.time, "process_time", lambda: clock["t"])
    orig = planner_module.NMPCProblem.solve

    def slow_solve(self: object, *a: object, **k: object) -> object:
        clock["t"] += 0.15  # each solve "takes" 0.15 s of CPU, more than dt = 0.1 s
        return orig(self, *a, **k)  # type: ignore[arg-type]

    monkeypatch.setattr(planner_module.NMPCProblem, "solve", slow_solve)
    with pytest.warns(RuntimeWarning, match="longer than the control period.*horizon 7"):
        for _ in range(8):
            action, _ = policy.predict(obs)
            obs, *_ = env.step(action)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        policy.predict(obs)  # once per problem


@pytest.mark.parametrize(
    ("settings", "names"),
    [
        ({"nmpc": {"horizon": 10}}, r"nmpc\.horizon=10 is set by the planner.*\.horizon"),
        ({"horizon": 12, "nmpc": {"horizon": 10}}, r"RaltperConfig\.horizon \(now 12\)"),
        ({"nmpc": {"n_ellipse_slots": 3}}, r"nmpc\.n_ellipse_slots=3 is set by the planner"),
        ({"nmpc": {"n_polygon_slots": 2}}, r"nmpc\.n_polygon_slots=2 is set by the planner"),
    ],
)
def test_nmpc_fields_the_planner_sets_are_refused(settings: dict[str, Any], names: str) -> None:
    """The planner builds the NLP with RaltperConfig.horizon, the env's dt and a slot per
    obstacle: an nmpc asking for another value had been silently ignored."""
    with pytest.raises(ValueError, match=names):
        RaltperConfig.from_dict(settings)


def test_nmpc_fields_the_planner_sets_round_trip_and_agree() -> None:
    cfg = RaltperConfig(horizon=12, nmpc=NMPCConfig(w_u=0.1))
    assert RaltperConfig.from_dict(cfg.to_dict()) == cfg  # to_dict writes nmpc's defaults
    assert RaltperConfig.from_dict({"horizon": 12, "nmpc": {"horizon": 12}}).horizon == 12


def test_an_nmpc_dt_other_than_the_envs_is_refused() -> None:
    env = gym.make("RaltperLane-v0")
    obs, _ = env.reset(seed=0)
    policy = RaltperPolicy.from_env(env, {"horizon": 5, "nmpc": {"dt": 0.2}})
    with pytest.raises(ValueError, match=r"nmpc\.dt=0\.2 is not used.*config\['dt'\]"):
        policy.predict(obs)
    policy = RaltperPolicy.from_env(env, {"horizon": 5, "nmpc": {"dt": 0.1}})  # the env's
    assert policy.predict(obs)[0].shape == (2,)
