"""``raltper bench``: run the speed benchmarks of the source checkout.

``benchmarks/env_speed.py`` and ``benchmarks/nmpc_speed.py`` (they live in the source
checkout, not in the wheel; a missing one is skipped with a note). Each benchmark's ``main``
prints its own markdown table; :func:`run_bench` captures that text (and still shows it on
stdout) and, with ``out``, saves it as ``out/<name>.md``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import inspect
import io
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

__all__ = ["BENCHMARKS", "BENCHMARK_DIR", "BenchResult", "run_bench"]

#: where ``raltper bench`` looks for the benchmark scripts (source checkout)
BENCHMARK_DIR = Path(__file__).resolve().parents[1] / "benchmarks"
#: the benchmarks ``raltper bench`` runs, in order
BENCHMARKS = ("env_speed", "nmpc_speed")


@dataclass
class BenchResult:
    """One benchmark: its name, what it printed (or why it was skipped), where it was saved."""

    name: str
    output: str
    skipped: str | None = None
    saved: Path | None = None


class _Tee(io.TextIOBase):
    def __init__(self, *streams: IO[str]) -> None:
        self._streams = streams

    def write(self, s: str) -> int:
        for st in self._streams:
            st.write(s)
        return len(s)

    def flush(self) -> None:
        for st in self._streams:
            st.flush()


def _load_main(path: Path, name: str) -> tuple[Callable[..., object] | None, str | None]:
    if not path.exists():
        return None, f"{path} not found (benchmarks ship with the source checkout); skipped"
    spec = importlib.util.spec_from_file_location(f"raltper_benchmark_{name}", path)
    if spec is None or spec.loader is None:
        return None, f"cannot import {path}; skipped"
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    main = getattr(module, "main", None)
    if not callable(main):
        return None, f"{path} has no main(); skipped"
    return main, None


def run_bench(
    out: str | Path | None = None,
    names: Sequence[str] = BENCHMARKS,
    *,
    echo: bool = True,
    step: Callable[[str], None] | None = None,
) -> list[BenchResult]:
    """Run the benchmarks ``names`` from :data:`BENCHMARK_DIR`; one :class:`BenchResult` each.

    ``echo`` also writes each benchmark's output to stdout as it runs; ``step(name)`` is
    called after each one (a progress display).
    """
    out_dir = Path(out) if out is not None else None
    if out_dir is not None:
        from raltper_eval.records import check_out_folder

        check_out_folder(out_dir)  # a file or an unwritable path: one line, before any run
    results = []
    for name in names:
        main, why = _load_main(BENCHMARK_DIR / f"{name}.py", name)
        if main is None:
            results.append(BenchResult(name, "", skipped=why))
        else:
            buf = io.StringIO()
            target = _Tee(sys.stdout, buf) if echo else buf
            with contextlib.redirect_stdout(target):  # type: ignore[type-var]
                if inspect.signature(main).parameters:
                    main([])
                else:
                    main()
            saved = None
            if out_dir is not None:
                saved = out_dir / f"{name}.md"
                saved.write_text(buf.getvalue())
            results.append(BenchResult(name, buf.getvalue(), saved=saved))
        if step is not None:
            step(name)
    return results
