"""The evaluation harness behind ``raltper evaluate``, ``raltper demo`` and ``raltper bench``.

Identical rollouts: every policy of one :func:`evaluate` call runs the seeds ``S, S+1, …,
S+N−1``, each episode in a fresh env and a fresh policy (:func:`run_episode`, the one task
function every executor runs). Executors: ``serial``, ``process`` (a
``concurrent.futures.ProcessPoolExecutor``, one worker per core by default) and ``ray``
(extra ``[ray]``). For the same seeds they give the same episode rows, up to the timing
columns (:data:`TIMING_COLUMNS`) and up to the planners' wall-clock budgets (IPOPT's
``max_cpu_time``, the Hybrid A* ``time_budget_s``): a solve cut short on a loaded machine can
change an episode.

    from planners.evaluation import evaluate
    result = evaluate("RaltperLane-v0", ["raltper", "nominal"], episodes=10, seed=0,
                      out="runs/lane")
    result.summary["policies"]["raltper"]["collision_rate"]

``out`` receives ``episodes.csv`` (one row per policy and episode, appended and flushed as
each episode finishes, so an interrupted run keeps what it finished), ``summary.json`` (the
keys of API.md, plus a few more), and PNG plots. An α sweep (``alpha_values``) adds
``sweep.csv``, ``sweep.json`` and ``sweep_*.png``.
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import inspect
import io
import json
import math
import multiprocessing
import os
import sys
import time
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import IO, Any

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401  (registers the env ids)
from planners.raltper import RaltperConfig
from planners.registry import POLICY_NAMES, make_policy
from raltper_gym.metrics import clopper_pearson, episode_metrics

__all__ = [
    "BACKENDS",
    "CSV_COLUMNS",
    "TIMING_COLUMNS",
    "EvaluationResult",
    "evaluate",
    "run_bench",
    "run_demo",
    "run_episode",
    "run_evaluate",
    "summarize",
]

#: executors :func:`evaluate` accepts
BACKENDS = ("serial", "process", "ray")
#: policies built on the RALTPER NMPC (they report solver statistics)
MPC_POLICIES = ("raltper", "raltper-halfspace", "disk", "nominal")
#: MPC policies whose constraints depend on α (the ones an α sweep varies)
RISK_POLICIES = ("raltper", "raltper-halfspace", "disk")
#: the policies ``raltper demo`` compares (plus the shipped ``ppo`` where it exists)
DEMO_POLICIES = ("raltper", "disk", "nominal", "astar")
DEMO_ENVS = ("RaltperLane-v0", "RaltperOpenArea-v0")
#: where ``raltper bench`` looks for ``env_speed.py`` and ``nmpc_speed.py`` (source checkout)
BENCHMARK_DIR = Path(__file__).resolve().parents[1] / "benchmarks"

#: columns of ``episodes.csv``, in order
CSV_COLUMNS = (
    "env",
    "policy",
    "policy_name",
    "seed",
    "alpha",
    "status",
    "error",
    "success",
    "collision",
    "offroad",
    "cost",
    "time_to_goal_s",
    "duration_s",
    "path_length_m",
    "min_clearance_m",
    "mean_abs_jerk",
    "lane_departures",
    "steps",
    "terminated",
    "truncated",
    "return",
    "kappa",
    "solves",
    "solver_failures",
    "fallbacks",
    "stalls",
    "replans",
    "iterations_mean",
    "solver_statuses",
    "solve_ms_p50",
    "solve_ms_p95",
    "solve_ms_max",
    "wall_s",
)
#: columns that measure time on the machine, so differ between runs of the same seeds
TIMING_COLUMNS = ("solve_ms_p50", "solve_ms_p95", "solve_ms_max", "wall_s")


# ------------------------------------------------------------------------------ one episode
def _mpc_config(policy_kwargs: Mapping[str, Any] | None) -> RaltperConfig | None:
    """A :class:`RaltperConfig` from plain keywords (nested ``nmpc`` / ``astar`` as dicts)."""
    if not policy_kwargs:
        return None
    base = RaltperConfig()
    valid = {f.name for f in fields(RaltperConfig)}
    unknown = sorted(set(policy_kwargs) - valid)
    if unknown:
        raise ValueError(
            f"unknown policy setting(s) {', '.join(map(repr, unknown))}; valid RaltperConfig "
            f"fields are: {', '.join(sorted(valid))}"
        )
    kw = dict(policy_kwargs)
    for nested in ("nmpc", "astar"):
        value = kw.get(nested)
        if isinstance(value, Mapping):
            sub = getattr(base, nested)
            sub_valid = {f.name for f in fields(sub)}
            bad = sorted(set(value) - sub_valid)
            if bad:
                raise ValueError(
                    f"unknown {nested} setting(s) {', '.join(map(repr, bad))}; valid: "
                    f"{', '.join(sorted(sub_valid))}"
                )
            kw[nested] = replace(sub, **value)
    return replace(base, **kw)


def _make_env(env_id: str, env_config: Mapping[str, Any] | None, **kwargs: Any) -> gym.Env:
    if env_config:
        kwargs["config"] = dict(env_config)
        if "max_steps" in env_config:
            kwargs["max_episode_steps"] = int(env_config["max_steps"])
    return gym.make(env_id, **kwargs)


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _percentile(values: Sequence[float] | np.ndarray, q: float) -> float:
    a = np.asarray(values, dtype=float)
    return float(np.percentile(a, q)) if a.size else math.nan


def run_episode(
    env_id: str,
    policy_name: str,
    seed: int,
    env_config: Mapping[str, Any] | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
    *,
    label: str | None = None,
    keep_trajectory: bool = True,
) -> dict[str, Any]:
    """Roll out ``policy_name`` on a fresh ``env_id`` reset with ``seed``; one result row.

    Args:
        env_id: a registered id, e.g. ``"RaltperLane-v0"``.
        policy_name: a name :func:`planners.make_policy` takes (``raltper``, ``astar``,
            ``ppo:PATH``, …).
        seed: the episode's seed (``env.reset(seed=seed)``; also seeds ``random``).
        env_config: the env's ``config=`` (checked merge); ``max_steps`` also sets the
            TimeLimit.
        policy_kwargs: :class:`~planners.RaltperConfig` fields for the MPC policies, e.g.
            ``{"alpha": 0.05, "nmpc": {"max_cpu_time": 1.0}}``; ignored by the others.
        label: the row's ``policy`` column (default ``policy_name``), e.g. ``raltper@alpha=0.05``.
        keep_trajectory: add ``row["trajectory"]`` (not a CSV column) with ``poses``
            ``(T+1, 3)``, ``time`` ``(T,)`` s, ``clearance`` ``(T,)`` m, ``solve_ms``
            ``(T,)`` (empty for non-MPC policies) and ``obstacles`` (true centres, ``(T, n, 2)``).

    Whatever the policy raises during the episode (an ``Exception``) is recorded in the
    row (``status = "error"``, ``error`` = the message) with the metrics of the steps done;
    it does not propagate, so a sweep goes on. ``KeyboardInterrupt`` does propagate.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "env": env_id,
        "policy": label or policy_name,
        "policy_name": policy_name,
        "seed": int(seed),
        "alpha": math.nan,
        "status": "ok",
        "error": "",
    }
    infos: list[dict[str, Any]] = []
    actions: list[np.ndarray] = []
    poses: list[np.ndarray] = []
    solve_ms: list[float] = []
    iterations: list[int] = []
    statuses: Counter[str] = Counter()
    terminated = truncated = False
    ret = 0.0
    dt = 0.1
    kappa = math.nan
    policy: Any = None
    env: gym.Env | None = None
    try:
        env = _make_env(env_id, env_config)
        base = env.unwrapped
        dt = float(getattr(base, "dt", dt))
        config = dict(policy_kwargs) if policy_kwargs and policy_name in MPC_POLICIES else None
        policy = make_policy(policy_name, env, config=config, seed=int(seed))
        is_mpc = callable(getattr(policy, "stats", None))
        if policy_name in RISK_POLICIES:
            row["alpha"] = float(policy.config.alpha)  # resolved: the user's, else the env's
        space = env.action_space
        low = np.asarray(getattr(space, "low", -np.inf), dtype=float)
        high = np.asarray(getattr(space, "high", np.inf), dtype=float)
        obs, _ = env.reset(seed=int(seed))
        policy.reset()
        poses.append(np.asarray(obs["ego"], dtype=float).copy())
        start = np.ones(1, dtype=bool)
        while not (terminated or truncated):
            action, _ = policy.predict(obs, None, start, True)
            start = np.zeros(1, dtype=bool)
            if is_mpc:
                info0 = policy.last_info[0]
                statuses[str(info0.get("solver_status", info0.get("status", "?")))] += 1
                solve_ms.append(float(info0.get("solve_ms", math.nan)))
                iterations.append(int(info0.get("iterations", -1)))
                if math.isnan(kappa):
                    kappa = float(info0.get("kappa", math.nan))
            obs, reward, terminated, truncated, info = env.step(action)
            actions.append(np.clip(np.asarray(action, dtype=float), low, high))
            infos.append(info)
            poses.append(np.asarray(obs["ego"], dtype=float).copy())
            ret += float(reward)
    except Exception as err:
        row["status"] = "error"
        row["error"] = _one_line(err)
    finally:
        if env is not None:
            with contextlib.suppress(Exception):
                env.close()

    m = episode_metrics(infos, actions, dt, poses=poses if poses else None)
    row.update(m.as_dict())
    stats: dict[str, int] = {}
    if policy is not None and callable(getattr(policy, "stats", None)):
        with contextlib.suppress(Exception):
            stats = dict(policy.stats()[0])
    row.update(
        {
            "terminated": bool(terminated),
            "truncated": bool(truncated),
            "return": ret,
            "kappa": kappa,
            "solves": int(stats.get("solves", 0)),
            "solver_failures": int(stats.get("failures", 0)),
            "fallbacks": int(stats.get("fallbacks", 0)),
            "stalls": int(stats.get("stalls", 0)),
            "replans": int(stats.get("replans", 0)),
            "iterations_mean": float(np.mean(iterations)) if iterations else math.nan,
            "solver_statuses": json.dumps(dict(sorted(statuses.items()))),
            "solve_ms_p50": _percentile(solve_ms, 50),
            "solve_ms_p95": _percentile(solve_ms, 95),
            "solve_ms_max": float(np.max(solve_ms)) if solve_ms else math.nan,
            "wall_s": time.perf_counter() - t0,
        }
    )
    if keep_trajectory:
        obstacles = [np.asarray(i.get("true_obstacles", np.zeros((0, 2))), float) for i in infos]
        row["trajectory"] = {
            "poses": np.array(poses, dtype=float) if poses else np.zeros((0, 3)),
            "time": np.array([float(i.get("time", (k + 1) * dt)) for k, i in enumerate(infos)]),
            "clearance": np.array([float(i.get("clearance", math.inf)) for i in infos]),
            "solve_ms": np.array(solve_ms, dtype=float),
            "obstacles": np.array(obstacles) if obstacles else np.zeros((0, 0, 2)),
        }
    return row


