"""Executors: run :func:`~raltper_eval.rollout.run_task` for many tasks; yield rows.

``serial`` runs in this process, in task order. ``process`` is a
``concurrent.futures.ProcessPoolExecutor`` (``fork`` on Linux). ``ray`` (extra ``[ray]``)
attaches to a running cluster when given an address (``auto``, ``HOST:PORT``,
``ray://HOST:10001``, or ``RAY_ADDRESS`` in the environment) and otherwise starts a local
one with ``workers`` CPUs. ``process`` and ``ray`` keep a bounded number of tasks in flight
(:func:`max_in_flight`: twice the workers or the cluster's CPUs), so a 100,000-episode sweep
neither floods the scheduler nor holds every pending future; they yield rows in completion
order (match rows by ``policy`` and ``seed``). A task whose worker died yields an error row.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import operator
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from raltper_eval.rollout import check_interrupt, error_row, run_task, watch_interrupts

__all__ = [
    "BACKENDS",
    "check_seed",
    "check_workers",
    "connect_ray",
    "free_port",
    "max_in_flight",
    "ray_head",
    "require_ray",
    "run_tasks",
]

#: executors :func:`run_tasks` accepts
BACKENDS = ("serial", "process", "ray")
#: tasks in flight per worker (or per cluster CPU): enough to keep every worker busy
IN_FLIGHT_PER_WORKER = 2


def _integer(value: Any, flag: str, least: int, why: str = "") -> int:
    """``value`` as an int >= ``least``: ``TypeError`` unless an integer (ints and numpy
    integers; not a bool, a float or a string), ``ValueError`` below ``least``; the message
    names ``flag`` (and ``why``)."""
    try:
        n = operator.index(value)
    except TypeError:
        n = None
    if n is None or isinstance(value, bool):
        raise TypeError(f"{flag} must be an integer, got {value!r}")
    if n < least:
        raise ValueError(f"{flag} must be >= {least}{why}, got {n}")
    return n


def check_count(value: Any, flag: str) -> int:
    """``value`` as a count, an int >= 1 (``True`` is not a count); the message names
    ``flag``."""
    return _integer(value, flag, 1)


def check_workers(workers: int | None) -> int:
    """``workers`` (:func:`check_count`), or the number of cores when ``None``."""
    if workers is None:
        return max(1, os.cpu_count() or 1)
    return check_count(workers, "--workers")


def check_seed(seed: int) -> int:
    """The first seed of a run as an int; ``TypeError`` unless an integer, ``ValueError``
    below 0 (Gymnasium seeds are non-negative)."""
    return _integer(seed, "--seed", 0, " (Gymnasium seeds are non-negative)")


def max_in_flight(cpus: float) -> int:
    """How many tasks an executor keeps submitted at once for ``cpus`` workers."""
    return max(1, IN_FLIGHT_PER_WORKER * int(max(1.0, cpus)))


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")


def _mp_context() -> Any:
    """``fork`` on Linux (workers inherit the imports and the built NLPs; scripts need no
    ``if __name__ == "__main__"`` guard), else the platform's default start method."""
    if sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context()


TaskFn = Callable[[Any], dict[str, Any]]
ErrorFn = Callable[[Any, BaseException], dict[str, Any]]


def _serial(tasks: Sequence[Any], fn: TaskFn) -> Iterator[dict[str, Any]]:
    """The tasks in this process, in order. A Ctrl-C that a solver swallowed during a task
    (:func:`~raltper_eval.rollout.watch_interrupts`) raises ``KeyboardInterrupt`` instead of
    yielding that task's row: the interruption stops the run and leaves no row it changed."""
    with watch_interrupts():
        for task in tasks:
            row = fn(task)
            check_interrupt()
            yield row


def _process(
    tasks: Sequence[Any], workers: int, fn: TaskFn, on_error: ErrorFn
) -> Iterator[dict[str, Any]]:
    """Start the pool and submit the first window now (the pool forks all its workers at the
    first submit, before any thread of the caller's progress display could start); the
    iterator submits the rest as rows come back."""
    n = max(1, min(workers, len(tasks)))
    ex = ProcessPoolExecutor(max_workers=n, mp_context=_mp_context(), initializer=_init_worker)
    queue = iter(tasks)
    window = max_in_flight(n)
    futures: dict[Future[dict[str, Any]], Any] = {}

    def submit(count: int) -> None:
        for task in queue:
            futures[ex.submit(fn, task)] = task
            count -= 1
            if count <= 0:
                return

    try:
        submit(window)
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise

    def drain() -> Iterator[dict[str, Any]]:
        try:
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = futures.pop(fut)
                    try:
                        yield fut.result()
                    except Exception as err:  # a worker died (BrokenProcessPool, pickling, ...)
                        yield on_error(task, err)
                submit(window - len(futures))
        finally:
            ex.shutdown(wait=False, cancel_futures=True)

    return drain()


def require_ray() -> Any:
    """Import Ray, or raise an ``ImportError`` naming the extra."""
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            "the ray backend needs Ray: pip install 'raltper-gym[ray]' (or use --backend process)"
        ) from err
    return ray


