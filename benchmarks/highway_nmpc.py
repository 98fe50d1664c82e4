"""RALTPER solve time on RaltperHighway-v0 with K = 5 cars (issue 6, "Performance").

Runs ``make_policy("raltper", env)`` (the highway preset, :mod:`planners.presets`) in closed
loop for ``--episodes`` seeded episodes of at most ``--steps`` control steps each, and records
every NMPC solve: wall time of the IPOPT call (ms), iterations, and whether IPOPT succeeded
(the CPU cap is the preset's, 80 % of dt). Prints a markdown table: the median and p95 solve
time over all cycles and over the cycles with at least one car within 15 m, the success
fraction, and the episodes' outcomes.

Usage::

    python benchmarks/highway_nmpc.py [--episodes 3] [--steps 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401  (registers the Raltper ids)
from planners import make_policy


def run(episodes: int, steps: int, seed: int) -> dict[str, Any]:
    """Closed-loop episodes; per-cycle solve ms, iterations, success and car proximity."""
    env = gym.make("RaltperHighway-v0", config={"obstacles_count": 5})
    ms: list[float] = []
    iters: list[int] = []
    ok: list[bool] = []
    near: list[bool] = []
    outcomes: list[str] = []
    t0 = time.perf_counter()
    try:
        for e in range(episodes):
            obs, info = env.reset(seed=seed + e)
            policy = make_policy("raltper", env)
            outcome = "truncated"
            for _ in range(steps):
                action, _ = policy.predict(obs, deterministic=True)
                li = policy.last_info[0]
                ms.append(float(li["solve_ms"]))
                iters.append(int(li["iterations"]))
                ok.append(bool(li["success"]))
                gaps = np.hypot(*(obs["obstacles"] - obs["ego"][:2]).T)[obs["obstacles_mask"] > 0]
                near.append(bool(gaps.size and gaps.min() < 15.0))
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    if info["collision"]:
                        outcome = "collision"
                    elif info["offroad"]:
                        outcome = "offroad"
                    else:
                        outcome = "success" if info["is_success"] else "ended"
                    break
            outcomes.append(outcome)
    finally:
        env.close()
    return {
        "ms": np.array(ms),
        "iters": np.array(iters),
        "ok": np.array(ok),
        "near": np.array(near),
        "outcomes": outcomes,
        "wall_s": time.perf_counter() - t0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="seeded episodes")
    parser.add_argument("--steps", type=int, default=300, help="control steps per episode")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    args = parser.parse_args()
    r = run(args.episodes, args.steps, args.seed)
    print(f"RALTPER on RaltperHighway-v0, K = 5 cars, {platform.processor() or platform.machine()}")
    print(f"episodes: {', '.join(r['outcomes'])} ({r['wall_s']:.0f} s wall)\n")
    print("| cycles | n | solve ms median | solve ms p95 | iterations median | IPOPT success |")
    print("|---|---|---|---|---|---|")
    for label, sel in (("all", np.ones_like(r["near"])), ("car within 15 m", r["near"])):
        if not sel.any():
            continue
        ms, it, ok = r["ms"][sel], r["iters"][sel], r["ok"][sel]
        print(
            f"| {label} | {sel.sum()} | {np.median(ms):.1f} | {np.percentile(ms, 95):.1f} "
            f"| {np.median(it):.0f} | {ok.mean():.1%} |"
        )


if __name__ == "__main__":
    main()
