"""Speed of the obstacle trackers in ``planners.prediction``.

For one obstacle and each tracker kind (KF, EKF, UKF, IMM) this times ``update(z)``,
``predict(20)`` and one control step ``update(z); predict(20)``, in microseconds per call:
the median over ``--repeat`` repeats of ``timeit`` (``--number`` calls each). The
measurements follow Illustrative Example 2 (CTRV, v = 1.8 m/s, omega = 1.5 rad/s,
T = 0.1 s, process noise 0.05 m, measurement noise 0.1 m). Prints a markdown table.

Usage::

    python benchmarks/tracker_speed.py [--repeat 7] [--number 200] [--horizon 20]
"""

from __future__ import annotations

import argparse
import itertools
import platform
import statistics
import timeit
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from planners.prediction import Tracker, TrackerKind, make_tracker

DT = 0.1  # s
MEAS_STD = 0.1  # m
PROCESS_STD = 0.05  # m per step
KINDS: tuple[TrackerKind, ...] = ("kf", "ekf", "ukf", "imm")


@dataclass(frozen=True)
class Timing:
    """Median time per call (µs) of one tracker kind."""

    kind: str
    update_us: float
    predict_us: float
    step_us: float


def example2_measurements(steps: int, seed: int = 0) -> np.ndarray:
    """``(steps, 2)`` noisy centres (m) of the Example 2 CTRV walker."""
    rng = np.random.default_rng(seed)
    s = np.array([0.0, 0.0, 0.0, 1.8, 1.5])
    out = np.empty((steps, 2))
    for k in range(steps):
        s = s + np.array([s[3] * np.cos(s[2]) * DT, s[3] * np.sin(s[2]) * DT, s[4] * DT, 0, 0])
        s[:2] += rng.normal(0.0, PROCESS_STD, 2)
        out[k] = s[:2] + rng.normal(0.0, MEAS_STD, 2)
    return out


def _median_us(fn: Callable[[], object], repeat: int, number: int) -> float:
    times = timeit.Timer(fn).repeat(repeat=repeat, number=number)
    return statistics.median(times) / number * 1e6


def time_kind(kind: TrackerKind, *, repeat: int, number: int, horizon: int) -> Timing:
    """Time ``update``, ``predict(horizon)`` and both for a warmed-up tracker of ``kind``."""
    meas = example2_measurements(200)
    tracker: Tracker = make_tracker(kind, meas[0], DT, MEAS_STD, PROCESS_STD)
    for z in meas[1:100]:
        tracker.update(z)
    stream: Iterator[np.ndarray] = itertools.cycle(meas[100:])

    def update() -> None:
        tracker.update(next(stream))

    def predict() -> None:
        tracker.predict(horizon)

    def step() -> None:
        tracker.update(next(stream))
        tracker.predict(horizon)

    return Timing(
        kind=kind,
        update_us=_median_us(update, repeat, number),
        predict_us=_median_us(predict, repeat, number),
        step_us=_median_us(step, repeat, number),
    )


def markdown_table(timings: Sequence[Timing], horizon: int) -> str:
    """The timings as a markdown table."""
    lines = [
        f"| tracker | update (µs) | predict({horizon}) (µs) | update + predict({horizon}) (µs) |",
        "|---|---:|---:|---:|",
    ]
    lines += [
        f"| {t.kind} | {t.update_us:.1f} | {t.predict_us:.1f} | {t.step_us:.1f} |" for t in timings
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timeit repeats (median taken)")
    parser.add_argument("--number", type=int, default=200, help="calls per repeat")
    parser.add_argument("--horizon", type=int, default=20, help="prediction steps N")
    args = parser.parse_args(argv)
    if args.repeat < 1 or args.number < 1 or args.horizon < 1:
        parser.error("--repeat, --number and --horizon must be >= 1")
    timings = [
        time_kind(kind, repeat=args.repeat, number=args.number, horizon=args.horizon)
        for kind in KINDS
    ]
    print(
        f"Trackers, one obstacle, median of {args.repeat} x {args.number} calls "
        f"(Python {platform.python_version()}, numpy {np.__version__})\n"
    )
    print(markdown_table(timings, args.horizon))


if __name__ == "__main__":
    main()
