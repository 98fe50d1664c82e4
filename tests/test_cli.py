"""The ``raltper`` command: one-line errors with exit 2 before any episode, and the happy paths."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

import raltper_eval.bench as bench
import raltper_eval.rollout as rollout
from raltper_eval.cli import main

LANE = "RaltperLane-v0"


def _one_line_error(
    capsys: pytest.CaptureFixture[str], *fragments: str, cmd: str = "evaluate"
) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"raltper {cmd}: error:"), err
    for fragment in fragments:
        assert fragment in err, err
    return err


@pytest.fixture
def no_episode(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if any episode runs."""

    def ran(*args: Any, **kwargs: Any) -> dict[str, Any]:
        raise AssertionError("an episode ran")

    monkeypatch.setattr(rollout, "run_episode", ran)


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
        (["--env", LANE, "--policy", "astar", "--seed", "-1"], ("--seed must be >= 0",)),
        (["--env", LANE, "--policy", "raltper", "--policy-config", '{"risk_budget": 2}'],
         ("RaltperConfig.risk_budget must lie in (0, 1)",)),
        (["--env", LANE, "--policy", "astar", "--env-config", "{dt: 1"], ("not valid JSON",)),
        (["--env", LANE, "--policy", "astar", "--env-config", "@/nonexistent.json"],
         ("cannot read /nonexistent.json",)),
        (["--env", LANE, "--policy", "astar", "--env-config", "[1]"], ("a JSON object",)),
        (["--env", LANE, "--policy", "astar", "--env-config", '{"nope": 1}'],
         ("unknown config key",)),
        (["--env", LANE, "--policy", "raltper", "--policy-config", '{"nope": 1}'],
         ("unknown policy setting", "horizon")),
        (["--env", LANE, "--policy", "astar", "--compute-model", "fixed:4"],
         ("--compute-model needs --realtime",)),
        (["--env", LANE, "--policy", "astar", "--realtime", "--compute-model", "fast"],
         ("--compute-model takes",)),
        (["--env", LANE, "--policy", "astar", "--address", "auto"], ("add --backend ray",)),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str],
    fragments: tuple[str, ...],
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    no_episode: None,
) -> None:
    assert main(["evaluate", *argv, "--out", str(tmp_path / "out")]) == 2
    _one_line_error(capsys, *fragments)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("out", ["/etc/hostname/sub", "/sys/raltper-x", "/proc/raltper-x"])
def test_an_unwritable_out_is_refused(
    out: str, capsys: pytest.CaptureFixture[str], no_episode: None
) -> None:
    argv = ["evaluate", "--env", LANE, "--policy", "random", "--episodes", "1", "--out", out]
    assert main(argv) == 2
    _one_line_error(capsys, f"--out {out}")


def test_bad_model_files_fail_before_any_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_episode: None
) -> None:
    pytest.importorskip("stable_baselines3")
    from planners.rl import pretrained_path

    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"junk bytes, not a zip" * 20)
    for policy in (f"ppo:{junk}", f"sac:{pretrained_path('ppo', LANE)}"):
        argv = ["evaluate", "--env", LANE, "--policy", policy, "--episodes", "1"]
        assert main([*argv, "--out", str(tmp_path / "out")]) == 2
        _one_line_error(capsys, f"policy {policy!r} cannot run on {LANE}")


