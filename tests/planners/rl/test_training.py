"""train(): the record, the Monitor logs, mixtures of env configs, the scaled features."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401

pytest.importorskip("stable_baselines3")

from planners.rl import make_training_env, train
from tests.planners.rl.tiny import LANE, OBS, TINY_PPO


def test_the_record_holds_what_reproduces_the_run(tiny_models: dict[str, Path]) -> None:
    record = json.loads(tiny_models["dict"].with_suffix(".json").read_text())
    assert record["algo"] == "ppo" and record["env"] == LANE and record["seed"] == 0
    assert record["timesteps"] == 64 and record["policy"] == "MultiInputPolicy"
    assert record["trained_timesteps"] == 64
    assert record["env_config"] == {"max_steps": 20, "observation": OBS}
    hp = record["hyperparameters"]
    assert hp["n_steps"] == 64 and hp["n_epochs"] == 1 and hp["gamma"] == 0.99
    assert hp["policy_kwargs"]["features_extractor_class"].endswith("ScaledCombinedExtractor")
    assert hp["policy_kwargs"]["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}
    assert {"torch", "stable_baselines3", "gymnasium"} <= record["versions"].keys()
    assert record["wall_time_s"] >= 0


def test_monitor_logs_record_success_collision_and_cost(tiny_models: dict[str, Path]) -> None:
    files = sorted(tiny_models["dict"].with_suffix(".monitor").glob("*.monitor.csv"))
    assert len(files) == 1
    lines = [x for x in files[0].read_text().splitlines() if not x.startswith("#")]
    rows = list(csv.DictReader(lines))
    assert rows and {"r", "l", "t", "is_success", "collision", "cost"} <= rows[0].keys()
    assert sum(int(r["l"]) for r in rows) <= 64 and all(int(r["l"]) <= 20 for r in rows)


def test_a_mixture_cycles_its_configs_over_the_envs() -> None:
    cfgs = [{"layout": "paper", "observation": OBS}, {"layout": "random", "observation": OBS}]
    vec = make_training_env("RaltperOpenArea-v0", cfgs, n_envs=3)
    layouts = [c["layout"] for c in vec.get_attr("config")]
    assert layouts == ["paper", "random", "paper"]
    assert "ranges" in vec.observation_space.spaces
    with pytest.raises(ValueError, match="same observation"):
        make_training_env(LANE, [{"observation": OBS}, {}], n_envs=2)
    flat = make_training_env(LANE, {"observation": OBS}, n_envs=1, policy="MlpPolicy")
    assert isinstance(flat.observation_space, gym.spaces.Box)


def test_training_is_reproducible_for_a_seed(tmp_path: Path) -> None:
    kw = {
        "env_config": {"max_steps": 10, "observation": OBS},
        "hyperparameters": TINY_PPO,
        "progress_bar": False,
    }
    a = train("ppo", LANE, 64, 3, tmp_path / "a.zip", **kw)
    b = train("ppo", LANE, 64, 3, tmp_path / "b.zip", **kw)
    from stable_baselines3 import PPO

    pa, pb = PPO.load(a.model_path), PPO.load(b.model_path)
    for x, y in zip(pa.policy.parameters(), pb.policy.parameters(), strict=True):
        np.testing.assert_array_equal(x.detach().numpy(), y.detach().numpy())


def test_the_scaled_extractor_divides_each_component_by_its_bound() -> None:
    from planners.rl.features import ScaledCombinedExtractor, observation_scales

    space = gym.make(LANE, config={"observation": OBS}).observation_space
    scales = observation_scales(space)
    assert scales["ranges"] == [0.1] * 8  # 1 / max_range
    assert scales["ego"] == [0.1, 0.1, pytest.approx(1 / np.pi, abs=1e-6)]
    assert scales["obstacles_mask"] == [1.0]
    ext = ScaledCombinedExtractor(space, scales)
    import torch as th

    obs = {
        k: th.as_tensor(np.asarray(v, dtype=np.float32)[None]) for k, v in space.sample().items()
    }
    out = ext(obs).numpy()[0]
    assert out.shape == (ext.features_dim,) == (sum(len(v) for v in scales.values()),)
    expected = np.concatenate([obs[k].numpy().ravel() * np.array(scales[k]) for k in space])
    np.testing.assert_allclose(out, expected, rtol=1e-6)


def test_an_existing_model_is_replaced_only_with_overwrite(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import planners.rl.training as training

    kw = {
        "env_config": {"max_steps": 10, "observation": OBS},
        "hyperparameters": TINY_PPO,
        "progress_bar": False,
    }
    first = train("ppo", LANE, 64, 0, tmp_path / "m", **kw)  # ".zip" added
    assert first.model_path == tmp_path / "m.zip"
    (tmp_path / "m.png").write_bytes(b"the first model's curve")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    with monkeypatch.context() as m:
        m.setattr(training, "make_training_env", lambda *a, **k: pytest.fail("built an env"))
        for out in (tmp_path / "m.zip", tmp_path / "m"):
            with pytest.raises(FileExistsError, match=r"m\.zip, m\.json, m\.png, m\.monitor"):
                train("ppo", LANE, 64, 1, out, **kw)
        with pytest.raises(FileExistsError, match="overwrite=True"):
            train("ppo", LANE, 64, 1, tmp_path / "m.zip", **kw)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
    (tmp_path / "m.zip").unlink()  # any one of the files counts
    with pytest.raises(FileExistsError, match=r"\(m\.json, m\.png, m\.monitor\)"):
        train("ppo", LANE, 64, 1, tmp_path / "m.zip", **kw)
    again = train("ppo", LANE, 10, 1, tmp_path / "m.zip", overwrite=True, **kw)
    assert again.record["timesteps"] == 10 and again.record["trained_timesteps"] == 64
    assert again.record["seed"] == 1 and again.model_path.exists()
    assert json.loads((tmp_path / "m.json").read_text())["seed"] == 1
    assert not (tmp_path / "m.png").exists()  # the old model's curve is not left beside it


def test_a_model_sb3_refuses_leaves_no_logs_that_block_a_rerun(tmp_path: Path) -> None:
    kw = {"env_config": {"max_steps": 10}, "progress_bar": False}
    with pytest.raises(ValueError, match="PPO refused the hyperparameters: `batch_size` must"):
        train("ppo", LANE, 64, 0, tmp_path / "m.zip", hyperparameters={"batch_size": 1}, **kw)
    assert not list(tmp_path.iterdir())  # its m.monitor/ had made the rerun need overwrite
    train("ppo", LANE, 64, 0, tmp_path / "m.zip", hyperparameters=TINY_PPO, **kw)


def test_a_model_path_with_another_suffix_is_refused(tmp_path: Path) -> None:
    from planners.rl.training import model_zip_path

    assert model_zip_path(tmp_path / "m") == tmp_path / "m.zip"
    assert model_zip_path(tmp_path / "m.zip") == tmp_path / "m.zip"
    # ppo.seed0 and ppo.seed1 were both saved as ppo.zip, the second replacing the first
    with pytest.raises(ValueError, match=r"ppo\.seed0 would be saved as .*ppo\.zip: give .*"):
        train("ppo", LANE, 10, 0, tmp_path / "ppo.seed0")
    assert not list(tmp_path.iterdir())


def test_bad_arguments_name_the_fix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="algo must be one of"):
        train("td3", LANE, 10, 0, tmp_path / "x.zip")
    with pytest.raises(ValueError, match="timesteps"):
        train("ppo", LANE, 0, 0, tmp_path / "x.zip")
    with pytest.raises(ValueError, match="policy must be one of"):
        make_training_env(LANE, None, policy="CnnPolicy")


@pytest.mark.parametrize(
    ("algo", "hyperparameters", "error", "fragment"),
    [
        ("ppo", {"bogus": 1}, ValueError, "unknown ppo hyperparameter 'bogus'"),
        ("ppo", {"learning_rate": "fast"}, TypeError, "'learning_rate' must be a finite number"),
        ("ppo", {"n_steps": 2.5}, TypeError, "'n_steps' must be an integer"),
        ("ppo", {"seed": 3}, ValueError, "'seed' is set by the seed argument"),
        ("ppo", {"policy_kwargs": 3}, TypeError, "'policy_kwargs' must be a JSON object"),
        ("ppo-lag", {"cost_limit": "low"}, TypeError, "'cost_limit' must be a finite number"),
        ("sac", {"train_freq": "often"}, TypeError, "'train_freq' must be an integer or a list"),
        ("sac", {"train_freq": [4, "steps"]}, ValueError, "unit must be 'step' or 'episode'"),
        ("sac", {"ent_coef": "learn"}, ValueError, "'ent_coef' must be a number, 'auto' or"),
        ("sac", {"ent_coef": "autox"}, ValueError, "'ent_coef' must be a number, 'auto' or"),
        ("sac", {"ent_coef": "auto_x"}, ValueError, "'ent_coef' must be a number, 'auto' or"),
        ("sac", {"ent_coef": "auto_-0.1"}, ValueError, "'ent_coef' must be a number, 'auto' or"),
        ("sac", {"target_entropy": "high"}, ValueError, "'target_entropy' must be a number or"),
        (
            "ppo",
            {"policy_kwargs": {"net_arhc": [64]}},
            ValueError,
            r"unknown policy_kwargs key 'net_arhc' for ppo's MultiInputPolicy "
            r"\(MultiInputActorCriticPolicy\); valid keys are: activation_fn, ",
        ),
        (
            "sac",
            {"policy_kwargs": {"net_arch": {"pi": [64], "qf": "wide"}}},
            TypeError,
            r"policy_kwargs\['net_arch'\] must be a list of integers or a JSON object of lists",
        ),
        ("ppo", {"policy_kwargs": {"n_critics": 2}}, ValueError, "key 'n_critics' for ppo's"),
        ("ppo-lag", {"policy_kwargs": {"bogus": 1}}, ValueError, r"\(CostMultiInputPolicy\)"),
        ("sac", {"policy_kwargs": {"use_sde": True}}, ValueError, "set by the use_sde hyper"),
        ("ppo", {"policy_kwargs": {"activation_fn": "nn.ReLU"}}, TypeError, "builds in Python"),
        (  # train's extractor scales the keys: it had failed with a TypeError after the env
            "ppo",
            {"policy_kwargs": {"features_extractor_kwargs": {"cnn_output_dim": 64}}},
            ValueError,
            "key 'cnn_output_dim' for ScaledCombinedExtractor; valid keys are: scales",
        ),
    ],
)
def test_bad_hyperparameters_are_refused_before_any_env_or_log_folder(
    tmp_path: Path, algo: str, hyperparameters: dict, error: type, fragment: str
) -> None:
    from planners.rl.training import check_hyperparameters

    with pytest.raises(error, match=fragment):
        check_hyperparameters(algo, hyperparameters)
    with pytest.raises(error, match=fragment):
        train(algo, LANE, 10, 0, tmp_path / "x.zip", hyperparameters=hyperparameters)
    assert not list(tmp_path.iterdir())  # no x.monitor/ left behind


def test_the_default_and_json_shaped_hyperparameters_pass_the_check() -> None:
    from planners.rl.training import DEFAULT_HYPERPARAMETERS, check_hyperparameters

    for algo, hyperparameters in DEFAULT_HYPERPARAMETERS.items():
        check_hyperparameters(algo, hyperparameters)
    check_hyperparameters("sac", {"train_freq": [4, "step"], "ent_coef": "auto_0.1"})
    check_hyperparameters("sac", {"ent_coef": "auto", "target_entropy": "auto"})
    check_hyperparameters("sac", {"ent_coef": 0.05, "target_entropy": -1.5})
    check_hyperparameters("ppo", {"learning_rate": 1, "target_kl": None, "device": "cpu"})
    kwargs = {"net_arch": [64], "ortho_init": False, "optimizer_kwargs": {"eps": 1e-5}}
    check_hyperparameters("ppo", {"policy_kwargs": kwargs}, "MlpPolicy")
    check_hyperparameters("sac", {"policy_kwargs": {"n_critics": 3, "net_arch": {"pi": [8]}}})
    import torch

    check_hyperparameters("ppo", {"policy_kwargs": {"activation_fn": torch.nn.Tanh}})


def test_policy_kwargs_are_checked_against_the_policy_that_is_built() -> None:
    from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy
    from stable_baselines3.sac.policies import MultiInputPolicy, SACPolicy

    from planners.rl.lagrangian import CostMlpPolicy
    from planners.rl.training import policy_class

    assert policy_class("ppo") is MultiInputActorCriticPolicy
    assert policy_class("ppo", "MlpPolicy") is ActorCriticPolicy
    assert policy_class("sac") is MultiInputPolicy and policy_class("sac", "MlpPolicy") is SACPolicy
    assert policy_class("ppo-lag", "MlpPolicy") is CostMlpPolicy
    with pytest.raises(ValueError, match="policy must be one of"):
        policy_class("ppo", "CnnPolicy")
