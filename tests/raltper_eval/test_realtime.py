"""Compute-aware timing semantics, checked with a policy whose compute time we control."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

import raltper_eval.rollout as rollout
from raltper_eval.realtime import ComputeModel, latency_steps
from raltper_eval.rollout import run_episode

LANE = "RaltperLane-v0"


class _Counter:
    """Drives straight ahead at 0.1 m/s × (its call number): the applied speed of each step
    tells which call's action it is. Reports ``iterations`` when given some."""

    def __init__(self, iterations: int | None = None, sleep_s: float = 0.0) -> None:
        self.calls = 0
        self.iterations = iterations
        self.sleep_s = sleep_s
        self.last_info: list[dict[str, Any]] = [{}]

    def reset(self) -> None:
        self.calls = 0

    def predict(self, obs: Any, state: Any = None, start: Any = None, det: bool = True) -> Any:
        self.calls += 1
        if self.sleep_s:
            time.sleep(self.sleep_s)
        self.last_info = [{} if self.iterations is None else {"iterations": self.iterations}]
        return np.array([0.1 * self.calls, 0.0], dtype=np.float32), state


def _applied_calls(realtime: str | None, monkeypatch: pytest.MonkeyPatch, **kw: Any) -> Any:
    """Run 10 lane steps with :class:`_Counter`; per step, the call whose action was applied
    (0: the initial zero action)."""
    monkeypatch.setattr(rollout, "make_policy", lambda name, env, **_: _Counter(**kw))
    row = run_episode(LANE, "fake", 0, {"max_steps": 10}, realtime=realtime)
    assert row["status"] == "ok", row["error"]
    speed = np.diff(row["trajectory"]["poses"][:, 0]) / 0.1  # θ = 0, ω = 0: Δx = v dt
    return np.round(speed / 0.1).astype(int).tolist(), row


def test_without_realtime_every_action_applies_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls, row = _applied_calls(None, monkeypatch)
    assert calls == list(range(1, 11))
    assert (row["policy_calls"], row["busy_steps"], row["deadline_misses"]) == (10, 0, 0)
    assert row["compute_model"] == ""


def test_fixed_zero_compute_is_the_plain_rollout(monkeypatch: pytest.MonkeyPatch) -> None:
    calls, row = _applied_calls("fixed:0", monkeypatch)
    assert calls == list(range(1, 11)) and row["compute_model"] == "fixed:0"


def test_compute_within_one_period_lands_on_the_next_step(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for model in ("fixed:30", "fixed:100"):  # 0 < c <= dt = 100 ms: one step of latency
        calls, row = _applied_calls(model, monkeypatch)
        assert calls == [0, *range(1, 10)], model  # call k's action acts on step k
        assert (row["policy_calls"], row["busy_steps"], row["deadline_misses"]) == (10, 0, 0)


def test_a_deadline_miss_holds_the_last_action(monkeypatch: pytest.MonkeyPatch) -> None:
    # 250 ms = 3 steps: asked on steps 0, 3, 6, 9; each action acts 3 steps later
    calls, row = _applied_calls("fixed:250", monkeypatch)
    assert calls == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3]
    assert (row["policy_calls"], row["busy_steps"], row["deadline_misses"]) == (4, 6, 4)


def test_per_iteration_charges_the_work_done(monkeypatch: pytest.MonkeyPatch) -> None:
    # 3 iterations × 50 ms = 150 ms: 2 steps (a miss); asked on steps 0, 2, 4, 6, 8
    calls, row = _applied_calls("per-iteration:50", monkeypatch, iterations=3)
    assert calls == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]
    assert (row["policy_calls"], row["deadline_misses"]) == (5, 5)
    # a policy that reports no iterations is charged nothing
    calls, _ = _applied_calls("per-iteration:50", monkeypatch)
    assert calls == list(range(1, 11))


def test_measured_charges_the_wall_time_of_predict(monkeypatch: pytest.MonkeyPatch) -> None:
    calls, row = _applied_calls("measured", monkeypatch, sleep_s=0.12)  # > dt: each one misses
    assert row["deadline_misses"] == row["policy_calls"] >= 1
    assert row["policy_calls"] <= 5 and row["busy_steps"] >= 5  # at least 2 steps per call
    assert calls[:2] == [0, 0]


def test_compute_model_parsing_and_latency() -> None:
    assert ComputeModel.parse("fixed:40") == ComputeModel("fixed", 40.0)
    assert str(ComputeModel.parse("per-iteration:0.5")) == "per-iteration:0.5"
    assert ComputeModel.parse("measured").deterministic is False
    for bad in ("fixed", "fixed:x", "slow:3", "measured:3", "fixed:-2"):
        with pytest.raises(ValueError, match="compute-model"):
            ComputeModel.parse(bad)
    assert [latency_steps(c, 0.1) for c in (0, 1, 100, 100.0001, 200, 201)] == [0, 1, 1, 2, 2, 3]
