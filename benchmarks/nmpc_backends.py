"""Solver backends side by side: replayed IPOPT cycles, closed-loop outcomes, scaling.

    python benchmarks/nmpc_backends.py [--lane-seeds 20] [--highway-steps 150] [--quick]
        [--skip replay closed scaling qp]

1. **Replay.** Closed loops of RALTPER with IPOPT (the default backend) on RaltperLane-v0
   (N = 30), the paper's open area (N = 30) and RaltperHighway-v0 (K = 5, its preset) record
   every cycle's NLP inputs (parameters, bounds, primal and multiplier warm starts). Each
   cycle is then solved by every backend (the warm starts translated by block name,
   :meth:`NMPCProblem.translate`), the backends interleaved cycle by cycle in a rotating
   order, so that all see the same machine load. Per backend: wall ms median / p95 / p99,
   thread CPU ms median, the solver's success rate and (in brackets) the rate of plans that
   are also slack-free (:attr:`PlanResult.feasible`, the plans the planner may execute), the
   IPOPT / backend ratio of medians, and max |Δu₀| against IPOPT's plan of the same cycle,
   over the cycles where both plans are slack-free (a soft plan is never executed, and its
   u₀ can differ by the whole control range from a feasible one); "p99 warm" leaves out each
   episode's first, cold cycle (no multipliers: sqp-rti solves it with IPOPT). sqp-rti also
   reports its preparation and feedback medians; "dual repair" is gauss-newton with
   ``rti_dual_repair=True``; "rescue" is gauss-newton with ``rti_rescue=True`` (IPOPT,
   warm-started, where the iterations fail); "qp_far_blocks False" is the fastest setting
   with the far distance blocks kept in its QPs (only the rows screened), "qp_screen None"
   with every inequality row in its QPs, "piqp-casadi" with CasADi's PIQP plugin instead of
   PIQP's own package (every row too), "dual repair, rti_max_iter 2" the fastest setting with
   the (compiled) dual repair and at most two QPs a cycle, for the comparisons in the same run.
2. **Closed loop.** Every backend drives lane seeds 0 … ``--lane-seeds``−1 and the paper open
   area through the unchanged planner: success, collisions, fallbacks, and an exact-geometry
   check of every executed plan (the footprint at each planned pose against each risk
   ellipse, static obstacle and the drivable area, with :func:`raltper_gym.geometry.distance`).
3. **Scaling.** N ∈ {10, 20, 40, 80} × walkers ∈ {1, 4, 8} in a 6 m corridor: 15 steps of
   each backend's own closed loop; median wall ms, success rate.
4. **QP solvers.** The QPs the fastest setting (sqp-rti gauss-newton + codegen) solves while
   it replays the recorded cycles of part 1, each solved again by every QP solver sqp-rti
   offers (:mod:`planners.nmpc.qp`: PIQP's package set up once and updated, with every row,
   with the default ``qp_screen`` and with the far blocks left out too (the default),
   CasADi's PIQP, HPIPM with the OCP structure, OSQP),
   interleaved QP by QP in a rotating order: ms a QP (median / p90 / max), failures, and max
   |Δd| against the package's step with every row on the same QP.

Markdown tables on stdout (the load average of the machine in the header).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401  (registers the env ids)
from planners import RaltperConfig, RaltperPolicy, make_policy
from planners.nmpc import EllipseSlot, NMPCConfig, NMPCProblem, PlanResult
from planners.nmpc.backends import SqpRtiBackend
from planners.nmpc.qp import ConicQP, PiqpQP, QPData, RecordingQP, RtiQP
from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.geometry import Disk, Ellipse, Polygon, distance

#: the backends compared: (label, NMPCConfig overrides)
VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("ipopt", {"backend": "ipopt"}),
    ("ipopt+codegen", {"backend": "ipopt", "codegen": True}),
    ("fatrop", {"backend": "fatrop"}),
    ("fatrop+codegen", {"backend": "fatrop", "codegen": True}),
    ("sqp-rti", {"backend": "sqp-rti"}),
    ("sqp-rti+codegen", {"backend": "sqp-rti", "codegen": True}),
    ("sqp-rti gauss-newton", {"backend": "sqp-rti", "rti_hessian": "gauss-newton"}),
    (
        "sqp-rti gauss-newton+codegen",
        {"backend": "sqp-rti", "rti_hessian": "gauss-newton", "codegen": True},
    ),
    (
        "sqp-rti gauss-newton, dual repair",
        {"backend": "sqp-rti", "rti_hessian": "gauss-newton", "rti_dual_repair": True},
    ),
    (
        "sqp-rti gauss-newton, rescue",
        {"backend": "sqp-rti", "rti_hessian": "gauss-newton", "rti_rescue": True},
    ),
)
#: replayed only, for the comparisons in the same run: the fastest setting with the far
#: distance blocks kept in its QPs, with every row in its QPs (no screening), with CasADi's
#: PIQP plugin (the same QP steps, every row, set up on every call) instead of PIQP's own
#: package, and with the dual repair and at most two QPs a cycle
REPLAY_ONLY: tuple[tuple[str, dict[str, Any]], ...] = (
    (
        "sqp-rti gauss-newton+codegen, qp_far_blocks False",
        {
            "backend": "sqp-rti",
            "rti_hessian": "gauss-newton",
            "codegen": True,
            "qp_far_blocks": False,
        },
    ),
    (
        "sqp-rti gauss-newton+codegen, qp_screen None",
        {
            "backend": "sqp-rti",
            "rti_hessian": "gauss-newton",
            "codegen": True,
            "qp_screen": None,
        },
    ),
    (
        "sqp-rti gauss-newton+codegen, piqp-casadi",
        {
            "backend": "sqp-rti",
            "rti_hessian": "gauss-newton",
            "codegen": True,
            "qp_solver": "piqp-casadi",
        },
    ),
    (
        "sqp-rti gauss-newton+codegen, dual repair, rti_max_iter 2",
        {
            "backend": "sqp-rti",
            "rti_hessian": "gauss-newton",
            "codegen": True,
            "rti_dual_repair": True,
            "rti_max_iter": 2,
        },
    ),
)
TARGETS = {"lane": (2.0, 8.0), "open area": (4.0, 15.0), "highway K=5": (5.0, math.inf)}


def _pct(a: Sequence[float], q: float) -> float:
    return float(np.percentile(np.asarray(a, dtype=float), q)) if len(a) else math.nan


# --------------------------------------------------------------------------- 1. replay
@dataclass
class Cycle:
    """One control cycle's NLP inputs (IPOPT's layout) and IPOPT's result."""

    p: np.ndarray
    lbg: np.ndarray
    w0: np.ndarray
    lam_g0: np.ndarray | None
    lam_x0: np.ndarray | None
    result: PlanResult


