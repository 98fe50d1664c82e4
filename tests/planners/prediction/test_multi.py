"""Tests for ``planners.prediction.multi``: association, births, deaths, slots."""

from __future__ import annotations

import numpy as np
import pytest

from planners.prediction import MultiObstacleTracker, TrackerConfig
from tests.planners.prediction.simulation import (
    HORIZON,
    MEAS_STD,
    PROCESS_STD,
    FloatArray,
    T,
)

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
    mot.update(np.array([[0.0, np.nan]]))  # a sensor dropout, not an error (no birth)
    assert mot.last_dropouts == 1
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


def test_multi_tracker_drop_restarts_a_track() -> None:
    mot = MultiObstacleTracker(KF_CONFIG, by_index=True)
    for k in range(5):
        mot.update(np.array([[0.1 * k, 0.0], [5.0, 0.1 * k]]))
    assert sorted(mot.tracks) == [0, 1]
    assert mot.tracks[0].hits == 5
    old = mot.tracks[0].tracker
    mot.drop(0)
    assert sorted(mot.tracks) == [1]  # the other track is untouched
    assert mot.tracks[1].hits == 5
    mot.drop(0)  # absent: no error
    mot.drop(np.int64(42))
    assert sorted(mot.tracks) == [1]
    # the next measurement in that slot is a birth with a fresh tracker at the new position
    mot.update(np.array([[-3.0, 2.0], [5.0, 0.5]]))
    assert sorted(mot.tracks) == [0, 1]
    assert mot.tracks[0].tracker is not old
    assert (mot.tracks[0].hits, mot.tracks[0].missed) == (1, 0)
    np.testing.assert_array_equal(mot.tracks[0].tracker.position, [-3.0, 2.0])
    assert mot.tracks[1].hits == 6
    for bad in (1.0, "0", True, None):
        with pytest.raises(ValueError, match="track_id"):
            mot.drop(bad)  # type: ignore[arg-type]


def test_multi_tracker_drop_keeps_automatic_ids_increasing() -> None:
    mot = MultiObstacleTracker(KF_CONFIG, gate=1.0)
    mot.update(np.array([[0.0, 0.0], [5.0, 5.0]]))
    assert sorted(mot.tracks) == [0, 1]
    mot.drop(1)
    mot.update(np.array([[0.0, 0.0], [5.0, 5.0]]))
    assert sorted(mot.tracks) == [0, 2]  # a new automatic id, not the dropped one


# --------------------------------------------------------------------------------------------
# sensor dropouts: NaN / inf in a row that the mask marks valid
# --------------------------------------------------------------------------------------------


def test_multi_tracker_dropout_predicts_the_track_only() -> None:
    rng = np.random.default_rng(3)
    mot = MultiObstacleTracker(KF_CONFIG, by_index=True)
    assert mot.last_dropouts == 0
    meas = np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0]]) + rng.normal(0.0, MEAS_STD, (8, 3, 2))
    reference = KF_CONFIG(meas[0, 1])  # slot 1's tracker, stepped by hand
    for k in range(8):
        z = meas[k].copy()
        if k in (4, 5):
            z[1] = [np.nan, np.nan] if k == 4 else [2.9, np.inf]
        mot.update(z)
        if k > 0:
            reference.update(None if k in (4, 5) else z[1])
        assert mot.last_dropouts == (1 if k in (4, 5) else 0)
        track = mot.tracks[1]
        np.testing.assert_array_equal(track.tracker.position, reference.position)
        np.testing.assert_array_equal(track.tracker.position_cov, reference.position_cov)
        if k == 5:
            assert (track.hits, track.missed) == (4, 2)  # two dropouts: two misses, no fusion
    assert (mot.tracks[1].hits, mot.tracks[1].missed) == (6, 0)
    assert [mot.tracks[i].hits for i in (0, 2)] == [8, 8]  # the other slots fused every step