# ------------------------------------------------------------------------------ executors
@dataclass(frozen=True)
class EpisodeTask:
    """The arguments of one :func:`run_episode` call (picklable, for every executor)."""

    env_id: str
    policy_name: str
    seed: int
    env_config: Mapping[str, Any] | None = None
    policy_kwargs: Mapping[str, Any] | None = None
    label: str | None = None
    keep_trajectory: bool = True

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`run_episode`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _error_row(task: EpisodeTask, err: BaseException) -> dict[str, Any]:
    """The row of a task whose worker died (the task function itself never raises)."""
    row: dict[str, Any] = dict.fromkeys(CSV_COLUMNS, math.nan)
    row.update(
        env=task.env_id,
        policy=task.label or task.policy_name,
        policy_name=task.policy_name,
        seed=task.seed,
        status="error",
        error=_one_line(err),
        success=False,
        collision=False,
        offroad=False,
        solver_statuses="{}",
    )
    row.update(dict.fromkeys(("steps", "lane_departures", "solves", "solver_failures"), 0))
    row.update(dict.fromkeys(("fallbacks", "stalls", "replans"), 0))
    return row


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")


def _run_serial(tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]:
    for task in tasks:
        yield run_episode(**task.kwargs())  # looked up at call time (tests patch it)


def _mp_context() -> Any:
    """``fork`` on Linux (workers inherit the imports and the built NLPs; scripts need no
    ``if __name__ == "__main__"`` guard), else the platform's default start method."""
    if sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context()


