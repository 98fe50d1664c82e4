"""The ``raltper`` command: ``demo``, ``envs``, ``evaluate``, ``train``, ``bench``.

The heavy imports (planners, CasADi solvers, torch) happen inside each command, so that
``raltper --help`` is instant. Errors a user can fix print one line on stderr and exit with
status 2, before any episode runs; no traceback wall. The harness computes and returns; this
module prints.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["env_descriptions", "main"]


class UsageError(Exception):
    """A mistake the user can fix; printed as one line."""


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default, except for required options (they have none)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.required or action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr (exit 2)."""

    def error(self, message: str) -> typing.NoReturn:
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {text} (see {self.prog} --help)\n")


POLICY_HELP = (
    "policy name: raltper, raltper-halfspace, disk, nominal, nominal-margin, astar, random, "
    "ppo, sac, ppo-lag (the shipped model), ppo:PATH, sac:PATH, shielded:ppo, shielded:sac, "
    "shielded:ppo:PATH (RALTPER as a safety filter); repeat for several"
)


def _parser() -> argparse.ArgumentParser:
    fmt = _Formatter
    p = _Parser(
        prog="raltper",
        description="Risk-aware local trajectory planning: environments, planners, evaluation.",
        formatter_class=fmt,
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = sub.add_parser(
        "demo",
        help="the paper's comparisons on both envs, with plots and a GIF",
        formatter_class=fmt,
    )
    demo.add_argument("--out", default="runs/demo", help="output folder (replaced on a rerun)")
    demo.add_argument("--episodes", type=int, default=10, help="seeds per env (>= 1)")
    demo.add_argument("--workers", type=int, default=None, help="processes (default: cores)")

    sub.add_parser("envs", help="list the registered Raltper environment ids", formatter_class=fmt)

    ev = sub.add_parser(
        "evaluate", help="identical rollouts of several policies on one env", formatter_class=fmt
    )
    ev.add_argument("--env", required=True, help="environment id, e.g. RaltperLane-v0")
    ev.add_argument("--policy", action="append", required=True, help=POLICY_HELP)
    ev.add_argument("--episodes", type=int, default=10, help="seeds per policy")
    ev.add_argument("--seed", type=int, default=0, help="first seed; episodes use S, S+1, ...")
    ev.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ev.add_argument(
        "--backend",
        choices=("serial", "process", "ray"),
        default=None,
        help="executor (default: process with several workers, else serial)",
    )
    ev.add_argument(
        "--address",
        default=None,
        help="Ray cluster to attach to: auto, HOST:PORT or ray://HOST:10001 (default: "
        "$RAY_ADDRESS, else a local Ray); needs --backend ray",
    )
    ev.add_argument(
        "--env-config", default=None, help="env config as JSON or @file.json, e.g. '{\"dt\": 0.1}'"
    )
    ev.add_argument(
        "--policy-config",
        default=None,
        help="RaltperConfig fields for the MPC policies as JSON or @file.json, "
        "e.g. '{\"horizon\": 20}'",
    )
    ev.add_argument(
        "--realtime",
        action="store_true",
        help="compute-aware: an action takes effect after the policy's compute time",
    )
    ev.add_argument(
        "--compute-model",
        default=None,
        help="with --realtime: measured (wall time of predict), fixed:MS or per-iteration:MS "
        "(default: measured)",
    )
    again = ev.add_mutually_exclusive_group()
    again.add_argument(
        "--resume", action="store_true", help="continue the run in --out (same settings)"
    )
    again.add_argument(
        "--overwrite", action="store_true", help="replace the run in --out (its files only)"
    )
    ev.add_argument("--alpha", default=None, help="comma-separated α values: an α sweep")
    ev.add_argument(
        "--out", default=None, help="folder for episodes.csv, summary.json, manifest.json, plots"
    )
    ev.add_argument("--plot-seed", type=int, default=None, help="seed whose trajectories to plot")
    ev.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    ev.add_argument("--no-progress", action="store_true", help="no progress display on stderr")

    ca = sub.add_parser(
        "calibrate",
        help="the realised risk of the chance constraints against α, on true positions",
        formatter_class=fmt,
    )
    ca.add_argument("--env", required=True, help="environment id, e.g. RaltperLane-v0")
    ca.add_argument("--alpha", required=True, help="comma-separated α values, e.g. 0.01,0.1")
    ca.add_argument("--episodes", type=int, default=20, help="seeds per combination")
    ca.add_argument("--seed", type=int, default=0, help="first seed")
    ca.add_argument("--tracker", default="kf", help="comma-separated trackers: kf,ekf,ukf,imm")
    ca.add_argument(
        "--risk-bound", default="ellipse,halfspace", help="comma-separated: ellipse,halfspace"
    )
    ca.add_argument(
        "--risk-budget",
        type=float,
        default=None,
        help="plan under the risk budget β instead of α (one --alpha); episodes against β",
    )
    ca.add_argument("--env-config", default=None, help="env config as JSON or @file.json")
    ca.add_argument("--policy-config", default=None, help="RaltperConfig fields as JSON/@file")
    ca.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ca.add_argument(
        "--backend",
        choices=("serial", "process", "ray"),
        default=None,
        help="executor (default: process with several workers, else serial)",
    )
    ca.add_argument("--address", default=None, help="Ray cluster to attach to (--backend ray)")
    ca.add_argument("--out", default=None, help="folder for calibration.json, reliability.png")
    ca.add_argument("--no-plots", action="store_true", help="write no PNG plot")
    ca.add_argument("--no-progress", action="store_true", help="no progress display on stderr")

    tr = sub.add_parser("train", help="train an SB3 agent (extra [rl])", formatter_class=fmt)
    tr.add_argument("--algo", choices=("ppo", "sac", "ppo-lag"), required=True, help="algorithm")
    tr.add_argument("--env", required=True, help="environment id")
    tr.add_argument("--timesteps", type=int, required=True, help="environment steps to train")
    tr.add_argument("--seed", type=int, default=0, help="training seed")
    tr.add_argument("--out", required=True, help="model path (.zip); a .json record goes beside")
    tr.add_argument(
        "--env-config",
        default=None,
        help="training env config as JSON or @file.json, or a JSON list of configs cycled over "
        'the --n-envs envs (a mixture), e.g. \'{"observation": {"ranges": 32}}\'',
    )
    tr.add_argument(
        "--policy",
        choices=("MultiInputPolicy", "MlpPolicy"),
        default="MultiInputPolicy",
        help="SB3 policy: the Dict observation, or the flattened one",
    )
    tr.add_argument("--n-envs", type=int, default=8, help="envs in the training DummyVecEnv")
    tr.add_argument(
        "--hyperparams",
        default=None,
        help="hyperparameters overriding the defaults, as JSON or @file.json",
    )
    tr.add_argument(
        "--eval-env-config",
        action="append",
        default=None,
        help='an extra evaluation setting (env config JSON, e.g. \'{"layout": "random"}\'); '
        "repeat for several; the plain env is always evaluated",
    )
    tr.add_argument("--eval-episodes", type=int, default=100, help="evaluation seeds (from 1000)")
    tr.add_argument("--tensorboard", default=None, help="tensorboard log folder")
    tr.add_argument("--threads", type=int, default=1, help="torch threads")
    tr.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a model already at --out (its .zip, .json, .png and .monitor/ logs)",
    )
    tr.add_argument("--no-progress", action="store_true", help="no progress display")

    be = sub.add_parser("bench", help="env and planner speed benchmarks", formatter_class=fmt)
    be.add_argument("--out", default=None, help="folder for the benchmark tables (markdown)")
    return p


