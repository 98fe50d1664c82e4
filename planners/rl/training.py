"""Training SB3 agents on raltper_gym envs: :func:`train` writes the model and its JSON record.

The training env is a ``DummyVecEnv`` of ``n_envs`` copies of ``gym.make(env_id,
config=...)``, each behind a ``Monitor`` that logs every episode's return, length,
``is_success``, ``collision`` and ``cost`` to ``<model>.monitor/<i>.monitor.csv`` (the
learning curves). ``env_config`` is one env config, or a list of them cycled over the envs
(a mixture, e.g. the paper layout in one env and random layouts in the others); every entry
must ask for the same observation. ``policy="MultiInputPolicy"`` (default) trains on the Dict
observation with each key scaled (:mod:`planners.rl.features`); ``"MlpPolicy"`` on the
flattened observation. Env ``i`` is seeded ``seed + i`` at its first reset, later resets
continue its own random stream; evaluations use other seeds (``raltper_eval.agents``).
"""

from __future__ import annotations

import copy
import inspect
import json
import math
import platform
import shutil
import sys
import time
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from planners.rl.loading import algo_class, require_sb3
from planners.rl.names import RL_ALGOS

__all__ = [
    "DEFAULT_HYPERPARAMETERS",
    "MONITOR_KEYWORDS",
    "POLICIES",
    "TrainResult",
    "check_hyperparameters",
    "check_policy_kwargs",
    "env_configs",
    "make_training_env",
    "model_files",
    "model_zip_path",
    "monitor_dir",
    "policy_class",
    "train",
]

#: the ``info`` keys each ``Monitor`` row records at the end of an episode
MONITOR_KEYWORDS = ("is_success", "collision", "cost")
#: the SB3 policy classes :func:`train` takes
POLICIES = ("MultiInputPolicy", "MlpPolicy")

_PPO: Mapping[str, Any] = {
    "n_steps": 256,
    "batch_size": 256,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "policy_kwargs": {"net_arch": {"pi": [128, 128], "vf": [128, 128]}},
}

#: per algorithm, the hyperparameters :func:`train` uses unless told otherwise (``train``
#: deep-copies them; PPO-Lagrangian is PPO's plus the multiplier's)
DEFAULT_HYPERPARAMETERS: Mapping[str, Mapping[str, Any]] = {
    "ppo": _PPO,
    "ppo-lag": {**_PPO, "cost_limit": 0.02, "lagrange_lr": 0.05, "lagrange_init": 0.0},
    "sac": {
        "learning_starts": 2000,
        "buffer_size": 300_000,
        "batch_size": 256,
        "learning_rate": 3e-4,
        "gamma": 0.99,
        "tau": 0.005,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [128, 128]},
    },
}


@dataclass
class TrainResult:
    """What :func:`train` wrote: the model, its JSON record and the Monitor logs."""

    model_path: Path
    record_path: Path
    record: dict[str, Any]
    monitor_dir: Path
    curve_path: Path | None = None  #: the learning-curve PNG, once drawn (raltper_eval)


def monitor_dir(model_path: str | Path) -> Path:
    """The folder of a model's Monitor logs: ``<model without .zip>.monitor``."""
    return Path(model_path).with_suffix(".monitor")


def model_zip_path(out: str | Path) -> Path:
    """The ``.zip`` a model trained for ``out`` is saved to: ``out`` itself, or ``out`` with
    ``.zip`` added when it has no suffix. Another suffix (``ppo.seed0``) raises
    ``ValueError``: its ``.zip`` would replace the suffix (``ppo.zip``, shared with
    ``ppo.seed1``), and ``ppo:ppo.seed0`` loads ``ppo.zip``."""
    out = Path(out)
    if out.suffix == ".zip":
        return out
    if out.suffix:
        raise ValueError(
            f"a model path ends in .zip or has no suffix; {out} would be saved as "
            f"{out.with_suffix('.zip')}: give {out}.zip"
        )
    return out.with_suffix(".zip")


