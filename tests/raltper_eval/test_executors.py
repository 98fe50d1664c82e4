"""Executors agree: serial, process pool, a local Ray and a Ray cluster attached by address
give the same rows (up to the timing columns); tasks in flight stay bounded."""

from __future__ import annotations

import importlib.util
from typing import Any

import pytest

from raltper_eval import evaluate, executors
from raltper_eval.executors import check_seed, max_in_flight, ray_head, run_tasks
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


class _FakeRay:
    """Just enough of Ray to see what the executor asks of it: the address it attaches to
    and how many tasks it keeps in flight."""

    def __init__(self) -> None:
        self.init_kwargs: dict[str, Any] = {}
        self.pending: set[int] = set()
        self.most_in_flight = 0
        self.values: dict[int, Any] = {}
        self.up = False

    def is_initialized(self) -> bool:
        return self.up

    def init(self, **kwargs: Any) -> None:
        self.init_kwargs, self.up = kwargs, True

    def shutdown(self) -> None:
        self.up = False

    def cluster_resources(self) -> dict[str, float]:
        return {"CPU": 3.0}

    def remote(self, num_cpus: int) -> Any:
        def wrap(fn: Any) -> Any:
            fake = self

            class Remote:
                def remote(self, task: Any) -> int:
                    ref = len(fake.values)
                    fake.values[ref] = fn(task)
                    fake.pending.add(ref)
                    fake.most_in_flight = max(fake.most_in_flight, len(fake.pending))
                    return ref

            return Remote()

        return wrap

    def wait(self, refs: list[int], num_returns: int) -> tuple[list[int], list[int]]:
        return refs[:1], refs[1:]

    def get(self, ref: int) -> Any:
        self.pending.discard(ref)
        return self.values[ref]

    def cancel(self, ref: int, force: bool) -> None:
        self.pending.discard(ref)


def test_ray_attaches_to_ray_address_and_keeps_twice_the_cluster_cpus_in_flight(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import sys

    fake = _FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    monkeypatch.setenv("RAY_ADDRESS", "head.example:6379")
    tasks = [EpisodeTask(LANE, "x", s) for s in range(20)]
    rows = list(run_tasks(tasks, "ray", 1, fn=_seen))
    assert fake.init_kwargs["address"] == "head.example:6379" and "num_cpus" not in fake.init_kwargs
    assert sorted(r["seed"] for r in rows) == list(range(20))
    assert fake.most_in_flight == max_in_flight(3) == 6  # 2 × the cluster's 3 CPUs
    assert not fake.up  # the executor attached, so it detached again
    fake2 = _FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake2)
    list(run_tasks(tasks[:2], "ray", 1, address="other:1", fn=_seen))
    assert fake2.init_kwargs["address"] == "other:1"  # --address wins over RAY_ADDRESS
    monkeypatch.delenv("RAY_ADDRESS")
    fake3 = _FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake3)
    list(run_tasks(tasks[:2], "ray", 2, fn=_seen))
    assert "address" not in fake3.init_kwargs and fake3.init_kwargs["num_cpus"] == 2  # local


def test_check_seed_takes_non_negative_integers_only() -> None:
    import numpy as np

    assert check_seed(0) == 0 and check_seed(np.int64(7)) == 7
    assert type(check_seed(np.int64(7))) is int
    for bad in (1.5, "3", True, None):
        with pytest.raises(TypeError, match="--seed must be an integer"):
            check_seed(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="--seed must be >= 0"):
        check_seed(-1)
    with pytest.raises(ValueError, match="--seed must be >= 0"):
        evaluate("RaltperLane-v0", ["random"], episodes=1, seed=-2)
