"""Orchestration: :func:`evaluate` checks everything, runs the episodes, writes the files and
returns an :class:`EvaluationResult`. It prints nothing; the caller (the CLI) prints.

Identical rollouts: every policy of one call runs the seeds ``S, S+1, …, S+N−1``, each
episode in a fresh env and a fresh policy (:func:`~raltper_eval.rollout.run_task`, the task
every executor runs). Before the first episode every input is checked (env id and config,
each policy built once on a probe env and asked for one action, model files loaded, the
output folder writable and free or resumable); any bad input raises ``ValueError``,
``FileNotFoundError`` or ``ImportError`` with a one-line message.

    from raltper_eval import evaluate
    result = evaluate("RaltperLane-v0", ["raltper", "nominal"], episodes=10, seed=0,
                      out="runs/lane")
    result.summary["policies"]["raltper"]["collision_rate"]
"""

from __future__ import annotations

import contextlib
import datetime
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from raltper_eval import records
from raltper_eval.executors import (
    BACKENDS,
    check_count,
    check_seed,
    check_workers,
    connect_ray,
    require_ray,
    run_tasks,
)
from raltper_eval.realtime import ComputeModel
from raltper_eval.rollout import (
    MPC_POLICIES,
    RISK_POLICIES,
    EpisodeTask,
    build_policy,
    check_interrupt,
    make_env,
    make_policy_env,
    one_line,
    policy_env_config,
    watch_interrupts,
)
from raltper_eval.summary import ordered, summarize, sweep_summary

__all__ = [
    "EvaluationResult",
    "check_budget_alphas",
    "check_policy_name",
    "evaluate",
    "label",
    "parse_alphas",
]

#: the first seeds whose rows keep their trajectories for the plots (with the plot seed); the
#: others keep their per-step timings only, so a large sweep's rows stay small in memory
PLOTTED_SEEDS = 20

#: ``callback(done, total, row)`` after each finished episode (e.g. a progress bar)
Callback = Callable[[int, int, Mapping[str, Any]], None]


@dataclass
class EvaluationResult:
    """What :func:`evaluate` computed and wrote."""

    env_id: str
    rows: list[dict[str, Any]]  #: one per policy and seed, sorted by (policy, seed)
    summary: dict[str, Any]  #: the content of ``summary.json``
    sweep: dict[str, Any] | None  #: the content of ``sweep.json`` (α sweep only)
    out: Path | None  #: the output folder, if any
    wall_s: float  #: wall time of the whole call (s)
    files: list[Path]  #: files written
    manifest: dict[str, Any] = field(default_factory=dict)  #: the content of ``manifest.json``
    backend: str = "serial"  #: the executor that ran the episodes
    resumed: int = 0  #: rows kept from an earlier run (``resume``)

    @property
    def errors(self) -> list[dict[str, Any]]:
        """The rows of episodes that raised."""
        return [r for r in self.rows if r["status"] != "ok"]

    @property
    def capped(self) -> list[dict[str, Any]]:
        """The rows of episodes in which the CPU safety cap (``NMPCConfig.max_cpu_time``)
        stopped a solve: their outcome depends on how fast the machine ran them, not on the
        iteration budgets alone."""
        return [r for r in self.rows if int(r.get("cap_hits") or 0) > 0]


def label(name: str, alpha: float | None) -> str:
    """The ``policy`` column of ``name`` at ``alpha`` (``raltper@alpha=0.05``)."""
    return name if alpha is None else f"{name}@alpha={alpha:g}"


