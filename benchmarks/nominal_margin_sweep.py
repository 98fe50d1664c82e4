"""Choose the default buffer of the ``nominal-margin`` baseline by a sweep on the paper lane.

``nominal-margin`` is the NMPC on mean predictions with ``d_min = r + margin`` (a fixed
inflation instead of a risk bound). For each margin this evaluates it on RaltperLane-v0 (paper
settings) on seeds 0..S-1 (the harness, resumable per margin under ``--out``) and prints
success and collision rates (95 % Clopper–Pearson intervals) and the mean time to goal. The
default (``planners.baselines.NOMINAL_MARGIN_M``) is the smallest margin whose collision
count is zero: the cheapest buffer a practitioner tuning on this lane would ship.

    python benchmarks/nominal_margin_sweep.py [--seeds 30] [--margins 0,0.1,0.2,0.3,0.4,0.5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from raltper_eval import evaluate


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--margins", default="0,0.1,0.2,0.3,0.4,0.5")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="runs/nominal_margin_sweep")
    args = p.parse_args(argv)
    out = Path(args.out)
    print(f"RaltperLane-v0 (paper settings), seeds 0..{args.seeds - 1}")
    print("| margin (m) | success [95% CI] | collision [95% CI] | mean time to goal (s) | wall s |")
    print("|---:|---|---|---:|---:|")
    for m in (float(v) for v in args.margins.split(",")):
        folder = out / f"margin_{m:g}"
        t0 = time.perf_counter()
        res = evaluate(
            "RaltperLane-v0",
            ["nominal-margin"],
            episodes=args.seeds,
            workers=args.workers,
            backend="process" if args.workers > 1 else "serial",
            out=folder,
            policy_config={"nominal_margin": m},
            plots=False,
            resume=folder.is_dir() and any(folder.iterdir()),
        )
        s = res.summary["policies"]["nominal-margin"]
        lo, hi = s["success_rate_ci95"]
        clo, chi = s["collision_rate_ci95"]
        print(
            f"| {m:.2f} | {s['success_rate']:.2f} [{lo:.2f}, {hi:.2f}] | "
            f"{s['collision_rate']:.2f} [{clo:.2f}, {chi:.2f}] | {s['mean_time_s']:.1f} | "
            f"{time.perf_counter() - t0:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
