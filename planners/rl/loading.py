"""Saved SB3 agents: finding, checking and loading them, and the policy adapter.

A model is trained on the env's Dict observation (``MultiInputPolicy``) or on its flattened
form (``MlpPolicy`` behind ``FlattenObservation``); :class:`SB3Policy` tells which from the
saved observation space (``Dict`` vs ``Box``) and feeds it accordingly. Every way a model
cannot act in an env — a missing or junk file, a model of another algorithm, an observation
the env does not produce — raises ``FileNotFoundError`` or ``ValueError`` with a one-line
reason when the policy is built, before any episode.

Nothing here imports torch or SB3 at module import; each function does so when called and
names the ``pip install`` that brings them when they are missing.
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from planners.base import split_observation
from planners.rl.names import RL_ALGOS, parse_agent_name
from raltper_gym.envs.observation import RANGES, SENSOR_KEYS

__all__ = [
    "SB3Policy",
    "algo_class",
    "load_agent",
    "model_file",
    "observation_config",
    "pretrained_path",
    "record_of",
    "require_sb3",
    "saved_algo",
    "zoo_obs_normalizer",
    "zoo_params_dir",
]


def require_sb3() -> Any:
    """The ``stable_baselines3`` module, or ``ImportError`` naming the extra that brings it."""
    try:
        import stable_baselines3
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError(
            "stable-baselines3 is missing: pip install 'raltper-gym[rl]' "
            "(install torch==2.13.0 first for the CPU build)"
        ) from err
    return stable_baselines3


_require_sb3 = require_sb3  # the former name, used by raltper_eval


def algo_class(algo: str) -> Any:
    """The SB3 algorithm class of ``algo`` (``ppo``, ``sac`` or ``ppo-lag``)."""
    if algo not in RL_ALGOS:
        raise ValueError(f"algo must be one of {', '.join(RL_ALGOS)}, got {algo!r}")
    sb3 = require_sb3()
    if algo == "ppo-lag":
        from planners.rl.lagrangian import PPOLagrangian

        return PPOLagrangian
    return sb3.PPO if algo == "ppo" else sb3.SAC


def pretrained_path(algo: str, env_id: str, env_config: Mapping[str, Any] | None = None) -> Path:
    """The shipped model of ``algo`` for ``env_id`` (package data ``planners/models``):
    ``{algo}_{env_id}.layout-{layout}.zip`` when ``env_config`` names a ``layout`` and such a
    model ships (e.g. the open area's random layouts), else ``{algo}_{env_id}.zip``."""
    if algo not in RL_ALGOS:
        raise ValueError(f"algo must be one of {', '.join(RL_ALGOS)}, got {algo!r}")
    folder = resources.files("planners") / "models"
    names = [f"{algo}_{env_id}.zip"]
    layout = (env_config or {}).get("layout")
    if layout:
        names.insert(0, f"{algo}_{env_id}.layout-{layout}.zip")
    for name in names:
        path = Path(str(folder / name))
        if path.exists():
            return path
    raise FileNotFoundError(
        f"no pretrained {algo} model for {env_id} ships with this package; train one with "
        f"`raltper train --algo {algo} --env {env_id} --timesteps 200000 --seed 0 --out "
        f"{algo}.zip` and pass --policy {algo}:{algo}.zip"
    )


def model_file(path: str | Path) -> Path:
    """The saved model that ``path`` names, found as SB3's ``load`` finds it: ``path`` itself
    or ``path`` with ``.zip`` appended (``runs/ppo.seed0`` → ``runs/ppo.seed0.zip``, not
    ``runs/ppo.zip``), with a leading ``~`` expanded (the shell does not expand it inside
    ``ppo:~/m.zip``). ``FileNotFoundError`` if neither exists."""
    p = Path(path).expanduser()
    if p.exists():
        return p
    appended = p.with_name(p.name + ".zip")
    if p.suffix != ".zip" and appended.exists():
        return appended
    raise FileNotFoundError(f"model file not found: {p}")


def _saved_data(path: Path) -> dict[str, Any]:
    """The ``data`` entry of a saved SB3 model (spaces, policy class, hyperparameters)."""
    require_sb3()
    from stable_baselines3.common.save_util import json_to_data

    try:
        with zipfile.ZipFile(path) as archive:
            text = archive.read("data").decode()
    except (zipfile.BadZipFile, KeyError, OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{path} is not a saved stable-baselines3 model ({err})") from err
    try:
        return dict(json_to_data(text))
    except Exception as err:  # a data entry SB3 cannot read back
        raise ValueError(f"{path}: cannot read the saved model's data ({err})") from err


def saved_algo(path: str | Path) -> str:
    """The algorithm a saved model was trained with, from its policy class: ``ppo``,
    ``ppo-lag`` (a cost critic in the policy) or ``sac``."""
    data = _saved_data(model_file(path))
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    cls = data.get("policy_class")
    if isinstance(cls, type) and issubclass(cls, SACPolicy):
        return "sac"
    if isinstance(cls, type) and issubclass(cls, ActorCriticPolicy):
        return "ppo-lag" if hasattr(cls, "predict_cost_values") else "ppo"
    raise ValueError(f"{path}: a {getattr(cls, '__name__', cls)} model, not PPO or SAC")


def load_agent(algo: str, path: str | Path) -> Any:
    """Load a saved SB3 model; ``FileNotFoundError`` / ``ValueError`` with one line for a
    missing file, a junk file or a model of another algorithm (a PPO-Lagrangian model is a
    PPO model too).

    Torch is set to one intra-op thread first: an agent acts on one observation at a time
    (more threads only add overhead), and a process that forks evaluation workers after
    loading must not hold an OpenMP thread pool, which a forked child cannot use (its first
    torch call would wait forever)."""
    cls = algo_class(algo)
    p = model_file(path)
    found = saved_algo(p)
    if found != algo and not (algo == "ppo" and found == "ppo-lag"):
        raise ValueError(f"{p} holds a {found} model, not {algo}; use --policy {found}:{p}")
    import torch

    torch.set_num_threads(1)
    return cls.load(p, device="cpu")


def record_of(path: str | Path) -> dict[str, Any]:
    """The JSON record saved beside a model by :func:`planners.rl.train`."""
    return dict(json.loads(Path(path).with_suffix(".json").read_text()))


def _record_observation(path: Path) -> dict[str, Any] | None:
    try:
        record = record_of(path)
    except (OSError, ValueError):
        return None
    cfg = record.get("env_config")
    if isinstance(cfg, list):
        cfg = cfg[0] if cfg else None
    if not isinstance(cfg, dict):
        return {} if "env_config" in record else None
    return dict(cfg.get("observation", {}))


#: the models rl_zoo3 saves beside the final one (``--eval-freq``, ``--save-freq``)
_ZOO_SIDE_MODELS = re.compile(r"best_model|rl_model_\d+_steps")


def zoo_params_dir(path: str | Path) -> Path | None:
    """The folder of rl_zoo3's ``config.yml`` (and ``vecnormalize.pkl``) for a model it
    saved, or None: ``<run>/<env id>/`` beside the final ``<run>/<env id>.zip``, and the
    same folder for the ``best_model.zip`` and ``rl_model_<n>_steps.zip`` of the run (the
    run's only sub-folder with a ``config.yml``)."""
    path = Path(path)
    own = path.parent / path.stem
    if (own / "config.yml").is_file():
        return own
    if _ZOO_SIDE_MODELS.fullmatch(path.stem) and path.parent.is_dir():
        found = [d for d in path.parent.iterdir() if (d / "config.yml").is_file()]
        if len(found) == 1:
            return found[0]
    return None


def zoo_obs_normalizer(path: str | Path) -> Any | None:
    """The ``VecNormalize`` rl_zoo3 saved for a model it trained with ``normalize: true``
    (``vecnormalize.pkl`` in :func:`zoo_params_dir`), unpickled without a venv: its
    ``normalize_obs`` turns an observation into what the model was trained on. None without
    one."""
    params = zoo_params_dir(path)
    stats = None if params is None else params / "vecnormalize.pkl"
    if stats is None or not stats.is_file():
        return None
    require_sb3()
    import pickle

    try:
        with stats.open("rb") as handle:
            normalizer = pickle.load(handle)  # the trust of the model file beside it
    except Exception as err:
        raise ValueError(f"{stats}: cannot read rl_zoo3's VecNormalize statistics ({err})") from err
    if not callable(getattr(normalizer, "normalize_obs", None)):
        raise ValueError(f"{stats} holds a {type(normalizer).__name__}, not a VecNormalize")
    return normalizer


def _zoo_observation(path: Path) -> dict[str, Any] | None:
    """The observation config in rl_zoo3's ``<model dir>/<env id>/config.yml`` (its
    ``env_kwargs``; :func:`zoo_params_dir`), or None without one."""
    params = zoo_params_dir(path)
    if params is None:
        return None
    conf = params / "config.yml"
    try:
        import yaml
    except ImportError:  # pragma: no cover - rl_zoo3 brings PyYAML
        return None

    class _Loader(yaml.SafeLoader):
        """SafeLoader that reads the OrderedDict rl_zoo3 writes as a plain dict."""

    def _ordered(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
        pairs = loader.construct_sequence(node.value[0], deep=True)  # type: ignore[index]
        return {str(k): v for k, v in pairs}

    _Loader.add_constructor(
        "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered
    )
    try:
        hyper = yaml.load(conf.read_text(), Loader=_Loader)
    except yaml.YAMLError:
        return None
    kwargs = hyper.get("env_kwargs") if isinstance(hyper, dict) else None
    config = kwargs.get("config") if isinstance(kwargs, dict) else None
    obs = config.get("observation") if isinstance(config, dict) else None
    return dict(obs) if isinstance(obs, dict) else {}


def observation_config(
    name: str, env_id: str, env_config: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The ``config["observation"]`` entries the policy ``name`` needs on ``env_id``: an
    agent's (its JSON record's env config; for an rl_zoo3 model the ``env_kwargs`` of the
    ``config.yml`` rl_zoo3 saved beside it; else the config :func:`planners.rl.train` saves
    in the zip; else what its saved Dict observation space says:
    the number of ``ranges`` and their ``max_range``); ``{}`` for every other policy and for
    a model that cannot be read (loading it then names the problem). ``env_config`` picks
    the shipped model of a layout (:func:`pretrained_path`)."""
    parsed = parse_agent_name(name)
    if parsed is None:
        return {}
    try:
        path = model_file(parsed.path) if parsed.path else pretrained_path(parsed.algo, env_id)
    except (FileNotFoundError, ValueError):
        return {}
    for found in (_record_observation(path), _zoo_observation(path)):
        if found is not None:
            return found
    try:
        data = _saved_data(path)
    except (ValueError, ImportError):
        return {}
    saved = data.get("raltper_observation")  # planners.rl.train saves it in the zip
    if isinstance(saved, dict):
        return dict(saved)
    space = data.get("observation_space")
    if isinstance(space, gym.spaces.Dict) and RANGES in space.spaces:
        box = space[RANGES]
        if isinstance(box, gym.spaces.Box):
            return {"ranges": int(box.shape[0]), "max_range": float(np.max(box.high))}
    return {}


def _flat_space_for(model_space: gym.spaces.Box, env_space: gym.spaces.Dict) -> gym.spaces.Dict:
    """The Dict space (the env's, or the env's without the sensor keys) whose flattened size
    is the flat model's input size."""
    want = int(model_space.shape[0])
    full = gym.spaces.flatdim(env_space)
    base = gym.spaces.Dict({k: s for k, s in env_space.spaces.items() if k not in SENSOR_KEYS})
    for candidate in (env_space, base):
        if gym.spaces.flatdim(candidate) == want:
            return candidate
    hint = ""
    extra = want - gym.spaces.flatdim(base) - 3  # goal_ego holds 3 values
    if extra > 0:
        hint = f"; a model trained with {extra} ranges needs config={{'observation': "
        hint += f"{{'ranges': {extra}}}}}"
    raise ValueError(
        f"the flattened model takes {want} values, this env's observation flattens to {full}{hint}"
    )


class SB3Policy:
    """An SB3 model behind the Dict-observation ``predict`` the other policies share.

    A ``MultiInputPolicy`` model gets the Dict observation with the keys it was trained on
    (the env may have more); a flattened (``MlpPolicy``) model gets the observation
    flattened with the env's space whose size matches (with or without the sensor keys).
    ``obs_normalizer`` (a ``VecNormalize``; :meth:`from_env` takes rl_zoo3's
    ``vecnormalize.pkl``, :func:`zoo_obs_normalizer`) normalises that input as in training.
    """

    def __init__(
        self,
        model: Any,
        observation_space: gym.spaces.Dict,
        n_envs: int = 1,
        obs_normalizer: Any | None = None,
    ) -> None:
        self.model = model
        self.observation_space = observation_space
        self.n_envs = n_envs
        self.obs_normalizer = obs_normalizer
        self.last_info: list[dict[str, Any]] = [{} for _ in range(n_envs)]
        space = model.observation_space
        self._keys: list[str] | None = None
        self._flat: gym.spaces.Dict | None = None
        if isinstance(space, gym.spaces.Dict):
            self._keys = list(space.spaces)
            _check_keys(space, observation_space)
        elif isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
            self._flat = _flat_space_for(space, observation_space)
        else:
            raise ValueError(
                f"the model's observation space is {space}; expected a Dict "
                "(MultiInputPolicy) or a flat Box (MlpPolicy on FlattenObservation)"
            )

    @property
    def is_dict(self) -> bool:
        """Whether the model takes the Dict observation (``MultiInputPolicy``)."""
        return self._keys is not None

    @classmethod
    def from_env(cls, env: Any, algo: str, path: str | Path) -> SB3Policy:
        """Load ``path`` for ``env`` (a Gymnasium env or a VecEnv with Dict observations)."""
        from planners.env_view import env_view

        view = env_view(env)
        space = view.single_observation_space
        if not isinstance(space, gym.spaces.Dict):
            raise TypeError("SB3Policy expects an env with the Dict observation of raltper_gym")
        model = load_agent(algo, path)
        return cls(model, space, view.num_envs, zoo_obs_normalizer(model_file(path)))

    def reset(self) -> None:
        """Stateless (MLP policies); nothing to forget."""

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The model's action for the (batched or single) Dict observation."""
        if self._keys is not None:
            split_observation(observation)  # a flattened input: TypeError naming the fix
            model_obs: Any = {k: np.asarray(observation[k]) for k in self._keys}
        else:
            per_env, batched = split_observation(observation)
            assert self._flat is not None
            rows = [gym.spaces.flatten(self._flat, {k: o[k] for k in self._flat}) for o in per_env]
            model_obs = np.stack(rows) if batched else rows[0]  # type: ignore[arg-type]
        if self.obs_normalizer is not None:
            model_obs = self.obs_normalizer.normalize_obs(model_obs)
        action, _ = self.model.predict(model_obs, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32), state


def _check_keys(model_space: gym.spaces.Dict, env_space: gym.spaces.Dict) -> None:
    missing = [k for k in model_space.spaces if k not in env_space.spaces]
    if missing:
        raise ValueError(
            f"the model was trained on observation key(s) {', '.join(map(repr, missing))} "
            "that this env does not produce; make the env with the model's "
            "config={'observation': {...}} (see its JSON record)"
        )
    for key, sub in model_space.spaces.items():
        env_sub = env_space[key]
        if sub.shape != env_sub.shape:
            raise ValueError(
                f"observation {key!r} has shape {env_sub.shape} here, the model was trained "
                f"on {sub.shape}"
            )
    if RANGES in model_space.spaces:
        trained = float(np.max(model_space[RANGES].high))  # type: ignore[attr-defined]
        here = float(np.max(env_space[RANGES].high))  # type: ignore[attr-defined]
        if not np.isclose(trained, here):
            raise ValueError(
                f"the model was trained with ranges up to max_range = {trained:g} m, this env "
                f"clips them at {here:g} m"
            )
