"""Evaluation records of trained RL agents: the metrics saved in the JSON beside a model.

``raltper train`` trains with :func:`planners.rl.train` (which writes the model and its
record: command, seed, versions) and then :func:`record_evaluation` adds deterministic
rollouts on :data:`EVAL_SEEDS`, run through :func:`~raltper_eval.rollout.run_episode`: the
same code path as ``raltper evaluate --policy algo:PATH``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from raltper_eval.rollout import run_episode

__all__ = ["EVAL_SEEDS", "evaluate_agent", "record_evaluation", "train_and_record"]

#: seeds of the evaluation recorded beside a trained model (never used for training)
EVAL_SEEDS = tuple(range(1000, 1010))


def evaluate_agent(
    algo: str,
    model_path: str | Path,
    env_id: str,
    seeds: tuple[int, ...] = EVAL_SEEDS,
    *,
    callback: Callable[[int, int, Mapping[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Deterministic rollouts of a saved agent on ``seeds``; the metrics recorded in its JSON.

    ``callback(done, total, row)`` is called after each episode (a progress display).
    """
    rows = []
    for s in seeds:
        rows.append(run_episode(env_id, f"{algo}:{model_path}", s, keep_trajectory=False))
        if callback is not None:
            callback(len(rows), len(seeds), rows[-1])
    keys = ("success", "collision", "steps", "path_length_m", "min_clearance_m")
    return {
        "seeds": list(seeds),
        "episodes": [{k: rows[i].get(k) for k in keys} for i in range(len(rows))],
        "success_rate": float(np.mean([bool(r["success"]) for r in rows])),
        "collision_rate": float(np.mean([bool(r["collision"]) for r in rows])),
    }


def record_evaluation(
    model_path: str | Path,
    env_id: str,
    algo: str,
    *,
    callback: Callable[[int, int, Mapping[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Evaluate a saved model on :data:`EVAL_SEEDS` and store the result in its JSON record."""
    record_path = Path(model_path).with_suffix(".json")
    record = json.loads(record_path.read_text()) if record_path.exists() else {}
    record["evaluation"] = evaluate_agent(algo, model_path, env_id, callback=callback)
    record_path.write_text(json.dumps(record, indent=2, default=str))
    return dict(record)


def train_and_record(
    algo: str,
    env_id: str,
    timesteps: int,
    seed: int,
    out: str | Path,
    *,
    evaluate: bool = True,
    callback: Callable[[int, int, Mapping[str, Any]], None] | None = None,
    **train_kwargs: Any,
) -> Any:
    """:func:`planners.rl.train`, then (``evaluate``) :func:`record_evaluation` of the model;
    returns the ``TrainResult`` with the evaluated record."""
    from planners.rl import train

    result = train(algo, env_id, timesteps, seed, out, **train_kwargs)  # type: ignore[arg-type]
    if evaluate:
        result.record = record_evaluation(result.model_path, env_id, algo, callback=callback)
    return result
