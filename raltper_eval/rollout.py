"""One episode, one row: the task every executor runs.

:func:`run_episode` rolls one policy out on a fresh env reset with one seed and returns one
row of ``episodes.csv`` (:data:`CSV_COLUMNS`); :class:`EpisodeTask` holds its arguments and
:func:`run_task` is the one function the executors call. Policies are built in one place,
:func:`build_policy` (the only call into :mod:`planners` that builds one).

Determinism: every column but the :data:`TIMING_COLUMNS` is a function of the task alone
(the env's seed fixes the world, the policies are deterministic and their solvers budget
iterations, not seconds), so serial, process and Ray runs, repeated runs and runs on a
loaded machine give the same rows. Exception: ``realtime`` with the ``measured`` compute
model, which makes the actions depend on how fast the machine is.

Compute-aware mode (``realtime``): :mod:`raltper_eval.realtime` states the timing semantics.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401  (registers the env ids)
from planners import make_policy
from planners.registry import MPC_POLICIES as _MPC_POLICIES
from raltper_eval.realtime import ComputeModel, latency_steps
from raltper_eval.worlds import WorldHash, true_centres
from raltper_gym.metrics import episode_metrics

__all__ = [
    "CSV_COLUMNS",
    "MPC_POLICIES",
    "PLANNER_COUNTS",
    "RISK_POLICIES",
    "TIMING_COLUMNS",
    "EpisodeTask",
    "build_policy",
    "make_env",
    "make_policy_env",
    "one_line",
    "policy_env_config",
    "row_differences",
    "run_episode",
    "run_task",
]

#: policies built on the RALTPER NMPC (``policy_config`` is a :class:`~planners.RaltperConfig`)
MPC_POLICIES = tuple(_MPC_POLICIES)
#: MPC policies whose constraints depend on α (the ones an α sweep varies): all but those
#: defined by ``risk_aware=False``
RISK_POLICIES = tuple(
    name for name, cls in _MPC_POLICIES.items() if cls.defining_fields.get("risk_aware", True)
)
#: the planner's counts reported as columns beside solves / failures / fallbacks / stalls /
#: replans / cap_hits (``policy.stats()``; 0 for policies that do not count them)
PLANNER_COUNTS = (
    "waits",
    "contingencies",
    "soft_plans",
    "brakes",
    "continuations",
    "unverified",
    "reseeds",
    "reseed_waits",
    "interventions",
    "dropouts",
)
#: columns that measure time on the machine: they differ between runs of the same seeds.
#: ``solve_ms_*``: the solver's own time per solve (``last_info["solve_ms"]``, MPC policies);
#: ``compute_ms_*``: wall time of each ``predict`` call, any policy; ``wall_s``: the episode.
TIMING_COLUMNS = (
    "solve_ms_p50",
    "solve_ms_p95",
    "solve_ms_max",
    "compute_ms_p50",
    "compute_ms_p95",
    "compute_ms_p99",
    "compute_ms_max",
    "wall_s",
)
#: columns of ``episodes.csv``, in order (the timing columns last)
CSV_COLUMNS = (
    "env",
    "policy",
    "policy_name",
    "seed",
    "world",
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
    "progress",
    "min_clearance_m",
    "min_ttc_s",
    "mean_abs_jerk",
    "lon_jerk_violations",
    "jerk_violations",
    "lane_departures",
    "offroad_steps",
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
    "cap_hits",
    *PLANNER_COUNTS,
    "iterations_mean",
    "iterations_total",
    "solver_statuses",
    "compute_model",
    "policy_calls",
    "busy_steps",
    "deadline_misses",
    *TIMING_COLUMNS,
)
#: columns read back as text, booleans and integers (:func:`raltper_eval.records.read_episodes`)
TEXT_COLUMNS: tuple[str, ...] = ("env", "policy", "policy_name", "world", "status", "error")
TEXT_COLUMNS += ("solver_statuses", "compute_model")
BOOL_COLUMNS: tuple[str, ...] = ("success", "collision", "offroad", "terminated", "truncated")
INT_COLUMNS: tuple[str, ...] = ("seed", "steps", "lane_departures", "offroad_steps")
INT_COLUMNS += ("lon_jerk_violations", "jerk_violations", "solves", "solver_failures")
INT_COLUMNS += ("fallbacks", "stalls", "replans", "cap_hits", "iterations_total")
INT_COLUMNS += PLANNER_COUNTS
INT_COLUMNS += ("policy_calls", "busy_steps", "deadline_misses")


# ------------------------------------------------------------------------------ building
def make_env(env_id: str, env_config: Mapping[str, Any] | None, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id, config=env_config)``; ``max_steps`` also sets the TimeLimit."""
    if env_config:
        kwargs["config"] = dict(env_config)
        if "max_steps" in env_config:
            kwargs["max_episode_steps"] = int(env_config["max_steps"])
    return gym.make(env_id, **kwargs)


