"""The evaluation harness: files and their keys, numbers against a hand-run, executors agree,
failures are recorded, interruptions keep the finished rows."""

from __future__ import annotations

import csv
import importlib.util
import itertools
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import planners.evaluation as ev
from planners import make_policy
from planners.evaluation import (
    CSV_COLUMNS,
    TIMING_COLUMNS,
    check_policy_name,
    evaluate,
    read_episodes,
    run_episode,
    summarize,
)

LANE, OPEN = "RaltperLane-v0", "RaltperOpenArea-v0"
API_KEYS = {
    "success_rate",
    "collision_rate",
    "collision_rate_ci95",
    "mean_time_s",
    "min_clearance_m",
    "mean_path_length_m",
    "mean_abs_jerk",
    "solve_ms_p50",
    "solve_ms_p95",
    "solver_failures",
}
#: a short lane episode for the NMPC (40 steps of 0.1 s), with no CPU cap that load could hit
SHORT = {"max_steps": 40}
NO_CAP = {"nmpc": {"max_cpu_time": 30.0}}


def _hand_run(env_id: str, name: str, seed: int) -> dict[str, Any]:
    """Roll the policy out by hand: success, collision and path length from the observations."""
    env = gym.make(env_id)
    policy = make_policy(name, env, seed=seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    xy = [np.asarray(obs["ego"][:2], dtype=float)]
    success = collision = False
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        xy.append(np.asarray(obs["ego"][:2], dtype=float))
        success |= bool(info["is_success"])
        collision |= bool(info["collision"])
        steps += 1
    env.close()
    path = float(sum(np.hypot(*(b - a)) for a, b in itertools.pairwise(xy)))
    return {"success": success, "collision": collision, "path_length_m": path, "steps": steps}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def _keyed(rows: list[dict[str, Any]]) -> dict[tuple[str, int], dict[str, Any]]:
    cols = [c for c in CSV_COLUMNS if c not in TIMING_COLUMNS]
    return {(r["policy"], int(r["seed"])): {c: r[c] for c in cols} for r in rows}


def _assert_same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> None:
    ka, kb = _keyed(a), _keyed(b)
    assert ka.keys() == kb.keys()
    for key in ka:
        diff = {c: (ka[key][c], kb[key][c]) for c in ka[key] if not _same(ka[key][c], kb[key][c])}
        assert not diff, f"{key}: {diff}"


@pytest.mark.parametrize("env_id", [LANE, OPEN])
def test_evaluate_writes_csv_json_plots_matching_a_hand_run(env_id: str, tmp_path: Path) -> None:
    res = evaluate(
        env_id, ["astar", "random"], episodes=3, seed=4, backend="serial", out=tmp_path,
        progress=False,
    )  # fmt: skip
    with (tmp_path / "episodes.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == CSV_COLUMNS
        raw = list(reader)
    assert len(raw) == 6
    assert {(r["policy"], int(r["seed"])) for r in raw} == {
        (p, s) for p in ("astar", "random") for s in (4, 5, 6)
    }
    summary = json.loads((tmp_path / "summary.json").read_text(), parse_constant=_no_nan)
    assert set(summary) == {"env", "seed", "episodes", "policies"}
    assert (summary["env"], summary["seed"], summary["episodes"]) == (env_id, 4, 3)
    assert list(summary["policies"]) == ["astar", "random"]
    for s in summary["policies"].values():
        assert API_KEYS <= set(s)
        assert len(s["collision_rate_ci95"]) == 2
        assert s["solve_ms_p50"] is None and s["solver_failures"] == 0  # no NMPC here
    for name in ("trajectories", "clearance", "time_to_goal"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000

    rows = read_episodes(tmp_path / "episodes.csv")
    for name in ("astar", "random"):
        mine = [_hand_run(env_id, name, seed) for seed in (4, 5, 6)]
        theirs = sorted((r for r in rows if r["policy"] == name), key=lambda r: r["seed"])
        for h, r in zip(mine, theirs, strict=True):
            assert r["status"] == "ok"
            assert (r["success"], r["collision"], r["steps"]) == (
                h["success"],
                h["collision"],
                h["steps"],
            )
            assert r["path_length_m"] == pytest.approx(h["path_length_m"], rel=1e-9)
        s = summary["policies"][name]
        assert s["success_rate"] == pytest.approx(np.mean([h["success"] for h in mine]))
        assert s["collision_rate"] == pytest.approx(np.mean([h["collision"] for h in mine]))
        wins = [h["path_length_m"] for h in mine if h["success"]]
        if wins:
            assert s["mean_path_length_m"] == pytest.approx(np.mean(wins))
    assert res.summary["policies"].keys() == summary["policies"].keys()


def _no_nan(token: str) -> float:
    raise AssertionError(f"summary.json holds {token}, which is not JSON")


def test_raltper_row_reports_the_solver(tmp_path: Path) -> None:
    res = evaluate(
        LANE, ["raltper"], episodes=1, seed=0, backend="serial", out=tmp_path,
        env_config=SHORT, progress=False,
    )  # fmt: skip
    (row,) = res.rows
    assert row["status"] == "ok" and row["steps"] == 40 and row["truncated"]
    assert row["solves"] == 40 and row["alpha"] == pytest.approx(0.1)
    assert sum(json.loads(row["solver_statuses"]).values()) == 40
    assert row["kappa"] > 0 and math.isfinite(row["solve_ms_p50"])
    assert row["trajectory"]["solve_ms"].shape == (40,)
    assert row["trajectory"]["poses"].shape == (41, 3)
    s = res.summary["policies"]["raltper"]
    assert s["solve_ms_p50"] > 0 and s["solve_ms_p95"] >= s["solve_ms_p50"]
    assert (tmp_path / "solve_ms.png").exists()


def test_serial_and_process_pool_give_identical_rows() -> None:
    kw: dict[str, Any] = {"episodes": 2, "seed": 10, "plots": False, "progress": False}
    kw.update(env_config={"max_steps": 15}, policy_kwargs=NO_CAP)
    names = ["astar", "random", "raltper"]
    serial = evaluate(LANE, names, backend="serial", **kw)
    pooled = evaluate(LANE, names, backend="process", workers=2, **kw)
    _assert_same_rows(serial.rows, pooled.rows)
    assert [r["policy"] for r in serial.rows] == [r["policy"] for r in pooled.rows]  # sorted


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")
def test_ray_gives_the_serial_rows() -> None:
    import ray

    kw: dict[str, Any] = {"episodes": 2, "seed": 3, "plots": False, "progress": False}
    serial = evaluate(OPEN, ["astar", "random"], backend="serial", **kw)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = evaluate(OPEN, ["astar", "random"], backend="ray", workers=2, **kw)
    finally:
        ray.shutdown()
    _assert_same_rows(serial.rows, remote.rows)


class _Exploding:
    """A policy that raises on its third step."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.calls = inner, 0
        self.last_info = inner.last_info

    def reset(self) -> None:
        self.inner.reset()

    def predict(self, *args: Any, **kwargs: Any) -> Any:
        self.calls += 1
        if self.calls == 3:
            raise RuntimeError("boom\nsecond line")
        return self.inner.predict(*args, **kwargs)


def test_a_policy_that_raises_is_a_failed_episode_and_the_sweep_goes_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = ev.make_policy

    def make(name: str, env: Any, **kw: Any) -> Any:
        policy = real(name, env, **kw)
        return _Exploding(policy) if kw.get("seed") == 1 else policy

    monkeypatch.setattr(ev, "make_policy", make)
    res = evaluate(LANE, ["astar"], episodes=3, seed=0, backend="serial", out=tmp_path,
                   plots=False, progress=False)  # fmt: skip
    rows = read_episodes(tmp_path / "episodes.csv")
    assert [(r["seed"], r["status"]) for r in rows] == [(0, "ok"), (1, "error"), (2, "ok")]
    failed = rows[1]
    assert failed["error"] == "RuntimeError: boom second line"
    assert failed["steps"] == 2 and not failed["success"]
    assert rows[0]["steps"] > 2 and rows[2]["steps"] > 2
    s = res.summary["policies"]["astar"]
    assert s["errors"] == 1 and s["n"] == 3
    assert "1 episode(s) raised" in capsys.readouterr().err


def test_interrupt_keeps_the_finished_rows(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = ev.run_episode
    calls = {"n": 0}

    def interrupted(*args: Any, **kwargs: Any) -> dict[str, Any]:
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(ev, "run_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate(OPEN, ["astar", "random"], episodes=3, seed=0, backend="serial", out=tmp_path,
                 progress=False)  # fmt: skip
    rows = read_episodes(tmp_path / "episodes.csv")
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert sum(p["n"] for p in summary["policies"].values()) == 2


def test_alpha_sweep_writes_the_trade_off(tmp_path: Path) -> None:
    res = evaluate(
        LANE, ["raltper", "raltper-halfspace", "astar"], episodes=1, seed=0, backend="serial",
        out=tmp_path, alpha_values=[0.2, 0.05], env_config={"max_steps": 5}, progress=False,
    )  # fmt: skip
    labels = [r["policy"] for r in res.rows]
    assert labels == [
        "raltper@alpha=0.05",
        "raltper@alpha=0.2",
        "raltper-halfspace@alpha=0.05",
        "raltper-halfspace@alpha=0.2",
        "astar",
    ]
    sweep = json.loads((tmp_path / "sweep.json").read_text())
    assert sweep["alphas"] == [0.05, 0.2]
    pts = sweep["policies"]["raltper"]
    assert [p["alpha"] for p in pts] == [0.05, 0.2]
    assert pts[0]["kappa"] > pts[1]["kappa"] > 0  # smaller α, larger κ
    assert {p["risk_bound"] for p in sweep["policies"]["raltper-halfspace"]} == {"halfspace"}
    with (tmp_path / "sweep.csv").open(newline="") as f:
        assert len(list(csv.DictReader(f))) == 4
    for name in ("collision", "time", "tradeoff"):
        assert (tmp_path / f"sweep_{name}.png").exists()
    assert res.summary["policies"]["raltper@alpha=0.05"]["alpha"] == 0.05


def test_bad_input_fails_before_any_episode(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        check_policy_name("nope", LANE)
    with pytest.raises(FileNotFoundError, match="model file not found"):
        check_policy_name("ppo:/nonexistent.zip", LANE)
    with pytest.raises(ValueError, match="unknown env id"):
        evaluate("Nope-v0", ["astar"], out=tmp_path / "a")
    with pytest.raises(ValueError, match="unknown config key"):
        evaluate(LANE, ["astar"], env_config={"nope": 1}, out=tmp_path / "b")
    with pytest.raises(ValueError, match="episodes"):
        evaluate(LANE, ["astar"], episodes=0)
    with pytest.raises(ValueError, match="--alpha sweeps"):
        evaluate(LANE, ["astar"], alpha_values=[0.1])
    with pytest.raises(ValueError, match="RaltperConfig"):
        evaluate(LANE, ["raltper"], policy_kwargs={"nope": 1})
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_run_episode_records_an_unbuildable_policy() -> None:
    row = run_episode(LANE, "nope", 0)
    assert row["status"] == "error" and row["error"].startswith("ValueError: unknown policy")
    assert row["steps"] == 0 and not row["success"]


def test_summarize_by_hand() -> None:
    base = {"status": "ok", "policy_name": "astar", "offroad": False, "cost": 0.0}
    base |= {"solver_failures": 0, "fallbacks": 0, "stalls": 0, "alpha": math.nan}
    base |= {"solve_ms_p50": math.nan, "solve_ms_p95": math.nan, "solve_ms_max": math.nan}
    rows = [
        {**base, "policy": "a", "success": True, "collision": False, "time_to_goal_s": 10.0,
         "path_length_m": 20.0, "min_clearance_m": 0.5, "mean_abs_jerk": 1.0},
        {**base, "policy": "a", "success": True, "collision": False, "time_to_goal_s": 14.0,
         "path_length_m": 30.0, "min_clearance_m": 0.3, "mean_abs_jerk": 3.0},
        {**base, "policy": "a", "success": False, "collision": True, "time_to_goal_s": math.nan,
         "path_length_m": 5.0, "min_clearance_m": 0.0, "mean_abs_jerk": 2.0},
    ]  # fmt: skip
    s = summarize(rows)["a"]
    assert s["success_rate"] == pytest.approx(2 / 3)
    assert s["collision_rate"] == pytest.approx(1 / 3)
    assert s["collision_rate_ci95"] == pytest.approx([0.0084, 0.9057], abs=1e-4)
    assert s["mean_time_s"] == 12.0 and s["mean_path_length_m"] == 25.0  # successes only
    assert s["min_clearance_m"] == 0.0 and s["mean_min_clearance_m"] == pytest.approx(0.8 / 3)
    assert s["mean_abs_jerk"] == 2.0 and s["n"] == 3 and s["errors"] == 0
