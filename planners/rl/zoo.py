"""rl_zoo3 hyperparameter files for the raltper_gym ids (package data ``planners/zoo``).

One YAML per algorithm, an entry per env id: ``MultiInputPolicy``, the range observation in
``env_kwargs`` (``config={"observation": ...}``) and ``monitor_kwargs`` recording
``is_success``, ``collision`` and ``cost``::

    python -m rl_zoo3.train --algo ppo --env RaltperLane-v0 --gym-packages raltper_gym \\
        --conf-file planners/zoo/ppo.yml    # or planners.rl.zoo_hyperparams_path("ppo")

The model rl_zoo3 saves (``logs/ppo/RaltperLane-v0_1/RaltperLane-v0.zip``) evaluates with
``raltper evaluate --env RaltperLane-v0 --policy ppo:PATH``: its Dict observation space says
which ranges it needs. rl_zoo3 comes with ``pip install 'raltper-gym[zoo]'`` (its ``enjoy``
also needs ``requests``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["ZOO_ALGOS", "zoo_hyperparams_path"]

#: the algorithms with a shipped hyperparameter file
ZOO_ALGOS = ("ppo", "sac")


def zoo_hyperparams_path(algo: str) -> Path:
    """The rl_zoo3 hyperparameter file (``--conf-file``) of ``algo``."""
    if algo not in ZOO_ALGOS:
        raise ValueError(f"zoo hyperparameters exist for {', '.join(ZOO_ALGOS)}, not {algo!r}")
    return Path(str(resources.files("planners") / "zoo" / f"{algo}.yml"))
