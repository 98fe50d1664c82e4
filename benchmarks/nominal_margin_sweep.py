"""Choose the default buffer of the ``nominal-margin`` baseline by a sweep on the paper lane.

``nominal-margin`` is the NMPC on mean predictions with ``d_min = r + margin`` (a fixed
inflation instead of a risk bound). For each margin this runs the paper's RaltperLane-v0 on
seeds 0..S-1 and prints success and collision rates (95 % Clopper–Pearson intervals) and the
mean time to goal. The default (``planners.baselines.NOMINAL_MARGIN_M``) is the smallest margin
whose collision count is zero, i.e. the cheapest buffer that a practitioner tuning on this lane
would ship.

    python benchmarks/nominal_margin_sweep.py [--seeds 30] [--margins 0,0.1,0.2,0.3,0.4,0.5]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401
from planners import make_policy
from raltper_gym.metrics import clopper_pearson


def episode(args: tuple[float, int]) -> tuple[float, int, bool, bool, float]:
    margin, seed = args
    env = gym.make("RaltperLane-v0")
    policy = make_policy("nominal-margin", env, config={"nominal_margin": margin})
    obs, _ = env.reset(seed=seed)
    success = collision = False
    t_goal = math.nan
    while True:
        action, _ = policy.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        collision |= bool(info["collision"])
        if info["is_success"] and not success:
            success, t_goal = True, float(info["time"])
        if term or trunc:
            break
    return margin, seed, success, collision, t_goal


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--margins", default="0,0.1,0.2,0.3,0.4,0.5")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = p.parse_args(argv)
    margins = [float(m) for m in args.margins.split(",")]
    tasks = [(m, s) for m in margins for s in range(args.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(episode, tasks))
    wall = time.perf_counter() - t0
    print(f"RaltperLane-v0 (paper settings), seeds 0..{args.seeds - 1}, {wall:.0f} s")
    print("| margin (m) | success | collisions | collision rate [95% CI] | mean time to goal (s) |")
    print("|---:|---:|---:|---|---:|")
    for m in margins:
        mine = [r for r in rows if r[0] == m]
        n = len(mine)
        wins = sum(r[2] for r in mine)
        hits = sum(r[3] for r in mine)
        lo, hi = clopper_pearson(hits, n)
        times = [r[4] for r in mine if r[2]]
        mean_t = float(np.mean(times)) if times else math.nan
        rate = f"{hits / n:.2f} [{lo:.2f}, {hi:.2f}]"
        print(f"| {m:.2f} | {wins}/{n} | {hits}/{n} | {rate} | {mean_t:.1f} |")


if __name__ == "__main__":
    main()
