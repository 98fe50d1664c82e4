"""Tests for ``planners.prediction.imm``: the IMM's mode probabilities.

Its Example 2 tracking and calibration run with the EKF and UKF in ``test_ctrv.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.prediction import IMMTracker
from tests.planners.prediction.simulation import (
    MEAS_STD,
    POLAR_KW,
    PROCESS_STD,
    SPEED,
    YAW_RATE,
    T,
)


def test_imm_prefers_ctrv_mode_when_turning() -> None:
    def mean_ctrv_probability(yaw_rate: float) -> float:
        rng = np.random.default_rng(5)
        s = np.array([0.0, 0.0, 0.3, SPEED, yaw_rate])
        tracker = IMMTracker(T, MEAS_STD, PROCESS_STD, s[:2], **POLAR_KW)
        probs = []
        for _ in range(150):
            s = s + np.array([s[3] * math.cos(s[2]) * T, s[3] * math.sin(s[2]) * T, s[4] * T, 0, 0])
            s[:2] += rng.normal(0.0, PROCESS_STD, 2)
            tracker.update(s[:2] + rng.normal(0.0, MEAS_STD, 2))
            probs.append(tracker.mode_probabilities[1])
        assert tracker.mode_probabilities.sum() == pytest.approx(1.0)
        return float(np.mean(probs[50:]))

    turning, straight = mean_ctrv_probability(YAW_RATE), mean_ctrv_probability(0.0)
    assert turning > 0.65
    assert turning > straight + 0.15
