"""Compute-aware (``realtime``) evaluation: how long a policy takes, and when its action lands.

The timing semantics, in simulation steps of ``dt`` (what
:func:`raltper_eval.rollout.run_episode` does with ``realtime``):

* the policy is asked at step ``t`` with the observation of step ``t`` and charged ``c``
  milliseconds (``measured``: the wall time of ``predict``; ``fixed:MS``: ``MS``;
  ``per-iteration:MS``: ``MS`` × ``last_info["iterations"]``, 0 for a policy that reports no
  iterations);
* its action takes effect after ``d = ceil(c / dt)`` steps: it is applied on steps
  ``t + d, t + d + 1, …`` until the next action lands (``d = 0``, i.e. ``c = 0``, applies it
  at once, as without ``realtime``; any ``0 < c <= dt`` gives one step of latency);
* meanwhile the previously applied action is held (before the first action lands: the zero
  action, clipped into the action space), and the policy is not asked again until its
  result has landed: it is next asked at step ``t + d`` with that step's observation;
* a call with ``c > dt`` (``d >= 2``) is a deadline miss (column ``deadline_misses``).

A policy that assumes one call per control period (e.g. a tracker that predicts ``dt`` ahead)
sees the gaps a slow call leaves: that is the effect this mode measures. ``fixed`` and
``per-iteration`` keep the results reproducible; ``measured`` makes them depend on the machine.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["ComputeModel", "latency_steps"]


@dataclass(frozen=True)
class ComputeModel:
    """How long a ``predict`` call takes in compute-aware (``realtime``) mode.

    ``kind``: ``"measured"`` (the wall time of ``predict``), ``"fixed"`` (``ms`` per call) or
    ``"per-iteration"`` (``ms`` per solver iteration, ``last_info["iterations"]``).
    """

    kind: str = "measured"
    ms: float = 0.0  #: milliseconds per call (fixed) or per iteration (per-iteration)

    KINDS = ("measured", "fixed", "per-iteration")

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise ValueError(
                f"--compute-model must be measured, fixed:MS or per-iteration:MS, got {self.kind!r}"
            )
        if not (math.isfinite(self.ms) and self.ms >= 0):
            raise ValueError(f"--compute-model milliseconds must be >= 0, got {self.ms!r}")

    @classmethod
    def parse(cls, text: str | ComputeModel) -> ComputeModel:
        """``"measured"``, ``"fixed:5"`` or ``"per-iteration:0.4"`` (milliseconds)."""
        if isinstance(text, ComputeModel):
            return text
        kind, sep, ms = str(text).strip().partition(":")
        if kind == "measured" and not sep:
            return cls("measured")
        if kind in ("fixed", "per-iteration") and sep:
            try:
                return cls(kind, float(ms))
            except ValueError as err:
                if "compute-model" in str(err):
                    raise
        raise ValueError(
            f"--compute-model takes measured, fixed:MS or per-iteration:MS (milliseconds, "
            f"e.g. fixed:40), got {text!r}"
        )

    def __str__(self) -> str:
        return self.kind if self.kind == "measured" else f"{self.kind}:{self.ms:g}"

    @property
    def deterministic(self) -> bool:
        """Whether the charge depends on the task alone (not on the machine)."""
        return self.kind != "measured"

    def charge_ms(self, wall_ms: float, info: Mapping[str, Any]) -> float:
        """The compute time (ms) charged for one call that took ``wall_ms``."""
        if self.kind == "measured":
            return float(wall_ms)
        if self.kind == "fixed":
            return self.ms
        iterations = info.get("iterations")
        return self.ms * max(0, int(iterations)) if iterations is not None else 0.0


def latency_steps(compute_ms: float, dt_s: float) -> int:
    """``ceil(compute_ms / dt)``: steps until an action computed in ``compute_ms`` lands."""
    ratio = float(compute_ms) / (1000.0 * float(dt_s))
    return max(0, math.ceil(ratio - 1e-9))
