"""Tests for ``planners.prediction.ekf`` and ``.ukf`` (CTRV model): Illustrative Example 2.

The Example 2 tests run the IMM too: it tracks the same CTRV truth.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import UnscentedKalmanFilter

from planners.prediction import CTRVUKF, TrackerKind
from tests.planners.prediction.simulation import (
    HORIZON,
    MEAS_STD,
    POLAR_KINDS,
    POLAR_KW,
    PROCESS_STD,
    T,
    assert_calibrated,
    coverage,
    polar,
    simulate_ctrv,
)


@pytest.mark.parametrize("kind", POLAR_KINDS)
def test_example2_tracks_below_measurement_noise(kind: TrackerKind) -> None:
    truth, meas = simulate_ctrv(np.random.default_rng(7), 300)
    tracker = polar(kind, meas[0])
    est = np.empty_like(truth)
    est[0] = tracker.position
    for k in range(1, truth.shape[0]):
        tracker.update(meas[k])
        est[k] = tracker.position
    burn = 50
    # RMSE per coordinate, comparable with the per-coordinate measurement sigma 0.1 m
    rmse = math.sqrt(np.mean((est[burn:] - truth[burn:]) ** 2))
    raw = math.sqrt(np.mean((meas[burn:] - truth[burn:]) ** 2))
    assert rmse < 0.1
    assert rmse < 0.75 * raw
    assert tracker.position.shape == (2,)
    assert tracker.position_cov.shape == (2, 2)


@pytest.mark.parametrize("kind", POLAR_KINDS)
def test_example2_prediction_uncertainty_grows(kind: TrackerKind) -> None:
    _, meas = simulate_ctrv(np.random.default_rng(3), 80)
    tracker = polar(kind, meas[0])
    for z in meas[1:]:
        tracker.update(z)
    pred = tracker.predict(HORIZON)
    assert pred.means.shape == (HORIZON, 2)
    assert pred.covs.shape == (HORIZON, 2, 2)
    trace = np.trace(pred.covs, axis1=1, axis2=2)
    assert np.all(np.diff(trace) > 0.0)
    assert trace[0] > np.trace(tracker.position_cov)
    # the mean follows the turn: 5 steps of 0.18 m on the true circle
    assert np.linalg.norm(pred.means[-1] - tracker.position) == pytest.approx(0.9, abs=0.15)


@pytest.mark.parametrize(("kind", "seed"), [("ekf", 11), ("ukf", 12), ("imm", 13)])
def test_example2_prediction_is_calibrated(kind: TrackerKind, seed: int) -> None:
    runs = 500
    rate = coverage(lambda z: polar(kind, z), simulate_ctrv, runs=runs, burn=100, seed=seed)
    assert_calibrated(rate, runs)


def test_ukf_vectorised_steps_equal_filterpy_loops() -> None:
    """The UKF's vectorised sigma-point code reproduces filterpy's reference loops."""
    _, meas = simulate_ctrv(np.random.default_rng(2), 30)
    ours = CTRVUKF(T, MEAS_STD, PROCESS_STD, meas[0], **POLAR_KW)
    inner = ours.filter
    ref = UnscentedKalmanFilter(
        dim_x=5,
        dim_z=2,
        dt=T,
        hx=inner.hx,
        fx=inner.fx,
        points=inner.points_fn,
        sqrt_fn=inner.msqrt,
        x_mean_fn=inner.x_mean,
        residual_x=inner.residual_x,
    )
    ref.x, ref.P, ref.Q, ref.R = inner.x.copy(), inner.P.copy(), inner.Q.copy(), inner.R.copy()
    for z in meas[1:]:
        ours.update(z)
        ref.predict()
        ref.update(z)
        ref.x[2] = (ref.x[2] + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(ours.state, ref.x, atol=1e-9)
        np.testing.assert_allclose(ours.covariance, ref.P, atol=1e-9)
