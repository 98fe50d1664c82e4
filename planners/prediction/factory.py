"""Build a tracker by kind: :func:`make_tracker` and the :class:`TrackerConfig` factory.

The option sets list the keyword options each kind accepts, so that an unknown option raises
a ``ValueError`` naming the valid ones instead of a ``TypeError`` deep in a constructor.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from numpy.typing import ArrayLike

from planners.prediction.base import Tracker, _positive
from planners.prediction.ekf import CTRVEKF
from planners.prediction.imm import IMMTracker
from planners.prediction.kf import ConstantVelocityKF
from planners.prediction.ukf import CTRVUKF

TrackerKind = Literal["kf", "ekf", "ukf", "imm"]

_KF_OPTIONS = frozenset(
    {
        "velocity_std",
        "initial_velocity",
        "initial_velocity_std",
        "lateral_reversion",
        "lateral_reference",
    }
)
_POLAR_OPTIONS = frozenset(
    {
        "heading_std",
        "speed_std",
        "yaw_rate_std",
        "initial_heading",
        "initial_speed",
        "initial_yaw_rate",
        "initial_heading_std",
        "initial_speed_std",
        "initial_yaw_rate_std",
    }
)
_OPTIONS: dict[str, frozenset[str]] = {
    "kf": _KF_OPTIONS,
    "ekf": _POLAR_OPTIONS,
    "ukf": _POLAR_OPTIONS | {"sigma_alpha"},
    "imm": _POLAR_OPTIONS | {"transition", "initial_mode_probabilities"},
}
_CLASSES: dict[str, type[Any]] = {
    "kf": ConstantVelocityKF,
    "ekf": CTRVEKF,
    "ukf": CTRVUKF,
    "imm": IMMTracker,
}


def _check_kind_options(kind: str, options: Mapping[str, Any]) -> None:
    kinds = get_args(TrackerKind)
    if kind not in kinds:
        raise ValueError(f"kind must be one of {list(kinds)}, got {kind!r}")
    unknown = sorted(set(options) - _OPTIONS[kind])
    if unknown:
        raise ValueError(
            f"unknown option(s) {unknown} for tracker kind {kind!r}; "
            f"valid options: {sorted(_OPTIONS[kind])}"
        )


def make_tracker(
    kind: TrackerKind,
    measurement: ArrayLike,
    dt: float,
    measurement_std: float,
    process_std: float,
    **kw: Any,
) -> Tracker:
    """Build a tracker initialised at ``measurement`` ``(2,)`` (m).

    Args:
        kind: ``"kf"`` (:class:`ConstantVelocityKF`), ``"ekf"`` (:class:`CTRVEKF`),
            ``"ukf"`` (:class:`CTRVUKF`) or ``"imm"`` (:class:`IMMTracker`).
        measurement: first measured centre (m).
        dt: filter step (s).
        measurement_std: measurement noise per coordinate (m).
        process_std: position random walk per step (m).
        **kw: keyword options of that class; an unknown one raises ``ValueError`` naming the
            valid ones.
    """
    _check_kind_options(kind, kw)
    tracker: Tracker = _CLASSES[kind](dt, measurement_std, process_std, measurement, **kw)
    return tracker


@dataclass(frozen=True)
class TrackerConfig:
    """Settings for :func:`make_tracker`; calling the config builds a tracker, so an instance
    is a ``factory`` for :class:`MultiObstacleTracker`.

    Attributes:
        kind: tracker kind, ``"kf" | "ekf" | "ukf" | "imm"``.
        dt: filter step (s).
        measurement_std: measurement noise per coordinate (m).
        process_std: position random walk per step (m).
        options: class-specific keyword options (see the tracker classes).
    """

    kind: TrackerKind = "kf"
    dt: float = 0.1
    measurement_std: float = 0.1
    process_std: float = 0.05
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_kind_options(self.kind, self.options)
        _positive("dt", self.dt)
        _positive("measurement_std", self.measurement_std)
        _positive("process_std", self.process_std)

    def make(self, measurement: ArrayLike) -> Tracker:
        """A new tracker initialised at ``measurement`` ``(2,)`` (m)."""
        return make_tracker(
            self.kind,
            measurement,
            self.dt,
            self.measurement_std,
            self.process_std,
            **dict(self.options),
        )

    def __call__(self, measurement: ArrayLike) -> Tracker:
        return self.make(measurement)