# ------------------------------------------------------------------------------ helpers
def _check_env_id(env_id: str) -> str:
    """``env_id`` as registered: ``raltper_gym:ID`` (the form ``gym.make`` and
    ``SubprocVecEnv`` take) is ``ID``, so that both name the same results."""
    import gymnasium as gym

    import raltper_gym  # noqa: F401

    module, sep, plain = env_id.partition(":")
    if sep and module == "raltper_gym":
        env_id = plain
    if env_id not in gym.registry:
        known = ", ".join(sorted(i for i in gym.registry if i.startswith("Raltper")))
        raise UsageError(f"unknown env id {env_id!r}; known ids: {known}")
    return env_id


def _check_env_config(env_id: str, config: Any, flag: str) -> None:
    """Type-check ``config`` (one env config, or a list of them) against ``env_id``'s defaults
    now, with the rules ``gym.make`` applies (:func:`raltper_gym.config.merge_config`): a
    wrongly typed value (``{"dt": "0.1"}``, ``null``, a nested ``"ranges": "x"``) becomes a
    one-line ``UsageError`` naming ``flag``, before any work. Only this check's errors are
    converted; a ``TypeError`` raised later is a bug and keeps its traceback."""
    if config is None:
        return
    from raltper_gym import env_class

    creator = env_class(env_id)
    if not hasattr(creator, "merged_config"):
        return  # not a raltper_gym env class: gym.make checks its own config
    for cfg in config if isinstance(config, list) else [config]:
        try:
            creator.merged_config(cfg)
        except (TypeError, ValueError) as err:
            raise UsageError(f"{flag}: {err}") from err


