"""Plots of a run (matplotlib, Agg): what :func:`~raltper_eval.evaluate` saves with ``plots``.

``trajectories.png`` (every policy on the map of one seed), ``clearance.png`` (clearance over
time), ``time_to_goal.png`` (box plots), ``solve_ms.png`` (solve-time histogram of the MPC
policies) and, for an α sweep, ``sweep_collision.png``, ``sweep_time.png`` and
``sweep_tradeoff.png``. They draw rows that carry a ``trajectory``: :func:`evaluate` keeps
those of the first ``PLOTTED_SEEDS`` seeds and the plot seed; rows read back from a file have
none, so a resumed run plots the episodes it ran.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from raltper_eval.rollout import make_env

__all__ = ["save_plots"]


def _finite(values: Sequence[Any]) -> np.ndarray:
    a = np.array([float(v) for v in values], dtype=float)
    return a[np.isfinite(a)]


_CLEARANCE_TOP_M = 5.0  # the clearance plot shows 0..5 m: the close calls, not the open road


def _colors(names: Sequence[str]) -> dict[str, Any]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {n: cmap(i % 10) for i, n in enumerate(names)}


def save_plots(
    out: Path,
    env_id: str,
    rows: Sequence[Mapping[str, Any]],
    plot_seed: int,
    env_config: Mapping[str, Any] | None = None,
    sweep: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Save ``trajectories.png`` (every policy on the map of ``plot_seed``),
    ``clearance.png`` (clearance over time), ``time_to_goal.png`` (box plots) and
    ``solve_ms.png`` (solve-time histogram of the MPC policies); plus ``sweep_*.png``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from raltper_gym.rendering import draw_scenario

    names = list(dict.fromkeys(str(r["policy"]) for r in rows))
    colors = _colors(names)
    files: list[Path] = []
    traj_rows = [r for r in rows if "trajectory" in r]

    # trajectories on the map of the plot seed
    env = make_env(env_id, env_config)
    env.reset(seed=plot_seed)
    scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
    env.close()
    xmin, xmax, ymin, ymax = scenario.bounds
    elongated = (xmax - xmin) > 4 * (ymax - ymin)  # a lane: stretch y to show the swerves
    width = 12.0
    height = 4.0 if elongated else float(np.clip(width * (ymax - ymin) / (xmax - xmin), 3, 9))
    fig, ax = plt.subplots(figsize=(width, height + 1.0), layout="constrained")
    draw_scenario(ax, scenario)
    seed_rows = [r for r in traj_rows if int(r["seed"]) == plot_seed]
    radii = [float(p.radius) for p in scenario.pedestrians]
    for r in seed_rows:
        tr = r["trajectory"]
        xy = tr["poses"]
        name = str(r["policy"])
        ax.plot(xy[:, 0], xy[:, 1], color=colors[name], lw=1.8, label=name)
        if len(xy) and xy.shape[1] >= 3:  # the footprint where the episode ended
            end = scenario.footprint.transformed(xy[-1, :3]).vertices
            ax.fill(end[:, 0], end[:, 1], facecolor="none", edgecolor=colors[name], lw=1.0)
        if r["collision"] or r["offroad"] or r["status"] != "ok":
            ax.plot(xy[-1, 0], xy[-1, 1], "x", color=colors[name], ms=10, mew=2.5)
        obst = tr["obstacles"]
        if r["collision"] and obst.ndim == 3 and obst.shape[0]:  # who was hit, and where
            for j, p in enumerate(obst[-1]):
                if j < len(radii):
                    ax.add_patch(Circle(tuple(p), radii[j], fill=False, ec=colors[name], lw=1.0))
    longest = max(seed_rows, key=lambda r: len(r["trajectory"]["obstacles"]), default=None)
    if longest is not None:
        obst = longest["trajectory"]["obstacles"]
        if obst.ndim == 3 and obst.shape[0] and obst.shape[1]:
            for j in range(obst.shape[1]):
                ax.plot(
                    obst[:, j, 0],
                    obst[:, j, 1],
                    ":",
                    color="#8c564b",
                    lw=1.5,
                    label="pedestrian (true)" if j == 0 else None,
                )
    ax.plot(*np.asarray(scenario.start)[:2], "o", color="k", ms=6)
    ax.set_xlim(xmin - 0.5, xmax + 0.5)
    ax.set_ylim(ymin - 0.5, ymax + 0.5)
    if not elongated:
        ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]" + (" (stretched)" if elongated else ""))
    ax.set_title(
        f"{env_id}, seed {plot_seed}: trajectories and final footprints "
        "(x = collision / off-road / error)"
    )
    if ax.get_legend_handles_labels()[0]:
        fig.legend(loc="outside lower center", fontsize=8, ncols=min(len(names) + 1, 7))
    files.append(_save(fig, out / "trajectories.png"))

    # clearance over time: every episode thin, the plot seed thick
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for r in traj_rows:
        tr = r["trajectory"]
        c = np.where(np.isfinite(tr["clearance"]), tr["clearance"], np.nan)
        bold = int(r["seed"]) == plot_seed
        ax.plot(
            tr["time"],
            c,
            color=colors[str(r["policy"])],
            lw=2.0 if bold else 0.6,
            alpha=1.0 if bold else 0.35,
            label=str(r["policy"]) if bold else None,
        )
    ax.axhline(0.0, color="k", lw=0.8)
    top = max((np.nanmax(_finite(list(r["trajectory"]["clearance"])), initial=0.0)
               for r in traj_rows), default=1.0)  # fmt: skip
    clipped = top > _CLEARANCE_TOP_M
    ax.set_ylim(-0.05, _CLEARANCE_TOP_M if clipped else max(top, 0.1) * 1.05)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("clearance [m]" + (f" (clipped at {_CLEARANCE_TOP_M:g} m)" if clipped else ""))
    ax.set_title(f"{env_id}: true clearance to the nearest obstacle (bold: seed {plot_seed})")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "clearance.png"))

    # time to goal: box plots over the successful episodes
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(names) + 2), 4.5))
    data = [
        _finite([r["time_to_goal_s"] for r in rows if r["policy"] == n and r["success"]])
        for n in names
    ]
    ax.boxplot([d if d.size else [math.nan] for d in data], tick_labels=names)
    for i, d in enumerate(data, start=1):
        n_all = sum(1 for r in rows if r["policy"] == names[i - 1])
        ax.annotate(
            f"{d.size}/{n_all}",
            (i, 0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 4),
            textcoords="offset points",
            ha="center",
            fontsize=8,
        )
    ax.set_ylabel("time to goal [s]")
    ax.set_title(f"{env_id}: time to goal (successful episodes / all)")
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right")
    fig.tight_layout()
    files.append(_save(fig, out / "time_to_goal.png"))

    # solve-time histogram of the MPC policies
    solve = {
        n: np.concatenate([r["trajectory"]["solve_ms"] for r in traj_rows if r["policy"] == n])
        for n in names
        if any(r["policy"] == n and r["trajectory"]["solve_ms"].size for r in traj_rows)
    }
    if solve:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        allv = _finite(list(np.concatenate(list(solve.values()))))
        allv = allv[allv > 0]
        lo, hi = (max(allv.min(), 1e-2), allv.max()) if allv.size else (0.1, 100.0)
        bins = np.geomspace(lo, max(hi, lo * 1.01), 40).tolist()
        for n, v in solve.items():
            ax.hist(
                v[np.isfinite(v)],
                bins=bins,
                histtype="step",
                lw=1.5,
                color=colors[n],
                label=f"{n} (p50 {np.nanmedian(v):.1f} ms)",
            )
        ax.set_xscale("log")
        ax.set_xlabel("NMPC solve time [ms]")
        ax.set_ylabel("solves")
        ax.set_title(f"{env_id}: solve times, every control step")
        _legend(ax, fontsize=8)
        fig.tight_layout()
        files.append(_save(fig, out / "solve_ms.png"))

    if sweep is not None:
        files += _plot_sweep(out, sweep)
    plt.close("all")
    return files


def _legend(ax: Any, **kw: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_sweep(out: Path, sweep: Mapping[str, Any]) -> list[Path]:
    import matplotlib.pyplot as plt

    colors = _colors(list(sweep["policies"]))
    files = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, pts in sweep["policies"].items():
        a = np.array([p["alpha"] for p in pts])
        rate = np.array([p["collision_rate"] for p in pts])
        ci = np.array([p["collision_rate_ci95"] for p in pts]).reshape(-1, 2)
        yerr = np.vstack([rate - ci[:, 0], ci[:, 1] - rate])
        ax.errorbar(a, rate, yerr=yerr, marker="o", capsize=3, color=colors[name], label=name)
    ax.set_xscale("log")
    ax.set_xlabel("α (acceptable collision probability)")
    ax.set_ylabel("empirical collision rate per episode")
    ax.set_title(f"{sweep['env']}: collision rate vs α (95 % Clopper–Pearson)")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "sweep_collision.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, pts in sweep["policies"].items():
        a = np.array([p["alpha"] for p in pts])
        t = np.array([p["mean_time_s"] for p in pts], dtype=float)
        s = np.array([p["std_time_s"] for p in pts], dtype=float)
        ax.errorbar(a, t, yerr=s, marker="o", capsize=3, color=colors[name], label=name)
    ax.set_xscale("log")
    ax.set_xlabel("α (acceptable collision probability)")
    ax.set_ylabel("time to goal [s] (mean ± std, successes)")
    ax.set_title(f"{sweep['env']}: time to goal vs α")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "sweep_time.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, pts in sweep["policies"].items():
        t = np.array([p["mean_time_s"] for p in pts], dtype=float)
        rate = np.array([p["collision_rate"] for p in pts])
        ax.plot(t, rate, "-o", color=colors[name], label=name)
        for p, x, y in zip(pts, t, rate, strict=True):
            if np.isfinite(x):
                ax.annotate(
                    f"α={p['alpha']:g}",
                    (x, y),
                    xytext=(4, 4),
                    textcoords="offset points",
                    fontsize=7,
                )
    ax.set_xlabel("time to goal [s]")
    ax.set_ylabel("collision rate")
    ax.set_title(f"{sweep['env']}: risk / efficiency trade-off")
    _legend(ax, fontsize=8)
    fig.tight_layout()
    files.append(_save(fig, out / "sweep_tradeoff.png"))
    return files