def model_files(model_path: str | Path) -> list[Path]:
    """The files of a trained model at ``model_path`` (``.zip`` added) that exist: the model,
    its ``.json`` record, its ``.png`` learning curve (``raltper train`` draws it) and its
    Monitor logs (:func:`monitor_dir`, when it holds a log). :func:`train` refuses to replace
    them unless ``overwrite=True``."""
    model = Path(model_path)
    if model.suffix != ".zip":  # no suffix (model_zip_path refuses another)
        model = model.with_suffix(".zip")
    found = [p for p in (model.with_suffix(s) for s in (".zip", ".json", ".png")) if p.exists()]
    logs = monitor_dir(model)
    if logs.is_dir() and any(logs.glob("*.monitor.csv")):
        found.append(logs)
    return found


def env_configs(env_config: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None) -> list[dict]:
    """``env_config`` as a non-empty list of configs (one config, or a list of them), checked
    to ask for one observation."""
    if env_config is None:
        return [{}]
    cfgs = [dict(env_config)] if isinstance(env_config, Mapping) else [dict(c) for c in env_config]
    if not cfgs:
        raise ValueError("env_config: give an env config, or a non-empty list of them")
    for c in cfgs:
        if not isinstance(c, Mapping):
            raise ValueError(f"env_config entries must be JSON objects, got {c!r}")
    obs = [json.dumps(c.get("observation", {}), sort_keys=True) for c in cfgs]
    if len(set(obs)) > 1:
        raise ValueError(
            "the env configs of a mixture must ask for the same observation "
            f"(config['observation']); got {sorted(set(obs))}"
        )
    return cfgs


def _make_one(env_id: str, cfg: Mapping[str, Any], flat: bool, log: Path | None) -> gym.Env:
    from stable_baselines3.common.monitor import Monitor

    import raltper_gym  # noqa: F401  (registers the ids)

    kwargs: dict[str, Any] = {}
    if cfg:
        kwargs["config"] = copy.deepcopy(dict(cfg))
        if "max_steps" in cfg:
            kwargs["max_episode_steps"] = int(cfg["max_steps"])
    env: gym.Env = gym.make(env_id, **kwargs)
    if flat:
        env = gym.wrappers.FlattenObservation(env)
    filename = None if log is None else str(log)
    return Monitor(env, filename, info_keywords=MONITOR_KEYWORDS)


def make_training_env(
    env_id: str,
    env_config: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
    *,
    n_envs: int = 1,
    policy: str = "MultiInputPolicy",
    log_dir: str | Path | None = None,
) -> Any:
    """The ``DummyVecEnv`` an agent is trained on (see the module docstring)."""
    require_sb3()
    from stable_baselines3.common.vec_env import DummyVecEnv

    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {', '.join(POLICIES)}, got {policy!r}")
    if int(n_envs) < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    cfgs = env_configs(env_config)
    flat = policy == "MlpPolicy"
    logs: list[Path | None] = [None] * int(n_envs)
    if log_dir is not None:
        folder = Path(log_dir)
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.glob("*.monitor.csv"):
            old.unlink()
        logs = [folder / str(i) for i in range(int(n_envs))]
    fns = [
        (lambda i=i: _make_one(env_id, cfgs[i % len(cfgs)], flat, logs[i]))
        for i in range(int(n_envs))
    ]
    return DummyVecEnv(fns)  # type: ignore[arg-type]


#: ``__init__`` arguments :func:`train` sets itself, and the option that sets each
_SET_BY_TRAIN = {
    "policy": "the policy argument (--policy)",
    "env": "the env id (--env)",
    "seed": "the seed argument (--seed)",
    "tensorboard_log": "the tensorboard argument (--tensorboard)",
    "verbose": "train",
    "_init_setup_model": "train",
}


