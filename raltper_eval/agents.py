"""Records of trained RL agents: the evaluation and the learning curve saved beside a model.

``raltper train`` trains with :func:`planners.rl.train` (which writes the model, its record —
command, seed, versions, hyperparameters, env config — and the Monitor logs), then
:func:`record_evaluation` adds deterministic rollouts on seeds training never used
(:data:`EVAL_SEEDS`, from 1000; training seeds its envs ``seed + i`` once), run through
:func:`~raltper_eval.rollout.run_episode`: the same code path as ``raltper evaluate --policy
algo:PATH``, so the env gets the agent's observation keys and the world is the one every
other policy sees. :func:`learning_curve` bins the Monitor logs and :func:`plot_learning_curve`
draws them (``<model>.png``).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from raltper_eval.rollout import run_episode
from raltper_eval.summary import policy_summary

__all__ = [
    "EVAL_SEEDS",
    "LearningCurve",
    "check_eval_env_configs",
    "check_training_seeds",
    "eval_seeds",
    "evaluate_agent",
    "finished_episodes",
    "learning_curve",
    "plot_learning_curve",
    "record_evaluation",
    "setting_label",
    "train_and_record",
]

#: the first evaluation seed; training never resets with seeds this large
FIRST_EVAL_SEED = 1000
#: seeds of the evaluation recorded beside a trained model (never used for training)
EVAL_SEEDS = tuple(range(FIRST_EVAL_SEED, FIRST_EVAL_SEED + 100))

Callback = Callable[[int, int, Mapping[str, Any]], None]


def eval_seeds(n: int) -> tuple[int, ...]:
    """The first ``n`` evaluation seeds (1000, 1001, ...)."""
    if int(n) < 1:
        raise ValueError(f"the evaluation needs at least one seed, got {n}")
    return tuple(range(FIRST_EVAL_SEED, FIRST_EVAL_SEED + int(n)))


def check_training_seeds(seed: int, n_envs: int, seeds: Sequence[int]) -> None:
    """``ValueError`` when a training env would reset with an evaluation seed: env ``i``
    starts from seed ``seed + i``, so an evaluation on ``seeds`` would replay its first world."""
    train_seeds = range(int(seed), int(seed) + int(n_envs))
    shared = sorted(set(train_seeds) & {int(s) for s in seeds})
    if shared:
        raise ValueError(
            f"seed {seed} with {n_envs} env(s) resets the training envs with seeds "
            f"{train_seeds[0]}..{train_seeds[-1]}, and the evaluation uses {shared[0]} "
            f"(seeds {min(seeds)}..{max(seeds)}): choose a seed below "
            f"{min(seeds) - int(n_envs) + 1} or above {max(seeds)}"
        )


def check_eval_env_configs(
    env_id: str,
    env_config: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None,
    eval_env_configs: Sequence[Mapping[str, Any]],
) -> None:
    """``ValueError``, before training, for an evaluation setting the agent trained with
    ``env_config`` could not run in: one whose ``config["observation"]`` sets a value the
    training config sets otherwise (the rollout adds the agent's keys and refuses a clash),
    or whose observation differs in a key's shape or in ``max_range`` (a loaded model
    refuses those); probe envs of both are made, no episode is run."""
    from planners.rl.loading import _check_keys
    from planners.rl.training import env_configs
    from raltper_eval.rollout import make_env

    train_cfg = env_configs(env_config)[0]
    needs = dict(train_cfg.get("observation") or {})
    train_space = None
    for cfg in eval_env_configs:
        given = dict(cfg.get("observation") or {})
        clash = [k for k, v in needs.items() if k in given and given[k] != v]
        if clash:
            parts = ", ".join(f"{k}={given[k]!r} (trained with {needs[k]!r})" for k in clash)
            raise ValueError(
                f"{json.dumps(dict(cfg))} sets config['observation'] {parts}; the agent's "
                "observation keys are added to every evaluation setting"
            )
        if train_space is None:
            train_space = make_env(env_id, train_cfg).observation_space
        space = make_env(env_id, {**cfg, "observation": {**given, **needs}}).observation_space
        if not isinstance(train_space, gym.spaces.Dict) or not isinstance(space, gym.spaces.Dict):
            continue  # not a raltper_gym observation: the evaluation reports it
        try:
            _check_keys(train_space, space)
        except ValueError as err:
            raise ValueError(f"{json.dumps(dict(cfg))}: {err}") from err


def setting_label(env_config: Mapping[str, Any] | None) -> str:
    """The key of an evaluation setting in the record: ``layout=random``, ``default``."""
    if not env_config:
        return "default"
    return ",".join(
        f"{k}={json.dumps(v, sort_keys=True)}".replace('"', "")
        for k, v in sorted(env_config.items())
    )


def evaluate_agent(
    algo: str,
    model_path: str | Path,
    env_id: str,
    seeds: Sequence[int] = EVAL_SEEDS,
    *,
    env_config: Mapping[str, Any] | None = None,
    callback: Callback | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """Deterministic rollouts of a saved agent on ``seeds`` of ``env_id`` (with
    ``env_config``; the agent's observation keys are added by the rollout); the metrics
    recorded in its JSON, rates with 95 % Clopper–Pearson intervals.

    ``name`` is the policy name (default ``algo:model_path``; e.g. ``shielded:ppo:PATH``).
    ``callback(done, total, row)`` is called after each episode (a progress display).
    """
    policy = name or f"{algo}:{model_path}"
    rows = []
    for s in seeds:
        rows.append(run_episode(env_id, policy, s, env_config, keep_trajectory=False))
        if callback is not None:
            callback(len(rows), len(seeds), rows[-1])
    errors = [r["error"] for r in rows if r["status"] != "ok"]
    if errors:
        raise ValueError(f"{policy} raised in {len(errors)} episode(s), e.g. {errors[0]}")
    keys = ("success", "collision", "steps", "path_length_m", "min_clearance_m", "cost")
    summ = policy_summary(rows)  # the harness's rule: intervals over worlds when seeds repeat
    return {
        "seeds": [int(x) for x in seeds],
        "env_config": dict(env_config or {}),
        "episodes": [{k: r.get(k) for k in keys} for r in rows],
        "success_rate": float(summ["success_rate"]),
        "success_rate_ci95": list(summ["success_rate_ci95"]),
        "collision_rate": float(summ["collision_rate"]),
        "collision_rate_ci95": list(summ["collision_rate_ci95"]),
        "ci95_basis": summ["ci95_basis"],
        "mean_episode_cost": float(np.mean([float(r["cost"]) for r in rows])),
        "mean_time_to_goal_s": _mean([r["time_to_goal_s"] for r in rows if r["success"]]),
        "distinct_worlds": int(summ["distinct_worlds"]),
    }


def _mean(values: Sequence[Any]) -> float | None:
    a = np.array([float(v) for v in values], dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else None


def record_evaluation(
    model_path: str | Path,
    env_id: str,
    algo: str,
    *,
    seeds: Sequence[int] = EVAL_SEEDS,
    eval_env_configs: Sequence[Mapping[str, Any]] = (),
    callback: Callback | None = None,
) -> dict[str, Any]:
    """Evaluate a saved model on ``seeds`` of the plain env (``evaluation``) and of each
    extra setting (``evaluations[label]``) and store the results in its JSON record,
    replacing those of an earlier evaluation."""
    record_path = Path(model_path).with_suffix(".json")
    record = json.loads(record_path.read_text()) if record_path.exists() else {}
    total = len(seeds) * (1 + len(eval_env_configs))
    done = [0]

    def step(d: int, t: int, row: Mapping[str, Any]) -> None:
        done[0] += 1
        if callback is not None:
            callback(done[0], total, row)

    record["evaluation"] = evaluate_agent(algo, model_path, env_id, seeds, callback=step)
    extra = {}
    for cfg in eval_env_configs:
        extra[setting_label(cfg)] = evaluate_agent(
            algo, model_path, env_id, seeds, env_config=cfg, callback=step
        )
    record.pop("evaluations", None)  # an earlier call's settings, on its seeds
    if extra:
        record["evaluations"] = extra
    record_path.write_text(json.dumps(record, indent=2, default=str))
    return dict(record)


# ------------------------------------------------------------------------------ curves
@dataclass
class LearningCurve:
    """Monitor episodes binned by training timesteps (one entry per bin)."""

    timesteps: np.ndarray  #: end of each bin (env steps over all envs)
    mean_return: np.ndarray
    success_rate: np.ndarray
    collision_rate: np.ndarray
    episodes: np.ndarray  #: episodes that ended in each bin

    def as_records(self) -> list[dict[str, float]]:
        """JSON-friendly rows (for the model's record)."""
        return [
            {
                "timesteps": int(t),
                "mean_return": round(float(r), 3),
                "success_rate": round(float(s), 3),
                "collision_rate": round(float(c), 3),
                "episodes": int(n),
            }
            for t, r, s, c, n in zip(
                self.timesteps,
                self.mean_return,
                self.success_rate,
                self.collision_rate,
                self.episodes,
                strict=True,
            )
        ]


def _truthy(text: str) -> float:
    return 1.0 if text.strip() in ("True", "true", "1", "1.0") else 0.0


def finished_episodes(monitor_dir: str | Path) -> int:
    """How many episodes the ``*.monitor.csv`` logs in ``monitor_dir`` hold (0 without any:
    a run shorter than one episode)."""
    return len(_monitor_rows(monitor_dir)) if any(Path(monitor_dir).glob("*.monitor.csv")) else 0


def _monitor_rows(monitor_dir: str | Path) -> list[tuple[float, float, int, float, float]]:
    files = sorted(Path(monitor_dir).glob("*.monitor.csv"))
    if not files:
        raise FileNotFoundError(f"no *.monitor.csv files in {monitor_dir}")
    rows: list[tuple[float, float, int, float, float]] = []
    for f in files:
        with f.open() as handle:
            lines = [line for line in handle if not line.startswith("#")]
        for r in csv.DictReader(lines):
            rows.append(
                (
                    float(r["t"]),
                    float(r["r"]),
                    int(float(r["l"])),
                    _truthy(r.get("is_success", "")),
                    _truthy(r.get("collision", "")),
                )
            )
    return rows


def learning_curve(monitor_dir: str | Path, bins: int = 40) -> LearningCurve:
    """Bin the episodes of every ``*.monitor.csv`` in ``monitor_dir``, ordered by their end
    time, by the cumulative env steps at their end."""
    rows = _monitor_rows(monitor_dir)
    if not rows:
        raise ValueError(f"the Monitor logs in {monitor_dir} hold no finished episode")
    rows.sort(key=lambda x: x[0])
    steps = np.cumsum([x[2] for x in rows])
    edges = np.linspace(0, steps[-1], int(bins) + 1)
    idx = np.clip(np.searchsorted(edges, steps, side="left") - 1, 0, int(bins) - 1)
    out = {k: np.full(int(bins), math.nan) for k in ("r", "s", "c")}
    count = np.zeros(int(bins), dtype=int)
    arr = np.array([(x[1], x[3], x[4]) for x in rows])
    for b in range(int(bins)):
        m = idx == b
        count[b] = int(m.sum())
        if count[b]:
            out["r"][b], out["s"][b], out["c"][b] = arr[m].mean(axis=0)
    keep = count > 0
    return LearningCurve(
        edges[1:][keep], out["r"][keep], out["s"][keep], out["c"][keep], count[keep]
    )


def plot_learning_curve(curve: LearningCurve, path: str | Path, title: str) -> Path:
    """Save the curve as a PNG: mean episode return, success and collision rates vs steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
    a.plot(curve.timesteps, curve.mean_return, color="tab:blue")
    a.set_xlabel("training env steps")
    a.set_ylabel("mean episode return")
    a.grid(alpha=0.3)
    b.plot(curve.timesteps, curve.success_rate, color="tab:green", label="success")
    b.plot(curve.timesteps, curve.collision_rate, color="tab:red", label="collision")
    b.set_ylim(-0.03, 1.03)
    b.set_xlabel("training env steps")
    b.set_ylabel("rate over the bin's episodes")
    b.grid(alpha=0.3)
    b.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def train_and_record(
    algo: str,
    env_id: str,
    timesteps: int,
    seed: int,
    out: str | Path,
    *,
    evaluate: bool = True,
    seeds: Sequence[int] = EVAL_SEEDS,
    eval_env_configs: Sequence[Mapping[str, Any]] = (),
    callback: Callback | None = None,
    **train_kwargs: Any,
) -> Any:
    """:func:`planners.rl.train`, then the learning curve (``<model>.png`` and the record's
    ``learning_curve``) and (``evaluate``) :func:`record_evaluation`; returns the
    ``TrainResult`` with the final record and ``curve_path``. A run in which no training
    episode finished has no curve (``learning_curve`` is ``[]``, ``curve_path`` None) and is
    evaluated all the same."""
    from planners.rl import train

    if evaluate:
        check_training_seeds(seed, int(train_kwargs.get("n_envs", 1)), seeds)
        check_eval_env_configs(env_id, train_kwargs.get("env_config"), eval_env_configs)
    result = train(algo, env_id, timesteps, seed, out, **train_kwargs)
    record = json.loads(result.record_path.read_text())
    record["learning_curve"] = []
    if finished_episodes(result.monitor_dir):
        curve = learning_curve(result.monitor_dir)
        title = f"{algo} on {env_id}: {int(timesteps)} steps, seed {int(seed)}"
        png = result.model_path.with_suffix(".png")
        result.curve_path = plot_learning_curve(curve, png, title)
        record["learning_curve"] = curve.as_records()
    result.record_path.write_text(json.dumps(record, indent=2, default=str))
    result.record = record
    if evaluate:
        result.record = record_evaluation(
            result.model_path,
            env_id,
            algo,
            seeds=seeds,
            eval_env_configs=eval_env_configs,
            callback=callback,
        )
    return result
