"""Raw ``env.step`` throughput with random actions, no rendering, one process.

    python benchmarks/env_speed.py [--steps 20000] [--repeats 5] [--ranges 16]

Actions are drawn up front (so sampling is not timed); episodes that end are reset inside
the timed loop, as a training loop would. Prints a markdown table of the median steps/s over
the repeats, for our envs (through ``gym.make``, i.e. with Gymnasium's wrappers, and
unwrapped) and, in the same run, highway-env's ``highway-fast-v0`` with ContinuousAction.
A second table gives the cost of the range sensor: steps/s through ``gym.make`` without it,
with ``config={"observation": {"ranges": n}}`` and with ``"dynamic": True`` as well.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np

import raltper_gym  # noqa: F401

TARGETS = {"RaltperLane-v0": 20_000, "RaltperOpenArea-v0": 10_000}


def _rate(env: Any, actions: np.ndarray) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return len(actions) / (time.perf_counter() - t0)


def measure(env_id: str, steps: int, repeats: int, unwrapped: bool = False, **kw: Any) -> float:
    """Median steps/s of ``env_id`` over ``repeats`` runs of ``steps`` random actions."""
    env = gym.make(env_id, **kw)
    space = env.action_space
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, size=(steps, *space.shape)).astype(space.dtype)
    target = env.unwrapped if unwrapped else env
    rates = [_rate(target, actions) for _ in range(repeats)]
    env.close()
    return float(np.median(rates))


def main(argv: list[str] | None = None) -> str:
    """Run the benchmark; returns (and prints) the markdown table."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--ranges", type=int, default=16, help="rays of the range-sensor rows")
    args = p.parse_args(argv)
    rows = []
    for env_id in ("RaltperLane-v0", "RaltperOpenArea-v0"):
        wrapped = measure(env_id, args.steps, args.repeats)
        raw = measure(env_id, args.steps, args.repeats, unwrapped=True)
        rows.append((env_id, wrapped, raw, TARGETS[env_id]))
    highway = None
    try:
        import highway_env  # noqa: F401

        highway = measure(
            "highway-fast-v0",
            max(200, args.steps // 50),
            args.repeats,
            config={"action": {"type": "ContinuousAction"}},
        )
    except ImportError:
        pass
    lines = [
        "| env | steps/s (gym.make) | steps/s (unwrapped) | target | × highway-fast-v0 |",
        "|---|---:|---:|---:|---:|",
    ]
    for env_id, wrapped, raw, target in rows:
        ratio = f"{wrapped / highway:.0f}×" if highway else "n/a"
        lines.append(f"| {env_id} | {wrapped:,.0f} | {raw:,.0f} | ≥ {target:,} | {ratio} |")
    if highway:
        lines.append(f"| highway-fast-v0 (ContinuousAction) | {highway:,.0f} | | | 1× |")
    n = args.ranges
    lines += [
        "",
        f"| env | steps/s | steps/s, {n} ranges | steps/s, {n} ranges + dynamic |",
        "|---|---:|---:|---:|",
    ]
    sensor_ids = ["RaltperLane-v0", "RaltperOpenArea-v0"]
    stress = [i for i in ("RaltperLaneCrowd-v0", "RaltperOpenAreaDynamic-v0") if i in gym.registry]
    for env_id in sensor_ids + stress:
        rates = [
            measure(env_id, args.steps, args.repeats, config=cfg)
            for cfg in (
                {},
                {"observation": {"ranges": n}},
                {"observation": {"ranges": n, "dynamic": True}},
            )
        ]
        lines.append(f"| {env_id} | " + " | ".join(f"{r:,.0f}" for r in rates) + " |")
    table = "\n".join(lines)
    print(table)
    return table


if __name__ == "__main__":
    main()