def _init_parameters(cls: type) -> dict[str, inspect.Parameter]:
    """The keyword arguments ``cls(...)`` takes: its ``__init__``'s, and, while an
    ``__init__`` passes ``**kwargs`` on, its base classes'."""
    params: dict[str, inspect.Parameter] = {}
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        try:  # string annotations (``from __future__ import annotations``) evaluated
            sig = inspect.signature(init, eval_str=True)
        except Exception:  # one that cannot be evaluated: those stay strings (not checked)
            sig = inspect.signature(init)
        for name, p in sig.parameters.items():
            if name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                params.setdefault(name, p)
        if not any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
            break
    return params


def _arms(annotation: Any) -> list[Any]:
    origin = typing.get_origin(annotation)
    if origin is typing.Union or origin is types.UnionType:
        return [arm for a in typing.get_args(annotation) for arm in _arms(a)]
    return [annotation]


def _fits(value: Any, arm: Any) -> bool | None:
    """Whether ``value`` (from JSON) fits one arm of an annotation; ``None``: cannot tell."""
    if arm is inspect.Parameter.empty or arm is Any or isinstance(arm, str | typing.ForwardRef):
        return None
    if arm is None or arm is type(None):
        return value is None
    if arm is bool:
        return isinstance(value, bool)
    if arm is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if arm is float:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        return number and math.isfinite(value)
    if arm is str:
        return isinstance(value, str)
    origin = typing.get_origin(arm) or arm
    if origin in (dict, Mapping):
        args = typing.get_args(arm)
        if not isinstance(value, Mapping):
            return False
        return not args or all(_fits(v, args[1]) is not False for v in value.values())
    if origin is tuple:
        items = typing.get_args(arm)
        if not isinstance(value, list | tuple) or (items and len(value) != len(items)):
            return False
        return all(_fits(v, a) is not False for v, a in zip(value, items, strict=False))
    if origin is list:  # e.g. a policy's net_arch: list[int] | dict[str, list[int]]
        (item,) = typing.get_args(arm) or (Any,)
        return isinstance(value, list) and all(_fits(v, item) is not False for v in value)
    if isinstance(origin, type):
        return isinstance(value, origin)  # callables (schedules), classes: not from JSON
    return None


_WORDS = {bool: "true or false", int: "an integer", float: "a finite number", str: "a string"}


def _expected(annotation: Any) -> str:
    words = []
    for arm in _arms(annotation):
        origin = typing.get_origin(arm) or arm
        if arm is None or arm is type(None):
            words.append("null")
        elif arm in _WORDS:
            words.append(_WORDS[arm])
        elif origin in (dict, Mapping):
            args = typing.get_args(arm)
            inner = _plural(args[1]) if args and args[1] is not Any else "values"
            words.append("a JSON object" + (f" of {inner}" if inner != "values" else ""))
        elif origin is list:
            args = typing.get_args(arm)
            words.append(f"a list of {_plural(args[0])}" if args else "a list")
        elif origin is tuple:
            inner = ", ".join(_WORDS.get(a, "a value") for a in typing.get_args(arm))
            words.append(f"a list [{inner}]")
    return " or ".join(dict.fromkeys(words)) or "a value SB3 builds in Python (not JSON)"


def _plural(annotation: Any) -> str:
    if typing.get_origin(annotation) is list and typing.get_args(annotation):
        return f"lists of {_plural(typing.get_args(annotation)[0])}"
    words = {bool: "booleans", int: "integers", float: "finite numbers", str: "strings"}
    return words.get(annotation, "values")


#: policy ``__init__`` arguments the SB3 algorithm passes itself, and what sets each
_SET_BY_ALGO = {
    "observation_space": "the env",
    "action_space": "the env",
    "lr_schedule": "the learning_rate hyperparameter",
    "use_sde": "the use_sde hyperparameter",
}


def _auto_coefficient(text: str) -> bool:
    """``"auto"`` or ``"auto_<initial value > 0>"`` (SAC's ``ent_coef``)."""
    if text == "auto":
        return True
    head, _, number = text.partition("_")
    try:
        return head == "auto" and math.isfinite(float(number)) and float(number) > 0
    except ValueError:
        return False


