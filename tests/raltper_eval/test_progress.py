"""The progress display: lines in a log (thinned), a bar on a terminal, and the evaluate
callback form."""

from __future__ import annotations

import io

from raltper_eval.progress import Progress


def test_log_lines_are_the_first_and_every_twentieth() -> None:
    out = io.StringIO()
    with Progress("sweep", total=100, stream=out, terminal=False) as bar:
        for k in range(100):
            bar.advance(text=f"seed {k}")
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 + 20  # the first step (it started), then every 5th of 100
    assert lines[0].startswith("[1/100] sweep: seed 0") and lines[1].startswith("[5/100]")
    assert lines[-1].startswith("[100/100] sweep: seed 99")


def test_callback_form_and_a_bar_on_a_terminal() -> None:
    out = io.StringIO()
    with Progress("lane", total=0, stream=out, terminal=True) as bar:
        for done in (1, 2, 3):
            bar(done, 3, {"policy": "raltper", "seed": done})
    assert bar.done == 3 and bar.total == 3
    assert "3/3" in out.getvalue() and "raltper seed 3" in out.getvalue()


def test_disabled_prints_nothing() -> None:
    out = io.StringIO()
    with Progress("quiet", total=2, stream=out, enabled=False) as bar:
        bar.advance()
        bar.advance()
    assert out.getvalue() == "" and bar.done == 2
