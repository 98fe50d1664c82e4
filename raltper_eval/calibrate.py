"""Calibration of the risk bounds, measured on the true obstacle positions (docs/math.md 1, 2, 9).

Each chance constraint of a plan bounds an event by its α: for plan step ``k`` and obstacle
``i``, ``dist(E(x_k), o_i(t + k)) < d_min`` — the footprint at the planned pose comes closer
than ``d_min`` to the obstacle's *true* centre ``k`` steps later — has probability at most α
(the ellipse bound and the half-space bound alike). :func:`calibrate` runs RALTPER for every
combination of α, tracker and risk bound on the same seeds, and counts for every executed plan
(``decision == "plan"``) and every constraint whose step the episode reached:

* ``trials`` / ``events``: every constraint;
* ``active_trials`` / ``active_events``: the constraints that bind (margin of the exact
  distance to the κ-region below :data:`ACTIVE_M`), where the half-space bound is tight;
* ``outside``: the true centre outside the κ-ellipse (the event of the paper's region: for a
  calibrated tracker and the ellipse bound its frequency is α);
* the episodes' collision rate (against β when a risk budget is set: the planner then plans
  under β split over steps and obstacles and does not use α, so a risk budget takes one α,
  which only labels the cell; each constraint's own bound is then its share of β).

Frequencies come with 95 % Clopper–Pearson intervals (``raltper_gym.metrics``). The events of
one plan are correlated, so the intervals are narrower than the evidence warrants; the
episode collision rate's interval is exact over independent episodes. The executors of
:mod:`raltper_eval.executors` run the episodes (serial, process or Ray, the same counts).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from raltper_eval.evaluate import check_budget_alphas, first_repeat
from raltper_eval.executors import BACKENDS, check_count, check_seed, check_workers, run_tasks
from raltper_eval.records import check_out_folder, jsonable, write_json
from raltper_eval.rollout import build_policy, check_interrupt, make_env, one_line
from raltper_eval.worlds import true_centres
from raltper_gym.geometry import Disk, Ellipse, Polygon, distance
from raltper_gym.metrics import clopper_pearson

__all__ = [
    "ACTIVE_M",
    "CALIBRATION_FILES",
    "CalibrationResult",
    "CalibrationTask",
    "calibrate",
    "calibration_episode",
    "frequency",
    "plot_reliability",
]

#: a constraint binds when the exact distance to its κ-region exceeds d_min by less (m)
ACTIVE_M = 0.02
#: the files :func:`calibrate` writes into ``out``
CALIBRATION_FILES = ("calibration.json", "reliability.png")
#: the counts of one episode, summed over episodes
COUNT_KEYS = (
    "trials",
    "events",
    "active_trials",
    "active_events",
    "outside",
    "plans",
    "steps",
)


@dataclass(frozen=True)
class CalibrationTask:
    """One episode of one combination (picklable, for every executor)."""

    env_id: str
    seed: int
    alpha: float
    tracker: str
    risk_bound: str
    env_config: Mapping[str, Any] | None = None
    policy_config: Mapping[str, Any] | None = None
    risk_budget: float | None = None


def _settings(task: CalibrationTask) -> dict[str, Any]:
    cfg = dict(task.policy_config or {})
    cfg.update(alpha=task.alpha, tracker=task.tracker, risk_bound=task.risk_bound)
    if task.risk_budget is not None:
        cfg["risk_budget"] = task.risk_budget
    return cfg


def calibration_episode(task: CalibrationTask) -> dict[str, Any]:
    """Run one episode of ``task`` and count its chance-constraint events (one row)."""
    row: dict[str, Any] = {"seed": task.seed, "alpha": task.alpha, "tracker": task.tracker}
    row.update(risk_bound=task.risk_bound, status="ok", error="", collision=False)
    row.update(dict.fromkeys(COUNT_KEYS, 0))
    env = None
    try:
        env = make_env(task.env_id, task.env_config)
        policy = build_policy("raltper", env, _settings(task), task.seed)
        obs, _ = env.reset(seed=task.seed)
        policy.reset()
        plans: list[dict[str, Any] | None] = []
        truth: list[np.ndarray] = []
        start = np.ones(1, dtype=bool)
        while True:
            action, _ = policy.predict(obs, None, start, True)
            check_interrupt()  # a Ctrl-C the solver swallowed: stop, keep no row
            start[:] = False
            diag = policy.last_info[0]
            plans.append(diag if diag.get("decision") == "plan" else None)
            obs, _, terminated, truncated, info = env.step(action)
            truth.append(true_centres(info))
            row["collision"] = row["collision"] or bool(info["collision"])
            if terminated or truncated:
                break
        footprint = policy.planners[0].footprint
        row.update(_count(plans, truth, footprint))
        row["steps"] = len(plans)
    except Exception as err:  # recorded, not raised: a sweep goes on
        row["status"], row["error"] = "error", one_line(err)
    finally:
        if env is not None:
            env.close()
    return row


def _count(
    plans: Sequence[dict[str, Any] | None], truth: Sequence[np.ndarray], footprint: Polygon | Disk
) -> dict[str, int]:
    """The event counts of one episode: ``truth[t + k - 1]`` are the true centres ``k`` steps
    after the observation of ``plans[t]``."""
    c = dict.fromkeys(COUNT_KEYS, 0)
    steps = len(truth)
    for t, diag in enumerate(plans):
        if diag is None:
            continue
        c["plans"] += 1
        plan, kap = np.asarray(diag["plan"]), float(diag["kappa"])
        means, covs = diag["predictions"]["means"], diag["predictions"]["covs"]
        for j, slot in enumerate(np.asarray(diag["obstacle_slots"], dtype=int)):
            d_min = float(diag["d_min"][j])
            for k in range(1, plan.shape[0]):
                if t + k > steps or slot >= truth[t + k - 1].shape[0]:
                    break
                true = truth[t + k - 1][slot]
                ego = _placed(footprint, plan[k, :3])
                event = _point_distance(ego, true) < d_min
                region = Ellipse(means[j, k - 1], kap**2 * covs[j, k - 1] + 1e-9 * np.eye(2))
                active = distance(ego, region) - d_min < ACTIVE_M
                delta = true - means[j, k - 1]
                inside = float(delta @ np.linalg.solve(region.shape, delta)) <= 1.0
                c["trials"] += 1
                c["events"] += int(event)
                c["active_trials"] += int(active)
                c["active_events"] += int(active and event)
                c["outside"] += int(not inside)
    return c


def _error_row(task: CalibrationTask, err: BaseException) -> dict[str, Any]:
    """The row of an episode whose worker died."""
    row: dict[str, Any] = {"seed": task.seed, "alpha": task.alpha, "tracker": task.tracker}
    row.update(risk_bound=task.risk_bound, status="error", error=one_line(err), collision=False)
    row.update(dict.fromkeys(COUNT_KEYS, 0))
    return row


def _placed(footprint: Polygon | Disk, pose: np.ndarray) -> Polygon | Disk:
    if isinstance(footprint, Disk):
        return Disk(pose[:2], footprint.radius)
    return footprint.transformed(pose)


def _point_distance(shape: Polygon | Disk, point: np.ndarray) -> float:
    return distance(shape, Disk(point, 1e-9))


def frequency(events: int, trials: int) -> dict[str, Any]:
    """``{"rate", "ci95", "events", "trials"}`` with the exact Clopper–Pearson interval."""
    lo, hi = clopper_pearson(int(events), int(trials))
    return {
        "rate": events / trials if trials else math.nan,
        "ci95": [lo, hi],
        "events": int(events),
        "trials": int(trials),
    }


@dataclass
class CalibrationResult:
    """What :func:`calibrate` measured: one entry per (α, tracker, bound), and the rows."""

    env_id: str
    seeds: list[int]
    risk_budget: float | None
    combos: list[dict[str, Any]]
    rows: list[dict[str, Any]] = field(default_factory=list)
    out: Path | None = None
    files: list[Path] = field(default_factory=list)
    wall_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The content of ``calibration.json``."""
        data = asdict(self)
        data.pop("rows")
        data.pop("files")
        data["out"] = None if self.out is None else str(self.out)
        return data