def _run_process(tasks: Sequence[EpisodeTask], workers: int) -> Iterator[dict[str, Any]]:
    """Start the pool and submit every task now (so that the workers are forked before any
    progress-bar thread starts); the returned iterator yields rows as they finish."""
    n = max(1, min(workers, len(tasks)))
    ex = ProcessPoolExecutor(max_workers=n, mp_context=_mp_context(), initializer=_init_worker)
    futures: dict[Future[dict[str, Any]], EpisodeTask] = {}
    try:
        for task in tasks:
            futures[ex.submit(run_episode, **task.kwargs())] = task
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    return _drain(ex, futures)


def _drain(
    ex: ProcessPoolExecutor, futures: dict[Future[dict[str, Any]], EpisodeTask]
) -> Iterator[dict[str, Any]]:
    try:
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as err:  # a worker died (BrokenProcessPool, pickling, ...)
                yield _error_row(futures[fut], err)
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def _require_ray() -> Any:
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            "the ray backend needs Ray: pip install 'raltper-gym[ray]' (or use --backend process)"
        ) from err
    return ray


def _run_ray(tasks: Sequence[EpisodeTask], workers: int) -> Iterator[dict[str, Any]]:
    ray = _require_ray()
    started = False
    if not ray.is_initialized():
        ray.init(
            num_cpus=workers,
            include_dashboard=False,
            log_to_driver=False,
            runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}},
        )
        started = True
    remote = ray.remote(num_cpus=1)(run_episode)
    pending = {remote.remote(**task.kwargs()): task for task in tasks}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            ref = done[0]
            task = pending.pop(ref)
            try:
                yield ray.get(ref)
            except Exception as err:  # the worker died
                yield _error_row(task, err)
    finally:
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def run_tasks(
    tasks: Sequence[EpisodeTask], backend: str = "serial", workers: int | None = None
) -> Iterator[dict[str, Any]]:
    """Run :func:`run_episode` for every task; yields rows as episodes finish.

    ``serial`` yields in task order; ``process`` and ``ray`` in completion order (match rows
    by ``policy`` and ``seed``).
    """
    n = _workers(workers)
    if backend == "serial":
        return _run_serial(tasks)
    if backend == "process":
        return _run_process(tasks, n)
    if backend == "ray":
        _require_ray()  # fail here, before the first row, with the install hint
        return _run_ray(tasks, n)
    raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")


def _workers(workers: int | None) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if int(workers) < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    return int(workers)


# ------------------------------------------------------------------------------ validation
def check_policy_name(name: str, env_id: str) -> None:
    """Raise ``ValueError`` / ``FileNotFoundError`` / ``ImportError`` for a policy that
    :func:`planners.make_policy` could not build, before any episode runs."""
    if name in POLICY_NAMES and name not in ("ppo", "sac"):
        return
    algo, sep, path = name.partition(":")
    if algo in ("ppo", "sac") and (path or not sep):
        from planners.rl import _require_sb3, pretrained_path

        model = Path(path) if path else pretrained_path(algo, env_id)  # raises if not shipped
        if not model.exists() and not model.with_suffix(".zip").exists():
            raise FileNotFoundError(
                f"model file not found: {model}; train one with `raltper train --algo {algo} "
                f"--env {env_id} --timesteps 200000 --seed 0 --out {algo}.zip`"
            )
        _require_sb3()
        return
    raise ValueError(
        f"unknown policy {name!r}; choose from {', '.join(POLICY_NAMES)}, or ppo:PATH / sac:PATH"
    )


def _check_env(env_id: str, env_config: Mapping[str, Any] | None) -> None:
    if env_id not in gym.registry:
        known = ", ".join(sorted(i for i in gym.registry if i.startswith("Raltper")))
        raise ValueError(f"unknown env id {env_id!r}; known ids: {known}")
    _make_env(env_id, env_config).close()  # unknown config keys raise ValueError here


# ------------------------------------------------------------------------------ aggregation
def _finite(values: Sequence[Any]) -> np.ndarray:
    a = np.array([float(v) for v in values], dtype=float)
    return a[np.isfinite(a)]


def _mean(values: Sequence[Any]) -> float:
    a = _finite(values)
    return float(a.mean()) if a.size else math.nan


def _policy_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    n_success = sum(bool(r["success"]) for r in rows)
    n_collision = sum(bool(r["collision"]) for r in rows)
    n_offroad = sum(bool(r["offroad"]) for r in rows)
    ok = [r for r in rows if r["status"] == "ok"]
    wins = [r for r in rows if r["success"]]
    mpc = rows[0]["policy_name"] in MPC_POLICIES if rows else False
    solve = [r["trajectory"]["solve_ms"] for r in rows if "trajectory" in r]
    pooled = np.concatenate(solve) if solve else np.zeros(0)
    if pooled.size:
        p50, p95, pmax = _percentile(pooled, 50), _percentile(pooled, 95), float(pooled.max())
    else:  # rows read back without trajectories: per-episode values
        med = _finite([r["solve_ms_p50"] for r in rows])
        p50 = float(np.median(med)) if med.size else math.nan
        p95 = float(np.max(_finite([r["solve_ms_p95"] for r in rows]), initial=math.nan))
        pmax = float(np.max(_finite([r["solve_ms_max"] for r in rows]), initial=math.nan))
    statuses: Counter[str] = Counter()
    for r in rows:
        statuses.update(json.loads(r.get("solver_statuses") or "{}"))
    clear = _finite([r["min_clearance_m"] for r in ok])
    return {
        "success_rate": n_success / n if n else math.nan,
        "collision_rate": n_collision / n if n else math.nan,
        "collision_rate_ci95": list(clopper_pearson(n_collision, n)),
        "mean_time_s": _mean([r["time_to_goal_s"] for r in wins]),
        "min_clearance_m": float(clear.min()) if clear.size else math.nan,
        "mean_path_length_m": _mean([r["path_length_m"] for r in wins]),
        "mean_abs_jerk": _mean([r["mean_abs_jerk"] for r in ok]),
        "solve_ms_p50": p50 if mpc else math.nan,
        "solve_ms_p95": p95 if mpc else math.nan,
        "solver_failures": int(sum(int(r["solver_failures"] or 0) for r in rows if mpc)),
        # extras beyond API.md
        "n": n,
        "errors": n - len(ok),
        "success_rate_ci95": list(clopper_pearson(n_success, n)),
        "offroad_rate": n_offroad / n if n else math.nan,
        "offroad_rate_ci95": list(clopper_pearson(n_offroad, n)),
        "mean_min_clearance_m": float(clear.mean()) if clear.size else math.nan,
        "mean_cost": _mean([r["cost"] for r in ok]),
        "solve_ms_max": pmax if mpc else math.nan,
        "fallbacks": int(sum(int(r["fallbacks"] or 0) for r in rows if mpc)),
        "stalls": int(sum(int(r["stalls"] or 0) for r in rows if mpc)),
        "solver_statuses": dict(sorted(statuses.items())),
        "policy_name": rows[0]["policy_name"] if rows else "",
        "alpha": _mean([r["alpha"] for r in rows]),
    }