def policy_env_config(
    env_id: str, env_config: Mapping[str, Any] | None, policy_name: str
) -> Mapping[str, Any] | None:
    """``env_config`` with the observation keys that ``policy_name`` needs added
    (:func:`planners.rl.observation_config`: a learning agent's range sensor; nothing for the
    other policies). These keys only add to the observation: the world — scenario, obstacle
    motion, measurement noise — of a seed stays the one every other policy sees. A value
    the env config sets differently raises ``ValueError``."""
    from planners.rl import observation_config

    needs = observation_config(policy_name, env_id, env_config)
    if not needs:
        return env_config
    cfg = dict(env_config or {})
    given = dict(cfg.get("observation") or {})
    clash = {k: (given[k], v) for k, v in needs.items() if k in given and given[k] != v}
    if clash:
        parts = ", ".join(f"{k}={v[1]!r} (the env config sets {v[0]!r})" for k, v in clash.items())
        raise ValueError(f"policy {policy_name!r} needs config['observation'] {parts}")
    cfg["observation"] = {**given, **needs}
    return cfg


def make_policy_env(
    env_id: str, env_config: Mapping[str, Any] | None, policy_name: str, **kwargs: Any
) -> gym.Env:
    """The env ``policy_name`` runs in: :func:`make_env` with :func:`policy_env_config`
    (the one place the harness makes an env for a policy)."""
    return make_env(env_id, policy_env_config(env_id, env_config, policy_name), **kwargs)


def build_policy(
    name: str, env: gym.Env, policy_config: Mapping[str, Any] | None, seed: int
) -> Any:
    """The policy ``name`` for ``env``: the one place the evaluation builds policies.

    ``policy_config`` holds :class:`~planners.RaltperConfig` fields as plain values (nested
    ``nmpc`` / ``astar`` as dicts) for the MPC names (:data:`MPC_POLICIES`) and the shield of
    the ``shielded:`` agents; they layer on
    the env's preset (only the keys given count), the name's defining fields on top. The
    other policies take no MPC settings. Unknown keys raise ``ValueError`` naming the valid
    ones.
    """
    shielded = name.startswith("shielded:")
    config = dict(policy_config) if (name in MPC_POLICIES or shielded) and policy_config else None
    return make_policy(name, env, config=config, seed=int(seed))


class _Sigint:
    """Whether SIGINT arrived while :func:`watch_interrupts` watched (see there)."""

    seen = False


def interrupt_seen() -> bool:
    """Whether Ctrl-C (SIGINT) arrived in this process while :func:`watch_interrupts` ran."""
    return _Sigint.seen


def check_interrupt() -> None:
    """Raise ``KeyboardInterrupt`` if Ctrl-C arrived under :func:`watch_interrupts`."""
    if _Sigint.seen:
        raise KeyboardInterrupt