#: the strings SB3 documents for arguments that take a number or a string: the check on the
#: string, and the words of the error
_STRINGS: Mapping[str, tuple[typing.Callable[[str], bool], str]] = {
    "ent_coef": (_auto_coefficient, "a number, 'auto' or 'auto_<initial value > 0>'"),
    "target_entropy": (lambda text: text == "auto", "a number or 'auto'"),
}
#: the units of ``train_freq=[n, unit]`` (SB3's ``TrainFrequencyUnit``)
_TRAIN_FREQ_UNITS = ("step", "episode")


def policy_class(algo: str, policy: str = "MultiInputPolicy") -> type:
    """The SB3 policy class that :func:`train` builds for ``algo`` and ``policy``
    (``MultiInputPolicy``: the Dict observation; ``MlpPolicy``: the flattened one;
    ``ppo-lag``: the same with a cost critic)."""
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {', '.join(POLICIES)}, got {policy!r}")
    if algo == "ppo-lag":
        from planners.rl.lagrangian import cost_policy

        return cost_policy(policy)
    return algo_class(algo).policy_aliases[policy]  # type: ignore[no-any-return]


def _check_value(name: str, key: str, value: Any, annotation: Any) -> None:
    fits = [_fits(value, arm) for arm in _arms(annotation)]
    if fits and all(f is False for f in fits):
        raise TypeError(
            f"{name} must be {_expected(annotation)}, got {value!r} ({type(value).__name__})"
        )
    if isinstance(value, str) and key in _STRINGS and not _STRINGS[key][0](value):
        raise ValueError(f"{name} must be {_STRINGS[key][1]}, got {value!r}")
    if key == "train_freq" and isinstance(value, list | tuple) and len(value) == 2:
        if isinstance(value[1], str) and value[1] not in _TRAIN_FREQ_UNITS:
            units = " or ".join(repr(u) for u in _TRAIN_FREQ_UNITS)
            raise ValueError(f"{name}: the unit must be {units}, got {value[1]!r}")


def check_policy_kwargs(algo: str, policy: str, policy_kwargs: Mapping[str, Any] | None) -> None:
    """Refuse ``policy_kwargs`` that the policy class :func:`train` builds
    (:func:`policy_class`) would refuse: ``ValueError`` for a key its ``__init__`` does not
    take (or one the algorithm passes itself), ``TypeError`` for a value that does not fit
    the argument's annotation (``net_arch`` a list of integers or an object of them; a class
    such as ``activation_fn`` cannot come from JSON)."""
    if not policy_kwargs:
        return
    cls = policy_class(algo, policy)
    params = _init_parameters(cls)
    for key, value in policy_kwargs.items():
        if key in _SET_BY_ALGO:
            raise ValueError(f"policy_kwargs {key!r} is set by {_SET_BY_ALGO[key]}, not here")
        if key not in params:
            valid = ", ".join(sorted(k for k in params if k not in _SET_BY_ALGO))
            raise ValueError(
                f"unknown policy_kwargs key {key!r} for {algo}'s {policy} ({cls.__name__}); "
                f"valid keys are: {valid}"
            )
        _check_value(f"policy_kwargs[{key!r}]", key, value, params[key].annotation)
    extractor_kwargs = policy_kwargs.get("features_extractor_kwargs")
    if extractor_kwargs:
        extractor = policy_kwargs.get("features_extractor_class")
        if extractor is None and policy == "MultiInputPolicy":
            from planners.rl.features import ScaledCombinedExtractor

            extractor = ScaledCombinedExtractor  # train's, unless another class is given
        elif extractor is None:
            extractor = params["features_extractor_class"].default
        if isinstance(extractor, type):
            _check_extractor_kwargs(extractor, extractor_kwargs)


def _check_extractor_kwargs(extractor: type, kwargs: Mapping[str, Any]) -> None:
    params = _init_parameters(extractor)
    params.pop("observation_space", None)  # the policy passes it
    for key, value in kwargs.items():
        if key not in params:
            valid = ", ".join(sorted(params)) or "none"
            raise ValueError(
                f"unknown policy_kwargs['features_extractor_kwargs'] key {key!r} for "
                f"{extractor.__name__}; valid keys are: {valid}"
            )
        name = f"policy_kwargs['features_extractor_kwargs'][{key!r}]"
        _check_value(name, key, value, params[key].annotation)