def summarize(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per-policy summary (keyed by the ``policy`` column, in order of first appearance).

    Rates are over all episodes, an episode that raised counting as neither a success nor a
    collision; ``*_ci95`` are 95 % Clopper–Pearson intervals. ``mean_time_s`` and
    ``mean_path_length_m`` average the successful episodes; ``min_clearance_m`` is the
    smallest clearance of any episode (m), ``mean_min_clearance_m`` the mean of the
    per-episode minima; ``solve_ms_p50/p95`` pool every solve of every episode (ms).
    """
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(str(r["policy"]), []).append(r)
    return {name: _policy_summary(g) for name, g in groups.items()}


def _jsonable(x: Any) -> Any:
    """NaN and ±inf -> None (JSON has neither); numpy scalars -> Python."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if is_dataclass(x) and not isinstance(x, type):
        return _jsonable(asdict(x))
    return x


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    path.write_text(json.dumps(_jsonable(data), indent=2) + "\n")


class _CsvRows:
    """``episodes.csv`` written one flushed row at a time."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self._file: IO[str] = path.open("w", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=list(columns), extrasaction="ignore")
        self._writer.writeheader()
        self._file.flush()

    def write(self, row: Mapping[str, Any]) -> None:
        self._writer.writerow({k: _csv_value(v) for k, v in row.items() if k != "trajectory"})
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def _csv_value(v: Any) -> Any:
    if isinstance(v, float | np.floating):
        return repr(float(v))  # full precision; nan and inf read back with float()
    return v


def read_episodes(path: str | Path) -> list[dict[str, Any]]:
    """Read ``episodes.csv`` back, with numbers and booleans typed as :func:`run_episode`."""
    text_cols = {"env", "policy", "policy_name", "status", "error", "solver_statuses"}
    bool_cols = {"success", "collision", "offroad", "terminated", "truncated"}
    int_cols = {"seed", "steps", "lane_departures", "solves", "solver_failures", "fallbacks"}
    int_cols |= {"stalls", "replans"}
    out = []
    with Path(path).open(newline="") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = {}
            for k, v in raw.items():
                if k in text_cols:
                    row[k] = v
                elif k in bool_cols:
                    row[k] = v == "True"
                elif k in int_cols:
                    row[k] = int(float(v)) if v not in ("", "nan") else 0
                else:
                    row[k] = float(v) if v != "" else math.nan
            out.append(row)
    return out


# ------------------------------------------------------------------------------ evaluate
@dataclass
class EvaluationResult:
    """What :func:`evaluate` computed and wrote."""

    env_id: str
    rows: list[dict[str, Any]]  #: one per policy and episode, in task order
    summary: dict[str, Any]  #: the content of ``summary.json``
    sweep: dict[str, Any] | None  #: the content of ``sweep.json`` (α sweep only)
    out: Path | None  #: the output folder, if any
    wall_s: float  #: wall time of the whole call (s)
    files: list[Path]  #: files written


def _label(name: str, alpha: float | None) -> str:
    return name if alpha is None else f"{name}@alpha={alpha:g}"


def _make_tasks(
    env_id: str,
    policies: Sequence[str],
    seeds: Sequence[int],
    env_config: Mapping[str, Any] | None,
    policy_kwargs: Mapping[str, Any] | None,
    alpha_values: Sequence[float] | None,
) -> list[EpisodeTask]:
    runs: list[tuple[str, float | None]] = []
    for name in policies:
        if alpha_values and name in RISK_POLICIES:
            runs.extend((name, a) for a in alpha_values)
        else:
            runs.append((name, None))
    tasks = []
    for seed in seeds:  # seed-major: long MPC episodes spread over the workers early
        for name, alpha in runs:
            kw = dict(policy_kwargs or {})
            if alpha is not None:
                kw["alpha"] = float(alpha)
            tasks.append(
                EpisodeTask(
                    env_id, name, int(seed), env_config, kw or None, _label(name, alpha), True
                )
            )
    return tasks


def evaluate(
    env_id: str,
    policies: Sequence[str],
    episodes: int = 10,
    seed: int = 0,
    workers: int | None = None,
    backend: str | None = None,
    out: str | Path | None = None,
    alpha_values: Sequence[float] | None = None,
    *,
    env_config: Mapping[str, Any] | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
    plot_seed: int | None = None,
    plots: bool = True,
    progress: bool = True,
    console: Any = None,
) -> EvaluationResult:
    """Identical rollouts of ``policies`` on ``env_id``: seeds ``seed … seed+episodes−1``.

    Args:
        env_id: registered environment id.
        policies: policy names (:data:`planners.POLICY_NAMES`, ``ppo:PATH``, ``sac:PATH``).
        episodes: seeds per policy.
        seed: the first seed.
        workers: processes for ``process`` / CPUs for ``ray`` (default: ``os.cpu_count()``).
        backend: ``serial``, ``process`` or ``ray``; default ``process`` when there are
            several workers and episodes, else ``serial``.
        out: folder for ``episodes.csv``, ``summary.json`` and the plots; ``None`` writes
            nothing and only prints the table.
        alpha_values: an α sweep: the risk-aware MPC policies among ``policies`` (``raltper``,
            ``raltper-halfspace``, ``disk``) run at each α (labels ``raltper@alpha=0.05``);
            the others run once, as α-independent references. Adds ``sweep.csv``,
            ``sweep.json`` and ``sweep_*.png``.
        env_config: the env's ``config=`` for every episode.
        policy_kwargs: :class:`~planners.RaltperConfig` fields for the MPC policies.
        plot_seed: the seed whose trajectories are drawn (default ``seed``).
        plots: save the PNG plots (needs ``out``).
        progress: show a progress bar (on stderr).
        console: a ``rich.console.Console`` for the table (default: stdout).

    Raises ``ValueError`` (unknown policy, env id or config key, bad numbers),
    ``FileNotFoundError`` (a missing model file) and ``ImportError`` (a missing extra)
    before any episode runs. ``KeyboardInterrupt`` stops the run; ``episodes.csv`` keeps
    every finished episode and ``summary.json`` summarizes them (with ``"interrupted": true``).
    """

    t0 = time.perf_counter()
    console = console or _console()
    policies = list(policies)
    if not policies:
        raise ValueError("give at least one policy, e.g. --policy raltper")
    dup = sorted({p for p in policies if policies.count(p) > 1})
    if dup:
        raise ValueError(f"policy {dup[0]!r} is given twice; give each policy once")
    if int(episodes) < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    _check_env(env_id, env_config)
    for name in policies:
        check_policy_name(name, env_id)
    _mpc_config(policy_kwargs)  # unknown settings fail now
    alphas = _check_alphas(alpha_values, policies) if alpha_values else None
    seeds = list(range(int(seed), int(seed) + int(episodes)))
    plot_seed = seeds[0] if plot_seed is None else int(plot_seed)
    if plot_seed not in seeds:
        raise ValueError(f"--plot-seed must be one of the seeds {seeds[0]}..{seeds[-1]}")
    n_workers = _workers(workers)
    tasks = _make_tasks(env_id, policies, seeds, env_config, policy_kwargs, alphas)
    if backend is None:
        backend = "process" if n_workers > 1 and len(tasks) > 1 else "serial"
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        _require_ray()

    out_dir = Path(out) if out is not None else None
    files: list[Path] = []
    writer: _CsvRows | None = None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        writer = _CsvRows(out_dir / "episodes.csv", CSV_COLUMNS)
        files.append(writer.path)
    header = {"env": env_id, "seed": int(seed), "episodes": int(episodes)}
    rows: list[dict[str, Any]] = []
    try:
        _collect(tasks, backend, n_workers, writer, progress, env_id, rows)
    except KeyboardInterrupt:
        if out_dir is not None:
            done = _sorted_rows(rows, tasks)
            summary = {**header, "policies": summarize(done), "interrupted": True}
            _write_json(out_dir / "summary.json", summary)
        raise
    finally:
        if writer is not None:
            writer.close()
    rows = _sorted_rows(rows, tasks)
    summary = {**header, "policies": summarize(rows)}
    wall = time.perf_counter() - t0
    title = f"{env_id}: {episodes} episodes from seed {seed} ({backend}, {wall:.0f} s)"
    print_table(summary, console=console, title=title)
    errors = [r for r in rows if r["status"] != "ok"]
    if errors:
        first = errors[0]
        print(
            f"warning: {len(errors)} episode(s) raised, e.g. {first['policy']} seed "
            f"{first['seed']}: {first['error']}",
            file=sys.stderr,
        )
    sweep = _sweep_summary(rows, header, alphas) if alphas else None
    if sweep is not None:
        print_sweep_table(sweep, console=console)
    if out_dir is not None:
        _write_json(out_dir / "summary.json", summary)
        files.append(out_dir / "summary.json")
        if sweep is not None:
            files += _write_sweep(out_dir, sweep)
        if plots:
            files += save_plots(out_dir, env_id, rows, plot_seed, env_config, sweep)
    return EvaluationResult(env_id, rows, summary, sweep, out_dir, time.perf_counter() - t0, files)


def _collect(
    tasks: Sequence[EpisodeTask],
    backend: str,
    workers: int,
    writer: _CsvRows | None,
    progress: bool,
    env_id: str,
    rows: list[dict[str, Any]],
) -> None:
    """Run the tasks, appending each finished row to ``rows`` and to the CSV."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        disable=not progress,
        transient=False,
    )
    stream = run_tasks(tasks, backend, workers)  # before the bar's thread starts (fork)
    with bar:
        job = bar.add_task(f"{env_id} [{backend}]", total=len(tasks))
        try:
            for row in stream:
                rows.append(row)
                if writer is not None:
                    writer.write(row)
                bar.update(job, advance=1, description=f"{env_id}: {row['policy']} {row['seed']}")
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()


