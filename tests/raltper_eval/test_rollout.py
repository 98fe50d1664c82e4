"""One episode, one row: the solver's columns, and determinism on a loaded machine."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from planners.raltper.planner import STATS_KEYS
from raltper_eval.rollout import PLANNER_COUNTS, TIMING_COLUMNS, row_differences, run_episode

LANE, OPEN = "RaltperLane-v0", "RaltperOpenArea-v0"


def test_raltper_row_reports_the_solver() -> None:
    row = run_episode(LANE, "raltper", 0, {"max_steps": 40})
    assert row["status"] == "ok" and row["steps"] == 40 and row["truncated"]
    assert row["solves"] == 40 and row["alpha"] == pytest.approx(0.1)
    assert sum(json.loads(row["solver_statuses"]).values()) == 40
    assert row["kappa"] > 0 and math.isfinite(row["solve_ms_p50"])
    assert row["iterations_total"] >= 40 and row["iterations_mean"] >= 1
    assert row["cap_hits"] == 0
    assert row["trajectory"]["solve_ms"].shape == (40,)
    assert row["trajectory"]["poses"].shape == (41, 3)
    assert row["compute_ms_p99"] >= row["compute_ms_p50"] > 0


def test_every_planner_count_column_is_a_key_the_planner_counts() -> None:
    """The row reads the planner's counts with ``stats.get(key, 0)``: a column whose key the
    planner does not define (a typo, a renamed key) would be 0 in every row, silently. The
    keys are those ``run_episode`` reads (``failures`` is the ``solver_failures`` column)."""
    columns = {"solves", "failures", "fallbacks", "stalls", "replans", "cap_hits", *PLANNER_COUNTS}
    assert columns <= set(STATS_KEYS), columns - set(STATS_KEYS)


def test_run_episode_records_an_unbuildable_policy() -> None:
    row = run_episode(LANE, "nope", 0)
    assert row["status"] == "error" and row["error"].startswith("ValueError: unknown policy")
    assert row["steps"] == 0 and not row["success"]


# ------------------------------------------------------------------------------ determinism
@pytest.mark.slow  # about 30 s on 2 cores
def test_rows_are_identical_on_a_loaded_machine() -> None:
    """Three raltper lane episodes, twice: once on an idle machine, once while two busy loops
    load both cores. Every non-timing column must agree (iterations included)."""
    env = {"max_steps": 80}
    quiet = [run_episode(LANE, "raltper", s, env, keep_trajectory=False) for s in range(3)]
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = [run_episode(LANE, "raltper", s, env, keep_trajectory=False) for s in range(3)]
    finally:
        for p in loops:
            p.kill()
        for p in loops:
            p.wait(timeout=10)
    assert all(r["status"] == "ok" for r in quiet + loaded)
    assert row_differences(quiet, loaded) == {}
    assert "iterations_total" not in TIMING_COLUMNS and "wall_s" in TIMING_COLUMNS