def check_hyperparameters(
    algo: str, hyperparameters: Mapping[str, Any] | None, policy: str = "MultiInputPolicy"
) -> None:
    """Refuse, before anything is built, hyperparameters that ``algo``'s class would refuse:
    ``ValueError`` for a key its ``__init__`` does not take (or one :func:`train` sets
    itself), ``TypeError`` for a value that does not fit the argument's annotation (numbers
    where SB3 takes numbers or schedules, integers where it takes integers, ...; a schedule
    or a class cannot come from JSON), ``ValueError`` for a string SB3 does not document
    (SAC's ``ent_coef`` takes a number, ``"auto"`` or ``"auto_0.1"``; ``target_entropy`` a
    number or ``"auto"``; ``train_freq`` the units ``"step"`` and ``"episode"``). The keys
    of ``policy_kwargs`` are checked against the policy class ``policy`` makes for ``algo``
    (:func:`check_policy_kwargs`)."""
    if not hyperparameters:
        return
    if not isinstance(hyperparameters, Mapping):
        raise TypeError(f"hyperparameters must be a mapping, got {type(hyperparameters).__name__}")
    params = _init_parameters(algo_class(algo))
    for key, value in hyperparameters.items():
        if key in _SET_BY_TRAIN:
            raise ValueError(f"hyperparameter {key!r} is set by {_SET_BY_TRAIN[key]}, not here")
        if key not in params:
            valid = ", ".join(sorted(k for k in params if k not in _SET_BY_TRAIN))
            raise ValueError(f"unknown {algo} hyperparameter {key!r}; valid keys are: {valid}")
        annotation = dict if key == "policy_kwargs" else params[key].annotation
        _check_value(f"hyperparameter {key!r}", key, value, annotation)
    check_policy_kwargs(algo, policy, hyperparameters.get("policy_kwargs"))


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("raltper_gym", "stable_baselines3", "torch", "gymnasium", "numpy", "casadi"):
        try:
            mod = __import__(name)
            out[name] = str(getattr(mod, "__version__", "?"))
        except ImportError:
            out[name] = "missing"
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    return value