@dataclass
class Recording:
    problem: NMPCProblem
    cycles: list[Cycle] = field(default_factory=list)


def record(
    env: gym.Env[Any, Any], make: Callable[[], Any], seeds: Sequence[int], steps: int
) -> Recording:
    """Closed loops with IPOPT; every solve's inputs and result (``NMPCProblem.solve`` is
    wrapped for the duration, so the first, cold cycle of each episode is recorded too)."""
    cycles: list[Cycle] = []
    problems: list[NMPCProblem] = []
    real = NMPCProblem.solve

    def spy(
        self: NMPCProblem,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> PlanResult:
        res = real(self, p, lbg, w0, lam_g0, lam_x0)
        cycles.append(Cycle(p, lbg, w0, lam_g0, lam_x0, res))
        if not any(q is self for q in problems):
            problems.append(self)
        return res

    NMPCProblem.solve = spy  # type: ignore[method-assign]
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            policy = make()
            for k in range(steps):
                action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
                obs, _, term, trunc, _ = env.step(action)
                if term or trunc:
                    break
    finally:
        NMPCProblem.solve = real  # type: ignore[method-assign]
    assert len(problems) == 1, "one NLP per recording"
    return Recording(problems[0], cycles)


def _inputs(
    prob: NMPCProblem, base: NMPCProblem, cyc: Cycle
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """A recorded cycle's ``lbg``, warm start and multipliers (:meth:`NMPCProblem.solve`'s
    arguments after ``p``), translated to ``prob``."""
    w0 = prob.translate(base, cyc.w0, "w")
    lbg = prob.translate(base, cyc.lbg, "lbg")
    if cyc.lam_g0 is None or cyc.lam_x0 is None:
        return lbg, w0, None, None
    return (
        lbg,
        w0,
        prob.translate(base, cyc.lam_g0, "lam_g"),
        prob.translate(base, cyc.lam_x0, "lam_x"),
    )


def recording_case(env_id: str) -> tuple[gym.Env[Any, Any], Callable[[], Any]]:
    """The env of a replayed case and the policy recorded on it: RALTPER's defaults, the
    highway with K = 5 cars and its preset."""
    if "Highway" in env_id:
        env = gym.make(env_id, config={"obstacles_count": 5})
        return env, lambda: make_policy("raltper", env)
    env = gym.make(env_id)
    return env, lambda: RaltperPolicy.from_env(env)


def replay(
    rec: Recording, variants: Sequence[tuple[str, dict[str, Any]]]
) -> dict[str, dict[str, Any]]:
    """Every recorded cycle on every variant, interleaved in a rotating order."""
    base = rec.problem
    probs = {
        name: NMPCProblem(base.model, base.footprint, base.config.replace(**kw))
        for name, kw in variants
    }
    out: dict[str, dict[str, Any]] = {
        name: {
            "ms": [],
            "cpu": [],
            "prep": [],
            "feedback": [],
            "ok": [],
            "feasible": [],
            "du": [],
            "iters": [],
            "warm": [],
        }
        for name in probs
    }
    names = list(probs)
    for i, cyc in enumerate(rec.cycles):
        order = names[i % len(names) :] + names[: i % len(names)]
        for name in order:
            prob = probs[name]
            lbg, w0, lam_g, lam_x = _inputs(prob, base, cyc)
            t0 = time.thread_time()
            res = prob.solve(cyc.p, lbg, w0, lam_g, lam_x)
            cpu = 1e3 * (time.thread_time() - t0)
            o = out[name]
            o["ms"].append(res.solve_ms)
            o["cpu"].append(cpu)
            o["prep"].append(res.prep_ms)
            o["feedback"].append(res.feedback_ms)
            o["ok"].append(res.success)
            o["feasible"].append(res.feasible)
            o["iters"].append(res.iterations)
            o["warm"].append(lam_g is not None)
            if res.feasible and cyc.result.feasible:
                o["du"].append(float(np.max(np.abs(res.controls[0] - cyc.result.controls[0]))))
    return out


def replay_table(
    title: str, stats: dict[str, dict[str, Any]], target: tuple[float, float]
) -> list[str]:
    ref = float(np.median(stats["ipopt"]["ms"]))
    ref_cpu = float(np.median(stats["ipopt"]["cpu"]))
    lines = [
        f"#### {title}: {len(stats['ipopt']['ms'])} replayed IPOPT cycles "
        f"(target for the fastest: median ≤ {target[0]:g} ms, p99 ≤ {target[1]:g} ms)",
        "",
        "| backend | median ms | p95 ms | p99 ms | p99 warm ms | CPU median ms "
        "| prep / feedback median ms | median iters | success (slack-free) "
        "| IPOPT / backend (wall, CPU) | max abs Δu₀ vs IPOPT, both slack-free |",
        "|---|---:|---:|---:|---:|---:|---|---:|---:|---|---:|",
    ]
    for name, o in stats.items():
        med, cpu = float(np.median(o["ms"])), float(np.median(o["cpu"]))
        warm = [ms for ms, w in zip(o["ms"], o["warm"], strict=True) if w]
        split = (
            f"{np.median(o['prep']):.2f} / {np.median(o['feedback']):.2f}"
            if name.startswith("sqp-rti")
            else "–"
        )
        du = f"{max(o['du']):.2g}" if o["du"] and name != "ipopt" else "–"
        lines.append(
            f"| {name} | {med:.2f} | {_pct(o['ms'], 95):.2f} | {_pct(o['ms'], 99):.2f} | "
            f"{_pct(warm, 99):.2f} | {cpu:.2f} | {split} | {np.median(o['iters']):.0f} | "
            f"{np.mean(o['ok']):.1%} ({np.mean(o['feasible']):.1%}) | "
            f"{ref / med:.1f}×, {ref_cpu / cpu:.1f}× | {du} |"
        )
    return [*lines, ""]


# --------------------------------------------------------------------------- 2. closed loop
def plan_violation(planner: Any, plan: np.ndarray) -> float:
    """How far (m) the plan's poses 1..N come inside a risk region, static obstacle
    (d_min − 1e-3 allowed) or outside the drivable area; 0 for a clean plan."""
    inp = planner.last_inputs
    sc = planner.scenario
    body = planner.footprint
    worst = 0.0
    for k in range(1, len(plan)):
        pose = plan[k][:3]
        if isinstance(body, Disk):
            ego: Polygon | Disk = Disk(pose[:2], body.radius)
            corners, inner = np.atleast_2d(pose[:2]), body.radius
        else:
            ego = body.transformed(pose)
            corners, inner = ego.vertices, 0.0
        worst = max(worst, float(np.max(corners @ sc.drivable.A.T - (sc.drivable.b - inner))))
        row = k - 1
        for slot in inp["ellipses"]:
            if slot is None or row >= len(slot.means):
                continue
            S = slot.kappa**2 * slot.covs[row] + 1e-9 * np.eye(2)
            d = distance(ego, Ellipse(slot.means[row], S))
            worst = max(worst, slot.d_min - 1e-3 - d)
        for pslot in inp["polygons"]:
            if pslot is None or row >= len(pslot.centers):
                continue
            c = pslot.centers[row]
            grow = pslot.kappa * np.sqrt(
                np.einsum("ij,jk,ik->i", pslot.A, pslot.covs[row], pslot.A)
            )
            obst = Polygon.from_halfspaces(pslot.A, pslot.b + pslot.A @ c + grow)
            worst = max(worst, pslot.d_min - 1e-3 - distance(ego, obst))
    return max(worst, 0.0)


def closed_loop(
    env_id: str, seeds: Sequence[int], nmpc: dict[str, Any], steps: int = 400
) -> dict[str, Any]:
    env = gym.make(env_id)
    out: dict[str, Any] = {
        "success": 0,
        "collision": 0,
        "episodes": 0,
        "fallbacks": 0,
        "solves": 0,
        "plans": 0,
        "bad_plans": 0,
        "worst": 0.0,
        "ms": [],
        "steps": [],
    }
    for seed in seeds:
        policy = RaltperPolicy.from_env(env, RaltperConfig(nmpc=NMPCConfig(**nmpc)))
        obs, _ = env.reset(seed=seed)
        info: dict[str, Any] = {}
        for k in range(steps):
            action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
            li = policy.last_info[0]
            planner = policy._planners[0]
            out["ms"].append(li["solve_ms"])
            if li["success"]:
                out["plans"] += 1
                v = plan_violation(planner, li["plan"])
                out["worst"] = max(out["worst"], v)
                out["bad_plans"] += v > 0.0
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        out["steps"].append(k + 1)
        out["episodes"] += 1
        out["success"] += bool(info.get("is_success"))
        out["collision"] += bool(info.get("collision"))
        st = policy.stats()[0]
        out["fallbacks"] += st["fallbacks"]
        out["solves"] += st["solves"]
    return out


# --------------------------------------------------------------------------- 3. scaling
def scaling(
    variants: Sequence[tuple[str, dict[str, Any]]],
    horizons: Sequence[int],
    counts: Sequence[int],
    steps: int = 15,
) -> list[tuple[Any, ...]]:
    model = DifferentialDrive()
    fp = Polygon.rectangle(3.0, 2.0)
    drivable = Polygon.rectangle(80.0, 6.0, center=(35.0, 0.0))
    rows = []
    for N in horizons:
        for n in counts:
            rng = np.random.default_rng(0)
            peds = np.column_stack((rng.uniform(8, 40, n), rng.choice([-2.3, 2.3], n)))
            row: list[Any] = [N, n]
            for _, kw in variants:
                prob = NMPCProblem(model, fp, NMPCConfig(horizon=N, n_ellipse_slots=n, **kw))
                x, goal, prev = np.zeros(3), np.array([60.0, 0.0]), None
                ms, ok = [], []
                for k in range(steps):
                    t_k = (k + 1 + np.arange(N)) * 0.1
                    slots = [
                        EllipseSlot(
                            np.column_stack((p[0] + 0.5 * t_k, np.full(N, p[1]))),
                            np.array([np.eye(2) * (0.01 + 0.0025 * j) for j in range(1, N + 1)]),
                            2.146,
                            0.35,
                        )
                        for p in peds
                    ]
                    if prev is None:
                        ref = np.zeros((N + 1, 3))
                        ref[:, 0] = x[0] + 1.6 * 0.1 * np.arange(N + 1)
                        p_, lbg = prob.parameters(x, goal, ref, np.zeros(2), drivable, slots)
                        w0 = prob.initial_guess(ref, np.tile([1.6, 0.0], (N, 1)), slots)
                        res = prob.solve(p_, lbg, w0)
                    else:
                        ref = np.vstack([prev.states[1:], prev.states[-1:]])
                        p_, lbg = prob.parameters(x, goal, ref, prev.controls[0], drivable, slots)
                        w0 = prob.shift(prev.w, "w")
                        w0[prob.w_slice("x0")] = x
                        res = prob.solve(
                            p_, lbg, w0, prob.shift(prev.lam_g, "g"), prob.shift(prev.lam_x, "w")
                        )
                    if k > 0:  # the cold start is a different solve: leave it out
                        ms.append(res.solve_ms)
                        ok.append(res.feasible)
                    prev = res if res.feasible else None
                    x = model.step(x, res.controls[0] if res.feasible else np.zeros(2), 0.1)
                row += [float(np.median(ms)), float(np.mean(ok))]
            rows.append(tuple(row))
    return rows


# --------------------------------------------------------------------------- 4. QP solvers
#: the setting whose QPs part 4 records (the fastest of part 1)
QP_SOURCE: dict[str, Any] = {"backend": "sqp-rti", "rti_hessian": "gauss-newton", "codegen": True}


def record_qps(rec: Recording) -> tuple[SqpRtiBackend, list[QPData]]:
    """The QPs the :data:`QP_SOURCE` setting solves while it replays ``rec``'s cycles, and
    its backend (the QPs' sparsity and stage structure)."""
    base = rec.problem
    prob = NMPCProblem(base.model, base.footprint, base.config.replace(**QP_SOURCE))
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    real = backend.qp
    backend.qp = spy = RecordingQP(real)
    try:
        for cyc in rec.cycles:
            prob.solve(cyc.p, *_inputs(prob, base, cyc))
    finally:
        backend.qp = real
    return backend, spy.qps


def qp_solvers(backend: SqpRtiBackend, qps: Sequence[QPData]) -> dict[str, dict[str, Any]]:
    """Every QP on every QP solver (fresh ones), interleaved in a rotating order: wall ms a
    QP, failures, and each step's max |Δd| against PIQP's package on the same QP."""
    h_sp, a_sp = backend._h_sp, backend._a_sp
    stages = backend.problem.stage_structure()
    screen = NMPCConfig().qp_screen
    far = PiqpQP(h_sp, a_sp, screen, backend.problem.distance_blocks())
    solvers: list[RtiQP] = [
        PiqpQP(h_sp, a_sp),
        PiqpQP(h_sp, a_sp, screen),
        *([far] if far.shapes else []),  # too few blocks: the screened solver again
        ConicQP("piqp", h_sp, a_sp),
        ConicQP("hpipm", h_sp, a_sp, stages),
        ConicQP("osqp", h_sp, a_sp),
    ]
    out: dict[str, dict[str, Any]] = {s.name: {"ms": [], "failed": 0, "dd": []} for s in solvers}
    for i, qp in enumerate(qps):
        steps: dict[str, np.ndarray] = {}
        for solver in solvers[i % len(solvers) :] + solvers[: i % len(solvers)]:
            t0 = time.perf_counter()
            step = solver.solve(qp)
            out[solver.name]["ms"].append(1e3 * (time.perf_counter() - t0))
            if step is None:
                out[solver.name]["failed"] += 1
            else:
                steps[solver.name] = step[0]
        ref = steps.get(solvers[0].name)
        for name, d in steps.items():
            if ref is not None and name != solvers[0].name:
                out[name]["dd"].append(float(np.max(np.abs(d - ref))))
    return out


def qp_table(title: str, stats: dict[str, dict[str, Any]]) -> list[str]:
    n = len(next(iter(stats.values()))["ms"])
    lines = [
        f"#### QP solvers, {title}: the {n} QPs of one replay of sqp-rti gauss-newton + codegen",
        "",
        "| QP solver | median ms | p90 ms | max ms | failed | max abs Δd vs piqp |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, o in stats.items():
        dd = f"{max(o['dd']):.1e}" if o["dd"] else "–"
        lines.append(
            f"| {name} | {np.median(o['ms']):.2f} | {_pct(o['ms'], 90):.2f} | "
            f"{max(o['ms']):.2f} | {o['failed']} | {dd} |"
        )
    return [*lines, ""]


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lane-seeds", type=int, default=20)
    ap.add_argument(
        "--replay-seeds", type=int, default=3, help="lane seeds recorded for the replay"
    )
    ap.add_argument("--highway-steps", type=int, default=150)
    ap.add_argument("--quick", action="store_true", help="fewer seeds, a smaller scaling table")
    ap.add_argument("--skip", nargs="*", default=(), help="parts to skip: replay closed scaling qp")
    args = ap.parse_args(argv)
    if args.quick:
        args.lane_seeds, args.replay_seeds, args.highway_steps = 3, 1, 60
    load = os.getloadavg()
    lines = [
        f"### NMPC backends ({platform.processor() or platform.machine()}, {os.cpu_count()} "
        f"cores; load average at start {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f})",
        "",
    ]
    print("\n".join(lines), flush=True)

    def emit(new: list[str]) -> None:
        lines.extend(new)
        print("\n".join(new), flush=True)

    if "replay" not in args.skip or "qp" not in args.skip:
        cases: list[tuple[str, str, Sequence[int], int]] = [
            ("lane", "RaltperLane-v0", range(args.replay_seeds), 400),
            ("open area", "RaltperOpenArea-v0", range(1), 400),
        ]
        try:
            import highway_env  # noqa: F401

            cases.append(("highway K=5", "RaltperHighway-v0", range(1), args.highway_steps))
        except ImportError:
            emit(["(highway-env not installed: no highway replay)", ""])
        for label, env_id, seeds, steps in cases:
            rec = record(*recording_case(env_id), seeds, steps)
            if "replay" not in args.skip:
                emit(replay_table(label, replay(rec, VARIANTS + REPLAY_ONLY), TARGETS[label]))
            if "qp" not in args.skip:
                emit(qp_table(label, qp_solvers(*record_qps(rec))))

    if "closed" not in args.skip:
        emit(
            [
                f"#### Closed loop: lane seeds 0–{args.lane_seeds - 1}, paper open area (seed 0)",
                "",
                "| backend | env | success | collisions | fallbacks / solves | solved plans | "
                "plans failing the exact check | worst excess (m) | median ms | steps |",
                "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
            ]
        )
        for label, kw in VARIANTS:
            if kw.get("codegen"):
                continue  # the same functions compiled: the same outcomes
            for env_id, seeds in (
                ("RaltperLane-v0", range(args.lane_seeds)),
                ("RaltperOpenArea-v0", range(1)),
            ):
                o = closed_loop(env_id, seeds, kw)
                emit(
                    [
                        f"| {label} | {env_id} | {o['success']}/{o['episodes']} | "
                        f"{o['collision']} | "
                        f"{o['fallbacks']}/{o['solves']} | {o['plans']} | {o['bad_plans']} | "
                        f"{o['worst']:.1e} | {np.median(o['ms']):.2f} | {sum(o['steps'])} |"
                    ]
                )
        emit([""])

    if "scaling" not in args.skip:
        plain = [(n, kw) for n, kw in VARIANTS if not kw.get("codegen")]
        horizons, counts = ((10, 20), (1, 4)) if args.quick else ((10, 20, 40, 80), (1, 4, 8))
        head = " | ".join(f"{n} ms | {n} ok" for n, _ in plain)
        emit(
            [
                "#### Scaling: corridor, walkers as Gaussian ellipses, 14 warm steps per cell",
                "",
                f"| N | walkers | {head} |",
                "|---:|---:|" + "---:|" * (2 * len(plain)),
            ]
        )
        for row in scaling(plain, horizons, counts):
            cells = " | ".join(
                f"{row[2 + 2 * i]:.2f} | {row[3 + 2 * i]:.0%}" for i in range(len(plain))
            )
            emit([f"| {row[0]} | {row[1]} | {cells} |"])
    return "\n".join(lines)


if __name__ == "__main__":
    main()