def _json_arg(text: str | None, flag: str) -> dict[str, Any] | None:
    """``--flag JSON`` or ``--flag @file``: a JSON object, or a one-line ``UsageError``."""
    if text is None:
        return None
    source = "JSON"
    if text.startswith("@"):
        path = Path(text[1:])
        try:
            text = path.read_text()
        except OSError as err:
            raise UsageError(f"{flag}: cannot read {path} ({err.strerror or err})") from err
        source = str(path)
    try:
        value = json.loads(text)
    except ValueError as err:
        raise UsageError(f"{flag}: {source} is not valid JSON ({err})") from err
    if not isinstance(value, dict):
        raise UsageError(f"{flag} must be a JSON object ({{...}}), got {type(value).__name__}")
    return value


def _check_out_file(path: Path) -> None:
    """The folder of ``path`` exists (or is created) and takes a file."""
    import tempfile

    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".raltper-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise UsageError(f"--out {path}: cannot write in {folder} ({err.strerror or err})") from err


def env_descriptions() -> dict[str, str]:
    """Registered ``Raltper*`` ids -> one line: the first paragraph of the env module's
    docstring (without its ``ID:`` prefix), else the first prose paragraph of the env class's
    docstring."""
    import inspect

    import gymnasium as gym

    from raltper_gym import env_class

    out = {}
    for env_id in sorted(i for i in gym.registry if i.startswith("Raltper")):
        line = ""
        try:
            creator = env_class(env_id)
            module = inspect.getmodule(creator)
            docs = [inspect.getdoc(module) or "", inspect.getdoc(creator) or ""]
        except Exception as err:  # an env whose extra is missing still gets listed
            docs = [f"(cannot import: {' '.join(str(err).split())})"]
        for doc in docs:
            # the first paragraph (a summary line may wrap), headings skipped
            paragraph: list[str] = []
            for raw in doc.splitlines():
                text = raw.strip()
                if text.startswith("#"):
                    continue
                if not text:
                    if paragraph:
                        break
                    continue
                paragraph.append(text)
            if paragraph:
                line = " ".join(paragraph)
                break
        prefix = f"{env_id}:"
        out[env_id] = line[len(prefix) :].strip() if line.startswith(prefix) else line
    return out


# ------------------------------------------------------------------------------ commands
def _envs(args: argparse.Namespace) -> int:
    # one line an env (its id first), so that `raltper envs | cut -d' ' -f1` lists the ids
    descriptions = env_descriptions()
    width = max(len(i) for i in descriptions) if descriptions else 0
    for env_id, text in descriptions.items():
        print(f"{env_id:<{width}}  {text}".rstrip())
    return 0


def _evaluate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    args.env = _check_env_id(args.env)
    env_config = _json_arg(args.env_config, "--env-config")
    _check_env_config(args.env, env_config, "--env-config")
    policy_config = _json_arg(args.policy_config, "--policy-config")
    if args.compute_model is not None and not args.realtime:
        raise UsageError("--compute-model needs --realtime")
    realtime: Any = (args.compute_model or "measured") if args.realtime else None
    from raltper_eval.evaluate import evaluate, parse_alphas
    from raltper_eval.progress import Progress
    from raltper_eval.tables import console, print_summary, print_sweep

    bar = Progress(f"{args.env}", 0, enabled=not args.no_progress)
    with bar:
        res = evaluate(
            args.env,
            args.policy,
            episodes=args.episodes,
            seed=args.seed,
            workers=args.workers,
            backend=args.backend,
            out=args.out,
            alpha_values=parse_alphas(args.alpha),
            env_config=env_config,
            policy_config=policy_config,
            realtime=realtime,
            address=args.address,
            resume=args.resume,
            overwrite=args.overwrite,
            plot_seed=args.plot_seed,
            plots=not args.no_plots,
            callback=bar,
            command=["raltper", *argv],
        )
    title = f"{args.env}: {args.episodes} episodes from seed {args.seed} ({res.backend}, "
    title += f"{res.wall_s:.0f} s)"
    out = console()
    print_summary(res.summary, out=out, title=title)
    if res.sweep is not None:
        print_sweep(res.sweep, out=out)
    if res.errors:
        first = res.errors[0]
        print(
            f"warning: {len(res.errors)} episode(s) raised, e.g. {first['policy']} seed "
            f"{first['seed']}: {first['error']}",
            file=sys.stderr,
        )
    if res.capped and realtime is None:
        hits = sum(int(r["cap_hits"]) for r in res.capped)
        print(
            f"warning: the CPU safety cap (NMPCConfig.max_cpu_time) stopped {hits} solve(s) in "
            f"{len(res.capped)} episode(s): their outcome depends on how fast this machine ran "
            'them; raise the cap (e.g. --policy-config \'{"nmpc": {"max_cpu_time": 60}}\') '
            "for results set by the iteration budgets alone",
            file=sys.stderr,
        )
    if res.out is not None:
        kept = f" ({res.resumed} kept from the earlier run)" if res.resumed else ""
        print(f"wrote {len(res.rows)} rows to {res.out / 'episodes.csv'}{kept}, summary.json")
    return 0