def _sorted_rows(rows: Sequence[dict[str, Any]], tasks: Sequence[EpisodeTask]) -> list[dict]:
    order = {(t.label or t.policy_name, t.seed): i for i, t in enumerate(tasks)}
    return sorted(rows, key=lambda r: order.get((r["policy"], r["seed"]), len(order)))


# ------------------------------------------------------------------------------ tables
def _console() -> Any:
    """A rich console on stdout; 150 columns wide when stdout is not a terminal (logs)."""
    from rich.console import Console

    console = Console()
    return console if console.is_terminal else Console(width=150)


def _fmt(x: Any, digits: int = 2) -> str:
    if x is None:
        return "-"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def _rate(s: Mapping[str, Any], key: str) -> str:
    lo, hi = s[f"{key}_ci95"]
    return f"{_fmt(s[key])} [{_fmt(lo)}–{_fmt(hi)}]"


def print_table(summary: Mapping[str, Any], *, console: Any = None, title: str = "") -> None:
    """Print the per-policy summary as a rich table."""
    from rich.table import Table

    console = console or _console()
    table = Table(title=title or str(summary.get("env", "")), show_lines=False)
    for col, justify in (
        ("policy", "left"),
        ("n", "right"),
        ("success [95% CI]", "right"),
        ("collision [95% CI]", "right"),
        ("offroad", "right"),
        ("time s", "right"),
        ("path m", "right"),
        ("min clear m", "right"),
        ("|jerk| m/s³", "right"),
        ("solve ms p50/p95", "right"),
        ("fallbacks", "right"),
        ("errors", "right"),
    ):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    for name, s in summary["policies"].items():
        mpc = s.get("policy_name", name) in MPC_POLICIES
        table.add_row(
            name,
            str(s["n"]),
            _rate(s, "success_rate"),
            _rate(s, "collision_rate"),
            _fmt(s["offroad_rate"]),
            _fmt(s["mean_time_s"], 1),
            _fmt(s["mean_path_length_m"], 1),
            _fmt(s["min_clearance_m"]),
            _fmt(s["mean_abs_jerk"], 1),
            f"{_fmt(s['solve_ms_p50'], 1)}/{_fmt(s['solve_ms_p95'], 1)}" if mpc else "-",
            str(s["fallbacks"]) if mpc else "-",
            str(s["errors"]),
        )
    console.print(table)


