"""Episode metrics from an info stream, and Clopper–Pearson intervals, against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raltper_gym.metrics import (
    MAX_JERK_MPS3,
    MAX_LON_JERK_MPS3,
    EpisodeMetrics,
    clopper_pearson,
    episode_metrics,
    jerk_violations,
    min_time_to_collision,
    route_progress,
)


def _infos() -> list[dict[str, object]]:
    """Four steps: off-road twice (two departures), success on the last one."""
    base = {"is_success": False, "collision": False, "offroad": False, "cost": 0.0}
    return [
        {**base, "clearance": 2.0, "time": 0.1},
        {**base, "offroad": True, "cost": 1.0, "clearance": 1.5, "time": 0.2},
        {**base, "clearance": 0.5, "time": 0.3},
        {**base, "offroad": True, "is_success": True, "cost": 1.0, "clearance": 1.0, "time": 0.4},
    ]


ACTIONS = [[0.0, 0.1], [1.0, 0.0], [1.0, -0.1], [3.0, 0.0]]  # v (m/s), ω (rad/s)
POSES = [[0, 0, 0], [3, 4, 0], [3, 4, 0], [6, 8, 0], [6, 8, 0]]  # 5 + 0 + 5 + 0 = 10 m


def test_hand_computed_episode() -> None:
    m = episode_metrics(_infos(), ACTIONS, 0.1, poses=POSES)
    assert isinstance(m, EpisodeMetrics)
    assert m.success and not m.collision and m.offroad
    assert m.cost == 2.0
    assert m.time_to_goal_s == pytest.approx(0.4)
    assert m.duration_s == pytest.approx(0.4)
    assert m.path_length_m == pytest.approx(10.0)
    assert m.min_clearance_m == 0.5
    # Δ²v = (1 - 2 + 0, 3 - 2 + 1) = (-1, 2) -> |·| / dt² = 100, 200 m/s³
    assert m.mean_abs_jerk == pytest.approx(150.0)
    assert m.lane_departures == 2
    assert m.steps == 4
    assert m.as_dict()["path_length_m"] == pytest.approx(10.0)


def test_jerk_of_an_acceleration_command() -> None:
    # Δa = (1, 0, 2) -> / dt = 10, 0, 20 -> mean 10 m/s³
    m = episode_metrics(_infos(), ACTIONS, 0.1, jerk_order=1)
    assert m.mean_abs_jerk == pytest.approx(10.0)


def test_defaults_without_time_or_poses() -> None:
    infos = [{k: v for k, v in i.items() if k != "time"} for i in _infos()]
    infos[3]["is_success"] = False
    m = episode_metrics(infos, np.asarray(ACTIONS), 0.5)
    assert math.isnan(m.time_to_goal_s)  # never reached
    assert m.duration_s == pytest.approx(2.0)  # (k + 1) dt
    assert math.isnan(m.path_length_m)


def test_collision_and_short_episodes() -> None:
    info = {"is_success": False, "collision": True, "offroad": False, "cost": 1.0}
    m = episode_metrics([{**info, "clearance": 0.0}], [[1.0, 0.0]], 0.1, poses=[[0, 0], [0.1, 0]])
    assert m.collision and not m.success
    assert m.path_length_m == pytest.approx(0.1)
    assert math.isnan(m.mean_abs_jerk)  # needs 3 commands
    empty = episode_metrics([], [], 0.1, poses=[[0, 0, 0]])
    assert empty.steps == 0 and empty.path_length_m == 0.0 and empty.min_clearance_m == math.inf


def test_bad_input_names_the_problem() -> None:
    with pytest.raises(ValueError, match="one action per info"):
        episode_metrics(_infos(), ACTIONS[:2], 0.1)
    with pytest.raises(ValueError, match="dt"):
        episode_metrics(_infos(), ACTIONS, 0.0)
    with pytest.raises(ValueError, match="jerk_order"):
        episode_metrics(_infos(), ACTIONS, 0.1, jerk_order=3)


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        (0, 100, 0.0, 0.0362),  # 1 - 0.025^(1/100)
        (100, 100, 0.9638, 1.0),
        (5, 10, 0.1871, 0.8129),
        (1, 20, 0.0013, 0.2487),
        (0, 0, 0.0, 1.0),
    ],
)
def test_clopper_pearson_known_values(k: int, n: int, lo: float, hi: float) -> None:
    got = clopper_pearson(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


def test_clopper_pearson_rejects_bad_counts() -> None:
    with pytest.raises(ValueError, match="0 <= k <= n"):
        clopper_pearson(3, 2)
    with pytest.raises(ValueError, match="confidence"):
        clopper_pearson(1, 2, confidence=1.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 200).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_clopper_pearson_brackets_the_rate_symmetrically(kn: tuple[int, int]) -> None:
    k, n = kn
    lo, hi = clopper_pearson(k, n)
    assert 0.0 <= lo <= hi <= 1.0
    if n:
        assert lo <= k / n <= hi
        lo2, hi2 = clopper_pearson(n - k, n)
        assert lo2 == pytest.approx(1.0 - hi, abs=1e-9)
        assert hi2 == pytest.approx(1.0 - lo, abs=1e-9)


def test_field_metrics_of_the_hand_episode() -> None:
    infos = [
        {**i, "distance_to_goal": d} for i, d in zip(_infos(), (8.0, 6.0, 4.0, 2.0), strict=True)
    ]
    m = episode_metrics(infos, ACTIONS, 0.1, poses=POSES, initial_info={"distance_to_goal": 10.0})
    assert m.offroad_steps == 2
    # clearances 2.0, 1.5, 0.5, 1.0 at 0.1 s steps: closing 5 m/s then 10 m/s, then opening
    assert m.min_ttc_s == pytest.approx(min(1.5 / 5.0, 0.5 / 10.0))
    assert m.progress == pytest.approx(1.0 - 2.0 / 10.0)
    # POSES jump 5 m, stand, jump 5 m, stand: huge jerks on each of the 2 third differences
    assert (m.lon_jerk_violations, m.jerk_violations) == (2, 2)


def test_time_to_collision_by_hand() -> None:
    t = [0.0, 0.5, 1.0, 1.5]
    # closes at 1 m/s (TTC 2.5 / 1), then at 2 m/s (TTC 1.5 / 2 = 0.75 s), then opens
    assert min_time_to_collision([3.0, 2.5, 1.5, 4.0], t) == pytest.approx(0.75)
    assert min_time_to_collision([1.0, 2.0, 3.0, 4.0], t) == math.inf  # never closing
    assert min_time_to_collision([1.0, 0.0, 0.5, 1.0], t) == 0.0  # contact
    assert min_time_to_collision([math.inf] * 4, t) == math.inf  # nothing to hit
    assert min_time_to_collision([], []) == math.inf
    with pytest.raises(ValueError, match="one time per clearance"):
        min_time_to_collision([1.0, 2.0], [0.0])


def _straight(speeds: list[float], dt: float) -> np.ndarray:
    """Poses along +x driven at ``speeds`` (one per step), heading 0."""
    x = np.concatenate([[0.0], np.cumsum(np.asarray(speeds) * dt)])
    return np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)


def test_jerk_violations_by_hand() -> None:
    dt = 0.1
    # constant acceleration 1 m/s²: zero jerk, no violation
    assert jerk_violations(_straight([0.1 * k for k in range(10)], dt), dt) == (0, 0)
    # a ramp in acceleration of 3 m/s³ (below both limits), then of 6 m/s³ (between them)
    a3 = [0.5 * 3.0 * (k * dt) ** 2 for k in range(10)]
    assert jerk_violations(_straight(a3, dt), dt) == (0, 0)
    a6 = [0.5 * 6.0 * (k * dt) ** 2 for k in range(10)]
    lon, total = jerk_violations(_straight(a6, dt), dt)
    assert lon == 8 and total == 0  # 6 > 4.13 on every one of the T - 2 = 8 values; 6 < 8.37
    a9 = [0.5 * 9.0 * (k * dt) ** 2 for k in range(10)]
    assert jerk_violations(_straight(a9, dt), dt) == (8, 8)  # Δ³ of T + 1 = 11 poses: 8 values
    # driving backwards at the same profile is the same jerk
    back = _straight(a6, dt)
    back[:, 2] = math.pi
    back[:, 0] *= -1
    assert jerk_violations(back, dt)[0] == 8
    assert jerk_violations(_straight([1.0, 1.0], dt), dt) == (0, 0)  # too short
    assert MAX_LON_JERK_MPS3 == 4.13 and MAX_JERK_MPS3 == 8.37


def test_route_progress_by_hand() -> None:
    assert route_progress(10.0, 2.5) == pytest.approx(0.75)
    assert route_progress(10.0, 12.0) == pytest.approx(-0.2)
    assert math.isnan(route_progress(None, 2.0))
    assert math.isnan(route_progress(0.0, 0.0))
