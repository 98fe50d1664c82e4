"""Ctrl-C in a serial run stops it even where a solver swallows the KeyboardInterrupt.

CasADi catches the KeyboardInterrupt raised inside an IPOPT solve (it warns
"KeyboardInterruptException") and returns a failed solve: `raltper evaluate --backend serial`
then went on, the planner reseeded, and the run finished with exit 0 and a row (solves 21,
solver_failures 1) that the uninterrupted run does not have. These tests swallow the
interrupt the same way, without a solver.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import raltper_eval.rollout as rollout
from raltper_eval import evaluate, read_episodes
from raltper_eval.executors import run_tasks


@pytest.fixture(autouse=True)
def _default_sigint() -> Iterator[None]:
    """Python's own SIGINT handler for each test, whatever an earlier test in this process
    left (the full suite runs these tests after others in the same xdist worker)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _swallowed_ctrl_c() -> None:
    """A Ctrl-C caught where it lands, as CasADi catches it inside a solve."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
    except KeyboardInterrupt:
        pass


def test_the_serial_executor_stops_at_a_swallowed_ctrl_c() -> None:
    def task(n: int) -> dict[str, Any]:
        if n == 1:
            _swallowed_ctrl_c()
        return {"n": n}

    rows = []
    with pytest.raises(KeyboardInterrupt):
        for row in run_tasks([0, 1, 2], "serial", 1, fn=task):
            rows.append(row)
    assert rows == [{"n": 0}]  # the row of the interrupted task is not yielded
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


class _SwallowingPolicy:
    """A zero action each step; its third predict of seed 1 swallows a Ctrl-C."""

    def __init__(self, env: Any, seed: int) -> None:
        self.shape, self.seed, self.calls = env.action_space.shape, seed, 0

    def reset(self) -> None:
        self.calls = 0

    def predict(self, obs: Any, *args: Any) -> tuple[np.ndarray, None]:
        self.calls += 1
        if self.seed == 1 and self.calls == 3:
            _swallowed_ctrl_c()
        return np.zeros(self.shape), None


def test_evaluate_serial_is_interrupted_by_a_swallowed_ctrl_c(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def build(name: str, env: Any, config: Any, seed: int) -> _SwallowingPolicy:
        return _SwallowingPolicy(env, seed)

    monkeypatch.setattr(rollout, "build_policy", build)  # the episodes' policies, not the probe's
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        evaluate(
            "RaltperLane-v0",
            ["random"],
            episodes=3,
            seed=0,
            backend="serial",
            out=out,
            plots=False,
            env_config={"max_steps": 5},
        )
    assert [r["seed"] for r in read_episodes(out / "episodes.csv")] == [0]
    assert '"interrupted": true' in (out / "summary.json").read_text()


def test_a_ctrl_c_swallowed_in_the_probe_stops_before_the_first_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    evaluate_module = sys.modules["raltper_eval.evaluate"]  # the module, not the function

    def build(name: str, env: Any, config: Any, seed: int) -> _SwallowingPolicy:
        return _SwallowingPolicy(env, 1)

    def no_episode(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("an episode ran")

    monkeypatch.setattr(evaluate_module, "build_policy", build)
    monkeypatch.setattr(rollout, "run_episode", no_episode)
    monkeypatch.setattr(_SwallowingPolicy, "predict", _ctrl_c_predict)  # at its first call
    with pytest.raises(KeyboardInterrupt):
        evaluate("RaltperLane-v0", ["random"], episodes=1, backend="serial", plots=False)


def _ctrl_c_predict(self: Any, obs: Any, *args: Any) -> tuple[np.ndarray, None]:
    _swallowed_ctrl_c()
    return np.zeros(self.shape), None