def parse_alphas(text: str | None) -> list[float] | None:
    """``"0.01,0.05"`` -> ``[0.01, 0.05]``; ``ValueError`` naming the expected form."""
    if text is None or not str(text).strip():
        return None
    try:
        return [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError as err:
        raise ValueError(
            f"--alpha takes comma-separated numbers in (0, 1), e.g. 0.01,0.05,0.1; got {text!r}"
        ) from err


# ------------------------------------------------------------------------------ checks
def _is_rl(name: str) -> tuple[str, str] | None:
    """``(algo, path)`` of an agent name (``path`` empty: the shipped model), else None."""
    from planners.rl import parse_agent_name

    agent = parse_agent_name(name)
    return None if agent is None else (agent.algo, agent.path or "")


def _model_path(name: str, env_id: str) -> Path | None:
    rl = _is_rl(name)
    if rl is None:
        return None
    algo, path = rl
    if path:
        from planners.rl.loading import model_file

        try:
            return model_file(path)
        except FileNotFoundError:
            return None
    from planners.rl import pretrained_path

    return pretrained_path(algo, env_id)


def check_policy_name(name: str, env_id: str) -> None:
    """Raise ``ValueError`` / ``FileNotFoundError`` / ``ImportError`` for a policy name that
    cannot be built (unknown name, missing model file, missing extra), without building it."""
    from planners import POLICY_NAMES

    rl = _is_rl(name)
    if name in POLICY_NAMES and rl is None:
        return
    if rl is not None:
        algo, _ = rl
        from planners.rl import require_sb3

        model = _model_path(name, env_id)  # the shipped one raises if there is none
        if model is None or not model.exists():
            raise FileNotFoundError(
                f"model file not found: {rl[1]}; train one with `raltper train --algo {algo} "
                f"--env {env_id} --timesteps 200000 --seed 0 --out {algo}.zip`"
            )
        require_sb3()
        return
    raise ValueError(
        f"unknown policy {name!r}; choose from {', '.join(POLICY_NAMES)}, or ALGO:PATH / "
        "shielded:ALGO:PATH (ALGO: ppo, sac, ppo-lag)"
    )


def _check_env_id(env_id: str) -> None:
    if env_id not in gym.registry:
        known = ", ".join(sorted(i for i in gym.registry if i.startswith("Raltper")))
        raise ValueError(f"unknown env id {env_id!r}; known ids: {known}")


def _check_env(env_id: str, env_config: Mapping[str, Any] | None) -> gym.Env:
    _check_env_id(env_id)
    if env_config is not None and not isinstance(env_config, Mapping):
        raise ValueError(f"--env-config must be a JSON object, got {env_config!r}")
    return make_env(env_id, env_config)  # unknown config keys raise ValueError here


def _probe(
    name: str,
    env: gym.Env,
    config: Mapping[str, Any] | None,
    seed: int,
    env_config: Mapping[str, Any] | None = None,
) -> None:
    """Build ``name`` on the probe ``env`` (or, for a policy that needs observation keys of
    its own, on the env :func:`~raltper_eval.rollout.make_policy_env` makes for it) and ask
    it for one action of the right shape."""
    own: gym.Env | None = None
    try:
        spec_id = env.spec.id if env.spec is not None else None
        if spec_id is not None and policy_env_config(spec_id, env_config, name) != env_config:
            env = own = make_policy_env(spec_id, env_config, name)
        policy = build_policy(name, env, config, seed)
        obs, _ = env.reset(seed=seed)
        policy.reset()
        action, _ = policy.predict(obs, None, np.ones(1, dtype=bool), True)
        shape = env.action_space.shape
        if shape is not None and np.shape(action) != shape:
            raise ValueError(f"its action has shape {np.shape(action)}, the env's is {shape}")
        if not np.all(np.isfinite(np.asarray(action, dtype=float))):
            raise ValueError(f"its action is not finite: {np.asarray(action).tolist()}")
    except (ValueError, FileNotFoundError, ImportError) as err:
        if name in MPC_POLICIES and "setting" in str(err):
            raise  # an unknown RaltperConfig key: the message names the valid ones
        kind = next(k for k in (FileNotFoundError, ImportError, ValueError) if isinstance(err, k))
        raise kind(f"policy {name!r} cannot run on {_env_name(env)}: {one_line(err)}") from err
    except Exception as err:  # a corrupt model file, a model of another algorithm, ...
        raise ValueError(
            f"policy {name!r} cannot run on {_env_name(env)}: {one_line(err)}"
        ) from err
    finally:
        if own is not None:
            with contextlib.suppress(Exception):
                own.close()


def _env_name(env: gym.Env) -> str:
    return str(env.spec.id) if env.spec is not None else type(env.unwrapped).__name__


def check_budget_alphas(alphas: Sequence[float], budget: float | None, fix: str) -> None:
    """``ValueError`` ending in ``fix`` when a risk budget β meets several α values: the
    planner then plans under β split over steps and obstacles and does not use α
    (``RaltperConfig.risk_budget``), so every α would run the same cell under another label
    (:func:`evaluate`'s α sweep and :func:`~raltper_eval.calibrate.calibrate` alike)."""
    distinct = len(set(alphas))
    if budget is not None and distinct > 1:
        raise ValueError(
            f"a risk budget (β = {budget}) plans under β split over steps and obstacles and "
            f"ignores α, so the {distinct} α values would run identical cells: {fix}"
        )


def first_repeat(values: Sequence[Any]) -> Any | None:
    """The first value that ``values`` lists a second time (None: each value once)."""
    return next((v for i, v in enumerate(values) if v in values[:i]), None)


def _check_alphas(
    alpha_values: Sequence[float],
    policies: Sequence[str],
    policy_config: Mapping[str, Any] | None = None,
) -> list[float]:
    alphas = [float(a) for a in alpha_values]
    for a in alphas:
        if not 0.0 < a < 1.0:
            raise ValueError(f"each α must lie in (0, 1), got {a:g}")
    if first_repeat(alphas) is not None:
        raise ValueError("--alpha lists a value twice")
    if not any(p in RISK_POLICIES for p in policies):
        raise ValueError(
            "--alpha sweeps the risk-aware MPC policies; add --policy raltper "
            "--policy raltper-halfspace (or disk)"
        )
    if (policy_config or {}).get("alpha") is not None:
        raise ValueError(
            "--policy-config sets 'alpha', which --alpha sets for each cell of the sweep (it "
            "would be replaced): give the values with --alpha only"
        )
    # the swept policies (RISK_POLICIES, all MPC policies) all take --policy-config's β
    budget = (policy_config or {}).get("risk_budget")
    check_budget_alphas(
        alphas, budget, "give one --alpha, or drop risk_budget from --policy-config to sweep α"
    )
    return sorted(alphas)


def _check_policies(policies: Any) -> list[str]:
    """The policy names of ``policies``: a list (any iterable but a mapping) of names, or one
    name as a bare string; ``TypeError`` for anything else, e.g. a policy object (every
    episode builds a fresh policy from its name)."""
    if isinstance(policies, str):
        return [policies]  # one name, not its characters
    if isinstance(policies, (Mapping, bytes)) or not isinstance(policies, Iterable):
        raise TypeError(
            "policies must be a list of policy names, e.g. ['raltper', 'nominal'], got "
            f"{type(policies).__name__}"
        )
    names = list(policies)
    for p in names:
        if not isinstance(p, str):
            raise TypeError(
                "policies must be a list of policy names (str), e.g. ['raltper', "
                f"'ppo:model.zip'], got a {type(p).__name__} among them: evaluate builds a "
                "fresh policy from its name for every episode, so it takes names, not objects"
            )
    return names


def _runs(
    policies: Sequence[str],
    policy_config: Mapping[str, Any] | None,
    alphas: Sequence[float] | None,
) -> list[tuple[str, str, dict[str, Any] | None]]:
    """``(label, name, config)`` per policy run, in the order given (α ascending)."""
    runs: list[tuple[str, str, dict[str, Any] | None]] = []
    for name in policies:
        shield = name.startswith("shielded:")  # RALTPER settings for the shield
        base = dict(policy_config) if policy_config and (name in MPC_POLICIES or shield) else {}
        if alphas and name in RISK_POLICIES:
            runs.extend((label(name, a), name, {**base, "alpha": float(a)}) for a in alphas)
        else:
            runs.append((name, name, base or None))
    return runs


def _manifest(
    env_id: str,
    env_config: Mapping[str, Any] | None,
    runs: Sequence[tuple[str, str, dict[str, Any] | None]],
    seeds: Sequence[int],
    alphas: Sequence[float] | None,
    realtime: ComputeModel | None,
    command: Sequence[str] | None,
) -> dict[str, Any]:
    policies = []
    for lab, name, config in runs:
        entry: dict[str, Any] = {"label": lab, "name": name, "config": config}
        model = _model_path(name, env_id)
        if model is not None:
            entry["model"] = str(model)
            entry["model_sha256"] = records.file_sha256(model)
        policies.append(entry)
    return {
        "command": list(command) if command is not None else ["raltper_eval.evaluate"],
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "env": env_id,
        "env_config": dict(env_config or {}),
        "policies": policies,
        "seeds": list(seeds),
        "alpha_values": list(alphas) if alphas else None,
        "realtime": None if realtime is None else {"compute_model": str(realtime)},
        "versions": records.versions(),
    }


# ------------------------------------------------------------------------------ evaluate
def evaluate(
    env_id: str,
    policies: Sequence[str],
    episodes: int = 10,
    seed: int = 0,
    workers: int | None = None,
    backend: str | None = None,
    out: str | Path | None = None,
    alpha_values: Sequence[float] | None = None,
    *,
    env_config: Mapping[str, Any] | None = None,
    policy_config: Mapping[str, Any] | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
    realtime: ComputeModel | str | bool | None = None,
    address: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    plot_seed: int | None = None,
    plots: bool = True,
    callback: Callback | None = None,
    progress: bool = False,
    command: Sequence[str] | None = None,
) -> EvaluationResult:
    """Identical rollouts of ``policies`` on ``env_id``: seeds ``seed … seed+episodes−1``.

    Args:
        env_id: registered environment id.
        policies: a list of policy names (:data:`planners.POLICY_NAMES`, ``ppo:PATH``,
            ``sac:PATH``); a bare string is one name. Not policy objects (``TypeError``):
            every episode builds a fresh policy from its name.
        episodes: seeds per policy (an int >= 1).
        seed: the first seed.
        workers: processes for ``process`` / CPUs of a local Ray (default: the cores).
        backend: ``serial``, ``process`` or ``ray``; default ``process`` when there are
            several workers and episodes, else ``serial``.
        out: folder for ``episodes.csv``, ``summary.json``, ``manifest.json`` and the plots;
            ``None`` writes nothing. A folder that holds files needs ``resume`` or
            ``overwrite``.
        alpha_values: an α sweep: the risk-aware MPC policies among ``policies`` (``raltper``,
            ``raltper-halfspace``, ``disk``) run at each α (labels ``raltper@alpha=0.05``);
            the others run once. Adds ``sweep.csv``, ``sweep.json`` and ``sweep_*.png``.
            Several α with ``policy_config["risk_budget"]`` raise ``ValueError``: the
            planner then plans under β and ignores α (identical cells).
        env_config: the env's ``config=`` for every episode.
        policy_config: :class:`~planners.RaltperConfig` fields (plain values) for the MPC
            policies; the others ignore it. ``policy_kwargs`` is its former name.
        realtime: compute-aware mode: a :class:`~raltper_eval.realtime.ComputeModel`, its text
            (``"measured"``, ``"fixed:40"``, ``"per-iteration:0.5"``) or ``True``
            (``measured``); timing semantics in :mod:`raltper_eval.realtime`.
        address: the Ray cluster to attach to (``auto``, ``HOST:PORT``, ``ray://…``; default
            ``RAY_ADDRESS``, else a local Ray is started).
        resume: continue the run in ``out``: keep its rows, run the missing (policy, seed)
            pairs; refused when its ``manifest.json`` differs in what defines the results.
        overwrite: replace the run in ``out`` (this harness's files only).
        plot_seed: the seed whose trajectories are drawn (default ``seed``).
        plots: save the PNG plots (needs ``out``).
        callback: called as ``callback(done, total, row)`` after each episode.
        progress: show a progress bar on stderr (a :class:`~raltper_eval.progress.Progress`);
            off by default, as the harness prints nothing unless asked.
        command: the command line to record in the manifest.

    ``KeyboardInterrupt`` stops the run; ``episodes.csv`` keeps every finished episode and
    ``summary.json`` summarizes them (with ``"interrupted": true``); ``resume`` continues it.
    """
    t0 = time.perf_counter()
    policies = _check_policies(policies)
    if not policies:
        raise ValueError("give at least one policy, e.g. --policy raltper")
    dup = first_repeat(policies)
    if dup is not None:
        raise ValueError(f"policy {dup!r} is given twice; give each policy once")
    episodes = check_count(episodes, "--episodes")
    seed = check_seed(seed)
    n_workers = check_workers(workers)
    if policy_kwargs is not None:
        policy_config = {**(policy_kwargs or {}), **(policy_config or {})}
    if policy_config is not None and not isinstance(policy_config, Mapping):
        raise ValueError(f"--policy-config must be a JSON object, got {policy_config!r}")
    model = None
    if realtime is True:
        model = ComputeModel("measured")
    elif realtime not in (None, False):
        model = ComputeModel.parse(realtime)  # type: ignore[arg-type]
    alphas = _check_alphas(alpha_values, policies, policy_config) if alpha_values else None
    seeds = list(range(int(seed), int(seed) + int(episodes)))
    plot_seed = seeds[0] if plot_seed is None else int(plot_seed)
    if plot_seed not in seeds:
        raise ValueError(f"--plot-seed must be one of the seeds {seeds[0]}..{seeds[-1]}")
    if resume and out is None:
        raise ValueError("--resume needs --out (the folder of the run to continue)")
    _check_env_id(env_id)
    for name in policies:
        check_policy_name(name, env_id)
    probe = _check_env(env_id, env_config)
    runs = _runs(policies, policy_config, alphas)
    try:
        with watch_interrupts():  # a Ctrl-C a solver swallowed in the probe stops the run
            for name in policies:  # every policy built and asked once, before any episode
                config = next(c for lab, n, c in runs if n == name)
                _probe(name, probe, config, seeds[0], env_config)
                check_interrupt()
    finally:
        with contextlib.suppress(Exception):
            probe.close()
    plotted = {*seeds[:PLOTTED_SEEDS], plot_seed}
    tasks = [
        EpisodeTask(env_id, name, s, env_config, config, lab, s in plotted, model)
        for s in seeds  # seed-major: long MPC episodes spread over the workers early
        for lab, name, config in runs
    ]
    if backend is None:
        backend = "process" if n_workers > 1 and len(tasks) > 1 else "serial"
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if address and backend != "ray":
        raise ValueError("--address attaches to a Ray cluster; add --backend ray")
    if backend == "ray":
        require_ray()

    manifest = _manifest(env_id, env_config, runs, seeds, alphas, model, command)
    out_dir = Path(out) if out is not None else None
    ray_started = False
    ray: Any = None
    if backend == "ray":  # attach (or start) before the folder is touched: a bad address fails
        ray, ray_started = connect_ray(address, n_workers)
    kept: list[dict[str, Any]] = []
    try:
        if out_dir is not None:
            kept = records.prepare_out(out_dir, manifest, resume=resume, overwrite=overwrite)
    except BaseException:
        if ray_started:
            ray.shutdown()
        raise
    order = {(lab, s): (i, s) for i, (lab, _, _) in enumerate(runs) for s in seeds}
    kept = [r for r in kept if (r["policy"], int(r["seed"])) in order]
    finished = {(r["policy"], int(r["seed"])) for r in kept}
    todo = [t for t in tasks if t.key not in finished]
    header: dict[str, Any] = {"env": env_id, "seed": int(seed), "episodes": int(episodes)}
    rows: list[dict[str, Any]] = list(kept)
    bar = None
    if progress and callback is None:
        from raltper_eval.progress import Progress

        bar = Progress(f"{env_id} [{backend}]", len(tasks))
        callback = bar
    files: list[Path] = []

    def sort(rs: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return sorted(rs, key=lambda r: order.get((r["policy"], int(r["seed"])), (len(runs), 0)))

    def summary_of(rs: list[dict[str, Any]], interrupted: bool = False) -> dict[str, Any]:
        s: dict[str, Any] = {**header, "policies": summarize(rs)}
        if model is not None:
            s["realtime"] = {"compute_model": str(model), "deterministic": model.deterministic}
        if interrupted:
            s["interrupted"] = True
        if kept:
            s["notes"] = [
                f"{len(kept)} episodes were kept from an earlier run (--resume); their per-step "
                "times are not pooled: compute_ms_* and solve_ms_* are approximate"
            ]
        return ordered(s)

    writer = records.CsvRows(out_dir / records.EPISODES) if out_dir is not None else None
    try:
        with bar if bar is not None else contextlib.nullcontext():
            if callback is not None and kept:
                callback(len(kept), len(tasks), kept[-1])
            for row in run_tasks(todo, backend, n_workers, address=address):
                rows.append(row)
                if writer is not None:
                    writer.write(row)
                if callback is not None:
                    callback(len(rows), len(tasks), row)
    except KeyboardInterrupt:
        if writer is not None:
            writer.close()
            writer = None
        if out_dir is not None:
            records.write_episodes(out_dir / records.EPISODES, sort(rows))
            records.write_json(out_dir / records.SUMMARY, summary_of(sort(rows), True))
        raise
    finally:
        if writer is not None:
            writer.close()
        if ray_started:
            ray.shutdown()
    rows = sort(rows)
    summary = summary_of(rows)
    sweep = sweep_summary(rows, header, alphas, RISK_POLICIES, label) if alphas else None
    if out_dir is not None:
        files.append(records.write_episodes(out_dir / records.EPISODES, rows))
        files.append(records.write_json(out_dir / records.SUMMARY, summary))
        files.append(out_dir / records.MANIFEST)
        if sweep is not None:
            files += records.write_sweep(out_dir, sweep)
        if plots:
            from raltper_eval.plots import save_plots

            files += save_plots(out_dir, env_id, rows, plot_seed, env_config, sweep)
    return EvaluationResult(
        env_id,
        rows,
        summary,
        sweep,
        out_dir,
        time.perf_counter() - t0,
        files,
        manifest,
        backend,
        len(kept),
    )