def _summarize(rows: Sequence[Mapping[str, Any]], budget: float | None) -> dict[str, Any]:
    ok = [r for r in rows if r["status"] == "ok"]
    total = {key: sum(int(r[key]) for r in ok) for key in COUNT_KEYS}
    collisions = sum(bool(r["collision"]) for r in ok)
    out: dict[str, Any] = {
        "episodes": len(rows),
        "errors": len(rows) - len(ok),
        "plans": total["plans"],
        "event": frequency(total["events"], total["trials"]),
        "active_event": frequency(total["active_events"], total["active_trials"]),
        "outside": frequency(total["outside"], total["trials"]),
        "episode_collision": frequency(collisions, len(ok)),
    }
    if budget is not None:
        out["risk_budget"] = budget
    return out


def _check(
    alphas: Sequence[float],
    trackers: Sequence[str],
    bounds: Sequence[str],
    episodes: int,
    budget: float | None = None,
) -> None:
    from planners.prediction import TrackerKind
    from planners.risk import check_alpha

    if not alphas:
        raise ValueError("give at least one α, e.g. --alpha 0.01,0.05,0.1,0.2")
    for a in alphas:
        check_alpha(a)
    check_budget_alphas(
        alphas, budget, "give one α with --risk-budget, or leave --risk-budget out to calibrate α"
    )
    known = TrackerKind.__args__  # type: ignore[attr-defined]
    for t in trackers:
        if t not in known:
            raise ValueError(f"unknown tracker {t!r}; choose from {', '.join(known)}")
    for b in bounds:
        if b not in ("ellipse", "halfspace"):
            raise ValueError(f"unknown risk bound {b!r}; choose from ellipse, halfspace")
    # a value given twice ran its cells twice, each summarized over both copies' rows
    for flag, values in (
        ("--alpha", [float(a) for a in alphas]),
        ("--tracker", trackers),
        ("--risk-bound", bounds),
    ):
        twice = first_repeat(values)
        if twice is not None:
            shown = f"{twice:g}" if isinstance(twice, float) else str(twice)
            raise ValueError(f"{flag} lists {shown} twice; give each value once")
    check_count(episodes, "--episodes")


