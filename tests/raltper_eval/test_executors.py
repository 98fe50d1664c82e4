"""Executors agree: serial, process pool, a local Ray and a Ray cluster attached by address
give the same rows (up to the timing columns); tasks in flight stay bounded."""

from __future__ import annotations

import importlib.util
from typing import Any

import pytest

from raltper_eval import evaluate, executors
from raltper_eval.executors import max_in_flight, ray_head, run_tasks
from raltper_eval.rollout import EpisodeTask, row_differences

LANE, OPEN = "RaltperLane-v0", "RaltperOpenArea-v0"
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="no ray")


def test_serial_and_process_pool_give_identical_rows() -> None:
    kw: dict[str, Any] = {"episodes": 2, "seed": 10, "plots": False}
    kw.update(env_config={"max_steps": 15})
    names = ["astar", "random", "raltper"]
    serial = evaluate(LANE, names, backend="serial", **kw)
    pooled = evaluate(LANE, names, backend="process", workers=2, **kw)
    assert row_differences(serial.rows, pooled.rows) == {}
    assert [r["policy"] for r in serial.rows] == [r["policy"] for r in pooled.rows]  # sorted


def _seen(task: EpisodeTask) -> dict[str, Any]:
    """A task function for the in-flight test (module level: picklable)."""
    return {"policy": task.policy_name, "seed": task.seed}


def test_process_pool_keeps_a_bounded_window_in_flight(monkeypatch: pytest.MonkeyPatch) -> None:
    submitted: list[int] = []

    class Counting(executors.ProcessPoolExecutor):
        def submit(self, *args: Any, **kwargs: Any) -> Any:
            submitted.append(1)
            return super().submit(*args, **kwargs)

    monkeypatch.setattr(executors, "ProcessPoolExecutor", Counting)
    tasks = [EpisodeTask(LANE, "x", s) for s in range(25)]
    stream = run_tasks(tasks, "process", 2, fn=_seen)
    assert len(submitted) == max_in_flight(2) == 4  # a window of 2 × 2 workers, not all 25
    first = next(stream)
    assert len(submitted) <= 4 + 4  # refilled as rows come back
    rest = list(stream)
    assert sorted(r["seed"] for r in [first, *rest]) == list(range(25))
    assert len(submitted) == 25


@needs_ray
def test_ray_gives_the_serial_rows() -> None:
    import ray

    kw: dict[str, Any] = {"episodes": 2, "seed": 3, "plots": False}
    serial = evaluate(OPEN, ["astar", "random"], backend="serial", **kw)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = evaluate(OPEN, ["astar", "random"], backend="ray", workers=2, **kw)
    finally:
        ray.shutdown()
    assert row_differences(serial.rows, remote.rows) == {}


@needs_ray
def test_ray_attached_to_a_running_cluster_gives_the_process_rows(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import ray

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    kw: dict[str, Any] = {"episodes": 4, "seed": 0, "plots": False}
    kw.update(env_config={"max_steps": 30})
    pooled = evaluate(LANE, ["astar"], backend="process", workers=2, **kw)
    with ray_head(num_cpus=2) as address:
        attached = evaluate(LANE, ["astar"], backend="ray", address=address, **kw)
        assert not ray.is_initialized()  # evaluate detached again
    assert len(attached.rows) == 4
    assert row_differences(pooled.rows, attached.rows) == {}
