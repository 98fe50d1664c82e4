"""The scenario builders (the static maps of the episodes) and the stress suite's draws."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from raltper_gym.geometry import Polygon, distance
from raltper_gym.scenarios import (
    CROWD_FIRST_X,
    CROWD_OTHER_SIDE_GAP,
    CROWD_SAME_SIDE_GAP,
    PAPER_GAP_M,
    WALKER_BAND,
    WALKER_CLEARANCE,
    WALKER_EGO_CLEARANCE,
    crossing_pedestrian,
    crossing_walkers,
    crowd_pedestrians,
    jitter_start,
    lane_band,
    narrowest_gap,
    open_area_paper,
    open_area_random,
)


def test_paper_layout_gap() -> None:
    sc = open_area_paper()
    assert narrowest_gap(sc.static_obstacles) == pytest.approx(PAPER_GAP_M, abs=0.1)
    assert len(sc.static_obstacles) == 4
    # the ego fits the gap (width 2 m < 2.6 m), its enclosing disk does not (3.61 m)
    assert 2.0 < PAPER_GAP_M < math.sqrt(13)


# ------------------------------------------------------------------------------- stress suite
SEEDS = range(50)


def test_lane_band_leaves_the_ego_width_free() -> None:
    lo, hi = lane_band(1.0, 3.0, 2.0, 0.3)
    assert (lo, hi) == pytest.approx((0.85, 1.5))
    assert lane_band(-1.0, 3.0, 2.0, 0.3) == pytest.approx((-1.5, -0.85))
    assert (lo - 0.3) - (-1.5) == pytest.approx(2.0 + 0.05)  # the free width beside the disk


def test_crowd_draws_follow_the_documented_distributions() -> None:
    counts = []
    for seed in SEEDS:
        peds = crowd_pedestrians(np.random.default_rng(seed))
        counts.append(len(peds))
        xs = [p.start[0] for p in peds]
        assert CROWD_FIRST_X[0] <= xs[0] < CROWD_FIRST_X[1]
        for a, b in itertools.pairwise(peds):
            gap = b.start[0] - a.start[0]
            same = np.sign(a.start[1]) == np.sign(b.start[1])
            lo, hi = CROWD_SAME_SIDE_GAP if same else CROWD_OTHER_SIDE_GAP
            assert lo <= gap < hi
        speeds = [p.speed for p in peds]
        assert speeds == sorted(speeds) and 0.6 <= speeds[0] and speeds[-1] <= 1.2
        for p in peds:
            assert 1.05 <= abs(p.lateral_reference) <= 1.15 and p.start[1] == p.lateral_reference
            assert p.lateral_band == pytest.approx(lane_band(np.sign(p.start[1]), 3.0, 2.0, 0.3))
            assert p.lateral_reversion == 0.3 and p.radius == 0.3 and p.progress_band == 2.0
    assert set(counts) == {2, 3}
    assert 15 <= counts.count(2) <= 35  # a fair draw of 2 or 3 over 50 seeds


def test_crossing_draws_follow_the_documented_distributions() -> None:
    sides = []
    for seed in SEEDS:
        p = crossing_pedestrian(np.random.default_rng(seed))
        side = np.sign(p.start[1])
        sides.append(side)
        assert abs(p.start[1]) == pytest.approx(1.5 + 0.3 + 0.2)
        assert 8.0 <= p.start[0] < 20.0 and 0.8 <= p.speed < 1.6 and 0.0 <= p.start_time < 8.0
        assert p.heading == pytest.approx(-side * math.pi / 2)
        np.testing.assert_allclose(p.velocity, [0.0, -side * p.speed], atol=1e-12)
        assert p.lateral_reversion == 0.0
    assert 15 <= sides.count(1.0) <= 35


@pytest.mark.parametrize("layout", ["paper", "random"])
def test_walker_routes_keep_clear_of_the_static_world(layout: str) -> None:
    counts = []
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        sc = open_area_paper() if layout == "paper" else open_area_random(rng)
        walkers = crossing_walkers(rng, sc)
        counts.append(len(walkers))
        for w in walkers:
            d = np.array([math.cos(w.heading), math.sin(w.heading)])
            a = np.asarray(w.start)
            assert w.route_length is not None and w.lateral_band is not None
            b = a + w.route_length * d
            swept = Polygon.rectangle(
                w.route_length + 2 * w.radius,
                2 * (WALKER_BAND + w.radius),
                center=(a + b) / 2,
                heading=w.heading,
            )
            assert all(sc.drivable.contains(p) for p in swept.vertices)
            assert min(distance(swept, o) for o in sc.static_obstacles) >= WALKER_CLEARANCE
            for pose in (sc.start, sc.goal):
                assert distance(swept, sc.footprint.transformed(pose)) >= WALKER_EGO_CLEARANCE
            assert 0.5 <= w.speed < 1.2 and 0.0 <= w.start_time < 4.0
            assert w.lateral_band[1] - w.lateral_band[0] == pytest.approx(2 * WALKER_BAND)
            # the route crosses the start -> goal line (paper: the diagonal x = y)
            if layout == "paper":
                assert np.sign(a[1] - a[0]) != np.sign(b[1] - b[0])
    assert set(counts) <= {1, 2, 3}
    if layout == "paper":
        assert set(counts) == {1, 2, 3}  # no walker was dropped for want of a route


def test_jitter_start() -> None:
    sc = open_area_paper()
    assert jitter_start(np.random.default_rng(0), sc, 0.0, 0.0) is sc
    starts = []
    for seed in SEEDS:
        j = jitter_start(np.random.default_rng(seed), sc, 0.5, 0.3)
        d = j.start - sc.start
        assert abs(d[0]) <= 0.5 and abs(d[1]) <= 0.5 and abs(d[2]) <= 0.3 + 1e-12
        fp = j.footprint.transformed(j.start)
        assert all(j.drivable.contains(p) for p in fp.vertices)
        assert min(distance(fp, o) for o in j.static_obstacles) >= 0.1
        starts.append(tuple(j.start))
    assert len(set(starts)) == len(starts)  # distinct worlds
    again = jitter_start(np.random.default_rng(3), sc, 0.5, 0.3)
    np.testing.assert_array_equal(again.start, starts[3])
