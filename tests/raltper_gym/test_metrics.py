"""Episode metrics from an info stream, and Clopper–Pearson intervals, against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raltper_gym.metrics import EpisodeMetrics, clopper_pearson, episode_metrics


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
