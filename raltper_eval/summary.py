"""Aggregation: rows of ``episodes.csv`` to the per-policy summary of ``summary.json``.

Keys come in a stable order (:data:`POLICY_KEYS`): docs/api.md's ten first, then the others. Rates
are over all episodes (an episode that raised counts as neither a success nor a collision);
``*_ci95`` are 95 % Clopper–Pearson intervals (:func:`raltper_gym.metrics.clopper_pearson`).
Seeds that draw the same world (``world`` column) are not independent trials: when a policy's
episodes fall in fewer distinct worlds than episodes, its intervals count worlds instead (a
world counts as an event when any of its episodes had it), and ``ci95_basis`` and ``note``
say so.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from raltper_eval.rollout import PLANNER_COUNTS
from raltper_gym.metrics import clopper_pearson

__all__ = ["API_KEYS", "POLICY_KEYS", "TOP_KEYS", "percentile", "policy_summary", "summarize"]

#: the per-policy keys of docs/api.md, in its order
API_KEYS = (
    "success_rate",
    "collision_rate",
    "collision_rate_ci95",
    "mean_time_s",
    "min_clearance_m",
    "mean_path_length_m",
    "mean_abs_jerk",
    "solve_ms_p50",
    "solve_ms_p95",
    "solver_failures",
)
#: every per-policy key of ``summary.json``, in order (see :func:`policy_summary`)
POLICY_KEYS = (
    *API_KEYS,
    "n",
    "errors",
    "distinct_worlds",
    "ci95_basis",
    "success_rate_ci95",
    "offroad_rate",
    "offroad_rate_ci95",
    "mean_min_clearance_m",
    "min_ttc_s",
    "mean_min_ttc_s",
    "mean_progress",
    "offroad_steps",
    "lon_jerk_violations",
    "jerk_violations",
    "mean_cost",
    "solve_ms_max",
    "compute_ms_p50",
    "compute_ms_p95",
    "compute_ms_p99",
    "compute_ms_max",
    "fallbacks",
    "fallback_rate",
    "stalls",
    "cap_hits",
    "cap_hit_rate",
    *PLANNER_COUNTS,
    "deadline_misses",
    "deadline_miss_rate",
    "solver_statuses",
    "policy_name",
    "alpha",
    "note",
)
#: top-level keys of ``summary.json``, in order (docs/api.md's four first; the rest when present)
TOP_KEYS = ("env", "seed", "episodes", "policies", "realtime", "interrupted", "notes")


def _rate(events: int, trials: int) -> float:
    return events / trials if trials else math.nan


def _finite(values: Sequence[Any]) -> np.ndarray:
    a = np.array([float(v) for v in values], dtype=float)
    return a[np.isfinite(a)]


def _mean(values: Sequence[Any]) -> float:
    a = _finite(values)
    return float(a.mean()) if a.size else math.nan


def percentile(values: Sequence[float] | np.ndarray, q: float) -> float:
    """The ``q``-th percentile of the finite ``values``; NaN when there are none."""
    a = _finite(list(np.asarray(values, dtype=float).ravel()))
    return float(np.percentile(a, q)) if a.size else math.nan


def _pooled(rows: Sequence[Mapping[str, Any]], key: str, column: str) -> dict[str, float]:
    """p50/p95/p99/max of the per-step times ``timings[key]`` pooled over the rows; for
    rows read back from a file (no ``timings``), from their per-episode columns instead:
    the median of the medians and the largest of the p95 / p99 / max."""
    arrays = [np.asarray(r["timings"][key]) for r in rows if "timings" in r]
    if len(arrays) == len(rows) and rows:
        pooled = np.concatenate(arrays) if arrays else np.zeros(0)
        return {q: percentile(pooled, p) for q, p in (("p50", 50), ("p95", 95), ("p99", 99))} | {
            "max": percentile(pooled, 100)
        }
    out = {"p50": percentile([r.get(f"{column}_p50", math.nan) for r in rows], 50)}
    for q in ("p95", "p99", "max"):
        vals = _finite([r.get(f"{column}_{q}", math.nan) for r in rows])
        out[q] = float(vals.max()) if vals.size else math.nan
    return out


def _rate_ci(
    rows: Sequence[Mapping[str, Any]], flag: str, by_world: bool
) -> tuple[float, list[float]]:
    """The rate of ``flag`` over episodes, and its interval over episodes or over worlds."""
    n = len(rows)
    k = sum(bool(r[flag]) for r in rows)
    if not by_world:
        return (k / n if n else math.nan), list(clopper_pearson(k, n))
    worlds: dict[str, bool] = {}
    for r in rows:
        worlds[str(r["world"])] = worlds.get(str(r["world"]), False) or bool(r[flag])
    return (k / n if n else math.nan), list(clopper_pearson(sum(worlds.values()), len(worlds)))


def policy_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The summary of one policy's rows (keys in :data:`POLICY_KEYS` order).

    ``mean_time_s`` and ``mean_path_length_m`` average the successful episodes;
    ``min_clearance_m`` and ``min_ttc_s`` are the smallest of any episode (m, s),
    ``mean_min_*`` the means of the per-episode minima; ``solve_ms_*`` pool every solve of
    every episode and ``compute_ms_*`` every ``predict`` call (ms); the solver keys are
    NaN/0 for a policy without solves. ``deadline_miss_rate``: misses per ``predict`` call.
    """
    n = len(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    wins = [r for r in rows if r["success"]]
    has_solver = any(int(r.get("solves") or 0) > 0 for r in rows)
    worlds = {str(r.get("world", "")) for r in rows if r.get("world")}
    distinct = len(worlds) if worlds else n
    by_world = bool(worlds) and distinct < n and all(r.get("world") for r in rows)
    success, success_ci = _rate_ci(rows, "success", by_world)
    collision, collision_ci = _rate_ci(rows, "collision", by_world)
    offroad, offroad_ci = _rate_ci(rows, "offroad", by_world)
    solve = _pooled(rows, "solve_ms", "solve_ms")
    compute = _pooled(rows, "compute_ms", "compute_ms")
    statuses: Counter[str] = Counter()
    for r in rows:
        statuses.update(json.loads(r.get("solver_statuses") or "{}"))
    clear = _finite([r["min_clearance_m"] for r in ok])
    ttc = _finite([r.get("min_ttc_s", math.nan) for r in ok])
    calls = sum(int(r.get("policy_calls") or 0) for r in rows)
    misses = sum(int(r.get("deadline_misses") or 0) for r in rows)

    def total(key: str) -> int:
        return int(sum(int(r.get(key) or 0) for r in rows))

    out: dict[str, Any] = {
        "success_rate": success,
        "collision_rate": collision,
        "collision_rate_ci95": collision_ci,
        "mean_time_s": _mean([r["time_to_goal_s"] for r in wins]),
        "min_clearance_m": float(clear.min()) if clear.size else math.nan,
        "mean_path_length_m": _mean([r["path_length_m"] for r in wins]),
        "mean_abs_jerk": _mean([r["mean_abs_jerk"] for r in ok]),
        "solve_ms_p50": solve["p50"] if has_solver else math.nan,
        "solve_ms_p95": solve["p95"] if has_solver else math.nan,
        "solver_failures": total("solver_failures"),
        "n": n,
        "errors": n - len(ok),
        "distinct_worlds": distinct,
        "ci95_basis": "worlds" if by_world else "episodes",
        "success_rate_ci95": success_ci,
        "offroad_rate": offroad,
        "offroad_rate_ci95": offroad_ci,
        "mean_min_clearance_m": float(clear.mean()) if clear.size else math.nan,
        "min_ttc_s": float(ttc.min()) if ttc.size else math.inf,
        "mean_min_ttc_s": float(ttc.mean()) if ttc.size else math.nan,
        "mean_progress": _mean([r.get("progress", math.nan) for r in ok]),
        "offroad_steps": total("offroad_steps"),
        "lon_jerk_violations": total("lon_jerk_violations"),
        "jerk_violations": total("jerk_violations"),
        "mean_cost": _mean([r["cost"] for r in ok]),
        "solve_ms_max": solve["max"] if has_solver else math.nan,
        "compute_ms_p50": compute["p50"],
        "compute_ms_p95": compute["p95"],
        "compute_ms_p99": compute["p99"],
        "compute_ms_max": compute["max"],
        "fallbacks": total("fallbacks"),
        "fallback_rate": _rate(total("fallbacks"), total("steps")) if has_solver else math.nan,
        "stalls": total("stalls"),
        "cap_hits": total("cap_hits"),
        "cap_hit_rate": _rate(total("cap_hits"), total("solves")) if has_solver else math.nan,
        **{key: total(key) for key in PLANNER_COUNTS},
        "deadline_misses": misses,
        "deadline_miss_rate": misses / calls if calls else math.nan,
        "solver_statuses": dict(sorted(statuses.items())),
        "policy_name": rows[0]["policy_name"] if rows else "",
        "alpha": _mean([r["alpha"] for r in rows]),
    }
    if by_world:
        out["note"] = (
            f"{n} episodes fall in {distinct} distinct worlds: the *_ci95 intervals count "
            "worlds (a world counts as an event when any of its episodes had it)"
        )
    return {k: out[k] for k in POLICY_KEYS if k in out}


def summarize(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per-policy summary (keyed by the ``policy`` column, in order of first appearance);
    each value is :func:`policy_summary` of that policy's rows."""
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(str(r["policy"]), []).append(r)
    return {name: policy_summary(g) for name, g in groups.items()}


def ordered(summary: Mapping[str, Any]) -> dict[str, Any]:
    """``summary`` with its top-level keys in :data:`TOP_KEYS` order (others after)."""
    keys = [k for k in TOP_KEYS if k in summary] + [k for k in summary if k not in TOP_KEYS]
    return {k: summary[k] for k in keys}


def sweep_summary(
    rows: Sequence[Mapping[str, Any]],
    header: Mapping[str, Any],
    alphas: Sequence[float],
    risk_policies: Sequence[str],
    label: Any,
) -> dict[str, Any]:
    """The α sweep: per risk-aware policy, one point per α (``label(name, α)`` rows)."""
    per: dict[str, list[dict[str, Any]]] = {}
    for name in dict.fromkeys(r["policy_name"] for r in rows):
        if name not in risk_policies:
            continue
        points = []
        for a in alphas:
            group = [r for r in rows if r["policy"] == label(name, a)]
            if not group:
                continue
            s = policy_summary(group)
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