# ------------------------------------------------------------------------------ α sweep
def _check_alphas(alpha_values: Sequence[float], policies: Sequence[str]) -> list[float]:
    alphas = [float(a) for a in alpha_values]
    for a in alphas:
        if not 0.0 < a < 1.0:
            raise ValueError(f"each α must lie in (0, 1), got {a:g}")
    if len(set(alphas)) != len(alphas):
        raise ValueError("--alpha lists a value twice")
    if not any(p in RISK_POLICIES for p in policies):
        raise ValueError(
            "--alpha sweeps the risk-aware MPC policies; add --policy raltper "
            "--policy raltper-halfspace (or disk)"
        )
    return sorted(alphas)


def _sweep_summary(
    rows: Sequence[Mapping[str, Any]], header: Mapping[str, Any], alphas: Sequence[float]
) -> dict[str, Any]:
    per: dict[str, list[dict[str, Any]]] = {}
    for name in dict.fromkeys(r["policy_name"] for r in rows):
        if name not in RISK_POLICIES:
            continue
        points = []
        for a in alphas:
            group = [r for r in rows if r["policy"] == _label(name, a)]
            if not group:
                continue
            s = _policy_summary(group)
            times = _finite([r["time_to_goal_s"] for r in group if r["success"]])
            points.append(
                {
                    "alpha": a,
                    "risk_bound": "halfspace" if name == "raltper-halfspace" else "ellipse",
                    "kappa": _mean([r["kappa"] for r in group]),
                    "n": s["n"],
                    "collision_rate": s["collision_rate"],
                    "collision_rate_ci95": s["collision_rate_ci95"],
                    "success_rate": s["success_rate"],
                    "success_rate_ci95": s["success_rate_ci95"],
                    "mean_time_s": s["mean_time_s"],
                    "std_time_s": float(times.std()) if times.size else math.nan,
                    "min_clearance_m": s["min_clearance_m"],
                    "mean_min_clearance_m": s["mean_min_clearance_m"],
                    "mean_path_length_m": s["mean_path_length_m"],
                    "errors": s["errors"],
                }
            )
        per[name] = points
    return {**header, "alphas": list(alphas), "policies": per}


_SWEEP_COLUMNS = (
    "policy",
    "risk_bound",
    "alpha",
    "kappa",
    "n",
    "collision_rate",
    "collision_ci95_lo",
    "collision_ci95_hi",
    "success_rate",
    "mean_time_s",
    "std_time_s",
    "min_clearance_m",
    "mean_min_clearance_m",
    "mean_path_length_m",
    "errors",
)


