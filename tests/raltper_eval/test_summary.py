"""summarize() against hand values; intervals over distinct worlds; the key order."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from raltper_eval import summarize
from raltper_eval.summary import API_KEYS, POLICY_KEYS
from raltper_gym.metrics import clopper_pearson

BASE: dict[str, Any] = {"status": "ok", "policy_name": "astar", "offroad": False, "cost": 0.0}
BASE |= {"solver_failures": 0, "fallbacks": 0, "stalls": 0, "alpha": math.nan}
BASE |= {"solve_ms_p50": math.nan, "solve_ms_p95": math.nan, "solve_ms_max": math.nan}


def _rows() -> list[dict[str, Any]]:
    return [
        {**BASE, "policy": "a", "world": "w0", "success": True, "collision": False,
         "time_to_goal_s": 10.0, "path_length_m": 20.0, "min_clearance_m": 0.5,
         "mean_abs_jerk": 1.0, "min_ttc_s": 2.0, "progress": 1.0},
        {**BASE, "policy": "a", "world": "w1", "success": True, "collision": False,
         "time_to_goal_s": 14.0, "path_length_m": 30.0, "min_clearance_m": 0.3,
         "mean_abs_jerk": 3.0, "min_ttc_s": 1.0, "progress": 0.9},
        {**BASE, "policy": "a", "world": "w2", "success": False, "collision": True,
         "time_to_goal_s": math.nan, "path_length_m": 5.0, "min_clearance_m": 0.0,
         "mean_abs_jerk": 2.0, "min_ttc_s": 0.0, "progress": 0.2},
    ]  # fmt: skip


def test_summarize_by_hand() -> None:
    s = summarize(_rows())["a"]
    assert s["success_rate"] == pytest.approx(2 / 3)
    assert s["collision_rate"] == pytest.approx(1 / 3)
    assert s["collision_rate_ci95"] == pytest.approx([0.0084, 0.9057], abs=1e-4)
    assert s["mean_time_s"] == 12.0 and s["mean_path_length_m"] == 25.0  # successes only
    assert s["min_clearance_m"] == 0.0 and s["mean_min_clearance_m"] == pytest.approx(0.8 / 3)
    assert s["mean_abs_jerk"] == 2.0 and s["n"] == 3 and s["errors"] == 0
    assert s["min_ttc_s"] == 0.0 and s["mean_min_ttc_s"] == pytest.approx(1.0)
    assert s["mean_progress"] == pytest.approx(0.7)
    assert s["distinct_worlds"] == 3 and s["ci95_basis"] == "episodes" and "note" not in s


def test_the_keys_come_in_the_documented_order() -> None:
    s = summarize(_rows())["a"]
    assert tuple(s)[: len(API_KEYS)] == API_KEYS
    assert list(s) == [k for k in POLICY_KEYS if k in s]


def test_intervals_count_distinct_worlds_when_seeds_repeat_a_world() -> None:
    rows = _rows()
    for r in rows:
        r["world"] = "same"  # three seeds of one static world
    s = summarize(rows)["a"]
    assert s["distinct_worlds"] == 1 and s["ci95_basis"] == "worlds"
    assert s["collision_rate"] == pytest.approx(1 / 3)  # the rate stays over episodes
    assert s["collision_rate_ci95"] == pytest.approx(list(clopper_pearson(1, 1)))
    assert s["success_rate_ci95"] == pytest.approx(list(clopper_pearson(1, 1)))
    assert "3 episodes fall in 1 distinct worlds" in s["note"]


def test_pooled_compute_percentiles() -> None:
    rows = _rows()
    for i, r in enumerate(rows):
        r["timings"] = {"compute_ms": np.arange(10.0) + 10 * i, "solve_ms": np.zeros(0)}
    s = summarize(rows)["a"]
    pooled = np.arange(30.0)
    assert s["compute_ms_p50"] == pytest.approx(np.percentile(pooled, 50))
    assert s["compute_ms_p99"] == pytest.approx(np.percentile(pooled, 99))
    assert s["compute_ms_max"] == 29.0
    assert math.isnan(s["solve_ms_p50"])  # no solves: no solver percentiles