#: the RaltperConfig fields calibrate sets per combination, and the flag that sweeps each
SWEPT_FIELDS = {"alpha": "--alpha", "tracker": "--tracker", "risk_bound": "--risk-bound"}


def _check_policy_config(
    policy_config: Mapping[str, Any] | None, risk_budget: float | None
) -> None:
    """``ValueError`` for a policy config that sets a field calibrate sets itself (each
    combination's α, tracker and bound, and ``--risk-budget``): it would be replaced
    silently."""
    if policy_config is None:
        return
    if not isinstance(policy_config, Mapping):
        raise ValueError(f"--policy-config must be a JSON object, got {policy_config!r}")
    for key, flag in SWEPT_FIELDS.items():
        if key in policy_config:
            raise ValueError(
                f"--policy-config sets {key!r}, which calibrate sets for each combination "
                f"(it would be replaced): give it with {flag} instead, e.g. "
                f"{flag} {policy_config[key]}"
            )
    if risk_budget is not None and "risk_budget" in policy_config:
        raise ValueError(
            "the risk budget is given twice (--risk-budget and --policy-config's risk_budget); "
            "give it once, with --risk-budget"
        )


def _check_dynamic(env: Any) -> None:
    """``ValueError`` naming the envs that have them, for an env without dynamic obstacles
    (:meth:`~raltper_gym.envs.common.CommonEnvMixin.has_dynamic_obstacles` of its config, so
    a highway with ``vehicles_count`` 0 is one): its plans hold no chance constraints, so
    there is nothing to calibrate."""
    inner = env.unwrapped
    if type(inner).has_dynamic_obstacles(inner.config):
        return
    import gymnasium as gym

    from raltper_gym import env_class
    from raltper_gym.envs.common import CommonEnvMixin

    ids: list[str] = []
    for env_id in sorted(gym.registry):
        if env_id.startswith("Raltper"):
            cls = env_class(env_id)
            dynamic = isinstance(cls, type) and issubclass(cls, CommonEnvMixin)
            if dynamic and cls.has_dynamic_obstacles():
                ids.append(env_id)
    name = env.spec.id if env.spec is not None else type(inner).__name__
    # the class has them by default: this config removed them (a highway without cars)
    why = " with this --env-config" if type(inner).has_dynamic_obstacles() else ""
    raise ValueError(
        f"{name} has no dynamic obstacles{why}, so its plans hold no chance constraints to "
        f"calibrate; choose an env with walkers or cars: {', '.join(ids)}"
    )