def _write_sweep(out: Path, sweep: Mapping[str, Any]) -> list[Path]:
    _write_json(out / "sweep.json", sweep)
    with (out / "sweep.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(_SWEEP_COLUMNS), extrasaction="ignore")
        w.writeheader()
        for name, points in sweep["policies"].items():
            for p in points:
                lo, hi = p["collision_rate_ci95"]
                w.writerow(
                    {
                        "policy": name,
                        **{k: _csv_value(v) for k, v in p.items()},
                        "collision_ci95_lo": repr(lo),
                        "collision_ci95_hi": repr(hi),
                    }
                )
    return [out / "sweep.json", out / "sweep.csv"]


def print_sweep_table(sweep: Mapping[str, Any], *, console: Any = None) -> None:
    """Print the α sweep (risk / efficiency trade-off) as a rich table."""
    from rich.table import Table

    console = console or _console()
    table = Table(title=f"{sweep['env']}: α sweep, {sweep['episodes']} episodes per point")
    for col in ("policy", "bound", "α", "κ", "collision [95 % CI]", "success", "time s", "clear m"):
        table.add_column(col, justify="left" if col in ("policy", "bound") else "right")
    for name, points in sweep["policies"].items():
        for p in points:
            table.add_row(
                name,
                p["risk_bound"],
                f"{p['alpha']:g}",
                _fmt(p["kappa"]),
                _rate(p, "collision_rate"),
                _fmt(p["success_rate"]),
                _fmt(p["mean_time_s"], 1),
                _fmt(p["mean_min_clearance_m"]),
            )
    console.print(table)


# ------------------------------------------------------------------------------ plots
_CLEARANCE_TOP_M = 5.0  # the clearance plot shows 0..5 m: the close calls, not the open road


def _colors(names: Sequence[str]) -> dict[str, Any]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {n: cmap(i % 10) for i, n in enumerate(names)}


def save_plots(
    out: Path,
    env_id: str,
    rows: Sequence[Mapping[str, Any]],
    plot_seed: int,
    env_config: Mapping[str, Any] | None = None,
    sweep: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Save ``trajectories.png`` (every policy on the map of ``plot_seed``),
    ``clearance.png`` (clearance over time), ``time_to_goal.png`` (box plots) and
    ``solve_ms.png`` (solve-time histogram of the MPC policies); plus ``sweep_*.png``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from raltper_gym.rendering import draw_scenario

    names = list(dict.fromkeys(str(r["policy"]) for r in rows))
    colors = _colors(names)
    files: list[Path] = []
    traj_rows = [r for r in rows if "trajectory" in r]

    # trajectories on the map of the plot seed
    env = _make_env(env_id, env_config)
    env.reset(seed=plot_seed)
    scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
    env.close()
    xmin, xmax, ymin, ymax = scenario.bounds
    elongated = (xmax - xmin) > 4 * (ymax - ymin)  # a lane: stretch y to show the swerves
    width = 12.0
    height = 4.0 if elongated else float(np.clip(width * (ymax - ymin) / (xmax - xmin), 3, 9))
    fig, ax = plt.subplots(figsize=(width, height + 1.0), layout="constrained")
    draw_scenario(ax, scenario)
    seed_rows = [r for r in traj_rows if int(r["seed"]) == plot_seed]
    radii = [float(p.radius) for p in scenario.pedestrians]
    for r in seed_rows:
        tr = r["trajectory"]
        xy = tr["poses"]
        name = str(r["policy"])
        ax.plot(xy[:, 0], xy[:, 1], color=colors[name], lw=1.8, label=name)
        if len(xy) and xy.shape[1] >= 3:  # the footprint where the episode ended
            end = scenario.footprint.transformed(xy[-1, :3]).vertices
            ax.fill(end[:, 0], end[:, 1], facecolor="none", edgecolor=colors[name], lw=1.0)
        if r["collision"] or r["offroad"] or r["status"] != "ok":
            ax.plot(xy[-1, 0], xy[-1, 1], "x", color=colors[name], ms=10, mew=2.5)
        obst = tr["obstacles"]
        if r["collision"] and obst.ndim == 3 and obst.shape[0]:  # who was hit, and where
            for j, p in enumerate(obst[-1]):
                if j < len(radii):
                    ax.add_patch(Circle(tuple(p), radii[j], fill=False, ec=colors[name], lw=1.0))
    longest = max(seed_rows, key=lambda r: len(r["trajectory"]["obstacles"]), default=None)
    if longest is not None:
        obst = longest["trajectory"]["obstacles"]
        if obst.ndim == 3 and obst.shape[0] and obst.shape[1]:
            for j in range(obst.shape[1]):
                ax.plot(
                    obst[:, j, 0],
                    obst[:, j, 1],
                    ":",
                    color="#8c564b",
                    lw=1.5,
                    label="pedestrian (true)" if j == 0 else None,
                )
    ax.plot(*np.asarray(scenario.start)[:2], "o", color="k", ms=6)
    ax.set_xlim(xmin - 0.5, xmax + 0.5)
    ax.set_ylim(ymin - 0.5, ymax + 0.5)
    if not elongated:
        ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]" + (" (stretched)" if elongated else ""))
    ax.set_title(
        f"{env_id}, seed {plot_seed}: trajectories and final footprints "
        "(x = collision / off-road / error)"
    )
    if ax.get_legend_handles_labels()[0]:
        fig.legend(loc="outside lower center", fontsize=8, ncols=min(len(names) + 1, 7))
    files.append(_save(fig, out / "trajectories.png"))

    # clearance over time: every episode thin, the plot seed thick
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for r in traj_rows:
        tr = r["trajectory"]
        c = np.where(np.isfinite(tr["clearance"]), tr["clearance"], np.nan)
        bold = int(r["seed"]) == plot_seed
        ax.plot(
            tr["time"],
            c,
            color=colors[str(r["policy"])],
            lw=2.0 if bold else 0.6,
            alpha=1.0 if bold else 0.35,
            label=str(r["policy"]) if bold else None,
        )
    ax.axhline(0.0, color="k", lw=0.8)
    top = max((np.nanmax(_finite(list(r["trajectory"]["clearance"])), initial=0.0)
               for r in traj_rows), default=1.0)  # fmt: skip
    clipped = top > _CLEARANCE_TOP_M
    ax.set_ylim(-0.05, _CLEARANCE_TOP_M if clipped else max(top, 0.1) * 1.05)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("clearance [m]" + (f" (clipped at {_CLEARANCE_TOP_M:g} m)" if clipped else ""))
    ax.set_title(f"{env_id}: true clearance to the nearest obstacle (bold: seed {plot_seed})")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "clearance.png"))

    # time to goal: box plots over the successful episodes
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(names) + 2), 4.5))
    data = [
        _finite([r["time_to_goal_s"] for r in rows if r["policy"] == n and r["success"]])
        for n in names
    ]
    ax.boxplot([d if d.size else [math.nan] for d in data], tick_labels=names)
    for i, d in enumerate(data, start=1):
        n_all = sum(1 for r in rows if r["policy"] == names[i - 1])
        ax.annotate(
            f"{d.size}/{n_all}",
            (i, 0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 4),
            textcoords="offset points",
            ha="center",
            fontsize=8,
        )
    ax.set_ylabel("time to goal [s]")
    ax.set_title(f"{env_id}: time to goal (successful episodes / all)")
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right")
    fig.tight_layout()
    files.append(_save(fig, out / "time_to_goal.png"))

    # solve-time histogram of the MPC policies
    solve = {
        n: np.concatenate([r["trajectory"]["solve_ms"] for r in traj_rows if r["policy"] == n])
        for n in names
        if any(r["policy"] == n and r["trajectory"]["solve_ms"].size for r in traj_rows)
    }
    if solve:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        allv = _finite(list(np.concatenate(list(solve.values()))))
        allv = allv[allv > 0]
        lo, hi = (max(allv.min(), 1e-2), allv.max()) if allv.size else (0.1, 100.0)
        bins = np.geomspace(lo, max(hi, lo * 1.01), 40).tolist()
        for n, v in solve.items():
            ax.hist(
                v[np.isfinite(v)],
                bins=bins,
                histtype="step",
                lw=1.5,
                color=colors[n],
                label=f"{n} (p50 {np.nanmedian(v):.1f} ms)",
            )
        ax.set_xscale("log")
        ax.set_xlabel("NMPC solve time [ms]")
        ax.set_ylabel("solves")
        ax.set_title(f"{env_id}: solve times, every control step")
        _legend(ax, fontsize=8)
        fig.tight_layout()
        files.append(_save(fig, out / "solve_ms.png"))

    if sweep is not None:
        files += _plot_sweep(out, sweep)
    plt.close("all")
    return files


def _legend(ax: Any, **kw: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_sweep(out: Path, sweep: Mapping[str, Any]) -> list[Path]:
    import matplotlib.pyplot as plt

    colors = _colors(list(sweep["policies"]))
    files = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, pts in sweep["policies"].items():
        a = np.array([p["alpha"] for p in pts])
        rate = np.array([p["collision_rate"] for p in pts])
        ci = np.array([p["collision_rate_ci95"] for p in pts]).reshape(-1, 2)
        yerr = np.vstack([rate - ci[:, 0], ci[:, 1] - rate])
        ax.errorbar(a, rate, yerr=yerr, marker="o", capsize=3, color=colors[name], label=name)
    ax.set_xscale("log")
    ax.set_xlabel("α (acceptable collision probability)")
    ax.set_ylabel("empirical collision rate per episode")
    ax.set_title(f"{sweep['env']}: collision rate vs α (95 % Clopper–Pearson)")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "sweep_collision.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, pts in sweep["policies"].items():
        a = np.array([p["alpha"] for p in pts])
        t = np.array([p["mean_time_s"] for p in pts], dtype=float)
        s = np.array([p["std_time_s"] for p in pts], dtype=float)
        ax.errorbar(a, t, yerr=s, marker="o", capsize=3, color=colors[name], label=name)
    ax.set_xscale("log")
    ax.set_xlabel("α (acceptable collision probability)")
    ax.set_ylabel("time to goal [s] (mean ± std, successes)")
    ax.set_title(f"{sweep['env']}: time to goal vs α")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "sweep_time.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, pts in sweep["policies"].items():
        t = np.array([p["mean_time_s"] for p in pts], dtype=float)
        rate = np.array([p["collision_rate"] for p in pts])
        ax.plot(t, rate, "-o", color=colors[name], label=name)
        for p, x, y in zip(pts, t, rate, strict=True):
            if np.isfinite(x):
                ax.annotate(
                    f"α={p['alpha']:g}",
                    (x, y),
                    xytext=(4, 4),
                    textcoords="offset points",
                    fontsize=7,
                )
    ax.set_xlabel("time to goal [s]")
    ax.set_ylabel("collision rate")
    ax.set_title(f"{sweep['env']}: risk / efficiency trade-off")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "sweep_tradeoff.png"))
    return files


