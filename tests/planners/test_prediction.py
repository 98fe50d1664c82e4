"""Tests for ``planners.prediction``: trackers, prediction consistency, multi-obstacle tracking.

The statistical tests simulate the truth with *the filter's own model* (MATH.md 4), so a
correct filter must be calibrated: the true centre ``k`` steps ahead lies in the predicted
90 % ellipse ``(o - mu)^T Sigma^-1 (o - mu) <= -2 ln 0.1`` at a rate within 3 standard errors
of 0.9.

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
import pytest
from filterpy.kalman import UnscentedKalmanFilter

from planners.prediction import (
    CTRVEKF,
    CTRVUKF,
    ConstantVelocityKF,
    IMMTracker,
    MultiObstacleTracker,
    ObstaclePrediction,
    Tracker,
    TrackerConfig,
    TrackerKind,
    make_tracker,
)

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


# --------------------------------------------------------------------------------------------
# Illustrative Example 2 (EKF, UKF, IMM)
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# constant-velocity KF on a straight walker
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# behaviour shared by all trackers
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# ObstaclePrediction, factory
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# MultiObstacleTracker
# --------------------------------------------------------------------------------------------

KF_CONFIG = TrackerConfig(kind="kf", dt=T, measurement_std=MEAS_STD, process_std=PROCESS_STD)


def walkers(
    rng: np.random.Generator, starts: FloatArray, velocities: FloatArray, steps: int
) -> tuple[FloatArray, FloatArray]:
    """``(steps + 1, M, 2)`` true centres of M constant-velocity walkers, and measurements."""
    t = np.arange(steps + 1)[:, None, None] * T
    truth = starts[None] + velocities[None] * t
    truth = truth + np.cumsum(rng.normal(0.0, PROCESS_STD, truth.shape), axis=0)
    return truth, truth + rng.normal(0.0, MEAS_STD, truth.shape)


def test_multi_tracker_crossing_walkers_with_ids() -> None:
    # A walks +x, B walks +y; their paths cross at (5, 0) at t = 5 s
    truth, meas = walkers(
        np.random.default_rng(0),
        np.array([[0.0, 0.0], [5.0, -5.0]]),
        np.array([[1.0, 0.0], [0.0, 1.0]]),
        100,
    )
    mot = MultiObstacleTracker(KF_CONFIG)
    ids = np.array([7, 3])
    for k in range(meas.shape[0]):
        order = np.random.default_rng(k).permutation(2)  # row order must not matter
        mot.update(meas[k][order], ids=ids[order])
    tracks = mot.tracks
    assert sorted(tracks) == [3, 7]
    np.testing.assert_allclose(tracks[7].tracker.position, truth[-1, 0], atol=0.3)
    np.testing.assert_allclose(tracks[3].tracker.position, truth[-1, 1], atol=0.3)
    preds = mot.predict(HORIZON)
    assert [tid for tid, _ in preds] == [3, 7]
    assert all(p.means.shape == (HORIZON, 2) for _, p in preds)


def test_multi_tracker_nearest_neighbour_keeps_separated_tracks_apart() -> None:
    truth, meas = walkers(
        np.random.default_rng(1),
        np.array([[0.0, 0.0], [0.0, 3.0]]),
        np.array([[1.0, 0.0], [1.0, 0.0]]),
        80,
    )
    mot = MultiObstacleTracker(KF_CONFIG, gate=1.0)
    mot.update(meas[0])
    first = {tid: t.tracker.position[1] for tid, t in mot.tracks.items()}
    assert len(first) == 2
    lower = min(first, key=first.__getitem__)
    upper = max(first, key=first.__getitem__)
    rng = np.random.default_rng(9)
    for k in range(1, meas.shape[0]):
        mot.update(meas[k][rng.permutation(2)])
        assert sorted(mot.tracks) == sorted(first)  # no births, no deaths, no swaps of ids
    np.testing.assert_allclose(mot.tracks[lower].tracker.position, truth[-1, 0], atol=0.3)
    np.testing.assert_allclose(mot.tracks[upper].tracker.position, truth[-1, 1], atol=0.3)


def test_multi_tracker_birth_and_death() -> None:
    max_missed = 3
    mot = MultiObstacleTracker(KF_CONFIG, gate=1.0, max_missed=max_missed)
    for k in range(10):
        mot.update(np.array([[0.1 * k, 0.0]]))
    assert list(mot.tracks) == [0]
    assert mot.tracks[0].hits == 10
    # a far measurement is a birth; the first walker goes missing
    traces = []
    for k in range(max_missed):
        mot.update(np.array([[10.0, 10.0 + 0.1 * k]]))
        if k < max_missed - 1:
            assert sorted(mot.tracks) == [0, 1]
            assert mot.tracks[0].missed == k + 1
            traces.append(np.trace(mot.tracks[0].tracker.position_cov))
    assert np.all(np.diff(traces) > 0.0)
    assert sorted(mot.tracks) == [1]  # died at its max_missed-th consecutive miss
    # an all-missing step (mask) only predicts
    mot.update(np.zeros((1, 2)), mask=np.array([False]))
    assert mot.tracks[1].missed == 1
    mot.reset()
    assert len(mot) == 0
    mot.update(np.array([[0.0, 0.0]]))
    assert list(mot.tracks) == [0]


def test_multi_tracker_by_index_slots_with_mask() -> None:
    mot = MultiObstacleTracker(KF_CONFIG, by_index=True, max_missed=2)
    z = np.array([[0.0, 0.0], [np.nan, np.nan], [4.0, 0.0]])
    mask = np.array([True, False, True])
    mot.update(z, mask=mask)
    assert sorted(mot.tracks) == [0, 2]
    # slot 0 and slot 2 swap places: by index they keep their ids regardless of distance
    mot.update(np.array([[4.0, 0.0], [1.0, 1.0], [0.0, 0.0]]))
    assert sorted(mot.tracks) == [0, 1, 2]
    assert mot.tracks[0].hits == 2
    assert mot.tracks[1].hits == 1


def test_multi_tracker_input_validation() -> None:
    mot = MultiObstacleTracker(KF_CONFIG)
    with pytest.raises(ValueError, match="shape"):
        mot.update(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="mask"):
        mot.update(np.zeros((2, 2)), mask=np.array([1, 0]))
    with pytest.raises(ValueError, match="mask"):
        mot.update(np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match="unique"):
        mot.update(np.zeros((2, 2)), ids=np.array([1, 1]))
    with pytest.raises(ValueError, match="ids"):
        mot.update(np.zeros((2, 2)), ids=np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="gate"):
        MultiObstacleTracker(KF_CONFIG, gate=0.0)
    with pytest.raises(ValueError, match="max_missed"):
        MultiObstacleTracker(KF_CONFIG, max_missed=0)
    mot.update(np.empty((0, 2)))
    assert len(mot) == 0
