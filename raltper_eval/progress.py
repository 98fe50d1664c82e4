"""Progress of a long command on stderr: one class for ``evaluate``, ``bench``, ``train`` (and
any later command with countable steps, e.g. a calibration sweep).

On a terminal it is a rich bar, redrawn on each step (no refresh thread, so that a process
pool may fork while it is shown); in a log (stderr not a terminal) it is a line per step,
thinned to about one in twenty and at least one per ``LOG_EVERY_S`` seconds for long jobs.

    with Progress("bench", total=2) as bar:
        for name in names:
            run(name)
            bar.advance(text=name)

A :class:`Progress` is also a ready ``callback`` for :func:`raltper_eval.evaluate`
(``callback(done, total, row)``).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from typing import IO, Any

__all__ = ["Progress"]

#: in a log, a progress line at least this often (s) while steps finish
LOG_EVERY_S = 30.0


class Progress:
    """A progress display for ``total`` steps, labelled ``description``."""

    def __init__(
        self,
        description: str,
        total: int,
        *,
        enabled: bool = True,
        stream: IO[str] | None = None,
        terminal: bool | None = None,
    ) -> None:
        self.description = description
        self.total = int(total)
        self.done = 0
        self.enabled = enabled
        self._stream = stream if stream is not None else sys.stderr
        is_tty = bool(getattr(self._stream, "isatty", lambda: False)())
        self._terminal = is_tty if terminal is None else terminal
        self._bar: Any = None
        self._job: Any = None
        self._t0 = time.perf_counter()
        self._last_line = -math.inf
        self._every = max(1, self.total // 20)

    def __enter__(self) -> Progress:
        self._t0 = time.perf_counter()
        if self.enabled and self._terminal:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=Console(file=self._stream),
                auto_refresh=False,
            )
            self._bar.start()
            self._job = self._bar.add_task(self.description, total=self.total)
            self._bar.refresh()
        return self

    def advance(self, n: int = 1, text: str | None = None) -> None:
        """``n`` more steps done; ``text`` says which."""
        self.done += n
        if not self.enabled:
            return
        label = f"{self.description}: {text}" if text else self.description
        if self._bar is not None:
            self._bar.update(self._job, advance=n, description=label)
            self._bar.refresh()
            return
        now = time.perf_counter()
        last = self.done >= self.total
        if last or self.done % self._every == 0 or now - self._last_line >= LOG_EVERY_S:
            self._last_line = now
            elapsed = now - self._t0
            print(f"[{self.done}/{self.total}] {label} ({elapsed:.0f} s)", file=self._stream)
            self._stream.flush()

    def __call__(self, done: int, total: int, row: Mapping[str, Any]) -> None:
        """The ``callback`` of :func:`raltper_eval.evaluate`."""
        if total != self.total:
            self.total = total
            self._every = max(1, total // 20)
            if self._bar is not None:
                self._bar.update(self._job, total=total)
        self.advance(done - self.done, text=f"{row.get('policy')} seed {row.get('seed')}")

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
