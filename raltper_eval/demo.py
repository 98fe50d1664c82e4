"""``raltper demo`` and the RL-versus-MPC study: tables, plots, frames and a GIF.

The study (:func:`run_study`, notebook 04 in full) compares :data:`STUDY_POLICIES` — RALTPER,
the nominal MPC with a fixed margin, the shipped PPO, SAC and PPO-Lagrangian agents and PPO
shielded by RALTPER — in each of :data:`STUDY_SETTINGS` on identical seeds (an agent whose
model is not shipped for an env is skipped with a note). Each agent runs with the
observation keys of its record (the range sensor), in the same world as the MPC policies.
:func:`study_rows` makes the table and :func:`plot_study` the figure: success against
collision (a Pareto view: up and to the left is better, with 95 % Clopper–Pearson
intervals) and compute per step. ``raltper demo`` runs the study's settings with the
paper's baselines (:data:`DEMO_POLICIES`) added, on ``--episodes`` seeds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from raltper_eval.evaluate import EvaluationResult, check_policy_name, evaluate
from raltper_eval.rollout import build_policy

__all__ = [
    "DEMO_ENVS",
    "DEMO_POLICIES",
    "STUDY_POLICIES",
    "STUDY_SETTINGS",
    "merge_results",
    "plot_study",
    "record_frame",
    "record_gif",
    "run_demo",
    "run_study",
    "study_policies",
    "study_rows",
]

#: the paper's comparisons that ``raltper demo`` adds to the study's policies
DEMO_POLICIES = ("raltper", "disk", "nominal", "astar")
DEMO_ENVS = ("RaltperLane-v0", "RaltperOpenArea-v0")
#: the policies of the RL-versus-MPC study (agents only where their model ships)
STUDY_POLICIES = ("raltper", "nominal-margin", "ppo", "sac", "ppo-lag", "shielded:ppo")
#: label -> (env id, env config, output folder name)
STUDY_SETTINGS: Mapping[str, tuple[str, dict[str, Any] | None, str]] = {
    "lane": ("RaltperLane-v0", None, "RaltperLane-v0"),
    "open area, paper layout": ("RaltperOpenArea-v0", {"layout": "paper"}, "RaltperOpenArea-v0"),
    "open area, random layouts": (
        "RaltperOpenArea-v0",
        {"layout": "random"},
        "RaltperOpenArea-v0-random",
    ),
}


def shipped(algo: str, env_id: str) -> str | None:
    """Why the shipped ``algo`` model of ``env_id`` cannot run, or ``None`` when it can."""
    try:
        check_policy_name(algo, env_id)
    except (FileNotFoundError, ImportError) as err:
        return str(err).split(";")[0]
    return None


def study_policies(
    env_id: str, policies: Sequence[str] = STUDY_POLICIES, notes: list[str] | None = None
) -> list[str]:
    """``policies`` less the agents whose model does not ship for ``env_id`` (a note each)."""
    out = []
    for name in policies:
        why = shipped(name, env_id)
        if why is None:
            out.append(name)
        elif notes is not None:
            notes.append(f"skipping {name} on {env_id}: {why}")
    return out


def run_study(
    out: str | Path,
    episodes: int | Mapping[str, int] = 50,
    workers: int | None = None,
    *,
    policies: Sequence[str] = STUDY_POLICIES,
    settings: Mapping[str, tuple[str, dict[str, Any] | None, str]] = STUDY_SETTINGS,
    progress: Callable[[str, int], Any] | None = None,
    notes: list[str] | None = None,
    seed: int = 0,
) -> dict[str, EvaluationResult]:
    """Evaluate ``policies`` in every setting on seeds ``seed .. seed + episodes - 1``
    (``episodes``: one count, or one per setting label) with output under ``out/<folder>``,
    replaced on a rerun; returns the results by label. ``progress(label, total)`` returns a
    per-setting ``callback`` for :func:`evaluate`."""
    counts = {
        label: int(episodes if isinstance(episodes, int) else episodes[label]) for label in settings
    }
    bad = {k: v for k, v in counts.items() if v < 1}
    if bad:
        raise ValueError(f"--episodes must be >= 1, got {bad}")
    results = {}
    for label, (env_id, env_config, folder) in settings.items():
        names = study_policies(env_id, policies, notes)
        callback = progress(label, len(names) * counts[label]) if progress else None
        results[label] = evaluate(
            env_id,
            names,
            counts[label],
            int(seed),
            workers,
            None,
            Path(out) / folder,
            env_config=env_config,
            overwrite=True,
            callback=callback,
            command=["raltper", "demo"],
        )
    return results


def merge_results(*parts: Mapping[str, EvaluationResult]) -> dict[str, EvaluationResult]:
    """Study results of several :func:`run_study` calls over the same settings and seeds
    (e.g. the MPC policies first, the agents once trained), as one result per setting:
    rows concatenated, policy summaries side by side, wall times added."""
    if not parts:
        return {}
    out = {}
    for label in parts[0]:
        group = [p[label] for p in parts]
        first = group[0]
        seeds = {(r.summary["seed"], r.summary["episodes"]) for r in group}
        if len(seeds) > 1:
            raise ValueError(f"{label}: the parts ran different seeds {sorted(seeds)}")
        summary = {**first.summary, "policies": {}}
        for r in group:
            summary["policies"].update(r.summary["policies"])
        out[label] = EvaluationResult(
            first.env_id,
            [row for r in group for row in r.rows],
            summary,
            None,
            first.out,
            sum(r.wall_s for r in group),
            [f for r in group for f in r.files],
        )
    return out


def _ms_per_step(rows: Sequence[Mapping[str, Any]], policy: str) -> float:
    """Median wall-clock ms of the policy's ``predict`` calls (env step excluded)."""
    v = [float(r["compute_ms_p50"]) for r in rows if r["policy"] == policy]
    v = [x for x in v if math.isfinite(x)]
    return float(np.median(v)) if v else math.nan


