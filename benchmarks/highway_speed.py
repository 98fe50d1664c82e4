"""Speed of RaltperHighway-v0 / RaltperParking-v0 against plain highway-env, in one run.

Every env is built with ``gym.make`` (so each carries the same Gymnasium wrappers), driven by
uniform random actions (``action_space.sample()``: for our physical boxes that is uniform in
highway-env's ``[-1, 1]²`` too) and reset whenever an episode ends; ``step`` and ``reset``
are timed apart (random steering ends our episodes often, by leaving the road, which plain
highway-env does not terminate on). Plain highway-env runs with ``ContinuousAction`` twice:
at its shipped frequencies (highway-fast-v0: 1 Hz policy / 5 Hz simulation; parking-v0:
5 Hz / 15 Hz) and at ours (10 Hz / 10 Hz, parking with the same 10 parked cars). At matched
frequencies the difference is the wrappers' work (noise, slots, exact clearance, scenario)
minus highway-env's own observation (pandas ``Kinematics`` / ``KinematicsGoal``), which the
wrappers replace by a no-op one. ``sim s/s`` is simulated seconds per wall-clock second.
Prints a markdown table (median of ``--repeat`` loops of ``--steps`` steps).

Usage::

    python benchmarks/highway_speed.py [--steps 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

import raltper_gym  # noqa: F401  (registers the Raltper ids)

_MATCHED = {"policy_frequency": 10, "simulation_frequency": 10}


@dataclass(frozen=True)
class Case:
    """One env to time: a label, how to build it and its control period (s)."""

    name: str
    setting: str
    make: Callable[[], gym.Env[Any, Any]]
    period_s: float


@dataclass(frozen=True)
class Result:
    """Median steps per second (step time only), median reset time and episodes per loop."""

    case: Case
    steps_per_s: float
    reset_ms: float
    episodes: int


def _plain(env_id: str, extra: dict[str, Any] | None = None) -> Callable[[], gym.Env[Any, Any]]:
    def make() -> gym.Env[Any, Any]:
        import highway_env  # noqa: F401  (registers highway-env's ids)

        cfg: dict[str, Any] = {"action": {"type": "ContinuousAction"}}
        cfg.update(extra or {})
        return gym.make(env_id, config=cfg)

    return make


def cases() -> list[Case]:
    """The envs of the table, ours first in each pair."""
    return [
        Case(
            "RaltperHighway-v0",
            "10 Hz policy / 10 Hz sim, 20 cars",
            lambda: gym.make("RaltperHighway-v0"),
            0.1,
        ),
        Case(
            "highway-fast-v0",
            "ContinuousAction, shipped 1 Hz / 5 Hz",
            _plain("highway-fast-v0"),
            1.0,
        ),
        Case(
            "highway-fast-v0",
            "ContinuousAction, 10 Hz / 10 Hz",
            _plain("highway-fast-v0", _MATCHED),
            0.1,
        ),
        Case(
            "RaltperParking-v0",
            "10 Hz / 10 Hz, 10 parked cars",
            lambda: gym.make("RaltperParking-v0"),
            0.1,
        ),
        Case(
            "parking-v0",
            "ContinuousAction, shipped 5 Hz / 15 Hz, 0 parked",
            _plain("parking-v0"),
            0.2,
        ),
        Case(
            "parking-v0",
            "ContinuousAction, 10 Hz / 10 Hz, 10 parked",
            _plain("parking-v0", {**_MATCHED, "vehicles_count": 10}),
            0.1,
        ),
    ]


def time_case(case: Case, steps: int, repeat: int, seed: int = 0) -> Result:
    """Median steps/s over ``repeat`` loops of ``steps`` random-action steps."""
    env = case.make()
    env.action_space.seed(seed)
    rates, resets, episodes = [], [], 0
    clock = time.perf_counter
    for r in range(repeat):
        env.reset(seed=seed + r)
        n_ep, step_s = 1, 0.0
        for _ in range(steps):
            action = env.action_space.sample()
            t0 = clock()
            _, _, terminated, truncated, _ = env.step(action)
            step_s += clock() - t0
            if terminated or truncated:
                t0 = clock()
                env.reset()
                resets.append(clock() - t0)
                n_ep += 1
        rates.append(steps / step_s)
        episodes = max(episodes, n_ep)
    env.close()
    reset_ms = 1e3 * statistics.median(resets) if resets else float("nan")
    return Result(case, statistics.median(rates), reset_ms, episodes)


def table(results: list[Result]) -> str:
    """Markdown table of the results."""
    lines = [
        "| env | setting | steps/s | µs/step | sim s/s | reset ms | episodes/loop |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        c = r.case
        lines.append(
            f"| {c.name} | {c.setting} | {r.steps_per_s:,.0f} | {1e6 / r.steps_per_s:,.0f} | "
            f"{r.steps_per_s * c.period_s:,.0f} | {r.reset_ms:.1f} | {r.episodes} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=1000, help="steps per timed loop")
    parser.add_argument("--repeat", type=int, default=3, help="timed loops per env (median)")
    args = parser.parse_args(argv)
    import highway_env

    results = [time_case(c, args.steps, args.repeat) for c in cases()]
    print(
        f"highway-env {highway_env.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()}; {args.steps} random-action steps x {args.repeat} (median)\n"
    )
    print(table(results))


if __name__ == "__main__":
    main()