@pytest.mark.parametrize("association", ["ids", "by_index", "nearest"])
def test_multi_tracker_dropout_equals_a_masked_out_row(association: str) -> None:
    """A dropout leaves every track exactly as if its row had been masked out."""
    rng = np.random.default_rng(4)
    kw = {"by_index": association == "by_index", "gate": 1.0, "max_missed": 3}
    with_nan, masked = MultiObstacleTracker(KF_CONFIG, **kw), MultiObstacleTracker(KF_CONFIG, **kw)
    ids = np.array([10, 11, 12, 13]) if association == "ids" else None
    _, meas = walkers(
        rng, np.array([[0.0, 0.0], [0.0, 3.0], [5.0, 0.0], [5.0, 3.0]]), np.ones((4, 2)), 40
    )
    dropouts = 0
    for k in range(meas.shape[0]):
        seen = rng.random(4) > 0.2
        dropout = ~seen & (rng.random(4) > 0.5)  # some misses are dropouts, some masked out
        z = meas[k].copy()
        z[dropout] = np.nan
        with_nan.update(z, mask=seen | dropout, ids=ids)
        masked.update(np.where(seen[:, None], meas[k], 0.0), mask=seen, ids=ids)
        assert with_nan.last_dropouts == int(dropout.sum())
        dropouts += with_nan.last_dropouts
        assert masked.last_dropouts == 0
        a, b = with_nan.tracks, masked.tracks
        assert list(a) == list(b)
        for tid in a:
            assert (a[tid].hits, a[tid].missed) == (b[tid].hits, b[tid].missed)
            np.testing.assert_array_equal(a[tid].tracker.position, b[tid].tracker.position)
            np.testing.assert_array_equal(a[tid].tracker.position_cov, b[tid].tracker.position_cov)
    assert len(with_nan) > 0
    assert dropouts > 0


def test_multi_tracker_dropout_never_starts_a_track() -> None:
    for kw in ({"by_index": True}, {}):
        mot = MultiObstacleTracker(KF_CONFIG, **kw)
        mot.update(np.array([[np.nan, np.nan], [1.0, np.nan], [-np.inf, 0.0]]))
        assert len(mot) == 0
        assert mot.last_dropouts == 3
    mot = MultiObstacleTracker(KF_CONFIG)
    mot.update(np.array([[np.nan, 0.0], [1.0, 1.0]]), ids=np.array([4, 5]))
    assert list(mot.tracks) == [5]
    assert mot.last_dropouts == 1


def test_multi_tracker_dropouts_count_as_misses_until_death() -> None:
    mot = MultiObstacleTracker(KF_CONFIG, by_index=True, max_missed=2)
    mot.update(np.array([[0.0, 0.0]]))
    mot.update(np.array([[np.nan, np.nan]]))
    assert mot.tracks[0].missed == 1
    mot.update(np.array([[np.nan, np.nan]]))
    assert len(mot) == 0  # died at its max_missed-th consecutive miss
    mot.update(np.array([[1.0, 1.0]]))
    assert mot.tracks[0].hits == 1  # reborn from the next finite measurement


def test_multi_tracker_dropout_counting() -> None:
    mot = MultiObstacleTracker(KF_CONFIG, by_index=True)
    z = np.array([[0.0, 0.0], [np.nan, np.nan], [np.nan, 1.0], [2.0, 2.0]])
    mot.update(z, mask=np.array([True, False, True, True]))
    assert mot.last_dropouts == 1  # NaN where the mask is False is ignored as before
    assert sorted(mot.tracks) == [0, 3]
    mot.update(z[[0, 3]])
    assert mot.last_dropouts == 0  # counts the last update only
    mot.update(z)
    assert mot.last_dropouts == 2
    # ids stay unique among the valid rows, dropouts included; a bad call changes nothing
    with pytest.raises(ValueError, match="unique"):
        mot.update(np.array([[0.0, 0.0], [np.nan, 0.0]]), ids=np.array([1, 1]))
    assert mot.last_dropouts == 2
    mot.reset()
    assert mot.last_dropouts == 0