def study_rows(results: Mapping[str, EvaluationResult]) -> list[dict[str, Any]]:
    """One row per setting and policy: rates with intervals, interventions per episode,
    time to goal, smallest clearance and the median compute per step."""
    rows = []
    for label, res in results.items():
        for name, s in res.summary["policies"].items():
            rows.append(
                {
                    "setting": label,
                    "policy": name,
                    "n": int(s["n"]),
                    "worlds": int(s.get("distinct_worlds", s["n"])),
                    "success": float(s["success_rate"]),
                    "success_ci95": list(s["success_rate_ci95"]),
                    "collision": float(s["collision_rate"]),
                    "collision_ci95": list(s["collision_rate_ci95"]),
                    "interventions_per_episode": float(s.get("interventions", 0)) / max(1, s["n"]),
                    "mean_time_s": float(s["mean_time_s"]),
                    "min_clearance_m": float(s["min_clearance_m"]),
                    "compute_ms_p50": _ms_per_step(res.rows, name),
                    "compute_ms_p95": float(s.get("compute_ms_p95", math.nan)),
                }
            )
    return rows


def plot_study(results: Mapping[str, EvaluationResult], path: str | Path) -> Path:
    """The study's figure: per setting, success vs collision with 95 % intervals (top) and
    the median compute per ``predict`` with its p95 (bottom, log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = study_rows(results)
    names = list(dict.fromkeys(r["policy"] for r in rows))
    color = {n: plt.get_cmap("tab10")(i % 10) for i, n in enumerate(names)}
    labels = list(results)
    fig, axes = plt.subplots(
        2, len(labels), figsize=(5.2 * len(labels), 8.4), layout="constrained", squeeze=False
    )
    for j, label in enumerate(labels):
        mine = [r for r in rows if r["setting"] == label]
        ax = axes[0, j]
        for k, r in enumerate(mine):  # side by side where points coincide
            x, y = r["collision"], r["success"]
            (xl, xh), (yl, yh) = r["collision_ci95"], r["success_ci95"]
            dx = 0.012 * (k - (len(mine) - 1) / 2)
            ax.errorbar(
                [x + dx],
                [y],
                xerr=[[x - xl], [xh - x]],
                yerr=[[y - yl], [yh - y]],
                fmt="osD^vPX"[names.index(r["policy"]) % 7],
                color=color[r["policy"]],
                capsize=3,
                ms=7,
                label=r["policy"],
            )
        ax.set_xlim(-0.03, 1.03)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("collision rate per episode")
        ax.set_ylabel("success rate")
        n = mine[0]["n"] if mine else 0
        worlds = mine[0]["worlds"] if mine else 0
        ax.set_title(f"{label}\n{n} seeds, {worlds} distinct world(s)", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
        bx = axes[1, j]
        y = np.arange(len(mine))
        ms = np.array([r["compute_ms_p50"] for r in mine], dtype=float)
        p95 = np.array([r["compute_ms_p95"] for r in mine], dtype=float)
        bx.barh(y, np.nan_to_num(ms), color=[color[r["policy"]] for r in mine])
        bx.errorbar(
            np.nan_to_num(ms),
            y,
            xerr=[np.zeros_like(ms), np.nan_to_num(p95 - ms)],
            fmt="none",
            ecolor="k",
            capsize=3,
            lw=1,
        )
        bx.set_yticks(y, [r["policy"] for r in mine])
        bx.invert_yaxis()
        bx.set_xscale("log")
        bx.set_xlabel("compute per step [ms] (median of predict, bar to p95)")
        bx.grid(axis="x", alpha=0.3, which="both")
    fig.suptitle("RL vs MPC: success vs collision (up and left is better) and compute per step")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def record_frame(
    path: str | Path,
    env_id: str,
    policy_name: str = "raltper",
    seed: int = 0,
    step: int = 45,
) -> Path:
    """Save one rendered PNG frame (plan and risk ellipses drawn) after ``step`` steps."""
    import matplotlib.image as mpimg

    env = gym.make(env_id, render_mode="rgb_array")
    policy = build_policy(policy_name, env, None, seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for _ in range(step):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    frame = np.asarray(env.render())
    env.close()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mpimg.imsave(path, frame)
    return path


def record_gif(
    path: str | Path,
    env_id: str = "RaltperLane-v0",
    policy_name: str = "raltper",
    seed: int = 0,
    every: int = 2,
) -> Path:
    """Render one episode of ``policy_name`` (plan and risk ellipses drawn) to a GIF.

    Every ``every``-th step becomes a frame, played at real time. Uses imageio when
    installed (``pip install imageio``), else Pillow (a matplotlib dependency).
    """
    env = gym.make(env_id, render_mode="rgb_array")
    policy = build_policy(policy_name, env, None, seed)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    frames = [np.asarray(env.render())]
    terminated = truncated = False
    k = 0
    start = np.ones(1, dtype=bool)
    while not (terminated or truncated):
        action, _ = policy.predict(obs, None, start, True)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        if k % every == 0 or terminated or truncated:
            frames.append(np.asarray(env.render()))
    dt = float(getattr(env.unwrapped, "dt", 0.1))
    env.close()
    frames += [frames[-1]] * 5  # hold the last frame
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ms = round(1000 * dt * every)
    try:
        import imageio.v3 as iio

        iio.imwrite(path, np.stack(frames), extension=".gif", duration=ms, loop=0)
    except ImportError:
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=ms, loop=0)
    return path


def run_demo(
    out: str | Path = "runs/demo",
    episodes: int = 10,
    workers: int | None = None,
    *,
    progress: Any = None,
    notes: list[str] | None = None,
) -> tuple[list[EvaluationResult], list[Path]]:
    """The study's settings with :data:`DEMO_POLICIES` added (agents where shipped), on
    ``episodes`` seeds (the paper layout once: with the default ``start_jitter`` of 0 it is
    one world whatever the seed), then the study figure (``out/study.png``), a frame of each
    env and a GIF of a lane episode under ``out``; the demo replaces its own earlier output. Returns
    the results and the figure/frame/GIF paths; prints nothing.

    ``progress(label, total)`` returns a per-setting ``callback`` for :func:`evaluate`;
    ``notes`` collects what was skipped and why.
    """
    if int(episodes) < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    policies = list(dict.fromkeys([*DEMO_POLICIES, *STUDY_POLICIES]))
    counts = {label: int(episodes) for label in STUDY_SETTINGS}
    counts["open area, paper layout"] = 1  # one world whatever the seed: once is the story
    results = run_study(out, counts, workers, policies=policies, progress=progress, notes=notes)
    out = Path(out)
    files = [plot_study(results, out / "study.png")]
    files += [
        record_frame(out / env_id / "frame.png", env_id, step=step)
        for env_id, step in (("RaltperLane-v0", 45), ("RaltperOpenArea-v0", 25))
    ]
    files.append(record_gif(out / "RaltperLane-v0" / "raltper_lane.gif"))
    return list(results.values()), files