#: what every Ray worker gets in its environment
RAY_ENV_VARS = {"OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def connect_ray(address: str | None, workers: int) -> tuple[Any, bool]:
    """``ray``, connected; and whether this call started it (and so must shut it down).

    An ``address`` (or ``RAY_ADDRESS``) attaches to that cluster; without one, a local
    cluster with ``workers`` CPUs is started. An already initialised Ray is used as it is.
    """
    ray = require_ray()
    if ray.is_initialized():
        return ray, False
    address = address or os.environ.get("RAY_ADDRESS") or None
    kwargs: dict[str, Any] = {
        "log_to_driver": False,
        "runtime_env": {"env_vars": dict(RAY_ENV_VARS)},
    }
    if address:
        try:
            ray.init(address=address, **kwargs)
        except Exception as err:
            raise ConnectionError(
                f"cannot attach to the Ray cluster at {address!r} ({' '.join(str(err).split())})"
                "; start one with `ray start --head --port=6379` or drop --address"
            ) from err
    else:
        ray.init(num_cpus=workers, include_dashboard=False, **kwargs)
    return ray, True


def _ray(
    tasks: Sequence[Any], workers: int, address: str | None, fn: TaskFn, on_error: ErrorFn
) -> Iterator[dict[str, Any]]:
    ray, started = connect_ray(address, workers)
    cpus = float(ray.cluster_resources().get("CPU", workers))
    window = max_in_flight(cpus)
    remote = ray.remote(num_cpus=1)(fn)
    queue = iter(tasks)
    pending: dict[Any, Any] = {}

    def submit(count: int) -> None:
        for task in queue:
            pending[remote.remote(task)] = task
            count -= 1
            if count <= 0:
                return

    def drain() -> Iterator[dict[str, Any]]:
        try:
            submit(window)
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                ref = done[0]
                task = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as err:  # the worker died
                    row = on_error(task, err)
                submit(window - len(pending))
                yield row
        finally:
            for ref in pending:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            if started:
                ray.shutdown()

    return drain()


def run_tasks(
    tasks: Sequence[Any],
    backend: str = "serial",
    workers: int | None = None,
    *,
    address: str | None = None,
    fn: TaskFn | None = None,
    on_error: ErrorFn | None = None,
) -> Iterator[dict[str, Any]]:
    """Run ``fn`` (default :func:`~raltper_eval.rollout.run_task`) for every task; yields rows
    as episodes finish. ``address`` is the Ray cluster to attach to (``ray`` only);
    ``on_error(task, err)`` is the row of a task whose worker died (default
    :func:`~raltper_eval.rollout.error_row`, for :class:`EpisodeTask`)."""
    n = check_workers(workers)
    task_fn = fn or run_task
    error_fn = on_error or error_row
    if backend == "serial":
        return _serial(tasks, task_fn)
    if backend == "process":
        return _process(tasks, n, task_fn, error_fn)
    if backend == "ray":
        require_ray()  # fail here, before the first row, with the install hint
        return _ray(tasks, n, address, task_fn, error_fn)
    raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")


def free_port() -> int:
    """A TCP port that is free on this machine now."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def ray_head(
    num_cpus: int = 2, port: int | None = None, temp_dir: str | None = None
) -> Iterator[str]:
    """A one-node Ray cluster for the duration of a ``with`` block; yields its address.

    Runs ``ray start --head --block`` (the ``ray`` next to this Python) in a process group
    of its own, and ends exactly that group at the end (never ``ray stop``, which would end
    every Ray on the machine). Workers get this process's ``PYTHONPATH``. For tests and
    benchmarks; a real cluster is started with ``ray start`` on each node (README).
    """
    import shutil
    import signal
    import subprocess
    import tempfile
    import time

    exe = Path(sys.executable).with_name("ray")
    ray_bin = str(exe) if exe.exists() else shutil.which("ray")
    if ray_bin is None:
        raise ImportError("the ray command is missing: pip install 'raltper-gym[ray]'")
    port = port or free_port()
    tmp = temp_dir or tempfile.mkdtemp(prefix="raltper-ray-", dir="/tmp")
    env = dict(os.environ, **RAY_ENV_VARS)
    env.pop("RAY_ADDRESS", None)
    cmd = [ray_bin, "start", "--head", "--block", f"--port={port}", f"--num-cpus={num_cpus}"]
    cmd += ["--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}"]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    address = f"127.0.0.1:{port}"
    try:
        _wait_for_port(port, proc, timeout_s=120.0)
        time.sleep(1.0)  # the raylet registers with the GCS shortly after the port opens
        yield address
    finally:
        for sig, wait_s in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 10.0)):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, sig)
            try:
                proc.wait(timeout=wait_s)
                break
            except subprocess.TimeoutExpired:
                continue
        _end_group(proc.pid)
        if temp_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)


def _wait_for_port(port: int, proc: Any, timeout_s: float) -> None:
    import socket
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ray start exited with status {proc.returncode}")
        with socket.socket() as s, contextlib.suppress(OSError):
            s.settimeout(0.5)
            s.connect(("127.0.0.1", port))
            return
        time.sleep(0.5)
    raise TimeoutError(f"the Ray head did not open port {port} within {timeout_s:.0f} s")


def _end_group(pgid: int) -> None:
    """SIGKILL whatever is left of the process group ``pgid`` (ours), until it is empty."""
    import signal
    import time

    for _ in range(50):
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            return
        time.sleep(0.1)