@contextlib.contextmanager
def watch_interrupts() -> Iterator[None]:
    """Remember a Ctrl-C (SIGINT) that arrives in this process meanwhile, whoever swallows
    its ``KeyboardInterrupt``: CasADi catches it inside an IPOPT solve (its warning
    "KeyboardInterruptException") and returns a failed solve, so an episode run in this
    process went on with a fallback the interruption caused, and the run finished as if
    never interrupted.
    :func:`run_episode` (and the serial executor after each task) raise ``KeyboardInterrupt``
    when one was seen. The handler in place is still called (by default it raises
    ``KeyboardInterrupt`` as before); outside the main thread, or where SIGINT is ignored,
    nothing is installed."""
    import signal
    import threading

    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield
        return

    def handler(signum: int, frame: Any) -> Any:
        _Sigint.seen = True
        return previous(signum, frame)  # type: ignore[operator]

    was = _Sigint.seen
    _Sigint.seen = False
    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _Sigint.seen = was


def one_line(err: BaseException) -> str:
    """``Type: message`` on one line."""
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


# ------------------------------------------------------------------------------ one episode
@dataclass(frozen=True)
class EpisodeTask:
    """The arguments of one :func:`run_episode` call (picklable, for every executor)."""

    env_id: str
    policy_name: str
    seed: int
    env_config: Mapping[str, Any] | None = None
    policy_config: Mapping[str, Any] | None = None
    label: str | None = None
    keep_trajectory: bool = True
    realtime: ComputeModel | None = None

    @property
    def key(self) -> tuple[str, int]:
        """``(policy label, seed)``: what identifies the task's row."""
        return (self.label or self.policy_name, int(self.seed))

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`run_episode`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def run_task(task: EpisodeTask) -> dict[str, Any]:
    """The one task function every executor runs: :func:`run_episode` of ``task``."""
    return run_episode(**task.kwargs())


def _percentile(values: Sequence[float] | np.ndarray, q: float) -> float:
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.percentile(a, q)) if a.size else math.nan


