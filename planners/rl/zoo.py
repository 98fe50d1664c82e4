"""rl_zoo3 hyperparameter files for the raltper_gym ids (package data ``planners/zoo``).

One YAML per algorithm, an entry per env id: ``MultiInputPolicy``, the range observation in
``env_kwargs`` (``config={"observation": ...}``) and ``monitor_kwargs`` recording
``is_success``, ``collision`` and ``cost``::

    python -m rl_zoo3.train --algo ppo --env RaltperLane-v0 --gym-packages raltper_gym \\
        --conf-file planners/zoo/ppo.yml    # or planners.rl.zoo_hyperparams_path("ppo")

rl_zoo3 2.9 gives ``env_kwargs`` from a hyperparameter file to the training envs only: its
evaluation env (``--eval-freq``, 25000 steps by default) is made without the range
observation and the run fails at the first evaluation (``KeyError: 'goal_ego'``). Pass the
same config as ``--eval-env-kwargs`` (:func:`zoo_eval_env_kwargs`), or ``--eval-freq -1``::

    python -m rl_zoo3.train --algo ppo --env RaltperLane-v0 --gym-packages raltper_gym \
        --conf-file planners/zoo/ppo.yml \
        --eval-env-kwargs "config:dict(observation=dict(ranges=32, max_range=10.0, dynamic=True))"

The model rl_zoo3 saves (``logs/ppo/RaltperLane-v0_1/RaltperLane-v0.zip``) evaluates with
``raltper evaluate --env RaltperLane-v0 --policy ppo:PATH``: its Dict observation space says
which ranges it needs. rl_zoo3 comes with ``pip install 'raltper-gym[zoo]'`` (its ``enjoy``
also needs ``requests``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["ZOO_ALGOS", "zoo_eval_env_kwargs", "zoo_hyperparams_path"]

#: the algorithms with a shipped hyperparameter file
ZOO_ALGOS = ("ppo", "sac")


def zoo_hyperparams_path(algo: str) -> Path:
    """The rl_zoo3 hyperparameter file (``--conf-file``) of ``algo``."""
    if algo not in ZOO_ALGOS:
        raise ValueError(f"zoo hyperparameters exist for {', '.join(ZOO_ALGOS)}, not {algo!r}")
    return Path(str(resources.files("planners") / "zoo" / f"{algo}.yml"))


def _python(value: Any) -> str:
    """``value`` as the Python expression rl_zoo3 evaluates: ``dict(key=...)`` for a dict."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{k}={_python(v)}" for k, v in value.items()) + ")"
    return repr(value)


def zoo_eval_env_kwargs(algo: str, env_id: str) -> list[str]:
    """The ``--eval-env-kwargs`` arguments that give rl_zoo3's evaluation env the
    ``env_kwargs`` of ``env_id``'s entry in :func:`zoo_hyperparams_path` (see the module
    docstring): ``["--eval-env-kwargs", "config:dict(...)", ...]``."""
    import yaml

    conf = yaml.safe_load(zoo_hyperparams_path(algo).read_text())
    if env_id not in conf:
        raise ValueError(f"{zoo_hyperparams_path(algo).name} has no entry for {env_id!r}")
    kwargs = conf[env_id].get("env_kwargs") or {}
    if not kwargs:
        return []
    return ["--eval-env-kwargs", *(f"{k}:{_python(v)}" for k, v in kwargs.items())]
