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
from dataclasses import dataclass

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
        # the risk regions of the last checked cycle's obstacles, by slot (SafetyCheck._regions)
        self._cycle: CycleObstacles | None = None
        self._cache: dict[tuple[int, bool], _Regions] = {}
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
        violating step (its margin is then the worst one seen so far). The risk regions are
        built once per ``obstacles`` object and reused by the checks that follow against it
        (the cycle's continuations), so its predictions must not change in place between
        them.
        """
        area = self.scenario.drivable
        states = np.asarray(states, dtype=float)
        worst = np.inf
        first: int | None = None
        dynamic: Sequence[EllipseSlot | PolygonSlot] = ()
        if obstacles is not None:
            dynamic = (
                [*(slot for slot, _ in obstacles.long), *obstacles.stopped]
                if long
                else [s for s in obstacles.slots if s is not None]
            )
        # the bounding-circle lower bounds of every step at once; the loop below computes an
        # exact distance only where that bound is within _FAR of d_min (or static_margin)
        static_lower = [
            np.hypot(states[:, 0] - c[0], states[:, 1] - c[1]) - r - self.reach
            for c, r in self._static_circles
        ]
        regions = [(r, *r.lower(states, self.reach)) for r in self._regions(dynamic, obstacles)]
        hard: int | None = None
        for k, x in enumerate(states):
            ego, corners, inner = self._body(x[:3])
            # the drivable area is checked to the env's own tolerance (1e-6 m), not _TOL: a
            # corner 1 mm outside already ends an episode
            margins = [float(np.min(area.b - inner - corners @ area.A.T)) - _TOL + _AREA_TOL]
            for shape, lower in zip(self._static, static_lower, strict=True):
                far = float(lower[k]) - self.static_margin
                if far > _FAR:
                    margins.append(far)  # a lower bound, far from 0
                else:
                    margins.append(distance(ego, shape) - self.static_margin)
            if hard is None and min(margins) < -_TOL:
                hard = k + 1
            margins += [
                region.margin(ego, int(rows[k]), lower[k]) for region, rows, lower in regions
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
        states = np.asarray(states, dtype=float)
        means = self._regions([slot for slot, _ in obstacles.long], obstacles, mean=True)
        regions = [(r, *r.lower(states, self.reach)) for r in means]
        for k, x in enumerate(states):
            ego, _, _ = self._body(x[:3])
            for region, rows, lower in regions:
                if region.margin(ego, int(rows[k]), lower[k]) < -_TOL:
                    return k + 1
        return None

    def _regions(
        self,
        slots: Sequence[EllipseSlot | PolygonSlot],
        obstacles: CycleObstacles | None,
        *,
        mean: bool = False,
    ) -> list[_Regions]:
        """The risk regions of ``slots`` (``mean``: at κ = 0, the predicted means), kept for
        the cycle's other checks; built anew when ``obstacles`` is not the previous check's
        (the cache holds the slots, so their ids stay theirs)."""
        if obstacles is not self._cycle:
            self._cycle, self._cache = obstacles, {}
        out = []
        for slot in slots:
            hit = self._cache.get((id(slot), mean))
            if hit is None:
                hit = self._cache[id(slot), mean] = _Regions(slot, 0.0 if mean else slot.kappa)
            out.append(hit)
        return out


def _circle(shape: Shape) -> tuple[np.ndarray, float]:
    """A bounding circle ``(centre, radius)`` of a shape (m)."""
    if isinstance(shape, Disk):
        return np.asarray(shape.center, float), float(shape.radius)
    if isinstance(shape, Ellipse):
        return np.asarray(shape.center, float), float(np.max(shape.semi_axes))
    c = np.asarray(shape.centroid, float)
    return c, float(shape.circumradius(c))


def _car_radius(slot: PolygonSlot, kappa: float) -> float:
    """A bound (m) on how far a car's κ-σ-inflated rectangle reaches from its mean centre,
    over every prediction row."""
    body = Polygon.from_halfspaces(slot.A, slot.b)
    grow = kappa * np.sqrt(np.einsum("ij,kjl,il->ki", slot.A, slot.covs, slot.A))
    return float(body.circumradius(np.zeros(2))) + float(np.max(grow, initial=0.0)) * math.sqrt(2)


class _Regions:
    """A dynamic obstacle's κ-risk regions, one per prediction row (a walker's κ-ellipse, a
    car's κ-σ-inflated rectangle), with a bounding radius of each about its centre. The same
    regions serve every state sequence checked against the cycle's predictions, so each
    exact region is built once, on first use."""

    def __init__(self, slot: EllipseSlot | PolygonSlot, kappa: float) -> None:
        self.slot, self.kappa = slot, kappa  # κ: the slot's, or 0 for its predicted means
        self.shapes: np.ndarray | None  #: a walker's κ-ellipse shape matrices; None for a car
        if isinstance(slot, EllipseSlot):
            self.centres = np.asarray(slot.means, dtype=float)
            self.shapes = kappa**2 * np.asarray(slot.covs, dtype=float) + 1e-9 * np.eye(2)
            self.radius: np.ndarray | float = np.sqrt(
                np.max(np.linalg.eigvalsh(self.shapes), axis=-1)
            )
        else:
            self.centres, self.shapes = np.asarray(slot.centers, dtype=float), None
            self.radius = _car_radius(slot, kappa)
        self._exact: list[Ellipse | Polygon | None] = [None] * len(self.centres)

    def lower(self, states: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """For ``states[k]`` as plan step ``k + 1``: the prediction row of each step (steps
        beyond the predictions use the last one) and a lower bound on the distance from the
        footprint (reaching ``reach`` m from the reference point) to its region, minus
        d_min (m)."""
        rows = np.minimum(np.arange(len(states)), len(self.centres) - 1)
        c = self.centres[rows]
        radius = self.radius[rows] if isinstance(self.radius, np.ndarray) else self.radius
        dist = np.hypot(states[:, 0] - c[:, 0], states[:, 1] - c[:, 1])
        return rows, dist - radius - reach - self.slot.d_min

    def margin(self, ego: Polygon | Disk, row: int, lower: float) -> float:
        """The distance (m) from the ego to the region of prediction row ``row``, minus
        d_min: ``lower`` (its bound from :meth:`lower`) where that is more than _FAR, else the
        exact distance."""
        if lower > _FAR:
            return float(lower)
        region = self._exact[row]
        if region is None:
            slot = self.slot
            if self.shapes is not None:
                region = Ellipse(self.centres[row], self.shapes[row])
            else:
                assert isinstance(slot, PolygonSlot)
                # the car at its mean, each face pushed out by its κ-σ risk margin
                # (docs/math.md 3)
                grow = self.kappa * np.sqrt(
                    np.einsum("ij,jk,ik->i", slot.A, slot.covs[row], slot.A)
                )
                region = Polygon.from_halfspaces(slot.A, slot.b + slot.A @ self.centres[row] + grow)
            self._exact[row] = region
        return distance(ego, region) - self.slot.d_min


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
        stopping = k >= len(head)
        u = model.stopping_control(s, dt) if stopping else model.clip_control(head[k])
        nxt = model.step(s, u, dt)
        states[k], controls[k] = nxt, u
        if stopping and nxt.tobytes() == s.tobytes():
            # at a standstill: the stopping control is the state's alone, so every later
            # step repeats this one exactly
            states[k + 1 :], controls[k + 1 :] = nxt, u
            break
        s = nxt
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
