"""The stress suite: RALTPER with a risk budget against the nominal MPC with a fixed buffer.

For every scenario of the suite (and the paper lane for reference) this evaluates ``raltper``
with ``RaltperConfig(risk_budget=β)`` and ``nominal-margin`` on the same seeds (the harness:
identical worlds, process executor, resumable per scenario under ``--out``), then prints one
markdown table: success and collision rates with 95 % Clopper–Pearson intervals, fallbacks per
step and by what ran (verified contingencies, soft plans, braking, unverified continuations),
CPU-cap hits per solve, waits (plans declined for want of a verified contingency), and whether
RALTPER dominates, is dominated by, or trades off against ``nominal-margin`` in
(collision rate, success rate).

    python benchmarks/stress.py --episodes 100 --out runs/stress [--budget 0.05] [--workers 2]

An interrupted run continues where it stopped (each scenario's folder is resumed).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from raltper_eval import evaluate

SUITE = (
    "RaltperLaneCrowd-v0",
    "RaltperCrossing-v0",
    "RaltperLaneErratic-v0",
    "RaltperOpenAreaDynamic-v0",
)
POLICIES = ("raltper", "nominal-margin")
#: the fallbacks by what ran (they sum to ``fallbacks``)
_KINDS = ("contingencies", "soft_plans", "brakes", "continuations")


def _cell(s: dict[str, Any], key: str) -> str:
    lo, hi = s[f"{key}_ci95"]
    return f"{s[key]:.2f} [{lo:.2f}, {hi:.2f}]"


def _relation(ours: dict[str, Any], other: dict[str, Any]) -> str:
    """'dominates', 'dominated' or 'trade-off' in (lower collision rate, higher success)."""
    c0, s0 = ours["collision_rate"], ours["success_rate"]
    c1, s1 = other["collision_rate"], other["success_rate"]
    if (c0, s0) == (c1, s1):
        return "equal"
    if c0 <= c1 and s0 >= s1:
        return "dominates"
    if c0 >= c1 and s0 <= s1:
        return "dominated"
    return "trade-off"


def run(env_id: str, episodes: int, seed: int, budget: float, workers: int, out: Path) -> dict:
    folder = out / env_id
    resume = folder.is_dir() and any(folder.iterdir())
    result = evaluate(
        env_id,
        list(POLICIES),
        episodes=episodes,
        seed=seed,
        workers=workers,
        backend="process" if workers > 1 else "serial",
        out=folder,
        policy_config={"risk_budget": budget},
        plots=False,
        resume=resume,
    )
    return result.summary


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=float, default=0.05, help="β of RALTPER")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="runs/stress")
    p.add_argument("--envs", default=",".join(SUITE), help="comma-separated env ids")
    args = p.parse_args(argv)
    out = Path(args.out)
    rows = []
    for env_id in args.envs.split(","):
        t0 = time.perf_counter()
        summary = run(env_id, args.episodes, args.seed, args.budget, args.workers, out)
        ours, other = summary["policies"]["raltper"], summary["policies"]["nominal-margin"]
        rows.append((env_id, ours, other, time.perf_counter() - t0))
        print(f"{env_id}: done in {time.perf_counter() - t0:.0f} s", flush=True)
    print(f"\n{args.episodes} seeds from {args.seed}; raltper with risk_budget = {args.budget}\n")
    print(
        "| scenario | policy | success [95% CI] | collision [95% CI] | fallbacks / step | "
        "contingency / soft / brake / continuation | cap hits / solve | waits | "
        "vs nominal-margin |"
    )
    print("|---|---|---|---|---:|---|---:|---:|---|")
    for env_id, ours, other, _ in rows:
        for name, s in (("raltper", ours), ("nominal-margin", other)):
            relation = _relation(ours, other) if name == "raltper" else ""
            print(
                f"| {env_id} | {name} | {_cell(s, 'success_rate')} | "
                f"{_cell(s, 'collision_rate')} | {s['fallback_rate']:.4f} | "
                f"{' / '.join(str(s[k]) for k in _KINDS)} | "
                f"{s['cap_hit_rate']:.4f} | {s['waits']} | {relation} |"
            )
    (out / "stress.json").write_text(
        json.dumps({env: {"raltper": o, "nominal-margin": n} for env, o, n, _ in rows}, default=str)
    )


if __name__ == "__main__":
    main()
