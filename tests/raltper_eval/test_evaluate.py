"""evaluate(): files and their keys, numbers against a hand-run, failures recorded, bad input
refused before any episode, interruptions keep the finished rows, the α sweep."""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_eval.rollout as rollout
from planners import make_policy
from raltper_eval import CSV_COLUMNS, check_policy_name, evaluate, read_episodes
from raltper_eval.summary import API_KEYS, POLICY_KEYS

LANE, OPEN = "RaltperLane-v0", "RaltperOpenArea-v0"
QUIET: dict[str, Any] = {"backend": "serial"}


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


def _no_nan(token: str) -> float:
    raise AssertionError(f"summary.json holds {token}, which is not JSON")


@pytest.mark.parametrize("env_id", [LANE, OPEN])
def test_evaluate_writes_csv_json_plots_matching_a_hand_run(env_id: str, tmp_path: Path) -> None:
    res = evaluate(env_id, ["astar", "random"], episodes=3, seed=4, out=tmp_path, **QUIET)
    raw_text = (tmp_path / "episodes.csv").read_bytes()
    assert b"\r\n" not in raw_text  # LF line endings
    with (tmp_path / "episodes.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == CSV_COLUMNS
        raw = list(reader)
    # sorted by policy (in the order given), then seed
    assert [(r["policy"], int(r["seed"])) for r in raw] == [
        (p, s) for p in ("astar", "random") for s in (4, 5, 6)
    ]
    summary = json.loads((tmp_path / "summary.json").read_text(), parse_constant=_no_nan)
    assert list(summary) == ["env", "seed", "episodes", "policies"]
    assert (summary["env"], summary["seed"], summary["episodes"]) == (env_id, 4, 3)
    assert list(summary["policies"]) == ["astar", "random"]
    for s in summary["policies"].values():
        assert tuple(s)[: len(API_KEYS)] == API_KEYS  # docs/api.md's keys first, in its order
        assert [k for k in POLICY_KEYS if k in s] == list(s)  # then the documented order
        assert len(s["collision_rate_ci95"]) == 2
        assert s["solve_ms_p50"] is None and s["solver_failures"] == 0  # no NMPC here
    for name in ("trajectories", "clearance", "time_to_goal"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["env"] == env_id and manifest["seeds"] == [4, 5, 6]
    assert [p["name"] for p in manifest["policies"]] == ["astar", "random"]
    assert {"numpy", "casadi", "gymnasium", "raltper_gym"} <= set(manifest["versions"])

    rows = read_episodes(tmp_path / "episodes.csv")
    for name in ("astar", "random"):
        mine = [_hand_run(env_id, name, seed) for seed in (4, 5, 6)]
        theirs = [r for r in rows if r["policy"] == name]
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
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = rollout.make_policy
    built = {"n": 0}

    def make(name: str, env: Any, **kw: Any) -> Any:
        policy = real(name, env, **kw)
        built["n"] += 1
        # the first build is the probe before any episode; then seeds 0, 1, 2
        return _Exploding(policy) if built["n"] > 1 and kw.get("seed") == 1 else policy

    monkeypatch.setattr(rollout, "make_policy", make)
    res = evaluate(LANE, ["astar"], episodes=3, seed=0, out=tmp_path, plots=False, **QUIET)
    rows = read_episodes(tmp_path / "episodes.csv")
    assert [(r["seed"], r["status"]) for r in rows] == [(0, "ok"), (1, "error"), (2, "ok")]
    failed = rows[1]
    assert failed["error"] == "RuntimeError: boom second line"
    assert failed["steps"] == 2 and not failed["success"]
    assert rows[0]["steps"] > 2 and rows[2]["steps"] > 2
    s = res.summary["policies"]["astar"]
    assert s["errors"] == 1 and s["n"] == 3
    assert [r["seed"] for r in res.errors] == [1]


def test_interrupt_keeps_the_finished_rows_and_resume_finishes_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = rollout.run_episode
    calls = {"n": 0}

    def interrupted(*args: Any, **kwargs: Any) -> dict[str, Any]:
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(rollout, "run_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate(OPEN, ["astar", "random"], episodes=3, seed=0, out=tmp_path, **QUIET)
    rows = read_episodes(tmp_path / "episodes.csv")
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert sum(p["n"] for p in summary["policies"].values()) == 2
    finished = {(r["policy"], r["seed"]) for r in rows}

    monkeypatch.setattr(rollout, "run_episode", real)
    ran: list[tuple[str, int]] = []

    def counted(*args: Any, **kwargs: Any) -> dict[str, Any]:
        row = real(*args, **kwargs)
        ran.append((row["policy"], row["seed"]))
        return row

    monkeypatch.setattr(rollout, "run_episode", counted)
    res = evaluate(OPEN, ["astar", "random"], episodes=3, seed=0, out=tmp_path, resume=True,
                   plots=False, **QUIET)  # fmt: skip
    assert len(ran) == 4 and not finished & set(ran)  # only the missing pairs ran
    assert res.resumed == 2
    again = read_episodes(tmp_path / "episodes.csv")
    assert [(r["policy"], r["seed"]) for r in again] == [
        (p, s) for p in ("astar", "random") for s in (0, 1, 2)
    ]
    for old in rows:  # the finished rows are kept as they were
        new = next(r for r in again if (r["policy"], r["seed"]) == (old["policy"], old["seed"]))
        assert new["wall_s"] == old["wall_s"] and new["steps"] == old["steps"]
    assert "interrupted" not in json.loads((tmp_path / "summary.json").read_text())


def test_alpha_sweep_writes_the_trade_off(tmp_path: Path) -> None:
    res = evaluate(
        LANE, ["raltper", "raltper-halfspace", "astar"], episodes=1, seed=0, out=tmp_path,
        alpha_values=[0.2, 0.05], env_config={"max_steps": 5}, **QUIET,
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


def test_bad_input_fails_before_any_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_episode(*args: Any, **kwargs: Any) -> dict[str, Any]:
        raise AssertionError("an episode ran")

    monkeypatch.setattr(rollout, "run_episode", no_episode)
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        check_policy_name("nope", LANE)
    with pytest.raises(FileNotFoundError, match="model file not found"):
        check_policy_name("ppo:/nonexistent.zip", LANE)
    (tmp_path / "ppo.zip").write_bytes(b"")  # another model: not the one ppo.seed0 names
    with pytest.raises(FileNotFoundError, match="model file not found"):
        check_policy_name(f"ppo:{tmp_path / 'ppo.seed0'}", LANE)
    with pytest.raises(ValueError, match="unknown env id"):
        evaluate("Nope-v0", ["astar"], out=tmp_path / "a")
    with pytest.raises(ValueError, match="unknown config key"):
        evaluate(LANE, ["astar"], env_config={"nope": 1}, out=tmp_path / "b")
    with pytest.raises(ValueError, match="episodes"):
        evaluate(LANE, ["astar"], episodes=0)
    with pytest.raises(ValueError, match="--alpha sweeps"):
        evaluate(LANE, ["astar"], alpha_values=[0.1])
    with pytest.raises(ValueError, match="RaltperConfig"):
        evaluate(LANE, ["raltper"], policy_config={"nope": 1})
    with pytest.raises(ValueError, match="compute-model"):
        evaluate(LANE, ["astar"], realtime="fixed:-1")
    with pytest.raises(ValueError, match="--address"):
        evaluate(LANE, ["astar"], backend="serial", address="auto")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.parametrize("bad", ["junk", "other-algo"])
def test_a_model_that_cannot_act_fails_before_any_episode(
    bad: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("stable_baselines3")
    from planners.rl import pretrained_path

    if bad == "junk":
        model = tmp_path / "junk.zip"
        model.write_bytes(b"\x00not a zip file\xff" * 10)
        name = f"ppo:{model}"
    else:
        name = f"sac:{pretrained_path('ppo', LANE)}"  # a PPO model loaded as SAC
    monkeypatch.setattr(rollout, "run_episode", lambda *a, **k: pytest.fail("an episode ran"))
    with pytest.raises(ValueError, match="cannot run on RaltperLane-v0"):
        evaluate(LANE, [name], episodes=1, out=tmp_path / "out", **QUIET)
    assert not (tmp_path / "out").exists()


def test_out_must_be_a_writable_folder(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    for out in (tmp_path / "file" / "sub", Path("/proc/raltper-eval-test")):
        with pytest.raises(ValueError, match=r"not a writable folder|is a file"):
            evaluate(LANE, ["random"], episodes=1, out=out, env_config={"max_steps": 2}, **QUIET)


def test_trajectory_and_field_metrics_of_a_short_episode() -> None:
    (row,) = evaluate(LANE, ["random"], episodes=1, env_config={"max_steps": 6}, **QUIET).rows
    assert row["steps"] == 6 and row["offroad_steps"] == 0
    assert -1.0 < row["progress"] < 1.0 and row["min_ttc_s"] > 0.0
    assert math.isfinite(row["min_clearance_m"]) and len(row["world"]) == 16
    assert row["policy_calls"] == 6 and row["busy_steps"] == 0 and row["deadline_misses"] == 0
    assert row["trajectory"]["compute_ms"].shape == (6,)


def _no_episode(*args: Any, **kwargs: Any) -> dict[str, Any]:
    raise AssertionError("an episode ran")


def test_an_alpha_sweep_under_a_risk_budget_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """With ``risk_budget`` in the policy config every swept policy plans under β and ignores
    α: several α values would run identical cells under different labels (as calibrate
    refuses). One α with a budget still runs (the α only labels the cell)."""
    from raltper_eval.cli import main

    monkeypatch.setattr(rollout, "run_episode", _no_episode)
    fix = "give one --alpha, or drop risk_budget from --policy-config to sweep α"
    with pytest.raises(ValueError, match=rf"would run identical cells: {fix}"):
        evaluate(
            LANE, ["raltper", "disk", "astar"], episodes=1, alpha_values=[0.01, 0.3],
            policy_config={"risk_budget": 0.05}, out=tmp_path / "api", **QUIET,
        )  # fmt: skip
    argv = ["evaluate", "--env", LANE, "--policy", "raltper", "--alpha", "0.01,0.3"]
    argv += ["--policy-config", '{"risk_budget": 0.05}', "--episodes", "1", "--workers", "1"]
    assert main([*argv, "--no-progress", "--out", str(tmp_path / "cli")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("raltper evaluate: error: a risk budget (β = 0.05)") and fix in line
    assert not (tmp_path / "api").exists() and not (tmp_path / "cli").exists()
    # a null budget is no budget: the sweep passes the check (and reaches the episodes)
    with pytest.raises(AssertionError, match="an episode ran"):
        evaluate(
            LANE, ["raltper"], episodes=1, alpha_values=[0.01, 0.3],
            policy_config={"risk_budget": None}, env_config={"max_steps": 2}, **QUIET,
        )  # fmt: skip


def test_an_alpha_sweep_with_alpha_in_the_policy_config_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The sweep used to replace the config's α with each swept value, silently."""
    monkeypatch.setattr(rollout, "run_episode", _no_episode)
    with pytest.raises(ValueError, match=r"--policy-config sets 'alpha'.*with --alpha only"):
        evaluate(
            LANE, ["raltper"], episodes=1, alpha_values=[0.01, 0.3],
            policy_config={"alpha": 0.2}, **QUIET,
        )  # fmt: skip


def test_policies_episodes_and_workers_are_type_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    """``policies`` is a list of names (a bare string is one name, not its characters);
    ``episodes`` and ``workers`` are integers (not floats, not bools), named in the message."""
    (row,) = evaluate(LANE, "random", episodes=1, env_config={"max_steps": 2}, **QUIET).rows
    assert row["policy"] == "random"
    monkeypatch.setattr(rollout, "run_episode", _no_episode)
    policy = make_policy("random", gym.make(LANE))
    for bad in ([policy], policy, 3, {"random": 1}, None):
        with pytest.raises(TypeError, match="policies must be a list of policy names"):
            evaluate(LANE, bad, episodes=1, **QUIET)  # type: ignore[arg-type]
    for kwargs, message in (
        ({"episodes": 2.5}, "--episodes must be an integer, got 2.5"),
        ({"episodes": True}, "--episodes must be an integer, got True"),
        ({"episodes": "2"}, "--episodes must be an integer, got '2'"),
        ({"workers": 1.5}, "--workers must be an integer, got 1.5"),
        ({"workers": True}, "--workers must be an integer, got True"),
    ):
        with pytest.raises(TypeError, match=message):
            evaluate(LANE, ["random"], **{"episodes": 1, **kwargs}, **QUIET)
    with pytest.raises(ValueError, match="--workers must be >= 1, got 0"):
        evaluate(LANE, ["random"], episodes=1, workers=0, **QUIET)
    with pytest.raises(ValueError, match="--episodes must be >= 1, got 0"):
        evaluate(LANE, ["random"], episodes=np.int64(0), **QUIET)  # numpy integers are integers
