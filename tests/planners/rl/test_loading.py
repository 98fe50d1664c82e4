"""Loading agents: shipped and saved models, Dict and flattened, and every way they fail."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401

pytest.importorskip("stable_baselines3")

from planners import make_policy
from planners.rl import SB3Policy, observation_config, pretrained_path, saved_algo
from tests.planners.rl.tiny import LANE, OBS

SHIPPED = [
    (a, e) for a in ("ppo", "sac", "ppo-lag") for e in ("RaltperLane-v0", "RaltperOpenArea-v0")
]


def _shipped() -> list[tuple[str, str]]:
    out = []
    for algo, env_id in SHIPPED:
        try:
            pretrained_path(algo, env_id)
        except FileNotFoundError:
            continue
        out.append((algo, env_id))
    return out


def _env(cfg: dict | None = None) -> gym.Env:
    return gym.make(LANE, config=cfg) if cfg else gym.make(LANE)


def test_ppo_and_sac_ship_for_the_lane_and_the_open_area() -> None:
    for pair in [(a, e) for a in ("ppo", "sac") for e in ("RaltperLane-v0", "RaltperOpenArea-v0")]:
        assert pair in _shipped()


@pytest.mark.parametrize(("algo", "env_id"), _shipped())
def test_pretrained_loads_and_acts_on_the_plain_env_id(algo: str, env_id: str) -> None:
    needs = observation_config(algo, env_id)
    env = gym.make(env_id, config={"observation": needs} if needs else None)
    policy = make_policy(algo, env)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, deterministic=True)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))
    record = json.loads(pretrained_path(algo, env_id).with_suffix(".json").read_text())
    assert record["algo"] == algo and record["env"] == env_id
    assert record["command"][:2] == ["raltper", "train"]
    assert {"seed", "timesteps", "versions", "hyperparameters", "env_config"} <= record.keys()
    assert len(record["evaluation"]["seeds"]) >= 50


def test_a_dict_model_gets_its_keys_and_a_flat_model_the_flattened_base(
    tiny_models: dict[str, Path],
) -> None:
    env = _env({"observation": OBS})  # the env has the sensor keys
    obs, _ = env.reset(seed=3)
    d = make_policy(f"ppo:{tiny_models['dict']}", env)
    f = make_policy(f"ppo:{tiny_models['flat']}", env)  # trained without them
    assert isinstance(d, SB3Policy) and d.is_dict
    assert isinstance(f, SB3Policy) and not f.is_dict
    for policy, model_obs in (
        (d, {k: obs[k] for k in d.model.observation_space.spaces}),
        (f, gym.spaces.flatten(f._flat, {k: obs[k] for k in f._flat.spaces})),  # type: ignore[union-attr]
    ):
        action, _ = policy.predict(obs)
        expected, _ = policy.model.predict(model_obs, deterministic=True)
        np.testing.assert_allclose(action, expected, rtol=0, atol=0)
    # batched (a VecEnv's observation): one action per env
    batch = {k: np.stack([v, v]) for k, v in obs.items()}
    for policy in (d, f):
        policy.n_envs = 2
        actions, _ = policy.predict(batch)
        assert actions.shape == (2, 2)
    assert f._flat is not None and "ranges" not in f._flat.spaces


def test_a_model_trained_with_ranges_on_an_env_without_them_fails_with_the_fix(
    tiny_models: dict[str, Path],
) -> None:
    with pytest.raises(ValueError, match=r"'ranges'.*does not produce.*observation"):
        make_policy(f"ppo:{tiny_models['dict']}", _env())
    with pytest.raises(ValueError, match=r"shape \(4,\) here, the model was trained on \(8,\)"):
        make_policy(f"ppo:{tiny_models['dict']}", _env({"observation": {**OBS, "ranges": 4}}))
    with pytest.raises(ValueError, match="max_range = 10 m, this env clips them at 5 m"):
        make_policy(f"ppo:{tiny_models['dict']}", _env({"observation": {**OBS, "max_range": 5.0}}))


def test_wrong_algorithm_junk_and_missing_files_fail_with_one_line(
    tiny_models: dict[str, Path], tmp_path: Path
) -> None:
    env = _env({"observation": OBS})
    assert saved_algo(tiny_models["dict"]) == "ppo"
    assert saved_algo(tiny_models["sac"]) == "sac"
    with pytest.raises(ValueError, match="holds a ppo model, not sac; use --policy ppo:"):
        make_policy(f"sac:{tiny_models['dict']}", env)
    with pytest.raises(ValueError, match="holds a sac model, not ppo"):
        make_policy(f"ppo:{tiny_models['sac']}", env)
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"\x00not a zip\xff" * 10)
    with pytest.raises(ValueError, match="not a saved stable-baselines3 model"):
        make_policy(f"ppo:{junk}", env)
    with pytest.raises(FileNotFoundError, match="not found"):
        make_policy(f"ppo:{tmp_path / 'none.zip'}", env)


def test_the_observation_config_comes_from_the_record_else_from_the_model(
    tiny_models: dict[str, Path], tmp_path: Path
) -> None:
    assert observation_config(f"ppo:{tiny_models['dict']}", LANE) == OBS
    assert observation_config(f"shielded:ppo:{tiny_models['dict']}", LANE) == OBS
    assert observation_config(f"ppo:{tiny_models['flat']}", LANE) == {}
    copied = tmp_path / "copied.zip"  # no JSON record beside it: the zip says it too
    shutil.copy(tiny_models["dict"], copied)
    assert observation_config(f"ppo:{copied}", LANE) == OBS  # had lost dynamic=True
    from stable_baselines3 import PPO

    bare = tmp_path / "bare.zip"  # a model of plain SB3: what its saved space says
    PPO("MultiInputPolicy", _env({"observation": OBS}), n_steps=8, batch_size=8).save(bare)
    assert observation_config(f"ppo:{bare}", LANE) == {"ranges": 8, "max_range": 10.0}
    for name in ("raltper", "astar", "random", "nominal", f"ppo:{tmp_path / 'none.zip'}"):
        assert observation_config(name, LANE) == {}


def test_rl_zoo3s_best_model_and_checkpoints_read_the_runs_config(tmp_path: Path) -> None:
    """rl_zoo3 saves ``<run>/<env id>.zip``, ``<run>/best_model.zip`` (--eval-freq) and
    ``<run>/rl_model_<n>_steps.zip`` (--save-freq) beside one ``<run>/<env id>/config.yml``;
    the side models had fallen back to the saved space, which loses ``dynamic``."""
    from collections import OrderedDict

    import yaml

    run = tmp_path / "logs" / "ppo" / f"{LANE}_1"
    (run / LANE).mkdir(parents=True)
    hyper = OrderedDict([("env_kwargs", {"config": {"observation": OBS}}), ("n_envs", 1)])
    (run / LANE / "config.yml").write_text(yaml.dump(hyper))  # rl_zoo3 dumps an OrderedDict
    from stable_baselines3 import PPO

    zoo_model = tmp_path / "zoo.zip"  # a model of plain SB3, as rl_zoo3 saves them
    PPO("MultiInputPolicy", _env({"observation": OBS}), n_steps=8, batch_size=8).save(zoo_model)
    for name in (f"{LANE}.zip", "best_model.zip", "rl_model_2000_steps.zip"):
        shutil.copy(zoo_model, run / name)
        assert observation_config(f"ppo:{run / name}", LANE) == OBS, name
    shutil.copy(zoo_model, run / "mine.zip")  # not one of rl_zoo3's names: its saved space
    assert observation_config(f"ppo:{run / 'mine.zip'}", LANE) == {"ranges": 8, "max_range": 10.0}


def test_rl_zoo3s_vecnormalize_statistics_normalise_the_agents_input(tmp_path: Path) -> None:
    """rl_zoo3 with ``normalize: true`` saves ``<run>/<env id>/vecnormalize.pkl``; the model
    acts on normalised observations, and had been fed raw ones."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    run = tmp_path / "ppo" / f"{LANE}_1"
    (run / LANE).mkdir(parents=True)
    venv = make_vec_env(LANE, n_envs=1, seed=0, env_kwargs={"config": {"max_steps": 20}})
    norm = VecNormalize(venv, norm_obs_keys=["ego", "goal", "obstacles"], norm_reward=False)
    model = PPO("MultiInputPolicy", norm, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(64)
    model.save(run / f"{LANE}.zip")
    norm.save(str(run / LANE / "vecnormalize.pkl"))
    (run / LANE / "config.yml").write_text("!!python/object/apply:collections.OrderedDict\n- []\n")
    env = _env()
    policy = make_policy(f"ppo:{run / LANE}.zip", env)
    assert policy.obs_normalizer is not None
    obs, _ = env.reset(seed=3)
    action, _ = policy.predict(obs)
    trained_on = norm.normalize_obs({k: v[None] for k, v in obs.items()})
    expected, _ = model.predict(trained_on, deterministic=True)
    np.testing.assert_allclose(action, expected[0], rtol=1e-6)
    raw, _ = model.predict(obs, deterministic=True)
    assert not np.allclose(raw, expected[0])  # the raw input acts differently
    (run / LANE / "vecnormalize.pkl").write_bytes(b"junk")
    with pytest.raises(ValueError, match="cannot read rl_zoo3's VecNormalize statistics"):
        make_policy(f"ppo:{run / LANE}.zip", env)


def test_a_layout_picks_its_own_shipped_model_where_one_ships(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from planners.rl import loading

    (tmp_path / "models").mkdir()
    for name in ("ppo_RaltperOpenArea-v0.zip", "ppo_RaltperOpenArea-v0.layout-random.zip"):
        (tmp_path / "models" / name).write_bytes(b"")
    monkeypatch.setattr(loading.resources, "files", lambda package: tmp_path)
    oa = "RaltperOpenArea-v0"
    assert pretrained_path("ppo", oa).name == "ppo_RaltperOpenArea-v0.zip"
    assert pretrained_path("ppo", oa, {"layout": "paper"}).name == "ppo_RaltperOpenArea-v0.zip"
    random = pretrained_path("ppo", oa, {"layout": "random"})
    assert random.name == "ppo_RaltperOpenArea-v0.layout-random.zip"
    with pytest.raises(FileNotFoundError, match="no pretrained sac model"):
        pretrained_path("sac", oa, {"layout": "random"})


def test_model_file_appends_zip_and_expands_the_home(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A model path is found as SB3's load finds it: ``.zip`` appended, not substituted
    (``ppo.seed0`` named ``ppo.zip`` when both existed), and ``~`` expanded (``ppo:~/m.zip``
    reached the CLI unexpanded and was reported missing)."""
    from planners.rl.loading import model_file

    for name in ("ppo.zip", "ppo.seed0.zip"):
        (tmp_path / name).write_bytes(b"")
    assert model_file(tmp_path / "ppo.seed0") == tmp_path / "ppo.seed0.zip"
    assert model_file(tmp_path / "ppo") == tmp_path / "ppo.zip"
    assert model_file(tmp_path / "ppo.zip") == tmp_path / "ppo.zip"
    monkeypatch.setenv("HOME", str(tmp_path))
    assert model_file("~/ppo.seed0.zip") == tmp_path / "ppo.seed0.zip"
    with pytest.raises(FileNotFoundError, match=r"ppo\.seed1"):
        model_file(tmp_path / "ppo.seed1")
