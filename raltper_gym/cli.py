"""The ``raltper`` command: ``demo``, ``evaluate``, ``train``, ``bench``.

The heavy imports (planners, CasADi solvers, torch) happen inside each command, so that
``raltper --help`` is instant and ``import raltper_gym`` never imports the planners.
Errors a user can fix print one line and exit with status 2; no traceback wall.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

__all__ = ["main"]


class UsageError(Exception):
    """A mistake the user can fix; printed as one line."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="raltper",
        description="Risk-aware local trajectory planning: environments, planners, evaluation.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="the paper's comparisons on both envs, with plots and a GIF")
    demo.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--episodes", type=int, default=None, help="seeds per env (default 10)")
    demo.add_argument("--workers", type=int, default=None, help="processes (default: cores)")

    ev = sub.add_parser("evaluate", help="identical rollouts of several policies on one env")
    ev.add_argument("--env", required=True, help="environment id, e.g. RaltperLane-v0")
    ev.add_argument(
        "--policy",
        action="append",
        required=True,
        help="raltper, raltper-halfspace, disk, nominal, astar, random, ppo, sac, ppo:PATH, "
        "sac:PATH (repeat for several)",
    )
    ev.add_argument("--episodes", type=int, default=10)
    ev.add_argument("--seed", type=int, default=0, help="first seed; episodes use S, S+1, ...")
    ev.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ev.add_argument("--backend", choices=("serial", "process", "ray"), default=None)
    ev.add_argument("--alpha", default=None, help="comma-separated α values: an α sweep")
    ev.add_argument("--out", default=None, help="folder for episodes.csv, summary.json, plots")
    ev.add_argument("--plot-seed", type=int, default=None, help="seed whose trajectories to plot")
    ev.add_argument("--no-plots", action="store_true")

    tr = sub.add_parser("train", help="train an SB3 agent (extra [rl])")
    tr.add_argument("--algo", choices=("ppo", "sac"), required=True)
    tr.add_argument("--env", required=True)
    tr.add_argument("--timesteps", type=int, required=True)
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--out", required=True, help="model path (.zip); a .json record goes beside")
    tr.add_argument("--tensorboard", default=None, help="tensorboard log folder")
    tr.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    tr.add_argument("--no-progress", action="store_true")

    be = sub.add_parser("bench", help="env and planner speed benchmarks")
    be.add_argument("--out", default=None, help="folder for the benchmark tables")
    return p


def _check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import raltper_gym  # noqa: F401

    if env_id not in gym.registry:
        known = ", ".join(sorted(i for i in gym.registry if i.startswith("Raltper")))
        raise UsageError(f"unknown env id {env_id!r}; known ids: {known}")


def _train(args: argparse.Namespace, argv: Sequence[str]) -> int:
    _check_env_id(args.env)
    if args.timesteps < 1:
        raise UsageError("--timesteps must be >= 1")
    try:
        from planners.rl import train
    except ImportError as err:
        raise UsageError(str(err)) from err
    result = train(
        args.algo,
        args.env,
        args.timesteps,
        args.seed,
        args.out,
        tensorboard=args.tensorboard,
        progress_bar=not args.no_progress,
        torch_threads=args.threads,
        command=["raltper", *argv],
    )
    print(f"saved {result.model_path} and {result.record_path}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    _check_env_id(args.env)
    from planners.evaluation import run_evaluate

    return int(run_evaluate(args) or 0)


def _demo(args: argparse.Namespace) -> int:
    from planners.evaluation import run_demo

    return int(run_demo(args) or 0)


def _bench(args: argparse.Namespace) -> int:
    from planners.evaluation import run_bench

    return int(run_bench(args) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``raltper`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        if args.command == "train":
            return _train(args, argv)
        if args.command == "evaluate":
            return _evaluate(args)
        if args.command == "demo":
            return _demo(args)
        return _bench(args)
    except (UsageError, ValueError, FileNotFoundError, ImportError) as err:
        print(f"raltper {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"raltper {args.command}: interrupted; finished episodes are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
