"""Terminal tables of a summary (rich), sized for a 100-column terminal.

The per-policy numbers are split over three narrow tables — outcomes, motion and safety,
compute — rather than one wide one that a terminal would wrap. The caller prints them
(:func:`print_summary`); the harness never does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = [
    "calibration_table",
    "console",
    "print_calibration",
    "print_summary",
    "print_sweep",
    "summary_tables",
    "sweep_table",
]

#: width of the console when stdout is not a terminal (logs, CI)
LOG_WIDTH = 100


def console(stderr: bool = False) -> Any:
    """A rich console on stdout (or stderr); :data:`LOG_WIDTH` wide when not a terminal."""
    from rich.console import Console

    c = Console(stderr=stderr)
    return c if c.is_terminal else Console(stderr=stderr, width=LOG_WIDTH)


def _fmt(x: Any, digits: int = 2) -> str:
    if x is None:
        return "-"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def _rate(s: Mapping[str, Any], key: str) -> str:
    lo, hi = s[f"{key}_ci95"]
    return f"{_fmt(s[key])} [{_fmt(lo)}–{_fmt(hi)}]"


def _ms(x: Any) -> str:
    """A time in ms, compact: one decimal below 10 ms, whole milliseconds above (so that a
    slow machine's larger numbers do not widen the table)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "-"
    if not math.isfinite(v):
        return "-"
    return f"{v:.1f}" if abs(v) < 10 else f"{v:.0f}"


def _int(s: Mapping[str, Any], key: str) -> str:
    v = s.get(key)
    return "-" if v is None else str(int(v))


def _table(title: str, columns: tuple[str, ...]) -> Any:
    from rich import box
    from rich.table import Table

    table = Table(title=title, box=box.SIMPLE_HEAD, title_justify="left", pad_edge=False)
    for i, col in enumerate(columns):
        table.add_column(col, justify="left" if i == 0 else "right", no_wrap=True)
    return table


def _summary_of(summary: Any) -> Mapping[str, Any]:
    """``summary`` itself, or the ``summary`` of an :class:`~raltper_eval.EvaluationResult`."""
    inner = getattr(summary, "summary", None)
    return inner if isinstance(inner, Mapping) else summary  # type: ignore[no-any-return]


def summary_tables(summary: Mapping[str, Any], title: str = "") -> list[Any]:
    """The three tables of ``summary`` (the content of ``summary.json``, or the
    :class:`~raltper_eval.EvaluationResult` that :func:`~raltper_eval.evaluate` returns)."""
    summary = _summary_of(summary)
    title = title or str(summary.get("env", ""))
    outcomes = _table(
        f"{title}: outcomes",
        ("policy", "n/worlds", "success [95% CI]", "collision [95% CI]", "offroad", "errors"),
    )
    motion = _table(
        f"{title}: motion and safety",
        ("policy", "time s", "path m", "progress", "clear m", "TTC s", "|jerk|", "jerk>lim"),
    )
    compute = _table(
        f"{title}: compute (ms)",
        ("policy", "solve p50/p95", "predict p50/p95/p99", "max", "fail", "fallb", "misses"),
    )
    for name, s in summary["policies"].items():
        solver = s.get("solve_ms_p50") is not None and math.isfinite(float(s["solve_ms_p50"]))
        outcomes.add_row(
            name,
            f"{s['n']}/{s.get('distinct_worlds', s['n'])}",
            _rate(s, "success_rate"),
            _rate(s, "collision_rate"),
            _fmt(s["offroad_rate"]),
            str(s["errors"]),
        )
        motion.add_row(
            name,
            _fmt(s["mean_time_s"], 1),
            _fmt(s["mean_path_length_m"], 1),
            _fmt(s.get("mean_progress")),
            _fmt(s["min_clearance_m"]),
            _fmt(s.get("min_ttc_s")),
            _fmt(s["mean_abs_jerk"], 1),
            f"{_int(s, 'lon_jerk_violations')}/{_int(s, 'jerk_violations')}",
        )
        compute.add_row(
            name,
            f"{_ms(s['solve_ms_p50'])}/{_ms(s['solve_ms_p95'])}" if solver else "-",
            "/".join(_ms(s.get(f"compute_ms_{q}")) for q in ("p50", "p95", "p99")),
            _ms(s.get("compute_ms_max")),
            str(s["solver_failures"]) if solver else "-",
            str(s["fallbacks"]) if solver else "-",
            _int(s, "deadline_misses") if summary.get("realtime") else "-",
        )
    return [outcomes, motion, compute]


def print_summary(summary: Mapping[str, Any], *, out: Any = None, title: str = "") -> None:
    """Print :func:`summary_tables` of ``summary`` (the content of ``summary.json``, or an
    :class:`~raltper_eval.EvaluationResult`), each once, with the notes below."""
    summary = _summary_of(summary)
    out = out or console()
    for table in summary_tables(summary, title):
        out.print(table)
    for name, s in summary["policies"].items():
        if s.get("note"):
            out.print(f"note: {name}: {s['note']}")
    if summary.get("notes"):
        for note in summary["notes"]:
            out.print(f"note: {note}")


def sweep_table(sweep: Mapping[str, Any]) -> Any:
    """The α sweep (risk / efficiency trade-off) as a rich table."""
    table = _table(
        f"{sweep['env']}: α sweep, {sweep['episodes']} episodes per point",
        ("policy", "bound", "α", "κ", "collision [95% CI]", "success", "time s", "clear m"),
    )
    for name, points in sweep["policies"].items():
        for p in points:
            table.add_row(
                name,
                p["risk_bound"],
                f"{p['alpha']:g}",
                _fmt(p["kappa"]),
                _rate(p, "collision_rate"),
                _fmt(p["success_rate"]),
                _fmt(p["mean_time_s"], 1),
                _fmt(p["mean_min_clearance_m"]),
            )
    return table


def print_sweep(sweep: Mapping[str, Any], *, out: Any = None) -> None:
    """Print :func:`sweep_table`."""
    (out or console()).print(sweep_table(sweep))


def _freq(f: Mapping[str, Any], digits: int = 4) -> str:
    lo, hi = f["ci95"]
    return f"{_fmt(f['rate'], digits)} [{_fmt(lo, digits)}–{_fmt(hi, digits)}]"


def calibration_table(result: Any) -> Any:
    """The calibration of :func:`raltper_eval.calibrate.calibrate` as a rich table."""
    from rich.table import Table

    table = Table(title=f"{result.env_id}: realised risk per chance constraint (95% CI)")
    for col in ("α", "tracker", "bound", "plans", "every constraint", "binding", "episodes hit"):
        table.add_column(col, justify="left" if col in ("tracker", "bound") else "right")
    for c in result.combos:
        table.add_row(
            f"{c['alpha']:g}",
            c["tracker"],
            c["risk_bound"],
            str(c["plans"]),
            _freq(c["event"]),
            _freq(c["active_event"]),
            _freq(c["episode_collision"], 2),
        )
    return table


def print_calibration(result: Any, *, out: Any = None) -> None:
    """Print :func:`calibration_table` (once)."""
    (out or console()).print(calibration_table(result))
