"""Evaluation throughput: episodes per minute of ``raltper`` on RaltperLane-v0, per executor.

Runs the same seeds with the serial executor, a process pool of 2 workers, and Ray attached
to a one-node cluster started here with ``ray start --head`` (2 CPUs), prints a markdown table,
and checks that the three give identical rows (every non-timing column of ``episodes.csv``;
exit status 1, with the differing rows, when they do not). 40 seeds take several minutes on
2 cores.

    python benchmarks/eval_throughput.py [--seeds 40] [--workers 2] [--env RaltperLane-v0]
                                         [--policy-config '{"horizon": 20}']
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Sequence
from typing import Any

from raltper_eval import evaluate
from raltper_eval.executors import ray_head
from raltper_eval.rollout import row_differences


def _run(label: str, args: argparse.Namespace, **kw: Any) -> tuple[str, float, list[dict]]:
    t0 = time.perf_counter()
    res = evaluate(args.env, [args.policy], episodes=args.seeds, seed=args.seed, plots=False,
                   policy_config=args.config, **kw)  # fmt: skip
    wall = time.perf_counter() - t0
    errors = len(res.errors)
    print(f"  {label}: {wall:.0f} s, {errors} errors", flush=True)
    return label, wall, res.rows


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="RaltperLane-v0")
    p.add_argument("--policy", default="raltper")
    p.add_argument("--seeds", type=int, default=40)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--policy-config", default=None, help="RaltperConfig fields as JSON")
    args = p.parse_args(argv)
    args.config = json.loads(args.policy_config) if args.policy_config else None
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{args.policy} on {args.env}, {args.seeds} seeds; load average {load:.1f}", flush=True)
    runs = [_run("serial", args, backend="serial")]
    runs.append(_run(f"process ({args.workers} workers)", args, backend="process",
                     workers=args.workers))  # fmt: skip
    with ray_head(num_cpus=args.workers) as address:
        runs.append(_run(f"ray attached ({args.workers} CPUs, incl. attach)", args, backend="ray",
                         address=address))  # fmt: skip
    base = runs[0][2]
    diffs = {label: row_differences(base, rows) for label, _, rows in runs[1:]}
    same = not any(diffs.values())
    print()
    print(f"{args.policy} on {args.env}: {args.seeds} episodes per executor, "
          f"{os.cpu_count()} cores ({platform.processor() or platform.machine()}), "
          f"load average at start {load:.1f}; rows "
          f"{'identical' if same else 'NOT identical'} across executors")  # fmt: skip
    print()
    print("| executor | wall s | episodes / min | speed-up |")
    print("|---|---:|---:|---:|")
    for label, wall, _ in runs:
        rate = 60.0 * args.seeds / wall
        print(f"| {label} | {wall:.0f} | {rate:.1f} | {runs[0][1] / wall:.2f}x |")
    for label, diff in diffs.items():
        if diff:
            capped = [k for k, d in diff.items() if "Maximum_CpuTime" in str(d)]
            cols = sorted({c for d in diff.values() for c in d})
            print(f"\n{label} differs from serial in {len(diff)} rows ({len(capped)} of them "
                  f"with an IPOPT CPU-time cap hit): {', '.join(cols)}")  # fmt: skip
            for key, d in list(diff.items())[:5]:
                print(f"  {key}: " + ", ".join(f"{c} {a!r} vs {b!r}" for c, (a, b) in d.items()
                                               if c in ("steps", "iterations_total",
                                                        "solver_statuses")))  # fmt: skip
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