def calibrate(
    env_id: str,
    alphas: Sequence[float],
    episodes: int,
    seed: int = 0,
    *,
    trackers: Sequence[str] = ("kf",),
    risk_bounds: Sequence[str] = ("ellipse", "halfspace"),
    risk_budget: float | None = None,
    env_config: Mapping[str, Any] | None = None,
    policy_config: Mapping[str, Any] | None = None,
    workers: int | None = None,
    backend: str | None = None,
    address: str | None = None,
    out: str | Path | None = None,
    plots: bool = True,
    callback: Callable[[int, int, Mapping[str, Any]], None] | None = None,
    overwrite: bool = False,
) -> CalibrationResult:
    """Measure the realised risk of every (α, tracker, bound) on seeds ``seed …``.

    Every bad input raises ``ValueError`` before the first episode (the env and a policy of
    each combination are built on a probe env first): among them an env without dynamic
    obstacles (nothing to calibrate) and a ``policy_config`` that sets ``alpha``,
    ``tracker`` or ``risk_bound`` (calibrate sets them per combination: give them in
    ``alphas``, ``trackers``, ``risk_bounds``). ``out`` receives
    ``calibration_episodes.csv``-like rows in ``calibration.json`` and ``reliability.png``;
    an ``out`` that holds either already raises ``FileExistsError`` before any episode,
    unless ``overwrite=True`` (``raltper calibrate`` refuses any non-empty ``--out``).
    """
    t0 = time.perf_counter()
    _check_policy_config(policy_config, risk_budget)
    if risk_budget is None and policy_config is not None:
        risk_budget = policy_config.get("risk_budget")  # the results are then against it
    _check(alphas, trackers, risk_bounds, episodes, risk_budget)
    seed = check_seed(seed)
    n_workers = check_workers(workers)
    backend = backend or ("process" if n_workers > 1 else "serial")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    seeds = list(range(int(seed), int(seed) + int(episodes)))
    combos = list(itertools.product([float(a) for a in alphas], trackers, risk_bounds))
    probe = make_env(env_id, env_config)
    try:
        _check_dynamic(probe)
        for a, t, b in combos:
            task = CalibrationTask(
                env_id, seeds[0], a, t, b, env_config, policy_config, risk_budget
            )
            build_policy("raltper", probe, _settings(task), seeds[0])  # RaltperConfig checks β
    finally:
        probe.close()
    out_dir = None if out is None else Path(out)
    if out_dir is not None:
        check_out_folder(out_dir)
        found = [n for n in CALIBRATION_FILES if (out_dir / n).exists()]
        if found and not overwrite:
            raise FileExistsError(
                f"{out_dir} holds a calibration already ({', '.join(found)}); pass "
                "overwrite=True to replace it, or choose a new folder"
            )
    tasks = [
        CalibrationTask(env_id, s, a, t, b, env_config, policy_config, risk_budget)
        for s in seeds
        for a, t, b in combos
    ]
    rows: list[dict[str, Any]] = []
    stream = run_tasks(
        tasks, backend, n_workers, address=address, fn=calibration_episode, on_error=_error_row
    )
    for row in stream:
        rows.append(row)
        if callback is not None:
            callback(len(rows), len(tasks), row)
    rows.sort(key=lambda r: (r["alpha"], r["tracker"], r["risk_bound"], r["seed"]))
    summary = []
    for a, t, b in combos:
        mine = [r for r in rows if (r["alpha"], r["tracker"], r["risk_bound"]) == (a, t, b)]
        summary.append({"alpha": a, "tracker": t, "risk_bound": b, **_summarize(mine, risk_budget)})
    result = CalibrationResult(env_id, seeds, risk_budget, summary, rows, out_dir)
    result.wall_s = time.perf_counter() - t0
    if out_dir is not None:
        data = result.as_dict()
        data["episodes"] = [jsonable(r) for r in rows]
        result.files.append(write_json(out_dir / "calibration.json", data))
        if plots:
            result.files.append(plot_reliability(result, out_dir / "reliability.png"))
    return result


def plot_reliability(result: CalibrationResult, path: Path) -> Path:
    """Stated risk α (x) against realised frequency (y) with 95 % intervals and the diagonal,
    per tracker and bound: all constraints and the binding ones."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharex=True, sharey=True)
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for combo in result.combos:
        groups.setdefault((combo["tracker"], combo["risk_bound"]), []).append(combo)
    alphas = sorted({c["alpha"] for c in result.combos})
    for ax, key, title in (
        (axes[0], "event", "every constraint"),
        (axes[1], "active_event", f"binding constraints (margin < {ACTIVE_M:g} m)"),
    ):
        ax.plot(alphas, alphas, "k--", lw=1, label="realised = stated")
        for (tracker, bound), combos in sorted(groups.items()):
            combos = sorted(combos, key=lambda c: c["alpha"])
            x = np.array([c["alpha"] for c in combos])
            y = np.array([c[key]["rate"] for c in combos], dtype=float)
            ci = np.array([c[key]["ci95"] for c in combos], dtype=float).reshape(-1, 2)
            yerr = np.vstack([np.maximum(y - ci[:, 0], 0), np.maximum(ci[:, 1] - y, 0)])
            ax.errorbar(x, y, yerr=yerr, marker="o", capsize=3, label=f"{bound}, {tracker}")
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.set_xlabel("stated risk α per step and obstacle")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("realised frequency of dist(footprint, true centre) < d_min")
    axes[1].legend(fontsize=8)
    fig.suptitle(f"{result.env_id}: reliability of the risk bounds ({len(result.seeds)} seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
