"""Shared set-up of the ``planners.prediction`` tests: simulated truths and calibration.

The statistical tests simulate the truth with *the filter's own model* (``docs/math.md``
section 4), so a correct filter must be calibrated: the true centre ``k`` steps ahead lies in
the predicted 90 % ellipse ``(o - mu)^T Sigma^-1 (o - mu) <= -2 ln 0.1`` at a rate within 3
standard errors of 0.9.

Illustrative Example 2 truth: CTRV with ``v = 1.8 m/s``, ``omega = 1.5 rad/s``,
``T = 0.1 s``, i.i.d. position noise ``0.05 m`` per step and coordinate, measurement noise
``0.1 m``; ``v`` and ``omega`` are exactly constant. The filters get the same position noise
and a ``1e-3`` per-step floor on the heading/speed/yaw-rate random walks (the truth has 0): a
numerical floor that keeps the covariance well conditioned and makes the filter at most
negligibly conservative. The IMM additionally hedges with its CV mode, which makes it
slightly conservative (coverage about 0.91-0.92), still within the tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from planners.prediction import Tracker, TrackerKind, make_tracker

T = 0.1  # s
SPEED = 1.8  # m/s
YAW_RATE = 1.5  # rad/s
PROCESS_STD = 0.05  # m per step
MEAS_STD = 0.1  # m
C90 = -2.0 * math.log(0.1)  # chi^2_2 90 % quantile
HORIZON = 5
FLOOR = 1e-3  # per-step floor on heading (rad), speed (m/s), yaw-rate (rad/s) random walks
POLAR_KW: dict[str, Any] = {"heading_std": FLOOR, "speed_std": FLOOR, "yaw_rate_std": FLOOR}
POLAR_KINDS: tuple[TrackerKind, ...] = ("ekf", "ukf", "imm")
ALL_KINDS: tuple[TrackerKind, ...] = ("kf", "ekf", "ukf", "imm")

FloatArray = np.ndarray

# --------------------------------------------------------------------------------------------
# simulated truths (exactly the filters' models)
# --------------------------------------------------------------------------------------------


def simulate_ctrv(rng: np.random.Generator, steps: int) -> tuple[FloatArray, FloatArray]:
    """Example 2: ``(steps + 1, 2)`` true centres and measurements, random start and heading."""
    s = np.array([*rng.uniform(-5.0, 5.0, 2), rng.uniform(-np.pi, np.pi), SPEED, YAW_RATE])
    truth = np.empty((steps + 1, 2))
    truth[0] = s[:2]
    for k in range(1, steps + 1):
        s = s + np.array([s[3] * np.cos(s[2]) * T, s[3] * np.sin(s[2]) * T, s[4] * T, 0.0, 0.0])
        s[:2] += rng.normal(0.0, PROCESS_STD, 2)
        truth[k] = s[:2]
    return truth, truth + rng.normal(0.0, MEAS_STD, truth.shape)


def simulate_walker(
    rng: np.random.Generator,
    steps: int,
    *,
    beta: float = 0.0,
    y_ref: float = 0.0,
    velocity_std: float = 0.02,
) -> tuple[FloatArray, FloatArray]:
    """Straight walker at 1 m/s along +x, the ConstantVelocityKF model with ``beta``."""
    s = np.array([0.0, rng.uniform(-1.0, 1.0), 1.0, 0.0])
    f = np.eye(4)
    f[0, 2] = f[1, 3] = T
    f[1, 1] = 1.0 - beta
    std = np.array([PROCESS_STD, PROCESS_STD, velocity_std, velocity_std])
    truth = np.empty((steps + 1, 2))
    truth[0] = s[:2]
    for k in range(1, steps + 1):
        s = f @ s + rng.normal(0.0, std)
        s[1] += beta * y_ref
        truth[k] = s[:2]
    return truth, truth + rng.normal(0.0, MEAS_STD, truth.shape)


def polar(kind: TrackerKind, z0: FloatArray) -> Tracker:
    return make_tracker(kind, z0, T, MEAS_STD, PROCESS_STD, **POLAR_KW)


def coverage(
    make: Callable[[FloatArray], Tracker],
    simulate: Callable[[np.random.Generator, int], tuple[FloatArray, FloatArray]],
    *,
    runs: int,
    burn: int,
    seed: int,
) -> FloatArray:
    """Fraction of runs whose true centre at step k ahead is in the 90 % ellipse, k=1..5."""
    rng = np.random.default_rng(seed)
    inside = np.zeros(HORIZON)
    for _ in range(runs):
        truth, meas = simulate(rng, burn + HORIZON)
        tracker = make(meas[0])
        for k in range(1, burn + 1):
            tracker.update(meas[k])
        pred = tracker.predict(HORIZON)
        err = truth[burn + 1 :] - pred.means
        d2 = np.einsum("ki,kij,kj->k", err, np.linalg.inv(pred.covs), err)
        inside += d2 <= C90
    return inside / runs


def assert_calibrated(rate: FloatArray, runs: int) -> None:
    tol = 3.0 * math.sqrt(0.9 * 0.1 / runs)
    assert np.all(np.abs(rate - 0.9) <= tol), f"90% coverage per step {rate}, tolerance {tol:.3f}"
