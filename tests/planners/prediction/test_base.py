"""Tests for ``planners.prediction.base``: behaviour every tracker shares, the filter base
class, and ``ObstaclePrediction``."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planners.prediction import (
    CTRVEKF,
    CTRVUKF,
    ConstantVelocityKF,
    IMMTracker,
    ObstaclePrediction,
    Tracker,
    TrackerKind,
    make_tracker,
)
from planners.prediction.base import FilterTracker
from tests.planners.prediction.simulation import (
    ALL_KINDS,
    MEAS_STD,
    PROCESS_STD,
    FloatArray,
    T,
    simulate_ctrv,
)


def warmed(kind: TrackerKind, steps: int = 30, seed: int = 0) -> tuple[Tracker, FloatArray]:
    _, meas = simulate_ctrv(np.random.default_rng(seed), steps)
    tracker = make_tracker(kind, meas[0], T, MEAS_STD, PROCESS_STD)
    for z in meas[1:]:
        tracker.update(z)
    return tracker, meas


def internal_state(tracker: Tracker) -> list[FloatArray]:
    inner: Any = getattr(tracker, "filter")  # noqa: B009
    if isinstance(tracker, IMMTracker):
        parts = [inner.x, inner.P, inner.mu]
        for f in inner.filters:
            parts += [f.x, f.P]
        return [np.array(p, dtype=float) for p in parts]
    return [np.array(inner.x, dtype=float), np.array(inner.P, dtype=float)]


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_tracker_satisfies_protocol(kind: TrackerKind) -> None:
    tracker, _ = warmed(kind, steps=3)
    assert isinstance(tracker, Tracker)


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_predict_leaves_filter_state_unchanged(kind: TrackerKind) -> None:
    tracker, _ = warmed(kind)
    before = internal_state(tracker)
    first = tracker.predict(20)
    tracker.predict(7, dt=0.05)
    again = tracker.predict(20)
    for a, b in zip(before, internal_state(tracker), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(first.means, again.means)
    np.testing.assert_array_equal(first.covs, again.covs)


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_missing_measurement_predicts_only(kind: TrackerKind) -> None:
    tracker, _ = warmed(kind)
    pred = tracker.predict(3)
    traces = [np.trace(tracker.position_cov)]
    for k in range(3):
        tracker.update(None)
        traces.append(np.trace(tracker.position_cov))
        # n missing updates land exactly on the n-step prediction
        np.testing.assert_allclose(tracker.position, pred.means[k], atol=1e-9)
        np.testing.assert_allclose(tracker.position_cov, pred.covs[k], atol=1e-12)
    assert np.all(np.diff(traces) > 0.0)


@pytest.mark.parametrize("kind", ALL_KINDS)
@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [1.0, 2.0, 3.0], [[1.0, 2.0]], "ab"])
def test_bad_measurement_raises(kind: TrackerKind, bad: Any) -> None:
    tracker, _ = warmed(kind, steps=2)
    before = internal_state(tracker)
    with pytest.raises(ValueError, match="measurement"):
        tracker.update(bad)
    for a, b in zip(before, internal_state(tracker), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_predict_argument_validation(kind: TrackerKind) -> None:
    tracker, _ = warmed(kind, steps=2)
    for n in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="n"):
            tracker.predict(n)  # type: ignore[arg-type]
    for dt in (0.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="dt"):
            tracker.predict(3, dt=dt)
    # a longer step is more uncertain
    short, long = tracker.predict(3), tracker.predict(3, dt=2 * T)
    assert np.all(np.trace(long.covs, axis1=1, axis2=2) > np.trace(short.covs, axis1=1, axis2=2))


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [
        (ConstantVelocityKF, {"dt": 0.0}, "dt"),
        (ConstantVelocityKF, {"measurement_std": -1.0}, "measurement_std"),
        (ConstantVelocityKF, {"lateral_reversion": 1.0}, "lateral_reversion"),
        (ConstantVelocityKF, {"initial_position": [0.0, np.nan]}, "initial_position"),
        (CTRVEKF, {"process_std": 0.0}, "process_std"),
        (CTRVEKF, {"yaw_rate_std": -0.1}, "yaw_rate_std"),
        (CTRVUKF, {"sigma_alpha": 1.5}, "sigma_alpha"),
        (IMMTracker, {"transition": [[0.9, 0.2], [0.1, 0.9]]}, "transition"),
        (IMMTracker, {"initial_mode_probabilities": [0.0, 0.0]}, "initial_mode_probabilities"),
    ],
)
def test_constructor_validation(cls: Any, kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {
        "dt": T,
        "measurement_std": MEAS_STD,
        "process_std": PROCESS_STD,
        "initial_position": [0.0, 0.0],
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        cls(**args)


def test_obstacle_prediction_validates_and_freezes() -> None:
    means = np.zeros((3, 2))
    covs = np.tile(np.eye(2), (3, 1, 1))
    pred = ObstaclePrediction(means, covs)
    means[0, 0] = 5.0  # copied on construction
    assert pred.means[0, 0] == 0.0
    assert pred.horizon == 3
    with pytest.raises(ValueError):
        pred.means[0, 0] = 1.0
    with pytest.raises(ValueError, match="means"):
        ObstaclePrediction(np.zeros((3, 3)), covs)
    with pytest.raises(ValueError, match="covs"):
        ObstaclePrediction(np.zeros((2, 2)), covs)
    with pytest.raises(ValueError, match="finite"):
        ObstaclePrediction(np.full((3, 2), np.nan), covs)
    with pytest.raises(ValueError, match="symmetric"):
        ObstaclePrediction(np.zeros((1, 2)), np.array([[[1.0, 0.5], [0.0, 1.0]]]))
    with pytest.raises(ValueError, match="semi-definite"):
        ObstaclePrediction(np.zeros((1, 2)), np.array([[[1.0, 2.0], [2.0, 1.0]]]))


# --------------------------------------------------------------------------------------------
# FilterTracker, the filters' abstract base class
# --------------------------------------------------------------------------------------------


class _StillFilter(FilterTracker):
    """A minimal complete filter: the state never moves, the covariance grows by 1 a step."""

    def __init__(self, dt: float) -> None:
        super().__init__(dt)
        self._filterpy = SimpleNamespace(x=np.array([[1.0], [2.0], [3.0]]), P=np.eye(3))
        self.fused: list[FloatArray | None] = []

    def _filter_step(self, z: FloatArray | None) -> None:
        self.fused.append(z)
        self._filterpy.P = self._filterpy.P + np.eye(3)

    def _predict_moments(self, n: int, dt: float) -> tuple[FloatArray, FloatArray]:
        means = np.tile(self._filterpy.x[:2, 0], (n, 1))
        covs = np.array([self._filterpy.P[:2, :2] + (k + 1) * dt * np.eye(2) for k in range(n)])
        return means, covs


@pytest.mark.parametrize("cls", [ConstantVelocityKF, CTRVEKF, CTRVUKF, IMMTracker])
def test_every_filter_derives_from_the_base(cls: type) -> None:
    assert issubclass(cls, FilterTracker)


def test_base_class_cannot_be_instantiated() -> None:
    with pytest.raises(TypeError, match="abstract"):
        FilterTracker(T)  # type: ignore[abstract]


@pytest.mark.parametrize("missing", ["_filter_step", "_predict_moments"])
def test_filter_missing_an_abstract_method_cannot_be_instantiated(missing: str) -> None:
    methods = {
        name: getattr(_StillFilter, name)
        for name in ("__init__", "_filter_step", "_predict_moments")
        if name != missing
    }
    incomplete = type("Incomplete", (FilterTracker,), methods)
    with pytest.raises(TypeError, match=missing):
        incomplete(T)


def test_base_class_shares_properties_and_argument_checks() -> None:
    f = _StillFilter(T)
    assert isinstance(f, Tracker)
    assert f.dt == T
    assert f.filter is f._filterpy
    np.testing.assert_array_equal(f.state, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(f.position, [1.0, 2.0])
    np.testing.assert_array_equal(f.covariance, np.eye(3))
    np.testing.assert_array_equal(f.position_cov, np.eye(2))
    f.state[0] = f.position[0] = f.covariance[0, 0] = f.position_cov[0, 0] = 9.0  # copies
    np.testing.assert_array_equal(f.filter.x[:, 0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(f.filter.P, np.eye(3))
    # update checks the measurement before the filter step sees it; None passes through
    f.update([0.5, 0.25])
    f.update(None)
    with pytest.raises(ValueError, match="measurement"):
        f.update([np.nan, 0.0])
    assert len(f.fused) == 2
    np.testing.assert_array_equal(f.fused[0], [0.5, 0.25])
    assert f.fused[1] is None
    # predict checks n and dt, defaults dt to the filter's, and returns the typed container
    pred = f.predict(3)
    assert isinstance(pred, ObstaclePrediction)
    np.testing.assert_allclose(pred.covs[:, 0, 0], 3.0 + T * np.arange(1, 4))
    np.testing.assert_allclose(f.predict(2, dt=0.5).covs[:, 0, 0], 3.0 + 0.5 * np.arange(1, 3))
    with pytest.raises(ValueError, match="n"):
        f.predict(0)
    with pytest.raises(ValueError, match="dt"):
        f.predict(2, dt=-1.0)
    with pytest.raises(ValueError, match="dt"):
        _StillFilter(0.0)
