"""The ``raltper`` command: one-line errors with a non-zero exit, and the happy paths."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

import planners.evaluation as ev
from raltper_gym.cli import main

LANE = "RaltperLane-v0"


def _one_line_error(capsys: pytest.CaptureFixture[str], *fragments: str) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("raltper evaluate: error:")
    for fragment in fragments:
        assert fragment in err
    return err


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--env", LANE, "--policy", "nope"], ("unknown policy 'nope'", "raltper, ")),
        (["--env", LANE, "--policy", "ppo:/nonexistent.zip"], ("model file not found",)),
        (["--env", "Nope-v0", "--policy", "astar"], ("unknown env id 'Nope-v0'", LANE)),
        (["--env", LANE, "--policy", "astar", "--episodes", "0"], ("--episodes must be >= 1",)),
        (["--env", LANE, "--policy", "raltper", "--alpha", "0.1,x"], ("--alpha takes",)),
        (["--env", LANE, "--policy", "raltper", "--alpha", "1.5"], ("(0, 1)",)),
        (["--env", LANE, "--policy", "astar", "--workers", "0"], ("--workers must be >= 1",)),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], fragments: tuple[str, ...], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["evaluate", *argv, "--out", str(tmp_path / "out")]) == 2
    _one_line_error(capsys, *fragments)


def test_missing_ray_names_the_extra(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    argv = ["evaluate", "--env", LANE, "--policy", "astar", "--backend", "ray"]
    assert main(argv) == 2
    _one_line_error(capsys, "pip install 'raltper-gym[ray]'")


def test_evaluate_command_writes_the_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["evaluate", "--env", LANE, "--policy", "astar", "--policy", "random"]
    argv += ["--episodes", "2", "--seed", "7", "--backend", "serial", "--out", str(tmp_path)]
    assert main([*argv, "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "astar" in out and "random" in out and "collision" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["seed"] == 7 and summary["episodes"] == 2
    assert len((tmp_path / "episodes.csv").read_text().strip().splitlines()) == 1 + 4
    assert not list(tmp_path.glob("*.png"))


def test_ctrl_c_exits_130_and_keeps_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = ev.run_episode
    calls = {"n": 0}

    def interrupted(*args: Any, **kwargs: Any) -> dict[str, Any]:
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(ev, "run_episode", interrupted)
    argv = ["evaluate", "--env", LANE, "--policy", "astar", "--episodes", "3"]
    assert main([*argv, "--backend", "serial", "--out", str(tmp_path)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert len((tmp_path / "episodes.csv").read_text().strip().splitlines()) == 1 + 1


def test_bench_runs_the_benchmarks_it_finds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = tmp_path / "benchmarks"
    bench.mkdir()
    (bench / "env_speed.py").write_text(
        "def main(argv=None):\n    print('| env | steps/s |')\n    return 0\n"
    )
    monkeypatch.setattr(ev, "BENCHMARK_DIR", bench)
    assert main(["bench", "--out", str(tmp_path / "tables")]) == 0
    out = capsys.readouterr().out
    assert "| env | steps/s |" in out
    assert "nmpc_speed.py not found" in out
    assert "steps/s" in (tmp_path / "tables" / "env_speed.md").read_text()


@pytest.mark.slow
def test_demo_runs_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "RaltperLane-v0" in out and "RaltperOpenArea-v0" in out
    for env_id in ("RaltperLane-v0", "RaltperOpenArea-v0"):
        summary = json.loads((tmp_path / env_id / "summary.json").read_text())
        assert {"raltper", "disk", "nominal", "astar"} <= set(summary["policies"])
        assert (tmp_path / env_id / "trajectories.png").exists()
    assert (tmp_path / "RaltperLane-v0" / "raltper_lane.gif").stat().st_size > 10_000