def run_episode(
    env_id: str,
    policy_name: str,
    seed: int,
    env_config: Mapping[str, Any] | None = None,
    policy_config: Mapping[str, Any] | None = None,
    *,
    label: str | None = None,
    keep_trajectory: bool = True,
    realtime: ComputeModel | str | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Roll out ``policy_name`` on a fresh ``env_id`` reset with ``seed``; one result row.

    Args:
        env_id: a registered id, e.g. ``"RaltperLane-v0"``.
        policy_name: a name :func:`planners.make_policy` takes (``raltper``, ``astar``,
            ``ppo:PATH``, …).
        seed: the episode's seed (``env.reset(seed=seed)``, and the ``random`` policy's).
        env_config: the env's ``config=`` (checked merge); ``max_steps`` also sets the
            TimeLimit.
        policy_config: :class:`~planners.RaltperConfig` fields for the MPC policies, e.g.
            ``{"alpha": 0.05, "nmpc": {"max_iter": 200}}``; ignored by the others.
        label: the row's ``policy`` column (default ``policy_name``), e.g. ``raltper@alpha=0.05``.
        keep_trajectory: add ``row["trajectory"]`` (not a CSV column; for the plots) with
            ``poses`` ``(T+1, 3)``, ``time`` ``(T,)`` s, ``clearance`` ``(T,)`` m, ``solve_ms``
            (one per solve, empty for non-MPC policies), ``compute_ms`` (one per ``predict``) and
            ``obstacles`` (true centres, ``(T, n, 2)``).
        realtime: a :class:`ComputeModel` (or its text, ``"fixed:40"``) for the compute-aware
            mode described in the module docstring; ``None``: every action at once.
        policy_kwargs: the former name of ``policy_config`` (merged under it).

    ``row["timings"]`` (not a CSV column) holds the per-call ``solve_ms`` and ``compute_ms``
    (float32) that the summary pools. Whatever the policy raises during the episode (an
    ``Exception``) is recorded in the row (``status = "error"``, ``error`` = the message)
    with the metrics of the steps done; it does not propagate, so a sweep goes on.
    ``KeyboardInterrupt`` does propagate.
    """
    t0 = time.perf_counter()
    if policy_kwargs is not None:
        policy_config = {**policy_kwargs, **(policy_config or {})}
    model = ComputeModel.parse(realtime) if realtime is not None else None
    row: dict[str, Any] = {
        "env": env_id,
        "policy": label or policy_name,
        "policy_name": policy_name,
        "seed": int(seed),
        "world": "",
        "alpha": math.nan,
        "status": "ok",
        "error": "",
        "compute_model": "" if model is None else str(model),
    }
    infos: list[dict[str, Any]] = []
    actions: list[np.ndarray] = []
    poses: list[np.ndarray] = []
    solve_ms: list[float] = []
    compute_ms: list[float] = []
    iterations: list[int] = []
    statuses: Counter[str] = Counter()
    info_reset: dict[str, Any] | None = None
    calls = busy = misses = 0
    terminated = truncated = False
    ret = 0.0
    dt = 0.1
    kappa = math.nan
    policy: Any = None
    env: gym.Env | None = None
    world: WorldHash | None = None
    try:
        env = make_policy_env(env_id, env_config, policy_name)
        base = env.unwrapped
        dt = float(getattr(base, "dt", dt))
        policy = build_policy(policy_name, env, policy_config, int(seed))
        if policy_name in RISK_POLICIES:
            cfg_alpha = (policy_config or {}).get("alpha")
            env_alpha = getattr(base, "config", {}).get("alpha", math.nan)
            row["alpha"] = float(cfg_alpha if cfg_alpha is not None else env_alpha)
        space = env.action_space
        low = np.asarray(getattr(space, "low", -np.inf), dtype=float)
        high = np.asarray(getattr(space, "high", np.inf), dtype=float)
        obs, info_reset = env.reset(seed=int(seed))
        world = WorldHash(getattr(base, "scenario", None))
        world.add(obs, info_reset)
        policy.reset()
        poses.append(np.asarray(obs["ego"], dtype=float).copy())
        applied = np.clip(np.zeros(space.shape or (), dtype=float), low, high)
        pending: tuple[np.ndarray, int] | None = None  # (action, step it lands on)
        start = np.ones(1, dtype=bool)
        k = 0
        while not (terminated or truncated):
            if pending is not None and pending[1] <= k:
                applied, pending = pending[0], None
            if pending is None:
                tc = time.perf_counter()
                action, _ = policy.predict(obs, None, start, True)
                wall_ms = 1000.0 * (time.perf_counter() - tc)
                check_interrupt()  # a Ctrl-C the solver swallowed: stop, keep no row
                start = np.zeros(1, dtype=bool)
                calls += 1
                compute_ms.append(wall_ms)
                last = getattr(policy, "last_info", None)
                info0: Mapping[str, Any] = last[0] if last else {}
                if "solve_ms" in info0 or "solver_status" in info0:
                    statuses[str(info0.get("solver_status", info0.get("status", "?")))] += 1
                    solve_ms.append(float(info0.get("solve_ms", math.nan)))
                    iterations.append(int(info0.get("iterations", -1)))
                    if math.isnan(kappa):
                        kappa = float(info0.get("kappa", math.nan))
                action = np.clip(np.asarray(action, dtype=float), low, high)
                delay = 0 if model is None else latency_steps(model.charge_ms(wall_ms, info0), dt)
                misses += int(delay >= 2)
                if delay == 0:
                    applied = action
                else:
                    pending = (action, k + delay)
            else:
                busy += 1
            obs, reward, terminated, truncated, info = env.step(applied.astype(space.dtype))
            world.add(obs, info)
            actions.append(applied.copy())
            infos.append(info)
            poses.append(np.asarray(obs["ego"], dtype=float).copy())
            ret += float(reward)
            k += 1
        world.complete(
            env, np.clip(np.zeros(space.shape or (), dtype=float), low, high).astype(space.dtype)
        )
    except Exception as err:
        row["status"] = "error"
        row["error"] = one_line(err)
    finally:
        if env is not None:
            with contextlib.suppress(Exception):
                env.close()

    m = episode_metrics(infos, actions, dt, poses=poses if poses else None, initial_info=info_reset)
    row.update(m.as_dict())
    stats: dict[str, int] = {}
    if policy is not None and callable(getattr(policy, "stats", None)):
        with contextlib.suppress(Exception):
            stats = dict(policy.stats()[0])
    its = [i for i in iterations if i >= 0]
    row.update(
        {
            "world": world.hexdigest() if world is not None else "",
            "terminated": bool(terminated),
            "truncated": bool(truncated),
            "return": ret,
            "kappa": kappa,
            "solves": int(stats.get("solves", 0)),
            "solver_failures": int(stats.get("failures", 0)),
            "fallbacks": int(stats.get("fallbacks", 0)),
            "stalls": int(stats.get("stalls", 0)),
            "replans": int(stats.get("replans", 0)),
            "cap_hits": int(stats.get("cap_hits", 0)),
            **{key: int(stats.get(key, 0)) for key in PLANNER_COUNTS},
            "iterations_mean": float(np.mean(its)) if its else math.nan,
            "iterations_total": int(sum(its)),
            "solver_statuses": json.dumps(dict(sorted(statuses.items()))),
            "policy_calls": calls,
            "busy_steps": busy,
            "deadline_misses": misses,
            "solve_ms_p50": _percentile(solve_ms, 50),
            "solve_ms_p95": _percentile(solve_ms, 95),
            "solve_ms_max": _percentile(solve_ms, 100),
            "compute_ms_p50": _percentile(compute_ms, 50),
            "compute_ms_p95": _percentile(compute_ms, 95),
            "compute_ms_p99": _percentile(compute_ms, 99),
            "compute_ms_max": _percentile(compute_ms, 100),
            "wall_s": time.perf_counter() - t0,
        }
    )
    row["timings"] = {  # float32: 4 bytes a step, kept for every episode of a large sweep
        "solve_ms": np.asarray(solve_ms, dtype=np.float32),
        "compute_ms": np.asarray(compute_ms, dtype=np.float32),
    }
    if keep_trajectory:
        obstacles = [true_centres(i) for i in infos]
        row["trajectory"] = {
            "poses": np.array(poses, dtype=float) if poses else np.zeros((0, 3)),
            "time": np.array([float(i.get("time", (k + 1) * dt)) for k, i in enumerate(infos)]),
            "clearance": np.array([float(i.get("clearance", math.inf)) for i in infos]),
            "solve_ms": np.array(solve_ms, dtype=float),
            "compute_ms": np.array(compute_ms, dtype=float),
            "obstacles": np.array(obstacles) if obstacles else np.zeros((0, 0, 2)),
        }
    return row


def error_row(task: EpisodeTask, err: BaseException) -> dict[str, Any]:
    """The row of a task whose worker died (:func:`run_task` itself never raises)."""
    row: dict[str, Any] = dict.fromkeys(CSV_COLUMNS, math.nan)
    row.update(
        env=task.env_id,
        policy=task.label or task.policy_name,
        policy_name=task.policy_name,
        seed=int(task.seed),
        world="",
        status="error",
        error=one_line(err),
        success=False,
        collision=False,
        offroad=False,
        terminated=False,
        truncated=False,
        solver_statuses="{}",
        compute_model="" if task.realtime is None else str(task.realtime),
    )
    row.update(dict.fromkeys(INT_COLUMNS, 0))
    row["seed"] = int(task.seed)
    return row


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def row_differences(
    a: Sequence[Mapping[str, Any]], b: Sequence[Mapping[str, Any]]
) -> dict[tuple[str, int], dict[str, tuple[Any, Any]]]:
    """Where two runs' rows differ outside :data:`TIMING_COLUMNS`: ``{(policy, seed):
    {column: (a, b)}}``; a (policy, seed) in only one run differs in ``"row"``. Empty when
    the runs agree."""
    cols = [c for c in CSV_COLUMNS if c not in TIMING_COLUMNS]
    ka = {(str(r["policy"]), int(r["seed"])): r for r in a}
    kb = {(str(r["policy"]), int(r["seed"])): r for r in b}
    out: dict[tuple[str, int], dict[str, tuple[Any, Any]]] = {}
    for key in sorted(set(ka) | set(kb)):
        if key not in ka or key not in kb:
            out[key] = {"row": (key in ka, key in kb)}
            continue
        diff = {c: (ka[key].get(c), kb[key].get(c)) for c in cols}
        diff = {c: v for c, v in diff.items() if not _same(*v)}
        if diff:
            out[key] = diff
    return out
