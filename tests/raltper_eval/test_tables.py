"""The terminal tables fit a 100-column terminal, each printed once."""

from __future__ import annotations

from typing import Any

from rich.console import Console

from raltper_eval import evaluate, print_summary, read_manifest


def test_tables_fit_100_columns_without_wrapping_a_row() -> None:
    res = evaluate(
        "RaltperLane-v0", ["raltper", "raltper-halfspace", "random"], episodes=1,
        backend="serial", alpha_values=[0.05, 0.2], env_config={"max_steps": 3}, plots=False,
    )  # fmt: skip
    console = Console(width=100, record=True, color_system=None)
    print_summary(res.summary, out=console, title="RaltperLane-v0: 1 episode")
    text = console.export_text()
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    labels = list(res.summary["policies"])
    assert "raltper-halfspace@alpha=0.05" in labels
    for title in ("outcomes", "motion and safety", "compute (ms)"):
        assert sum(title in line for line in lines) == 1  # each table once
    for label in labels:  # one line per policy and table: no cell was wrapped
        assert sum(line.lstrip().startswith(label + " ") for line in lines) == 3, label
    assert "0.00 [0.00–0.97]" in text  # a rate with its interval on one line


def test_slow_machine_numbers_do_not_widen_the_tables() -> None:
    """Compute times of a loaded machine (thousands of ms) keep every row on one line."""
    from raltper_eval.summary import summarize

    res = evaluate(
        "RaltperLane-v0", ["raltper-halfspace"], episodes=1, backend="serial",
        alpha_values=[0.05], env_config={"max_steps": 3}, plots=False,
    )  # fmt: skip
    summary = dict(res.summary)
    policies = summarize(res.rows)
    for s in policies.values():
        for key in ("solve_ms_p50", "solve_ms_p95", "compute_ms_p50", "compute_ms_p95"):
            s[key] = 12345.678
        s["compute_ms_p99"] = s["compute_ms_max"] = 98765.4
    summary["policies"] = policies
    console = Console(width=100, record=True, color_system=None)
    print_summary(summary, out=console, title="RaltperLane-v0")
    lines = console.export_text().splitlines()
    assert max(len(line) for line in lines) <= 100
    for label in policies:
        assert sum(line.lstrip().startswith(label + " ") for line in lines) == 3, label


def test_the_tables_draw_an_evaluation_result(tmp_path: Any) -> None:
    """docs/api.md: "`raltper_eval.tables` and `raltper_eval.plots` draw it" (the
    EvaluationResult): print_summary(result) raised AttributeError ('EvaluationResult' object
    has no attribute 'get'); it prints what print_summary(result.summary) prints. The run's
    manifest reads back from the folder's path given as text, as read_episodes takes it."""
    res = evaluate(
        "RaltperLane-v0", ["random"], episodes=1, backend="serial",
        env_config={"max_steps": 3}, plots=False, out=tmp_path / "run",
    )  # fmt: skip
    texts = []
    for arg in (res, res.summary):
        console = Console(width=100, record=True, color_system=None)
        print_summary(arg, out=console)
        texts.append(console.export_text())
    assert texts[0] == texts[1] and "random" in texts[0]
    manifest = read_manifest(str(tmp_path / "run"))
    assert manifest is not None and manifest["seeds"] == [0]