def _json_config(text: str | None, flag: str) -> Any:
    """``--flag JSON`` or ``--flag @file``: a JSON object or a list of JSON objects."""
    if text is None:
        return None
    if text.lstrip().startswith("["):
        try:
            value = json.loads(text)
        except ValueError as err:
            raise UsageError(f"{flag}: not valid JSON ({err})") from err
        if not value or not all(isinstance(v, dict) for v in value):
            raise UsageError(f"{flag}: a list must hold JSON objects ({{...}})")
        return value
    if text.startswith("@"):
        path = Path(text[1:])
        try:
            content = path.read_text()
        except OSError as err:
            raise UsageError(f"{flag}: cannot read {path} ({err.strerror or err})") from err
        if content.lstrip().startswith("["):
            return _json_config(content, flag)
    return _json_arg(text, flag)


def _train(args: argparse.Namespace, argv: Sequence[str]) -> int:
    args.env = _check_env_id(args.env)
    if args.timesteps < 1:
        raise UsageError("--timesteps must be >= 1")
    if args.n_envs < 1:
        raise UsageError("--n-envs must be >= 1")
    if args.eval_episodes < 1:
        raise UsageError("--eval-episodes must be >= 1")
    from raltper_eval.executors import check_seed

    check_seed(args.seed)
    env_config = _json_config(args.env_config, "--env-config")
    hyperparams = _json_arg(args.hyperparams, "--hyperparams")
    eval_configs = [_json_arg(c, "--eval-env-config") or {} for c in args.eval_env_config or ()]
    _check_env_config(args.env, env_config, "--env-config")
    for cfg in eval_configs:
        _check_env_config(args.env, cfg, "--eval-env-config")
    from planners.rl.training import model_files, model_zip_path  # import neither SB3 nor torch

    out = Path(args.out)
    try:
        model = model_zip_path(out)
    except ValueError as err:
        raise UsageError(f"--out: {err}") from err
    _check_out_file(model)
    existing = model_files(model)
    if existing and not args.overwrite:
        names = ", ".join(p.name for p in existing)
        raise UsageError(
            f"--out {out} holds a trained model already ({names}); add --overwrite to replace "
            "it, or choose a new path"
        )
    try:
        from planners.rl.training import check_hyperparameters
        from raltper_eval.agents import (
            check_eval_env_configs,
            check_training_seeds,
            eval_seeds,
            train_and_record,
        )
    except ImportError as err:
        raise UsageError(str(err)) from err
    try:
        check_training_seeds(args.seed, args.n_envs, eval_seeds(args.eval_episodes))
    except ValueError as err:
        raise UsageError(f"--seed: {err}") from err
    try:
        check_eval_env_configs(args.env, env_config, eval_configs)
    except ValueError as err:
        raise UsageError(f"--eval-env-config: {err}") from err
    try:
        check_hyperparameters(args.algo, hyperparams, args.policy)
    except (TypeError, ValueError) as err:
        raise UsageError(f"--hyperparams: {err}") from err
    from raltper_eval.progress import Progress

    seeds = eval_seeds(args.eval_episodes)
    total = len(seeds) * (1 + len(eval_configs))
    with Progress(f"evaluating on seeds {seeds[0]}..{seeds[-1]}", total,
                  enabled=not args.no_progress) as bar:  # fmt: skip
        result = train_and_record(
            args.algo,
            args.env,
            args.timesteps,
            args.seed,
            out,
            callback=bar,
            seeds=seeds,
            eval_env_configs=eval_configs,
            env_config=env_config,
            policy=args.policy,
            n_envs=args.n_envs,
            hyperparameters=hyperparams,
            tensorboard=args.tensorboard,
            progress_bar=not args.no_progress,
            torch_threads=args.threads,
            command=["raltper", *argv],
            overwrite=args.overwrite,
        )
    ev = result.record.get("evaluation", {})
    if ev:
        print(
            f"{args.env}: success {ev['success_rate']:.2f}, collision {ev['collision_rate']:.2f} "
            f"on {len(ev['seeds'])} seeds"
        )
    for label, e in result.record.get("evaluations", {}).items():
        print(f"{label}: success {e['success_rate']:.2f}, collision {e['collision_rate']:.2f}")
    if result.curve_path is None:
        print(
            f"saved {result.model_path} and {result.record_path} (no learning curve: no training "
            f"episode finished in {args.timesteps} steps)"
        )
    else:
        print(f"saved {result.model_path}, {result.record_path} and {result.curve_path}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    import time

    from raltper_eval.records import check_out_folder

    check_out_folder(Path(args.out))  # a file or an unwritable path: one line, before any run
    from raltper_eval.demo import run_demo
    from raltper_eval.progress import Progress
    from raltper_eval.tables import console, print_summary

    t0 = time.perf_counter()
    notes: list[str] = []
    with contextlib.ExitStack() as bars:

        def progress(env_id: str, total: int) -> Progress:
            return bars.enter_context(Progress(env_id, total))

        results, files = run_demo(args.out, args.episodes, args.workers, progress=progress,
                                  notes=notes)  # fmt: skip
    out = console()
    out.rule("demo summary")
    for note in notes:
        out.print(f"note: {note}")
    for res in results:
        where = res.out.name if res.out is not None else res.env_id  # the setting's folder
        print_summary(res.summary, out=out, title=f"{where} ({res.wall_s:.0f} s)")
    out.print(f"plots under {args.out}/<env>/; frames and animation: {', '.join(map(str, files))}")
    out.print(f"demo finished in {time.perf_counter() - t0:.0f} s")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from raltper_eval.bench import BENCHMARKS, run_bench
    from raltper_eval.progress import Progress
    from raltper_eval.records import check_out_folder

    if args.out is not None:
        check_out_folder(Path(args.out))  # before the first benchmark runs

    with Progress("bench", len(BENCHMARKS)) as bar:

        def step(name: str) -> None:
            bar.advance(text=name)

        results = run_bench(args.out, step=step)
    for r in results:
        if r.skipped:
            print(f"note: {r.skipped}")
    if args.out is not None and any(r.saved for r in results):
        print(f"wrote the tables under {args.out}")
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    args.env = _check_env_id(args.env)
    from raltper_eval.calibrate import calibrate
    from raltper_eval.evaluate import parse_alphas
    from raltper_eval.progress import Progress
    from raltper_eval.tables import print_calibration

    alphas = parse_alphas(args.alpha) or []
    listed = {
        k: [v.strip() for v in str(getattr(args, k)).split(",") if v.strip()]
        for k in ("tracker", "risk_bound")
    }
    env_config = _json_arg(args.env_config, "--env-config")
    _check_env_config(args.env, env_config, "--env-config")
    if args.out is not None:
        out = Path(args.out)
        if out.is_dir() and any(out.iterdir()):
            raise UsageError(
                f"--out {out} is not empty (calibrate neither resumes nor overwrites); "
                "choose a new folder"
            )
        from raltper_eval.records import check_out_folder

        # a file, or a folder that cannot be made: one line; nothing is made yet (calibrate()
        # makes the folder once the env and the settings pass)
        check_out_folder(out, create=False)
    with Progress(f"calibrate {args.env}", 0, enabled=not args.no_progress) as bar:
        result = calibrate(
            args.env,
            alphas,
            args.episodes,
            args.seed,
            trackers=listed["tracker"],
            risk_bounds=listed["risk_bound"],
            risk_budget=args.risk_budget,
            env_config=env_config,
            policy_config=_json_arg(args.policy_config, "--policy-config"),
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            out=args.out,
            plots=not args.no_plots,
            callback=bar,
        )
    print_calibration(result)
    if result.files:
        print(f"wrote {', '.join(str(f) for f in result.files)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``raltper`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:  # --help (0) or a usage error, printed as one line (2)
        return int(done.code or 0) if not isinstance(done.code, str) else 2
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    import gymnasium as gym

    try:
        if args.command == "train":
            return _train(args, argv)
        if args.command == "evaluate":
            return _evaluate(args, argv)
        if args.command == "demo":
            return _demo(args)
        if args.command == "envs":
            return _envs(args)
        if args.command == "calibrate":
            return _calibrate(args)
        return _bench(args)
    except (
        UsageError,
        ValueError,
        FileNotFoundError,
        ImportError,
        OSError,
        gym.error.Error,
    ) as err:
        text = " ".join(str(err).split()) or type(err).__name__
        print(f"raltper {args.command}: error: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"raltper {args.command}: interrupted; finished episodes are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