# ------------------------------------------------------------------------------ commands
def _parse_alphas(text: str | None) -> list[float] | None:
    if text is None or not str(text).strip():
        return None
    try:
        return [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError as err:
        raise ValueError(
            f"--alpha takes comma-separated numbers in (0, 1), e.g. 0.01,0.05,0.1; got {text!r}"
        ) from err


def run_evaluate(args: Any) -> int:
    """``raltper evaluate``: :func:`evaluate` with the command's arguments."""
    evaluate(
        args.env,
        args.policy,
        episodes=args.episodes,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        out=args.out,
        alpha_values=_parse_alphas(getattr(args, "alpha", None)),
        plot_seed=getattr(args, "plot_seed", None),
        plots=not getattr(args, "no_plots", False),
    )
    if args.out is not None:
        print(f"wrote {Path(args.out) / 'episodes.csv'}, summary.json and plots")
    return 0


def _shipped(algo: str, env_id: str) -> str | None:
    """Why the shipped ``algo`` model of ``env_id`` cannot run, or ``None`` when it can."""
    try:
        check_policy_name(algo, env_id)
    except (FileNotFoundError, ImportError) as err:
        return str(err).split(";")[0]
    return None


def record_frame(
    path: str | Path,
    env_id: str,
    policy_name: str = "raltper",
    seed: int = 0,
    step: int = 45,
) -> Path:
    """Save one rendered PNG frame (plan and risk ellipses drawn) after ``step`` steps."""
    import matplotlib.image as mpimg

    env = gym.make(env_id, render_mode="rgb_array")
    policy = make_policy(policy_name, env, seed=seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for _ in range(step):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    frame = np.asarray(env.render())
    env.close()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mpimg.imsave(path, frame)
    return path


def record_gif(
    path: str | Path,
    env_id: str = "RaltperLane-v0",
    policy_name: str = "raltper",
    seed: int = 0,
    every: int = 2,
) -> Path:
    """Render one episode of ``policy_name`` (plan and risk ellipses drawn) to a GIF.

    Every ``every``-th step becomes a frame, played at real time. Uses imageio when
    installed (``pip install imageio``), else Pillow (a matplotlib dependency).
    """
    env = gym.make(env_id, render_mode="rgb_array")
    policy = make_policy(policy_name, env, seed=seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    frames = [np.asarray(env.render())]
    terminated = truncated = False
    k = 0
    start = np.ones(1, dtype=bool)
    while not (terminated or truncated):
        action, _ = policy.predict(obs, None, start, True)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        if k % every == 0 or terminated or truncated:
            frames.append(np.asarray(env.render()))
    dt = float(getattr(env.unwrapped, "dt", 0.1))
    env.close()
    frames += [frames[-1]] * 5  # hold the last frame
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ms = round(1000 * dt * every)
    try:
        import imageio.v3 as iio

        iio.imwrite(path, np.stack(frames), extension=".gif", duration=ms, loop=0)
    except ImportError:
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=ms, loop=0)
    return path


def run_demo(args: Any) -> int:
    """``raltper demo``: the paper's comparisons on both envs, tables, plots and a GIF."""

    t0 = time.perf_counter()
    console = _console()
    out = Path(getattr(args, "out", None) or "runs/demo")
    episodes = int(getattr(args, "episodes", None) or 10)
    workers = getattr(args, "workers", None)
    results = []
    for env_id in DEMO_ENVS:
        policies = list(DEMO_POLICIES)
        why = _shipped("ppo", env_id)
        if why is None:
            policies.append("ppo")
        else:
            console.print(f"note: skipping ppo on {env_id}: {why}")
        results.append(
            evaluate(env_id, policies, episodes, 0, workers, None, out / env_id, console=console)
        )
    frames = [
        record_frame(out / env_id / "frame.png", env_id, step=step)
        for env_id, step in (("RaltperLane-v0", 45), ("RaltperOpenArea-v0", 25))
    ]
    gif = record_gif(out / "RaltperLane-v0" / "raltper_lane.gif")
    wall = time.perf_counter() - t0
    console.rule("demo summary")
    for res in results:
        print_table(res.summary, console=console, title=f"{res.env_id} ({res.wall_s:.0f} s)")
    console.print(
        f"plots under {out}/<env>/, frames {', '.join(map(str, frames))}, animation {gif}"
    )
    console.print(f"demo finished in {wall:.0f} s")
    return 0


class _Tee(io.TextIOBase):
    def __init__(self, *streams: IO[str]) -> None:
        self._streams = streams

    def write(self, s: str) -> int:
        for st in self._streams:
            st.write(s)
        return len(s)

    def flush(self) -> None:
        for st in self._streams:
            st.flush()


def run_bench(args: Any) -> int:
    """``raltper bench``: run ``benchmarks/env_speed.py`` and ``benchmarks/nmpc_speed.py``.

    They live in the source checkout (not in the wheel); a missing one is skipped with a note.
    With ``--out DIR`` each one's output is also saved as ``DIR/<name>.md``.
    """
    root = BENCHMARK_DIR
    out = Path(args.out) if getattr(args, "out", None) else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    ran = 0
    for name in ("env_speed", "nmpc_speed"):
        path = root / f"{name}.py"
        if not path.exists():
            print(f"note: {path} not found (benchmarks ship with the source checkout); skipped")
            continue
        spec = importlib.util.spec_from_file_location(f"raltper_benchmark_{name}", path)
        if spec is None or spec.loader is None:
            print(f"note: cannot import {path}; skipped")
            continue
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        main = getattr(module, "main", None)
        if not callable(main):
            print(f"note: {path} has no main(); skipped")
            continue
        print(f"== {name}")
        buf = io.StringIO()
        with contextlib.redirect_stdout(_Tee(sys.stdout, buf)):
            if inspect.signature(main).parameters:
                main([])
            else:
                main()
        if out is not None:
            (out / f"{name}.md").write_text(buf.getvalue())
        ran += 1
    if out is not None and ran:
        print(f"wrote the tables under {out}")
    return 0