def train(
    algo: str,
    env_id: str,
    timesteps: int,
    seed: int,
    out: str | Path,
    *,
    env_config: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
    policy: str = "MultiInputPolicy",
    n_envs: int = 1,
    hyperparameters: Mapping[str, Any] | None = None,
    tensorboard: str | None = None,
    progress_bar: bool = True,
    torch_threads: int = 1,
    command: list[str] | None = None,
    overwrite: bool = False,
) -> TrainResult:
    """Train ``algo`` (``ppo``, ``sac``, ``ppo-lag``) on ``env_id`` and save ``out``
    (``.zip``), ``out.json`` (the record) and the Monitor logs (:func:`monitor_dir`).

    ``hyperparameters`` override :data:`DEFAULT_HYPERPARAMETERS` key by key
    (``policy_kwargs`` too), checked first (:func:`check_hyperparameters`). The record holds
    the exact command, seed, timesteps (and ``trained_timesteps``, the env steps SB3 ran:
    whole rollouts, more than ``timesteps`` when one rollout is longer), wall time, package
    versions, the policy, ``n_envs``, the hyperparameters and the env config.
    (``raltper train`` adds the metrics of deterministic rollouts with
    ``raltper_eval.agents``; the planners do not depend on the evaluation.)

    A model already at ``out`` (any of :func:`model_files`: ``.zip``, ``.json``, ``.png`` or
    Monitor logs) raises ``FileExistsError`` before any env is built, unless
    ``overwrite=True``, which replaces them (the stale ``.png`` is removed; ``raltper
    train`` draws the new curve).
    """
    if int(timesteps) < 1:
        raise ValueError(f"timesteps must be >= 1, got {timesteps}")
    if algo not in RL_ALGOS:
        raise ValueError(f"algo must be one of {', '.join(RL_ALGOS)}, got {algo!r}")
    cfgs = env_configs(env_config)
    cls = algo_class(algo)
    check_hyperparameters(algo, hyperparameters, policy)  # before an env or a log folder
    out = model_zip_path(out)
    existing = model_files(out)
    if existing and not overwrite:
        names = ", ".join(p.name for p in existing)
        raise FileExistsError(
            f"{out} holds a trained model already ({names}); pass overwrite=True to replace "
            "it, or choose a new path"
        )
    import torch

    torch.set_num_threads(int(torch_threads))
    from stable_baselines3.common.utils import set_random_seed

    set_random_seed(seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".png").unlink(missing_ok=True)  # the old model's curve (overwrite=True)
    logs = monitor_dir(out)
    env = make_training_env(env_id, cfgs, n_envs=n_envs, policy=policy, log_dir=logs)
    hp: dict[str, Any] = copy.deepcopy(dict(DEFAULT_HYPERPARAMETERS[algo]))
    for key, value in (hyperparameters or {}).items():
        if key == "policy_kwargs" and isinstance(value, Mapping):
            hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), **value}
        else:
            hp[key] = value
    policy_kwargs = dict(hp.pop("policy_kwargs", {}))
    if policy == "MultiInputPolicy":
        from planners.rl.features import scaled_policy_kwargs

        scaled = scaled_policy_kwargs(env.observation_space)
        if "features_extractor_class" not in policy_kwargs:  # the scales, unless replaced
            extra = policy_kwargs.get("features_extractor_kwargs") or {}
            policy_kwargs["features_extractor_kwargs"] = {
                **scaled["features_extractor_kwargs"],
                **extra,
            }
        policy_kwargs = {**scaled, **policy_kwargs}
    policy_name: Any = policy_class(algo, policy) if algo == "ppo-lag" else policy
    kwargs: dict[str, Any] = {"seed": seed, "verbose": 0, "tensorboard_log": tensorboard}
    try:
        model = cls(policy_name, env, policy_kwargs=policy_kwargs, **kwargs, **hp)
    except BaseException as err:  # nothing trained: no Monitor logs left to block a rerun
        env.close()
        shutil.rmtree(logs, ignore_errors=True)
        if isinstance(err, AssertionError):  # SB3 checks some combinations with assert
            raise ValueError(f"{cls.__name__} refused the hyperparameters: {err}") from err
        raise
    t0 = time.perf_counter()
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401

        bar = progress_bar
    except ImportError:
        bar = False
    model.learn(total_timesteps=int(timesteps), progress_bar=bar)
    wall = time.perf_counter() - t0
    # the observation config inside the zip too: a model copied without its record still
    # says which sensor it needs (dynamic=True is not in its saved space)
    model.raltper_observation = dict(cfgs[0].get("observation") or {})
    model.save(out)
    env.close()
    record: dict[str, Any] = {
        "algo": algo,
        "env": env_id,
        "timesteps": int(timesteps),
        # what SB3 ran: whole rollouts (PPO: n_steps * n_envs), so at least one of them
        "trained_timesteps": int(model.num_timesteps),
        "seed": int(seed),
        "command": command if command is not None else sys.argv,
        "wall_time_s": round(wall, 1),
        "policy": policy,
        "observation": "Dict" if policy == "MultiInputPolicy" else "FlattenObservation(Dict)",
        "n_envs": int(n_envs),
        "env_config": cfgs[0] if len(cfgs) == 1 else cfgs,
        "hyperparameters": _jsonable({"seed": seed, **hp, "policy_kwargs": policy_kwargs}),
        "versions": _versions(),
    }
    if algo == "ppo-lag":
        record["lagrangian"] = model.lagrangian_record()
    record_path = out.with_suffix(".json")
    record_path.write_text(json.dumps(record, indent=2, default=str))
    return TrainResult(out, record_path, record, logs)
