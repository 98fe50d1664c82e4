"""Tests for ``planners.prediction.kf``: the constant-velocity KF on a straight walker."""

from __future__ import annotations

import numpy as np
import pytest

from planners.prediction import ConstantVelocityKF, Tracker
from tests.planners.prediction.simulation import (
    MEAS_STD,
    PROCESS_STD,
    FloatArray,
    T,
    assert_calibrated,
    coverage,
    simulate_walker,
)


@pytest.mark.parametrize(("beta", "seed"), [(0.0, 21), (0.3, 22)])
def test_cv_kf_prediction_is_calibrated(beta: float, seed: int) -> None:
    runs = 1000

    def make(z: FloatArray) -> Tracker:
        return ConstantVelocityKF(
            T,
            MEAS_STD,
            PROCESS_STD,
            z,
            velocity_std=0.02,
            lateral_reversion=beta,
            lateral_reference=1.1,
        )

    def simulate(rng: np.random.Generator, steps: int) -> tuple[FloatArray, FloatArray]:
        return simulate_walker(rng, steps, beta=beta, y_ref=1.1, velocity_std=0.02)

    rate = coverage(make, simulate, runs=runs, burn=60, seed=seed)
    assert_calibrated(rate, runs)


def test_cv_kf_lateral_reversion_pulls_prediction_to_reference() -> None:
    kf = ConstantVelocityKF(
        T, MEAS_STD, PROCESS_STD, (0.0, 0.0), lateral_reversion=0.3, lateral_reference=1.1
    )
    pred = kf.predict(40)
    assert pred.means[-1, 1] == pytest.approx(1.1, abs=1e-3)
    # the lateral variance saturates instead of growing without bound
    assert pred.covs[-1, 1, 1] < 0.1 * pred.covs[-1, 0, 0]


def test_cv_kf_tracks_straight_walker() -> None:
    truth, meas = simulate_walker(np.random.default_rng(4), 200)
    kf = ConstantVelocityKF(T, MEAS_STD, PROCESS_STD, meas[0])
    for z in meas[1:]:
        kf.update(z)
    assert kf.state[2] == pytest.approx(1.0, abs=0.3)
    assert np.linalg.norm(kf.position - truth[-1]) < 0.3
