"""Agents in the harness: their observation keys, identical worlds, records and curves."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from raltper_eval.agents import (
    EVAL_SEEDS,
    evaluate_agent,
    learning_curve,
    plot_learning_curve,
    setting_label,
)
from raltper_eval.cli import main
from raltper_eval.rollout import make_env, make_policy_env, policy_env_config, run_episode
from tests.planners.rl.tiny import LANE, OBS

SHIPPED = [
    (a, e) for a in ("ppo", "sac", "ppo-lag") for e in ("RaltperLane-v0", "RaltperOpenArea-v0")
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    pytest.importorskip("stable_baselines3")
    from tests.planners.rl.tiny import train_tiny_models

    return train_tiny_models(tmp_path_factory.mktemp("tiny_eval"))


def _shipped() -> list[tuple[str, str]]:
    try:
        from planners.rl import pretrained_path
    except ImportError:
        return []
    out = []
    for algo, env_id in SHIPPED:
        try:
            pretrained_path(algo, env_id)
        except FileNotFoundError:
            continue
        out.append((algo, env_id))
    return out


def test_the_agents_observation_keys_leave_the_world_as_it_is(tiny: dict[str, Path]) -> None:
    name = f"ppo:{tiny['dict']}"
    assert policy_env_config(LANE, None, name) == {"observation": OBS}
    with_keys, plain = make_policy_env(LANE, None, name), make_env(LANE, None)
    rng = np.random.default_rng(0)
    for seed in (0, 7):
        (oa, ia), (ob, ib) = with_keys.reset(seed=seed), plain.reset(seed=seed)
        assert "ranges" in oa and "ranges" not in ob
        for _ in range(60):
            action = rng.uniform([-2, -0.5], [2, 0.5]).astype(np.float32)
            oa, _, ta, ua, ia = with_keys.step(action)
            ob, _, tb, ub, ib = plain.step(action)
            np.testing.assert_array_equal(ia["true_obstacles"], ib["true_obstacles"])
            np.testing.assert_array_equal(oa["obstacles"], ob["obstacles"])
            np.testing.assert_array_equal(oa["ego"], ob["ego"])
            assert (ta, ua) == (tb, ub)
            if ta or ua:
                break


def test_other_policies_get_the_env_config_unchanged() -> None:
    cfg = {"max_steps": 5}
    for name in ("raltper", "nominal-margin", "astar", "random"):
        assert policy_env_config(LANE, cfg, name) is cfg
        assert policy_env_config(LANE, None, name) is None


def test_rows_of_an_agent_and_of_the_random_policy_share_the_world(tiny: dict[str, Path]) -> None:
    a = run_episode(LANE, f"ppo:{tiny['dict']}", 3, {"max_steps": 15})
    b = run_episode(LANE, "random", 3, {"max_steps": 15})
    assert a["status"] == b["status"] == "ok" and a["world"] == b["world"]
    n = min(len(a["trajectory"]["obstacles"]), len(b["trajectory"]["obstacles"]))
    np.testing.assert_array_equal(
        a["trajectory"]["obstacles"][:n], b["trajectory"]["obstacles"][:n]
    )


def test_evaluate_runs_an_agent_on_the_plain_env_id(
    tiny: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "evaluate",
        "--env",
        LANE,
        "--policy",
        f"ppo:{tiny['dict']}",
        "--policy",
        "random",
        "--episodes",
        "2",
        "--backend",
        "serial",
        "--no-plots",
        "--no-progress",
        "--env-config",
        '{"max_steps": 10}',
    ]
    assert main([*argv, "--out", str(tmp_path / "ok")]) == 0
    summary = json.loads((tmp_path / "ok" / "summary.json").read_text())
    assert all(s["errors"] == 0 and s["n"] == 2 for s in summary["policies"].values())
    capsys.readouterr()
    clash = ["--env-config", '{"max_steps": 10, "observation": {"ranges": 4}}']
    assert main([*argv[:-2], *clash, "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "needs config['observation'] ranges=8" in err
    assert not (tmp_path / "bad").exists()


def test_shielded_agents_count_interventions_in_rows_and_summary(
    tiny: dict[str, Path], tmp_path: Path
) -> None:
    from raltper_eval import evaluate

    res = evaluate(
        LANE,
        [f"shielded:ppo:{tiny['dict']}"],
        episodes=1,
        backend="serial",
        env_config={"max_steps": 8},
        out=tmp_path,
        plots=False,
        progress=False,
    )
    (row,) = res.rows
    assert row["status"] == "ok" and row["solves"] >= row["interventions"] >= 1
    (s,) = res.summary["policies"].values()
    assert s["interventions"] == row["interventions"]
    header = (tmp_path / "episodes.csv").read_text().splitlines()[0].split(",")
    assert "interventions" in header


def test_evaluate_agent_records_intervals_and_refuses_episodes_that_raised(
    tiny: dict[str, Path],
) -> None:
    ev = evaluate_agent("ppo", tiny["dict"], LANE, (1000, 1001), env_config={"max_steps": 5})
    assert ev["seeds"] == [1000, 1001] and len(ev["episodes"]) == 2
    lo, hi = ev["collision_rate_ci95"]
    assert 0.0 <= lo <= ev["collision_rate"] <= hi <= 1.0
    with pytest.raises(ValueError, match="raised in 1 episode"):
        evaluate_agent(
            "ppo", tiny["dict"], LANE, (1000,), env_config={"observation": {"ranges": 4}}
        )
    paper = evaluate_agent(
        "ppo", tiny["dict"], "RaltperOpenArea-v0", (1000, 1001), env_config={"max_steps": 3}
    )
    assert paper["distinct_worlds"] == 1 and paper["ci95_basis"] == "worlds"
    assert paper["collision_rate_ci95"][1] > 0.9  # one world: one trial
    assert setting_label({"layout": "random"}) == "layout=random"
    assert setting_label(None) == "default"


def test_the_learning_curve_bins_the_monitor_logs(tmp_path: Path) -> None:
    header = '#{"t_start": 0.0, "env_id": "x"}\nr,l,t,is_success,collision,cost\n'
    (tmp_path / "0.monitor.csv").write_text(
        header + "1.0,100,1.0,False,True,1.0\n3.0,100,3.0,True,False,0.0\n"
    )
    (tmp_path / "1.monitor.csv").write_text(
        header + "2.0,100,2.0,True,False,0.0\n4.0,100,4.0,True,False,0.0\n"
    )
    curve = learning_curve(tmp_path, bins=2)
    np.testing.assert_array_equal(curve.timesteps, [200, 400])
    np.testing.assert_allclose(curve.mean_return, [1.5, 3.5])
    np.testing.assert_allclose(curve.success_rate, [0.5, 1.0])
    np.testing.assert_allclose(curve.collision_rate, [0.5, 0.0])
    png = plot_learning_curve(curve, tmp_path / "c.png", "test")
    assert png.stat().st_size > 1000
    with pytest.raises(FileNotFoundError):
        learning_curve(tmp_path / "none")


@pytest.mark.slow
@pytest.mark.parametrize(("algo", "env_id"), _shipped())
def test_recorded_metrics_reproduce(algo: str, env_id: str) -> None:
    from planners.rl import pretrained_path

    path = pretrained_path(algo, env_id)
    record = json.loads(path.with_suffix(".json").read_text())
    recorded = record["evaluation"]
    seeds = tuple(recorded["seeds"])
    assert seeds == EVAL_SEEDS[: len(seeds)] and len(seeds) >= 50
    first = seeds[:20]  # the first 20 seeds: the rest run the same code
    again = evaluate_agent(algo, path, env_id, first)
    for a, b in zip(again["episodes"], recorded["episodes"][:20], strict=True):
        assert a["success"] == b["success"] and a["collision"] == b["collision"]
        assert a["steps"] == b["steps"]
        # torch's CPU kernels differ by instruction set (PyTorch does not promise identical
        # results across platforms): on an AVX2-only AMD EPYC the float32 actions of the
        # recorded agents move a path length by up to 1.8e-5 of itself (SAC, open area),
        # while every outcome and step count above stays exact
        assert a["path_length_m"] == pytest.approx(b["path_length_m"], rel=1e-4, abs=1e-6)


def test_the_shipped_agents_make_their_envs_from_the_plain_id() -> None:
    from planners.rl import observation_config

    for algo, env_id in _shipped():
        needs = observation_config(algo, env_id)
        env = make_policy_env(env_id, None, algo)
        assert isinstance(env.observation_space, gym.spaces.Dict)
        if needs.get("ranges"):
            assert env.observation_space["ranges"].shape == (needs["ranges"],)


def test_the_study_table_figure_and_merged_parts(tmp_path: Path) -> None:
    from raltper_eval.demo import merge_results, plot_study, run_study, study_rows

    settings = {"lane": (LANE, {"max_steps": 6}, "lane")}
    notes: list[str] = []
    a = run_study(
        tmp_path / "a", 2, 1, policies=["random", "nominal-margin"], settings=settings, notes=notes
    )
    b = run_study(
        tmp_path / "b",
        2,
        1,
        policies=["astar", "ppo:/nonexistent.zip"],
        settings=settings,
        notes=notes,
    )
    assert notes and "ppo:/nonexistent.zip" in notes[0]  # skipped, with the reason
    merged = merge_results(a, b)
    rows = study_rows(merged)
    assert [r["policy"] for r in rows] == ["random", "nominal-margin", "astar"]
    assert len(merged["lane"].rows) == 6
    for r in rows:
        assert r["n"] == 2 and 0 <= r["success_ci95"][0] <= r["success"] <= r["success_ci95"][1]
        assert r["compute_ms_p50"] > 0
    png = plot_study(merged, tmp_path / "study.png")
    assert png.stat().st_size > 10_000
    c = run_study(tmp_path / "c", 1, 1, policies=["random"], settings=settings)
    with pytest.raises(ValueError, match="different seeds"):
        merge_results(a, c)


def test_a_run_shorter_than_an_episode_is_saved_and_evaluated_without_a_curve(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "short.zip"
    hp = '{"n_steps": 8, "batch_size": 8, "n_epochs": 1}'
    argv = ["train", "--algo", "ppo", "--env", LANE, "--timesteps", "8", "--n-envs", "1"]
    argv += ["--hyperparams", hp, "--eval-episodes", "1", "--no-progress", "--out", str(out)]
    argv += ["--env-config", '{"max_steps": 30}', "--eval-env-config", '{"max_steps": 5}']
    assert main(argv) == 0, capsys.readouterr().err  # it had failed after training
    assert "no learning curve: no training episode finished in 8 steps" in capsys.readouterr().out
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["learning_curve"] == [] and record["evaluation"]["seeds"] == [1000]
    assert not out.with_suffix(".png").exists()


def test_training_seeds_that_are_evaluation_seeds_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import raltper_eval.agents as agents
    from raltper_eval.agents import check_training_seeds, train_and_record

    check_training_seeds(992, 8, EVAL_SEEDS)  # 992..999
    check_training_seeds(1100, 8, EVAL_SEEDS)
    with pytest.raises(ValueError, match=r"seeds 993\.\.1000, and the evaluation uses 1000"):
        check_training_seeds(993, 8, EVAL_SEEDS)
    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    argv = ["train", "--algo", "ppo", "--env", LANE, "--timesteps", "8", "--seed", "1005"]
    assert main([*argv, "--eval-episodes", "10", "--out", str(tmp_path / "m.zip")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--seed: seed 1005 with 8 env(s)" in err
    assert "choose a seed below 993 or above 1009" in err
    with pytest.raises(ValueError, match="the evaluation uses 1000"):
        train_and_record("ppo", LANE, 8, 1000, tmp_path / "m.zip", seeds=(1000,))
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("eval_config", "fragment"),
    [
        ('{"observation": {"ranges": 4}}', "sets config['observation'] ranges=4 (trained with 8)"),
        ('{"observation": {"max_range": 5.0}}', "this env clips them at 5 m"),
    ],
)
def test_an_evaluation_setting_the_agent_cannot_run_in_is_refused_before_training(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    eval_config: str,
    fragment: str,
) -> None:
    """It had trained, saved the model, then failed in the evaluation with exit 2."""
    import raltper_eval.agents as agents
    from raltper_eval.agents import check_eval_env_configs

    monkeypatch.setattr(agents, "train_and_record", lambda *a, **k: pytest.fail("trained"))
    argv = ["train", "--algo", "ppo", "--env", LANE, "--timesteps", "8", "--no-progress"]
    argv += ["--env-config", '{"observation": {"ranges": 8}}', "--eval-env-config", eval_config]
    assert main([*argv, "--out", str(tmp_path / "m.zip")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--eval-env-config:" in err and fragment in err
    assert not list(tmp_path.iterdir())
    trained = {"observation": {"ranges": 8}}
    check_eval_env_configs(LANE, trained, [{"max_steps": 5}, {"observation": {"dynamic": True}}])
    check_eval_env_configs(LANE, None, [{"observation": {"ranges": 4}}])  # keys it ignores


def test_a_new_evaluation_replaces_the_settings_of_the_earlier_one(
    tiny: dict[str, Path], tmp_path: Path
) -> None:
    import shutil

    from raltper_eval.agents import record_evaluation

    model = tmp_path / "m.zip"
    shutil.copy(tiny["dict"], model)
    shutil.copy(tiny["dict"].with_suffix(".json"), model.with_suffix(".json"))
    first = record_evaluation(
        model, LANE, "ppo", seeds=(1000,), eval_env_configs=[{"max_steps": 3}]
    )
    assert list(first["evaluations"]) == ["max_steps=3"]
    again = record_evaluation(model, LANE, "ppo", seeds=(1001,))
    assert again["evaluation"]["seeds"] == [1001]
    assert "evaluations" not in again  # the max_steps=3 entry was of seed 1000, kept stale
    assert "evaluations" not in json.loads(model.with_suffix(".json").read_text())
