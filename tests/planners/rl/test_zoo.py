"""rl_zoo3 trains on our ids with the shipped hyperparameter files, and ``raltper evaluate``
runs what it saved."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rl_zoo3")

from planners.rl import zoo_hyperparams_path
from raltper_eval.cli import main

IDS = ("RaltperLane-v0", "RaltperOpenArea-v0")


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_hyperparameter_files_ask_for_the_range_observation(algo: str) -> None:
    conf = yaml.safe_load(zoo_hyperparams_path(algo).read_text())
    assert set(IDS) <= conf.keys()
    for env_id in IDS:
        entry = conf[env_id]
        assert entry["policy"] == "MultiInputPolicy"
        assert entry["env_kwargs"]["config"]["observation"]["ranges"] == 32
        monitor = eval(entry["monitor_kwargs"])  # rl_zoo3 evaluates the string like this
        assert monitor == {"info_keywords": ("is_success", "collision", "cost")}


def test_rl_zoo3_trains_2000_steps_and_raltper_evaluates_the_model(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rl_zoo3.train import train

    logs = tmp_path / "logs"
    argv = [
        "train",
        "--algo",
        "ppo",
        "--env",
        "RaltperLane-v0",
        "--gym-packages",
        "raltper_gym",
        "--conf-file",
        str(zoo_hyperparams_path("ppo")),
        "-n",
        "2000",
        "--seed",
        "0",
        "-f",
        str(logs),
        "--eval-freq",
        "-1",
        "--num-threads",
        "1",
        "--log-interval",
        "-2",
    ]
    monkeypatch.setattr(sys, "argv", argv)
    train()
    (model,) = logs.glob("ppo/RaltperLane-v0_*/RaltperLane-v0.zip")
    from planners.rl import observation_config

    needs = observation_config(f"ppo:{model}", "RaltperLane-v0")  # from rl_zoo3's config.yml
    assert needs == {"ranges": 32, "max_range": 10.0, "dynamic": True}
    monitors = list(model.parent.glob("**/*.monitor.csv"))
    assert monitors and "is_success" in monitors[0].read_text().splitlines()[1]
    out = tmp_path / "eval"
    capsys.readouterr()
    code = main(
        [
            "evaluate",
            "--env",
            "RaltperLane-v0",
            "--policy",
            f"ppo:{model}",
            "--episodes",
            "2",
            "--seed",
            "5",
            "--backend",
            "serial",
            "--out",
            str(out),
            "--no-plots",
            "--no-progress",
            "--env-config",
            '{"max_steps": 30}',
        ]
    )
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    (entry,) = summary["policies"].values()
    assert summary["episodes"] == 2 and entry["n"] == 2 and entry["errors"] == 0


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_eval_env_kwargs_give_rl_zoo3s_evaluation_env_the_files_env_kwargs(
    algo: str,
) -> None:
    """rl_zoo3 2.9 makes its --eval-freq env without the file's env_kwargs (no ranges:
    KeyError 'goal_ego' at the first evaluation); the documented --eval-env-kwargs fix it."""
    from rl_zoo3.utils import StoreDict

    from planners.rl.zoo import zoo_eval_env_kwargs

    conf = yaml.safe_load(zoo_hyperparams_path(algo).read_text())
    for env_id in IDS:
        flag, *values = zoo_eval_env_kwargs(algo, env_id)
        parsed = argparse.Namespace()
        StoreDict(["--eval-env-kwargs"], "eval_env_kwargs", nargs="+")(None, parsed, values)
        assert flag == "--eval-env-kwargs"
        assert parsed.eval_env_kwargs == conf[env_id]["env_kwargs"]
    documented = zoo_eval_env_kwargs(algo, "RaltperLane-v0")[1]
    root = Path(__file__).resolve().parents[3]
    assert f'--eval-env-kwargs "{documented}"' in zoo_hyperparams_path(algo).read_text()
    assert f'--eval-env-kwargs "{documented}"' in (root / "README.md").read_text()
    with pytest.raises(ValueError, match="no entry for 'RaltperParking-v0'"):
        zoo_eval_env_kwargs(algo, "RaltperParking-v0")
