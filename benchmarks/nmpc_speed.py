"""NMPC solve times: closed loops, a naive rebuild-every-step baseline, and a scaling table.

    python benchmarks/nmpc_speed.py [--seeds 3] [--naive-steps 15] [--quick]

1. Closed loop of RaltperPolicy with N = 20 on RaltperLane-v0 and RaltperOpenArea-v0:
   per-solve wall time median / p95 / max (ms) and IPOPT iterations.
2. The same control cycles solved by a naive planner that rebuilds the identical NLP with
   ``casadi.Opti`` at every step (graph construction + solver creation + solve), and the
   ratio naive / ours (per control cycle, both including their own set-up work per cycle).
3. Scaling: N ∈ {10, 20, 40} × pedestrians ∈ {1, 4, 8} in a straight 6 m wide corridor.
4. Hybrid A* on the paper open area and on an unreachable goal.
Target (this 2-core machine): lane median ≤ 6 ms, p95 ≤ 15 ms; open area median ≤ 13 ms,
p95 ≤ 30 ms; naive / ours ≥ 20×; Hybrid A* ≤ 100 ms on the paper map.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from typing import Any

import casadi as ca
import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401
from planners import RaltperConfig, RaltperPolicy
from planners.collision import ellipse_block, polygon_block
from planners.hybrid_astar import HybridAStar, HybridAStarConfig
from planners.nmpc import EllipseSlot, NMPCConfig, NMPCProblem, PolygonSlot
from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.geometry import Polygon
from raltper_gym.scenarios import Scenario, open_area_paper

_TARGETS = {"RaltperLane-v0": (6.0, 15.0), "RaltperOpenArea-v0": (13.0, 30.0)}


def _stats(ms: list[float]) -> tuple[float, float, float]:
    a = np.asarray(ms)
    return float(np.median(a)), float(np.percentile(a, 95)), float(a.max())


# --------------------------------------------------------------------------- closed loops
def closed_loop(env_id: str, seeds: range, horizon: int = 20) -> dict[str, Any]:
    """Run RaltperPolicy; record solve times, iterations and the NLP inputs of every cycle."""
    env = gym.make(env_id)
    policy = RaltperPolicy.from_env(env, RaltperConfig(horizon=horizon))
    ms, iters, cycles, outcomes = [], [], [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        policy.reset()
        while True:
            action, _ = policy.predict(obs)
            d = policy.last_info[0]
            ms.append(d["solve_ms"])
            iters.append(d["iterations"])
            planner = policy._planners[0]
            assert planner is not None
            cycles.append((planner, planner.last_inputs, d))
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                outcomes.append(bool(info["is_success"]))
                break
    return {"ms": ms, "iters": iters, "cycles": cycles, "success": outcomes}


# --------------------------------------------------------------------------- the naive planner
def naive_solve(
    problem: NMPCProblem,
    x0: np.ndarray,
    goal: np.ndarray,
    reference: np.ndarray,
    drivable: Polygon,
    ellipses: list[EllipseSlot],
    polygons: list[PolygonSlot],
    guess: np.ndarray,
) -> float:
    """Build the same NLP with ``casadi.Opti`` (numbers as constants) and solve it; ms."""
    t0 = time.perf_counter()
    cfg, model, N = problem.config, problem.model, problem.N
    fp = problem.footprint
    assert isinstance(fp, Polygon)
    G, g = fp.A, fp.b
    opti = ca.Opti()
    X = opti.variable(model.nx, N + 1)
    U = opti.variable(model.nu, N)
    scale = ca.DM(1.0 / np.abs(model.control_upper))
    J = 0
    for k in range(1, N):
        d = X[:, k] - ca.DM(reference[k])
        J += cfg.w_ref * ca.dot(d, d)
    for k in range(1, N + 1):
        d = X[:2, k] - ca.DM(goal[:2])
        J += cfg.w_goal * ca.dot(d, d)
    for k in range(N):
        uk = U[:, k] * scale
        du = (U[:, k] - (ca.DM.zeros(model.nu) if k == 0 else U[:, k - 1])) * scale
        J += cfg.w_u * ca.dot(uk, uk) + cfg.w_du * ca.dot(du, du)
    opti.minimize(J)
    opti.subject_to(X[:, 0] == ca.DM(x0))
    for k in range(N):
        opti.subject_to(X[:, k + 1] == model.step_casadi(X[:, k], U[:, k], cfg.dt))
        opti.subject_to(opti.bounded(model.control_lower, U[:, k], model.control_upper))
    Ad, bd = ca.DM(drivable.A), ca.DM(drivable.b)
    for k in range(1, N + 1):
        c, s = ca.cos(X[2, k]), ca.sin(X[2, k])
        for v in fp.vertices:
            corner = ca.vertcat(X[0, k] + c * v[0] - s * v[1], X[1, k] + s * v[0] + c * v[1])
            opti.subject_to(ca.mtimes(Ad, corner) - bd <= -cfg.drivable_margin)
    blocks = []
    for slot in ellipses:
        for k in range(N):
            lam = opti.variable(2)
            mu = opti.variable(G.shape[0])
            opti.subject_to(mu >= 0)
            opti.set_initial(lam, np.array([-1.0, 0.0]))
            opti.set_initial(mu, np.full(G.shape[0], 0.25))
            blocks.append(
                ellipse_block(
                    X[:2, k + 1],
                    X[2, k + 1],
                    lam,
                    mu,
                    G,
                    g,
                    ca.DM(slot.means[k]),
                    ca.DM(slot.covs[k]),
                    slot.kappa,
                    slot.d_min,
                    eps=cfg.eps,
                )
            )
    for poly in polygons:
        for k in range(N):
            lam = opti.variable(poly.A.shape[0])
            mu = opti.variable(G.shape[0])
            opti.subject_to(lam >= 0)
            opti.subject_to(mu >= 0)
            opti.set_initial(lam, np.full(poly.A.shape[0], 0.2))
            opti.set_initial(mu, np.full(G.shape[0], 0.2))
            blocks.append(
                polygon_block(
                    X[:2, k + 1],
                    X[2, k + 1],
                    lam,
                    mu,
                    G,
                    g,
                    ca.DM(poly.A),
                    ca.DM(poly.b),
                    poly.d_min,
                    center=ca.DM(poly.centers[k]),
                    cov=ca.DM(poly.covs[k]),
                    kappa=poly.kappa,
                    eps=cfg.eps,
                )
            )
    for blk in blocks:
        for expr, lb, ub in zip(blk.g, blk.lbg, blk.ubg, strict=True):
            if lb == ub:
                opti.subject_to(expr == lb)
            elif math.isinf(ub):
                opti.subject_to(expr >= lb)
            else:
                opti.subject_to(expr <= ub)
    states = problem.states_of(guess)
    controls = problem.controls_of(guess)
    opti.set_initial(X, states.T)
    opti.set_initial(U, controls.T)
    opti.solver(
        "ipopt",
        {"print_time": False},
        {"print_level": 0, "sb": "yes", "tol": cfg.tol, "max_iter": cfg.max_iter},
    )
    try:
        opti.solve()
    except RuntimeError:
        pass  # counted all the same: the time was spent
    return 1e3 * (time.perf_counter() - t0)


def naive_ratio(run: dict[str, Any], steps: int) -> tuple[float, float]:
    """Median ms of the naive planner over the first ``steps`` cycles, and ours there."""
    naive, ours = [], []
    for planner, inp, d in run["cycles"][:steps]:
        slots = [s for s in inp["ellipses"] if s is not None]
        naive.append(
            naive_solve(
                planner.problem,
                inp["x0"],
                inp["goal"],
                inp["reference"],
                planner.scenario.drivable,
                slots,
                inp["polygons"],
                inp["w0"],
            )
        )
        ours.append(d["solve_ms"])
    return float(np.median(naive)), float(np.median(ours))


# --------------------------------------------------------------------------- scaling
def scaling(horizons: tuple[int, ...], counts: tuple[int, ...], steps: int = 25) -> list[tuple]:
    """Median solve ms and iterations in a corridor with ``n`` walkers, per (N, n)."""
    model = DifferentialDrive()
    fp = Polygon.rectangle(3.0, 2.0)
    drivable = Polygon.rectangle(80.0, 6.0, center=(35.0, 0.0))
    rows = []
    rng = np.random.default_rng(0)
    for N in horizons:
        for n in counts:
            prob = NMPCProblem(model, fp, NMPCConfig(horizon=N, n_ellipse_slots=n))
            peds = np.column_stack((rng.uniform(8, 40, n), rng.choice([-2.3, 2.3], n)))
            x = np.zeros(3)
            goal = np.array([60.0, 0.0])
            prev = None
            ms, its = [], []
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
                ref = np.zeros((N + 1, 3))
                ref[:, 0] = x[0] + 1.6 * 0.1 * np.arange(N + 1)
                if prev is not None:
                    ref = np.vstack([prev.states[1:], prev.states[-1:]])
                p, lbg = prob.parameters(x, goal, ref, np.zeros(2), drivable, slots)
                if prev is None:
                    w0 = prob.initial_guess(ref, np.tile([1.6, 0.0], (N, 1)), slots)
                    res = prob.solve(p, lbg, w0)
                else:
                    w0 = prob.shift(prev.w, "w")
                    w0[prob.w_slice("x0")] = x
                    res = prob.solve(
                        p, lbg, w0, prob.shift(prev.lam_g, "g"), prob.shift(prev.lam_x, "w")
                    )
                ms.append(res.solve_ms)
                its.append(res.iterations)
                prev = res if res.success else None
                u = res.controls[0] if res.success else np.zeros(2)
                x = model.step(x, u, 0.1)
            rows.append((N, n, *_stats(ms), float(np.median(its))))
    return rows


# --------------------------------------------------------------------------- Hybrid A*
def astar_times(runs: int = 10) -> list[tuple[str, float, str]]:
    """Median wall ms (build + plan) of Hybrid A* on the paper map and on an unreachable goal."""
    sc = open_area_paper()
    out = []
    enclosed = replace(
        sc,
        goal=np.array([9.0, 9.0, 0.0]),
        static_obstacles=(
            *sc.static_obstacles,
            Polygon.rectangle(8.0, 0.6, center=(9.0, 5.2)),
            Polygon.rectangle(0.6, 7.0, center=(5.3, 9.0)),
        ),
    )
    cases: list[tuple[str, Scenario]] = [("paper open area", sc), ("unreachable goal", enclosed)]
    for name, scen in cases:
        times, msg = [], ""
        for _ in range(runs):
            t0 = time.perf_counter()
            res = HybridAStar.from_scenario(scen, HybridAStarConfig()).plan(
                [float(v) for v in scen.start], [float(v) for v in scen.goal]
            )
            times.append(1e3 * (time.perf_counter() - t0))
            msg = res.message
        out.append((name, float(np.median(times)), msg))
    return out


def main(argv: list[str] | None = None) -> str:
    """Run every benchmark; returns (and prints) the markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--naive-steps", type=int, default=15)
    ap.add_argument("--quick", action="store_true", help="smaller scaling table")
    args = ap.parse_args(argv)
    lines = [
        "### Closed loop, N = 20 (per solve)",
        "",
        "| env | solves | median ms | p95 ms | max ms | median iters | target median / p95 "
        "| naive Opti ms | ours ms (same cycles) | naive / ours |",
        "|---|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for env_id, seeds in (("RaltperLane-v0", range(args.seeds)), ("RaltperOpenArea-v0", range(1))):
        run = closed_loop(env_id, seeds)
        med, p95, mx = _stats(run["ms"])
        naive, ours = naive_ratio(run, args.naive_steps)
        t_med, t_p95 = _TARGETS[env_id]
        lines.append(
            f"| {env_id} | {len(run['ms'])} | {med:.1f} | {p95:.1f} | {mx:.1f} | "
            f"{np.median(run['iters']):.0f} | ≤ {t_med:.0f} / ≤ {t_p95:.0f} | {naive:.0f} | "
            f"{ours:.1f} | {naive / ours:.0f}× |"
        )
    horizons, counts = ((10, 20), (1, 4)) if args.quick else ((10, 20, 40), (1, 4, 8))
    lines += [
        "",
        "### Scaling (corridor, walkers as Gaussian ellipses)",
        "",
        "| N | walkers | median ms | p95 ms | max ms | median iters |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for N, n, med, p95, mx, it in scaling(horizons, counts):
        lines.append(f"| {N} | {n} | {med:.1f} | {p95:.1f} | {mx:.1f} | {it:.0f} |")
    lines += [
        "",
        "### Hybrid A* (build + plan, median of 10)",
        "",
        "| case | ms | result |",
        "|---|---:|---|",
    ]
    for name, ms, msg in astar_times():
        lines.append(f"| {name} | {ms:.1f} | {msg} |")
    table = "\n".join(lines)
    print(table)
    return table


if __name__ == "__main__":
    main()
