"""Safety nets of the planner loop: exact checks, the braking contingency, the progress watchdog.

* :class:`SafetyCheck` checks a state sequence with the exact geometry of
  :mod:`raltper_gym.geometry` against the same constraints the NLP imposes — every footprint
  corner in the drivable area, ``static_margin`` to the static obstacles, and ``d_min`` to each
  dynamic obstacle's κ-risk region (the κ-ellipse of a walker, the κ-σ-inflated rectangle of
  a car) at the matching prediction step.
* :func:`continuation` / :func:`braking` build the contingencies (docs/math.md 8): a plan's
  remaining controls followed by braking, or braking at once (the stopping control of the
  vehicle model, held); the planner keeps a plan only if one of them, from the plan's next
  state, passes the check over the contingency horizon (fail-safe planning), and keeps it
  as :class:`Contingency` to run when a later solve fails.
* :class:`ProgressWatchdog` notices when the ego makes no progress towards the goal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from planners.nmpc import EllipseSlot, PolygonSlot
from planners.raltper.tracking import CycleObstacles
from raltper_gym.dynamics import VehicleModel
from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, distance
from raltper_gym.scenarios import Scenario

__all__ = [
    "CheckResult",
    "Contingency",
    "ProgressWatchdog",
    "SafetyCheck",
    "braking",
    "continuation",
]

_TOL = 1e-3  # m, slack of the exact check against the NLP's own tolerance
_AREA_TOL = 1e-6  # m, the envs' tolerance for a footprint corner outside the drivable area
_FAR = 1.0  # m: a pair whose bounding circles leave this margin gets no exact distance


@dataclass(frozen=True)
class CheckResult:
    """The outcome of :meth:`SafetyCheck.check`: whether every step passed, and the first
    step that did not (1-based, as plan steps), with the worst margin seen (m, < 0 fails).

    ``first_hard_violation`` is the first step that leaves the drivable area or comes closer
    than ``static_margin`` to a static obstacle (certain failures, unlike the probabilistic
    risk regions of the dynamic obstacles)."""

    ok: bool
    first_violation: int | None
    worst_margin: float
    first_hard_violation: int | None = None


class SafetyCheck:
    """The exact-geometry check of state sequences for one scenario and footprint."""

    def __init__(
        self,
        scenario: Scenario,
        footprint: Polygon | Disk,
        static_margin: float,
        drivable_margin: float = 0.0,
    ) -> None:
        self.scenario = scenario
        self.footprint = footprint
        self.static_margin = float(static_margin)
        self.drivable_margin = float(drivable_margin)
        self._static: list[Shape] = list(scenario.static_obstacles)
        # bounding circles (centre, radius) of the static obstacles and of the footprint: a
        # pair whose circles are far apart needs no exact distance (docs/math.md 8)
        self._static_circles = [_circle(shape) for shape in self._static]
        #: how far the footprint reaches from the reference point (m)
        self.reach = (
            float(footprint.radius)
            if isinstance(footprint, Disk)
            else float(np.max(np.hypot(*np.asarray(footprint.vertices).T)))
        )

    def _body(self, pose: np.ndarray) -> tuple[Polygon | Disk, np.ndarray, float]:
        body = self.footprint
        if isinstance(body, Disk):
            return Disk(pose[:2], body.radius), np.atleast_2d(pose[:2]), body.radius
        ego = body.transformed(pose)
        return ego, ego.vertices, 0.0

    def check(
        self,
        states: np.ndarray,
        obstacles: CycleObstacles | None,
        *,
        long: bool = False,
        stop_early: bool = False,
    ) -> CheckResult:
        """Check ``states[k]`` as plan step ``k + 1`` (k = 0 …) against the cycle's obstacles.

        ``long=False`` uses the horizon slots (the NLP's own constraints); ``long=True`` the
        contingency-horizon predictions and the stop hypotheses (``CycleObstacles.stopped``).
        Steps beyond the predictions use their last step. ``stop_early`` returns at the first
        violating step (its margin is then the worst one seen so far).
        """
        area = self.scenario.drivable
        worst = np.inf
        first: int | None = None
        dynamic: Sequence[EllipseSlot | PolygonSlot] = ()
        if obstacles is not None:
            dynamic = (
                [*(slot for slot, _ in obstacles.long), *obstacles.stopped]
                if long
                else [s for s in obstacles.slots if s is not None]
            )
        radii = [_car_radius(slot) if isinstance(slot, PolygonSlot) else 0.0 for slot in dynamic]
        hard: int | None = None
        for k, x in enumerate(np.asarray(states, dtype=float)):
            ego, corners, inner = self._body(x[:3])
            # the drivable area is checked to the env's own tolerance (1e-6 m), not _TOL: a
            # corner 1 mm outside already ends an episode
            margins = [float(np.min(area.b - inner - corners @ area.A.T)) - _TOL + _AREA_TOL]
            for shape, (c, r) in zip(self._static, self._static_circles, strict=True):
                lower = float(np.hypot(x[0] - c[0], x[1] - c[1])) - r - self.reach
                if lower - self.static_margin > _FAR:
                    margins.append(lower - self.static_margin)  # a lower bound, far from 0
                else:
                    margins.append(distance(ego, shape) - self.static_margin)
            if hard is None and min(margins) < -_TOL:
                hard = k + 1
            margins += [
                _dynamic_margin(ego, slot, k, x, self.reach, radius)
                for slot, radius in zip(dynamic, radii, strict=True)
            ]
            m = min(margins)
            worst = min(worst, m)
            if m < -_TOL and first is None:
                first = k + 1
                if stop_early:
                    break
        return CheckResult(first is None, first, float(worst), hard)

    def first_contact(self, states: np.ndarray, obstacles: CycleObstacles | None) -> int | None:
        """The first plan step (1-based, ``states[k]`` as step ``k + 1``) at which the
        footprint comes closer than ``d_min`` to a dynamic obstacle's predicted mean (the
        walker's disk, the car's rectangle at its mean centre: the risk regions at κ = 0,
        contingency-horizon predictions), or None."""
        if obstacles is None or not obstacles.long:
            return None
        means = [replace(slot, kappa=0.0) for slot, _ in obstacles.long]
        radii = [_car_radius(slot) if isinstance(slot, PolygonSlot) else 0.0 for slot in means]
        for k, x in enumerate(np.asarray(states, dtype=float)):
            ego, _, _ = self._body(x[:3])
            for slot, radius in zip(means, radii, strict=True):
                if _dynamic_margin(ego, slot, k, x, self.reach, radius) < -_TOL:
                    return k + 1
        return None


def _circle(shape: Shape) -> tuple[np.ndarray, float]:
    """A bounding circle ``(centre, radius)`` of a shape (m)."""
    if isinstance(shape, Disk):
        return np.asarray(shape.center, float), float(shape.radius)
    if isinstance(shape, Ellipse):
        return np.asarray(shape.center, float), float(np.max(shape.semi_axes))
    c = np.asarray(shape.centroid, float)
    return c, float(shape.circumradius(c))


def _car_radius(slot: PolygonSlot) -> float:
    """A bound (m) on how far a car's κ-σ-inflated rectangle reaches from its mean centre,
    over every prediction row."""
    body = Polygon.from_halfspaces(slot.A, slot.b)
    grow = slot.kappa * np.sqrt(np.einsum("ij,kjl,il->ki", slot.A, slot.covs, slot.A))
    return float(body.circumradius(np.zeros(2))) + float(np.max(grow, initial=0.0)) * math.sqrt(2)


def _dynamic_margin(
    ego: Polygon | Disk,
    slot: EllipseSlot | PolygonSlot,
    k: int,
    x: np.ndarray,
    reach: float,
    car_radius: float = 0.0,
) -> float:
    """Distance (m) from the ego to the slot's κ-risk region at prediction row ``k``, minus
    its d_min (a lower bound from bounding circles when that is already far from 0)."""
    if isinstance(slot, EllipseSlot):
        kk = min(k, len(slot.means) - 1)
        S = slot.kappa**2 * slot.covs[kk] + 1e-9 * np.eye(2)
        m = slot.means[kk]
        radius = float(np.sqrt(np.max(np.linalg.eigvalsh(S))))
        lower = float(np.hypot(x[0] - m[0], x[1] - m[1])) - radius - reach - slot.d_min
        if lower > _FAR:
            return lower
        return distance(ego, Ellipse(m, S)) - slot.d_min
    kk = min(k, len(slot.centers) - 1)
    c = slot.centers[kk]
    lower = float(np.hypot(x[0] - c[0], x[1] - c[1])) - car_radius - reach - slot.d_min
    if lower > _FAR:
        return lower
    # the car at its mean, each face pushed out by its κ-σ risk margin (docs/math.md 3)
    grow = slot.kappa * np.sqrt(np.einsum("ij,jk,ik->i", slot.A, slot.covs[kk], slot.A))
    car = Polygon.from_halfspaces(slot.A, slot.b + slot.A @ c + grow)
    return distance(ego, car) - slot.d_min


def braking(model: VehicleModel, x: np.ndarray, steps: int, dt: float) -> tuple[np.ndarray, ...]:
    """The braking manoeuvre from ``x``: ``steps`` states after ``x`` and their controls.

    Each step applies :meth:`VehicleModel.stopping_control` (a differential drive stops at
    once; a bicycle brakes as hard as its bounds allow, steering straight, then holds).
    """
    return continuation(model, x, np.zeros((0, model.nu)), steps, dt)


def continuation(
    model: VehicleModel, x: np.ndarray, head: np.ndarray, steps: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` states after ``x`` under the controls ``head`` (clipped to the bounds), then
    braking (:meth:`VehicleModel.stopping_control`) to fill the remaining steps; and the
    controls applied."""
    states = np.zeros((steps, model.nx))
    controls = np.zeros((steps, model.nu))
    s = np.asarray(x, dtype=float)
    head = np.asarray(head, dtype=float).reshape(-1, model.nu)
    for k in range(steps):
        u = model.clip_control(head[k]) if k < len(head) else model.stopping_control(s, dt)
        s = model.step(s, u, dt)
        states[k], controls[k] = s, u
    return states, controls


