"""raltper_eval: measures and reports. Identical rollouts of policies on raltper_gym envs,
their metrics, summaries with confidence intervals, records, tables, plots and the
``raltper`` command.

    from raltper_eval import evaluate
    result = evaluate("RaltperLane-v0", ["raltper", "nominal"], episodes=10, seed=0,
                      out="runs/lane")
    result.summary["policies"]["raltper"]["collision_rate_ci95"]

One concept per module: :mod:`~raltper_eval.rollout` (one episode, one row),
:mod:`~raltper_eval.realtime` (compute-aware timing), :mod:`~raltper_eval.worlds` (which
seeds share a world),
:mod:`~raltper_eval.executors` (serial, process, Ray), :mod:`~raltper_eval.summary`,
:mod:`~raltper_eval.records` (files, manifest, resume), :mod:`~raltper_eval.tables`,
:mod:`~raltper_eval.plots`, :mod:`~raltper_eval.evaluate` (orchestration),
:mod:`~raltper_eval.agents` (RL agents' records), :mod:`~raltper_eval.bench`,
:mod:`~raltper_eval.demo`, :mod:`~raltper_eval.progress`, :mod:`~raltper_eval.cli`.
It imports :mod:`planners` and :mod:`raltper_gym`; neither imports it.
"""

from __future__ import annotations

from raltper_eval.evaluate import EvaluationResult, check_policy_name, evaluate
from raltper_eval.executors import BACKENDS, run_tasks
from raltper_eval.realtime import ComputeModel
from raltper_eval.records import read_episodes, read_manifest
from raltper_eval.rollout import (
    CSV_COLUMNS,
    TIMING_COLUMNS,
    EpisodeTask,
    build_policy,
    run_episode,
    run_task,
)
from raltper_eval.summary import POLICY_KEYS, summarize
from raltper_eval.tables import print_summary

__all__ = [
    "BACKENDS",
    "CSV_COLUMNS",
    "POLICY_KEYS",
    "TIMING_COLUMNS",
    "ComputeModel",
    "EpisodeTask",
    "EvaluationResult",
    "build_policy",
    "check_policy_name",
    "evaluate",
    "print_summary",
    "read_episodes",
    "read_manifest",
    "run_episode",
    "run_task",
    "run_tasks",
    "summarize",
]
