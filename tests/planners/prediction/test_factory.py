"""Tests for ``planners.prediction.factory``: ``make_tracker`` and ``TrackerConfig``."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from planners.prediction import (
    CTRVEKF,
    CTRVUKF,
    ConstantVelocityKF,
    IMMTracker,
    TrackerConfig,
    TrackerKind,
    factory,
    make_tracker,
)
from tests.planners.prediction.simulation import (
    MEAS_STD,
    PROCESS_STD,
    T,
)


def test_make_tracker_and_config() -> None:
    kinds: dict[TrackerKind, type] = {
        "kf": ConstantVelocityKF,
        "ekf": CTRVEKF,
        "ukf": CTRVUKF,
        "imm": IMMTracker,
    }
    for kind, cls in kinds.items():
        assert isinstance(make_tracker(kind, [1.0, 2.0], T, MEAS_STD, PROCESS_STD), cls)
    kf = make_tracker("kf", [1.0, 2.0], T, MEAS_STD, PROCESS_STD, lateral_reversion=0.3)
    np.testing.assert_array_equal(kf.position, [1.0, 2.0])
    with pytest.raises(ValueError, match="kind"):
        make_tracker("lstm", [0.0, 0.0], T, MEAS_STD, PROCESS_STD)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="valid options"):
        make_tracker("ekf", [0.0, 0.0], T, MEAS_STD, PROCESS_STD, lateral_reversion=0.3)
    cfg = TrackerConfig(kind="ukf", options={"speed_std": 0.02})
    assert isinstance(cfg([0.0, 1.0]), CTRVUKF)
    with pytest.raises(ValueError, match="valid options"):
        TrackerConfig(kind="kf", options={"sigma_alpha": 0.5})


@pytest.mark.parametrize(
    ("kind", "cls"),
    [("kf", ConstantVelocityKF), ("ekf", CTRVEKF), ("ukf", CTRVUKF), ("imm", IMMTracker)],
)
def test_option_sets_are_the_keyword_options_of_each_class(kind: str, cls: type) -> None:
    """The factory's option sets and the constructors' keyword-only arguments agree."""
    keyword_only = {
        name
        for name, p in inspect.signature(cls).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    assert factory._OPTIONS[kind] == keyword_only
    assert factory._CLASSES[kind] is cls