@dataclass(frozen=True)
class Contingency:
    """A continuation kept to fall back on (docs/math.md 8).

    ``controls`` are applied from the *next* control cycle on (the previous plan's remaining
    controls, then braking; or braking; or the plan's controls, then holding its last one; or
    backing off straight, then braking; or an evasive speed and yaw rate held, then
    braking); ``kind`` says which (``"plan"``, ``"brake"``, ``"hold"``, ``"retreat"`` or
    ``"escape"``);
    ``states`` are where they lead from the state they were checked from; ``verified`` whether
    they passed :meth:`SafetyCheck.check` against that cycle's predictions.
    """

    kind: str
    states: np.ndarray
    controls: np.ndarray
    verified: bool


class ProgressWatchdog:
    """Counts a stall when the distance to the goal shrank by less than ``progress_m`` over
    the last ``window_s`` seconds (and not at the goal)."""

    def __init__(self, window_s: float, progress_m: float, goal_tolerance: float) -> None:
        self.window_s = float(window_s)
        self.progress_m = float(progress_m)
        self.goal_tolerance = float(goal_tolerance)
        self._history: list[tuple[float, float]] = []

    def reset(self) -> None:
        """Forget the history (after a stall, or a new episode)."""
        self._history.clear()

    def __call__(self, t: float, distance_to_goal: float) -> bool:
        """Record ``(t, d)``; True when this step completes a stall."""
        d = float(distance_to_goal)
        self._history.append((t, d))
        if d <= self.goal_tolerance:
            self._history.clear()
            return False
        t_first, d_first = self._history[0]
        if t - t_first >= self.window_s:
            if d_first - d < self.progress_m:
                self._history.clear()
                return True
            while self._history and t - self._history[0][0] > self.window_s:
                self._history.pop(0)
        return False