def test_missing_ray_names_the_extra(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    argv = ["evaluate", "--env", LANE, "--policy", "astar", "--backend", "ray"]
    assert main(argv) == 2
    _one_line_error(capsys, "pip install 'raltper-gym[ray]'")


def test_evaluate_command_writes_the_files_and_refuses_to_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["evaluate", "--env", LANE, "--policy", "astar", "--policy", "random"]
    argv += ["--episodes", "2", "--seed", "7", "--backend", "serial", "--out", str(tmp_path)]
    argv += ["--env-config", '{"max_steps": 20}', "--no-plots"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "astar" in captured.out and "random" in captured.out and "collision" in captured.out
    assert "[4/4]" in captured.err  # the progress lines (stderr is not a terminal here)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["seed"] == 7 and summary["episodes"] == 2
    assert len((tmp_path / "episodes.csv").read_text().strip().splitlines()) == 1 + 4
    assert not list(tmp_path.glob("*.png"))
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["command"][:2] == ["raltper", "evaluate"]
    assert manifest["env_config"] == {"max_steps": 20}

    before = (tmp_path / "episodes.csv").read_text()
    assert main(argv) == 2
    _one_line_error(capsys, "not empty", "--resume", "--overwrite")
    assert main([*argv, "--resume"]) == 0  # nothing left to run
    assert "4 kept from the earlier run" in capsys.readouterr().out
    other = [a if a != '{"max_steps": 20}' else '{"max_steps": 21}' for a in argv]
    assert main([*other, "--resume"]) == 2
    _one_line_error(capsys, "differs in 'env_config'")
    assert (tmp_path / "episodes.csv").read_text() == before
    assert main([*argv, "--resume", "--overwrite"]) == 2  # argparse: not allowed together
    _one_line_error(capsys, "not allowed with")
    # gym.make's module form names the same env, so the same run (it was an unknown id)
    prefixed = [a if a != LANE else f"raltper_gym:{LANE}" for a in argv]
    assert main([*prefixed, "--resume"]) == 0
    assert "4 kept from the earlier run" in capsys.readouterr().out


def test_policy_config_from_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "raltper.json"
    config.write_text(json.dumps({"horizon": 10, "alpha": 0.2}))
    argv = ["evaluate", "--env", LANE, "--policy", "raltper", "--episodes", "1", "--backend"]
    argv += ["serial", "--env-config", '{"max_steps": 3}', "--policy-config", f"@{config}"]
    assert main([*argv, "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["policies"][0]["config"] == {"horizon": 10, "alpha": 0.2}
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["policies"]["raltper"]["alpha"] == 0.2


def test_a_run_the_cpu_cap_cut_short_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Solves stopped by the CPU safety cap make the outcome depend on the machine's speed:
    the command says how many and how to raise the cap; by default (20 s) nothing is said."""
    argv = ["evaluate", "--env", LANE, "--policy", "raltper", "--episodes", "1", "--backend"]
    argv += ["serial", "--env-config", '{"max_steps": 3}', "--no-plots"]
    capped = '{"horizon": 10, "nmpc": {"max_cpu_time": 1e-9}}'
    assert main([*argv, "--policy-config", capped, "--out", str(tmp_path / "capped")]) == 0
    err = capsys.readouterr().err
    summary = json.loads((tmp_path / "capped" / "summary.json").read_text())
    hits = summary["policies"]["raltper"]["cap_hits"]
    assert hits >= 3  # every solve of the 3 steps
    assert f"stopped {hits} solve(s) in 1 episode(s)" in err and "max_cpu_time" in err
    plain = '{"horizon": 10}'
    assert main([*argv, "--policy-config", plain, "--out", str(tmp_path / "plain")]) == 0
    assert "safety cap" not in capsys.readouterr().err
    summary = json.loads((tmp_path / "plain" / "summary.json").read_text())
    assert summary["policies"]["raltper"]["cap_hits"] == 0


def test_realtime_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["evaluate", "--env", LANE, "--policy", "random", "--episodes", "1", "--backend"]
    argv += ["serial", "--env-config", '{"max_steps": 9}', "--realtime", "--compute-model"]
    argv += ["fixed:250", "--out", str(tmp_path), "--no-plots"]
    assert main(argv) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["realtime"] == {"compute_model": "fixed:250", "deterministic": True}
    assert summary["policies"]["random"]["deadline_misses"] == 3  # asked on steps 0, 3, 6
    assert summary["policies"]["random"]["deadline_miss_rate"] == 1.0
    assert "misses" in capsys.readouterr().out


def test_ctrl_c_exits_130_and_keeps_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = rollout.run_episode
    calls = {"n": 0}

    def interrupted(*args: Any, **kwargs: Any) -> dict[str, Any]:
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(rollout, "run_episode", interrupted)
    argv = ["evaluate", "--env", LANE, "--policy", "astar", "--episodes", "3"]
    assert main([*argv, "--backend", "serial", "--out", str(tmp_path)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert len((tmp_path / "episodes.csv").read_text().strip().splitlines()) == 1 + 1


def test_envs_lists_the_ids_with_a_line_each(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["envs"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    ids = [line.split()[0] for line in lines]
    assert {"RaltperLane-v0", "RaltperOpenArea-v0"} <= set(ids) and ids == sorted(ids)
    lane = next(line for line in lines if line.startswith("RaltperLane-v0"))
    assert "single lane" in lane and "RaltperLane-v0:" not in lane
    assert all(len(line.split(maxsplit=1)) == 2 for line in lines)  # every id has a description


def test_help_shows_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "seeds per policy (default: 10)" in text
    assert "first seed; episodes use S, S+1, ... (default: 0)" in text
    assert "--resume" in text and "--compute-model" in text and "--address" in text


@pytest.mark.parametrize("episodes", ["0", "-3"])
def test_demo_rejects_no_episodes(episodes: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--episodes", episodes]) == 2
    _one_line_error(capsys, "--episodes must be >= 1", cmd="demo")


def test_usage_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--env", LANE]) == 2  # --policy missing
    _one_line_error(capsys, "--policy", "--help")
    assert main(["evaluate", "--env", LANE, "--policy", "x", "--episodes", "many"]) == 2
    _one_line_error(capsys, "invalid int value")


def test_train_checks_out_before_training(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import raltper_eval.agents as agents

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    argv = ["train", "--algo", "ppo", "--env", LANE, "--timesteps", "10"]
    assert main([*argv, "--out", "/etc/hostname/model.zip"]) == 2
    _one_line_error(capsys, "--out /etc/hostname/model.zip", cmd="train")
    assert main([*argv, "--seed", "-3", "--out", "model.zip"]) == 2
    _one_line_error(capsys, "--seed must be >= 0", cmd="train")


def test_bench_runs_the_benchmarks_it_finds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "benchmarks"
    folder.mkdir()
    (folder / "env_speed.py").write_text(
        "def main(argv=None):\n    print('| env | steps/s |')\n    return 0\n"
    )
    monkeypatch.setattr(bench, "BENCHMARK_DIR", folder)
    assert main(["bench", "--out", str(tmp_path / "tables")]) == 0
    captured = capsys.readouterr()
    assert "| env | steps/s |" in captured.out
    assert "nmpc_speed.py not found" in captured.out
    assert "[2/2] bench: nmpc_speed" in captured.err  # a progress line per benchmark
    assert "steps/s" in (tmp_path / "tables" / "env_speed.md").read_text()


@pytest.mark.slow
def test_demo_runs_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "RaltperLane-v0" in out and "RaltperOpenArea-v0" in out
    assert out.count("RaltperLane-v0 (") == 3  # its three tables, each printed once
    for env_id in ("RaltperLane-v0", "RaltperOpenArea-v0"):
        summary = json.loads((tmp_path / env_id / "summary.json").read_text())
        assert {"raltper", "disk", "nominal", "astar"} <= set(summary["policies"])
        assert (tmp_path / env_id / "trajectories.png").exists()
    assert (tmp_path / "RaltperLane-v0" / "raltper_lane.gif").stat().st_size > 10_000
    assert main(["demo", "--out", str(tmp_path), "--episodes", "1"]) == 0  # replaces its output


def test_overwrite_of_a_folder_that_is_not_a_run_is_one_line_and_deletes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_episode: None
) -> None:
    (tmp_path / "my_figure.png").write_bytes(b"mine")
    (tmp_path / "summary.json").write_text('{"mine": 1}')
    argv = ["evaluate", "--env", LANE, "--policy", "random", "--episodes", "1", "--backend"]
    argv += ["serial", "--out", str(tmp_path), "--overwrite"]
    assert main(argv) == 2
    _one_line_error(capsys, "no manifest.json", "not a run of this harness")
    assert (tmp_path / "my_figure.png").read_bytes() == b"mine"
    assert (tmp_path / "summary.json").read_text() == '{"mine": 1}'


TRAIN = ["train", "--algo", "ppo", "--env", LANE, "--timesteps", "10", "--no-progress"]


@pytest.mark.parametrize("existing", ["model.zip", "model.json", "model.png"])
def test_train_refuses_an_existing_model_without_overwrite(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    existing: str,
) -> None:
    import types

    import raltper_eval.agents as agents

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    (tmp_path / existing).write_bytes(b"an earlier model")
    argv = [*TRAIN, "--eval-episodes", "1", "--out", str(tmp_path / "model.zip")]
    assert main(argv) == 2
    _one_line_error(capsys, "holds a trained model already", existing, "--overwrite", cmd="train")
    assert (tmp_path / existing).read_bytes() == b"an earlier model"

    calls: list[tuple[Path, bool]] = []

    def trained(algo: str, env_id: str, timesteps: int, seed: int, out: Path, **kw: Any) -> Any:
        calls.append((out, kw["overwrite"]))
        path = out.with_suffix(".zip")
        return types.SimpleNamespace(
            record={}, model_path=path, record_path=path.with_suffix(".json"), curve_path=None
        )

    monkeypatch.setattr(agents, "train_and_record", trained)
    assert main([*argv, "--overwrite"]) == 0
    assert calls == [(tmp_path / "model.zip", True)]  # planners.rl.train replaces it


@pytest.mark.parametrize(
    ("hyperparams", "fragment"),
    [
        ('{"bogus": 1}', "unknown ppo hyperparameter 'bogus'"),
        ('{"learning_rate": "fast"}', "'learning_rate' must be a finite number"),
        ('{"policy_kwargs": {"net_arhc": [64]}}', "unknown policy_kwargs key 'net_arhc'"),
    ],
)
def test_train_refuses_bad_hyperparams_before_building_anything(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    hyperparams: str,
    fragment: str,
) -> None:
    import raltper_eval.agents as agents

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    argv = [*TRAIN, "--hyperparams", hyperparams, "--out", str(tmp_path / "model.zip")]
    assert main(argv) == 2
    _one_line_error(capsys, "--hyperparams:", fragment, cmd="train")
    assert not list(tmp_path.iterdir())  # no model.monitor/


def test_train_refuses_an_out_with_another_suffix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import raltper_eval.agents as agents

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    assert main([*TRAIN, "--out", str(tmp_path / "ppo.seed0")]) == 2
    _one_line_error(capsys, "--out:", "would be saved as", "ppo.seed0.zip", cmd="train")
    assert not list(tmp_path.iterdir())


def test_train_checks_sac_strings_and_the_chosen_policys_kwargs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import raltper_eval.agents as agents

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    sac = ["train", "--algo", "sac", "--env", LANE, "--timesteps", "10", "--no-progress"]
    out = ["--out", str(tmp_path / "model.zip")]
    assert main([*sac, "--hyperparams", '{"ent_coef": "learn"}', *out]) == 2
    _one_line_error(capsys, "--hyperparams:", "'ent_coef' must be a number, 'auto' or", cmd="train")
    kwargs = '{"policy_kwargs": {"ortho_init": false}}'  # PPO's policies take it, SAC's do not
    assert main([*sac, "--policy", "MlpPolicy", "--hyperparams", kwargs, *out]) == 2
    _one_line_error(capsys, "--hyperparams:", "'ortho_init' for sac's MlpPolicy", cmd="train")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("config", "fragment"),
    [
        ('{"dt": "0.1"}', "config['dt'] must be a number"),
        ('{"dt": null}', "config['dt'] must be a number"),
        ('{"dt": true}', "config['dt'] must be a number"),
        ('{"observation": {"ranges": "x"}}', "config['observation']['ranges'] must be an integer"),
    ],
)
@pytest.mark.parametrize("cmd", ["evaluate", "calibrate", "train"])
def test_a_wrongly_typed_env_config_is_one_line_before_any_work(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    no_episode: None,
    cmd: str,
    config: str,
    fragment: str,
) -> None:
    import raltper_eval.agents as agents
    import raltper_eval.calibrate as calibrate

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    monkeypatch.setattr(calibrate, "calibrate", lambda *a, **k: pytest.fail("calibrated"))
    extra = {
        "evaluate": ["--policy", "random", "--episodes", "1", "--out", str(tmp_path / "o")],
        "calibrate": ["--alpha", "0.1", "--episodes", "1", "--out", str(tmp_path / "o")],
        "train": ["--algo", "ppo", "--timesteps", "10", "--out", str(tmp_path / "m.zip")],
    }[cmd]
    argv = [cmd, "--env", LANE, *extra, "--env-config", config, "--no-progress"]
    assert main(argv) == 2
    _one_line_error(capsys, "--env-config:", fragment, cmd=cmd)
    assert not list(tmp_path.iterdir())  # no folder, no model.monitor/


def test_a_wrongly_typed_eval_env_config_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import raltper_eval.agents as agents

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    argv = [*TRAIN, "--out", str(tmp_path / "m.zip"), "--eval-env-config", '{"dt": "x"}']
    assert main(argv) == 2
    _one_line_error(capsys, "--eval-env-config:", "config['dt'] must be a number", cmd="train")


@pytest.mark.parametrize("cmd", ["bench", "calibrate", "evaluate", "demo"])
@pytest.mark.parametrize(
    ("where", "fragments"),
    [
        ("afile", ("is a file, not a folder", "choose a folder")),
        ("afile/sub", ("is not a writable folder (Not a directory)", "choose a folder")),
    ],
)
def test_a_bad_out_folder_says_what_is_wrong_in_every_command(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    no_episode: None,
    cmd: str,
    where: str,
    fragments: tuple[str, ...],
) -> None:
    import raltper_eval.calibrate as calibrate
    import raltper_eval.demo as demo

    monkeypatch.setattr(bench, "run_bench", lambda *a, **k: pytest.fail("benchmarks ran"))
    monkeypatch.setattr(calibrate, "calibrate", lambda *a, **k: pytest.fail("calibrated"))
    monkeypatch.setattr(demo, "run_demo", lambda *a, **k: pytest.fail("demo ran"))
    (tmp_path / "afile").write_text("mine")
    out = str(tmp_path / where)
    argv = {
        "bench": ["bench"],
        "calibrate": ["calibrate", "--env", LANE, "--alpha", "0.1", "--no-progress"],
        "evaluate": ["evaluate", "--env", LANE, "--policy", "random", "--no-progress"],
        "demo": ["demo", "--episodes", "1"],
    }[cmd]
    assert main([*argv, "--out", out]) == 2
    err = _one_line_error(capsys, f"--out {out} ", *fragments, cmd=cmd)
    assert "Errno" not in err and "not an empty folder" not in err
    assert (tmp_path / "afile").read_text() == "mine"
