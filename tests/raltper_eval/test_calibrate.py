"""raltper calibrate: the event counting, the interval maths, a short run end to end."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.stats import binomtest

import raltper_eval.calibrate as calibrate_module
from raltper_eval.calibrate import _count, calibrate, frequency
from raltper_eval.cli import main
from raltper_gym.geometry import Polygon


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (7, 1000), (1, 3)])
def test_clopper_pearson_matches_scipy_exact_binomial(k: int, n: int) -> None:
    f = frequency(k, n)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert f["rate"] == pytest.approx(k / n)
    assert f["ci95"] == pytest.approx([ci.low, ci.high], abs=1e-9)
    assert frequency(0, 0)["ci95"] == [0.0, 1.0]


def test_events_are_counted_on_the_true_positions() -> None:
    """One plan of two steps, one walker: step 1's true centre is 0.2 m from the footprint
    (< d_min = 0.35: an event), step 2's is 2 m away; the true centre of step 2 lies outside
    the κ-ellipse."""
    body = Polygon.rectangle(3.0, 2.0)
    plan = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    diag = {
        "plan": plan,
        "kappa": 1.0,
        "predictions": {
            "means": np.array([[[1.7, 0.0], [2.0, 0.0]]]),
            "covs": np.tile(0.01 * np.eye(2), (1, 2, 1, 1)),
        },
        "obstacle_slots": np.array([0]),
        "d_min": np.array([0.35]),
    }
    truth = [np.array([[1.7, 0.0]]), np.array([[3.5, 0.0]])]
    c = _count([diag], truth, body)
    assert (c["plans"], c["trials"], c["events"], c["outside"]) == (1, 2, 1, 1)
    # the first step's constraint binds (its κ-ellipse is 0.1 m from the body: < d_min)
    assert c["active_trials"] >= 1 and c["active_events"] == 1
    # a plan past the end of the episode counts only the steps that happened
    assert _count([diag], truth[:1], body)["trials"] == 1


def test_a_short_calibration_run_writes_its_record(tmp_path: Path) -> None:
    result = calibrate(
        "RaltperLane-v0",
        [0.1],
        1,
        seed=0,
        risk_bounds=("halfspace",),
        env_config={"goal_distance": 8.0, "max_steps": 60},
        workers=1,
        out=tmp_path,
    )
    (combo,) = result.combos
    assert combo["episodes"] == 1 and combo["errors"] == 0 and combo["plans"] > 0
    assert combo["event"]["trials"] > 0 and 0.0 <= combo["event"]["rate"] <= 1.0
    data = json.loads((tmp_path / "calibration.json").read_text())
    assert data["combos"][0]["risk_bound"] == "halfspace" and len(data["episodes"]) == 1
    assert (tmp_path / "reliability.png").stat().st_size > 0


def test_bad_input_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["calibrate", "--env", "RaltperLane-v0", "--alpha", "1.5", "--episodes", "1"],
        ["calibrate", "--env", "RaltperLane-v0", "--alpha", "0.1", "--tracker", "nope"],
        ["calibrate", "--env", "Nope-v0", "--alpha", "0.1"],
        # a risk budget replaces α: several α values would run identical cells
        ["calibrate", "--env", "RaltperLane-v0", "--alpha", "0.1,0.2", "--risk-budget", "0.05"],
        ["calibrate", "--env", "RaltperLane-v0", "--alpha", "0.1", "--risk-budget", "1.5"],
        ["calibrate", "--env", "RaltperLane-v0", "--alpha", "0.1", "--seed", "-1"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error" in err[0]


def test_a_risk_budget_takes_one_alpha() -> None:
    """With β (the CLI's --risk-budget or ``policy_config["risk_budget"]``) the planner does
    not use α: several α values are refused before any episode, naming the fix."""
    for kwargs in ({"risk_budget": 0.05}, {"policy_config": {"risk_budget": 0.05}}):
        with pytest.raises(ValueError, match="give one α with --risk-budget"):
            calibrate("RaltperLane-v0", [0.05, 0.1], 1, **kwargs)  # type: ignore[arg-type]


def _no_episode(*args: Any, **kwargs: Any) -> dict[str, Any]:
    raise AssertionError("an episode ran")


@pytest.mark.parametrize(
    ("config", "flag"),
    [
        ('{"tracker": "ukf", "alpha": 0.3}', "--alpha 0.3"),
        ('{"tracker": "ukf"}', "--tracker ukf"),
        ('{"risk_bound": "halfspace"}', "--risk-bound halfspace"),
    ],
)
def test_a_policy_config_that_sets_a_swept_field_is_refused(
    config: str,
    flag: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """calibrate sets α, the tracker and the bound for each combination: the same fields in
    --policy-config would be replaced silently, so they are refused, naming the flag."""
    monkeypatch.setattr(calibrate_module, "calibration_episode", _no_episode)
    argv = ["calibrate", "--env", "RaltperLane-v0", "--alpha", "0.1", "--episodes", "1"]
    argv += ["--policy-config", config, "--no-progress", "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("raltper calibrate: error: --policy-config sets ")
    assert f"give it with {flag.split()[0]} instead, e.g. {flag}" in line
    with pytest.raises(ValueError, match=f"e.g. {flag}"):
        calibrate("RaltperLane-v0", [0.1], 1, policy_config=json.loads(config))
    # a risk budget given twice is refused; given once, in the policy config, the results
    # are against it (as with --risk-budget)
    with pytest.raises(ValueError, match="risk budget is given twice"):
        calibrate("RaltperLane-v0", [0.1], 1, risk_budget=0.05, policy_config={"risk_budget": 0.1})

    def counted(task: calibrate_module.CalibrationTask) -> dict[str, Any]:
        assert calibrate_module._settings(task)["risk_budget"] == 0.1
        return calibrate_module._error_row(task, RuntimeError("not run")) | {"status": "ok"}

    monkeypatch.setattr(calibrate_module, "calibration_episode", counted)
    result = calibrate(
        "RaltperLane-v0", [0.1], 1, policy_config={"risk_budget": 0.1}, workers=1, plots=False
    )
    assert result.risk_budget == 0.1 and all(c["risk_budget"] == 0.1 for c in result.combos)


def test_an_env_without_dynamic_obstacles_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """RaltperOpenArea-v0 and RaltperParking-v0 (parked cars are static) have no dynamic
    obstacles, so no chance constraints: refused before any episode, naming the envs that
    have them (the walker envs and the highway's cars)."""
    monkeypatch.setattr(calibrate_module, "calibration_episode", _no_episode)
    for env_id in ("RaltperOpenArea-v0", "RaltperParking-v0"):
        argv = ["calibrate", "--env", env_id, "--alpha", "0.1", "--episodes", "1"]
        assert main([*argv, "--no-progress", "--out", str(tmp_path / "out")]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith(f"raltper calibrate: error: {env_id} has no dynamic obstacles")
        envs = line.split("walkers or cars: ")[1].split(", ")
        assert "RaltperLane-v0" in envs and "RaltperHighway-v0" in envs
        assert "RaltperOpenAreaDynamic-v0" in envs and len(envs) == 6
        assert not any(e in envs for e in ("RaltperOpenArea-v0", "RaltperParking-v0"))
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match="RaltperOpenArea-v0 has no dynamic obstacles"):
        calibrate("RaltperOpenArea-v0", [0.1], 1)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"episodes": 2.5}, TypeError, "--episodes must be an integer, got 2.5"),
        ({"episodes": True}, TypeError, "--episodes must be an integer, got True"),
        ({"episodes": 0}, ValueError, "--episodes must be >= 1, got 0"),
        ({"episodes": 1, "workers": 1.5}, TypeError, "--workers must be an integer, got 1.5"),
    ],
)
def test_episodes_and_workers_are_integers(
    kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    # calibrate() used to run int(2.5) = 2 episodes, silently
    with pytest.raises(error, match=re.escape(message)):
        calibrate("RaltperLane-v0", [0.1], **kwargs)


def test_a_highway_without_cars_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The dynamic-obstacle check reads the env's config, not only its class: a highway with
    ``vehicles_count`` 0 has no cars, so nothing to calibrate (it used to run and print an
    empty table)."""
    monkeypatch.setattr(calibrate_module, "calibration_episode", _no_episode)
    argv = ["calibrate", "--env", "RaltperHighway-v0", "--alpha", "0.1", "--episodes", "1"]
    argv += ["--env-config", '{"vehicles_count": 0}', "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(
        "raltper calibrate: error: RaltperHighway-v0 has no dynamic obstacles with this "
        "--env-config"
    )
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match="has no dynamic obstacles with this --env-config"):
        calibrate("RaltperHighway-v0", [0.1], 1, env_config={"vehicles_count": 0})


@pytest.mark.parametrize(
    ("kwargs", "flag"),
    [
        ({"alphas": [0.05, 0.05]}, "--alpha"),
        ({"alphas": [0.05], "trackers": ["kf", "kf"]}, "--tracker"),
        ({"alphas": [0.05], "risk_bounds": ["ellipse", "ellipse"]}, "--risk-bound"),
    ],
)
def test_a_value_given_twice_is_refused(
    kwargs: dict[str, Any], flag: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A repeated α, tracker or bound ran its cell twice and summarized each copy over both
    copies' rows: `--alpha 0.05,0.05 --episodes 1` reported 2 cells of 2 episodes each (a
    narrower interval than 1 episode gives). It is refused, as evaluate's --alpha is."""
    monkeypatch.setattr(calibrate_module, "calibration_episode", _no_episode)
    with pytest.raises(ValueError, match=f"{flag} lists .* twice"):
        calibrate("RaltperLane-v0", episodes=1, backend="serial", **kwargs)


def test_a_value_given_twice_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["calibrate", "--env", "RaltperLane-v0", "--alpha", "0.05,0.050", "--episodes", "1"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--alpha lists 0.05 twice" in err[0]


def test_calibrate_in_python_keeps_an_earlier_calibration(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``calibrate(out=...)`` replaced an existing ``calibration.json`` silently (the command
    refuses a non-empty ``--out``); it now refuses before any episode unless overwrite=True."""
    monkeypatch.setattr(calibrate_module, "calibration_episode", _no_episode)
    (tmp_path / "calibration.json").write_text("{}")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        calibrate("RaltperLane-v0", [0.1], 1, risk_bounds=["ellipse"], out=tmp_path)
    assert (tmp_path / "calibration.json").read_text() == "{}"
    monkeypatch.undo()  # a real, short episode
    short = {"max_steps": 5}
    calibrate("RaltperLane-v0", [0.1], 1, risk_bounds=["ellipse"], env_config=short, out=tmp_path,
              plots=False, overwrite=True)  # fmt: skip
    data = json.loads((tmp_path / "calibration.json").read_text())
    assert data["env_id"] == "RaltperLane-v0" and len(data["episodes"]) == 1
