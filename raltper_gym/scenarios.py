"""Scenario dataclasses and builders: the static map of an episode.

A :class:`Scenario` is everything a planner may read as a map prior: the drivable area, the
static obstacle shapes, start and goal poses, the ego footprint and the models of the dynamic
obstacles. Environments build one per episode (``env.unwrapped.scenario``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from raltper_gym.geometry import Ellipse, Polygon, Shape, boundary, distance

__all__ = [
    "CROWD_FIRST_X",
    "CROWD_OTHER_SIDE_GAP",
    "CROWD_PROGRESS_BAND",
    "CROWD_SAME_SIDE_GAP",
    "ERRATIC_ALONG",
    "ERRATIC_CROSS",
    "ERRATIC_MODES",
    "ERRATIC_TRANSITION",
    "JITTER_ATTEMPTS",
    "JITTER_CLEARANCE",
    "PAPER_GAP_M",
    "PASSING_MARGIN",
    "WALKER_ATTEMPTS",
    "WALKER_BAND",
    "WALKER_CLEARANCE",
    "WALKER_EGO_CLEARANCE",
    "WALKER_HALF_LENGTH",
    "WALKER_ROUTE_SPAN",
    "WALKER_SKEW",
    "PedestrianModel",
    "Scenario",
    "SwitchingMotion",
    "crossing_pedestrian",
    "crossing_walkers",
    "crowd_pedestrians",
    "erratic_motion",
    "jitter_start",
    "lane_band",
    "lane_scenario",
    "narrowest_gap",
    "open_area_paper",
    "open_area_random",
]

#: Designed width (m) of the narrowest free gap of the paper's open area (rectangle-pentagon).
PAPER_GAP_M = 2.6


@dataclass(frozen=True)
class SwitchingMotion:
    """A Markov-switching walk: a mode per step, each with its own velocity.

    At every step the mode ``m`` moves to mode ``j`` with probability ``transition[m][j]``
    (rows sum to 1; the draws come from the world's generator), then the pedestrian moves
    with ``velocities[j]`` = ``(along, cross)`` (m/s, in the track frame of
    :class:`PedestrianModel`: along its heading and to its left) instead of ``(speed, 0)``.
    The episode starts in mode ``initial``. Probabilities are per step of the env's ``dt``.
    """

    modes: tuple[str, ...]  #: mode names, e.g. ("walk", "stop", "reverse", ...)
    velocities: tuple[tuple[float, float], ...]  #: (along, cross) velocity per mode (m/s)
    transition: tuple[tuple[float, ...], ...]  #: per-step switching probabilities (row: from)
    initial: int = 0  #: the mode at step 0

    def __post_init__(self) -> None:
        n = len(self.modes)
        P = np.asarray(self.transition, dtype=float)
        if n < 1 or P.shape != (n, n) or len(self.velocities) != n:
            raise ValueError(
                f"SwitchingMotion needs n modes, n velocities and an n x n transition matrix; "
                f"got {n} modes, {len(self.velocities)} velocities, matrix {P.shape}"
            )
        if np.any(P < 0) or not np.allclose(P.sum(axis=1), 1.0, atol=1e-9):
            raise ValueError("SwitchingMotion.transition rows must be probabilities summing to 1")
        if not 0 <= int(self.initial) < n:
            raise ValueError(f"SwitchingMotion.initial must index a mode, got {self.initial}")

    def stationary(self) -> np.ndarray:
        """The stationary distribution of the mode chain, ``(n,)``."""
        P = np.asarray(self.transition, dtype=float)
        w, v = np.linalg.eig(P.T)
        pi = np.real(v[:, int(np.argmin(np.abs(w - 1.0)))])
        return pi / pi.sum()


@dataclass(frozen=True)
class PedestrianModel:
    """A walking pedestrian: a disk whose centre follows a noisy walk along a heading.

    Track frame: ``along`` the unit vector ``(cos heading, sin heading)``, ``cross`` its left
    normal ``(-sin heading, cos heading)``; ``s = p · along``, ``c = p · cross``. True motion
    per step ``dt``: ``s += speed * dt + w_s`` and
    ``c += lateral_reversion * (lateral_reference - c) + w_c``, ``w ~ N(0, process_noise_std²)``
    per coordinate; measurements add ``N(0, measurement_noise_std²)`` to each world
    coordinate. With the default ``heading = 0`` this is ``x += speed * dt + w_x``,
    ``y += lateral_reversion * (lateral_reference - y) + w_y`` (the paper's lane pedestrian;
    ``speed`` is signed: negative walks along -x).

    Optional, all off by default: ``start_time`` (the pedestrian stands still, without
    process noise, until then, rounded to whole steps), ``lateral_band`` (hard limits on
    ``c``: the true centre never leaves them), ``route_length`` (``s`` stays within
    ``[s_start, s_start + route_length]``: it stops at the route's end), ``progress_band``
    (``s`` stays within that distance of the nominal progress ``s_start + speed · t_walked``:
    the pedestrian keeps their pace), ``switching`` (a :class:`SwitchingMotion` replacing
    ``(speed, 0)`` by the current mode's velocity; not together with ``progress_band``).
    ``speed``, ``heading``, ``lateral_reference`` and ``lateral_reversion`` are the
    *nominal* model a tracker may assume (e.g. constant velocity :attr:`velocity`).
    """

    start: tuple[float, float]  #: initial centre (m)
    radius: float = 0.3  #: disk radius (m)
    speed: float = 1.0  #: nominal signed walking speed along the heading (m/s)
    lateral_reference: float = 1.1  #: cross-track line the pedestrian keeps to (m; y at heading 0)
    lateral_reversion: float = 0.3  #: fraction of the cross-track offset corrected per step, [0, 1)
    process_noise_std: float = 0.05  #: motion noise per step and coordinate (m)
    measurement_noise_std: float = 0.1  #: measurement noise per coordinate (m)
    heading: float = 0.0  #: walking direction (rad, world frame)
    start_time: float = 0.0  #: stands still until this time (s)
    lateral_band: tuple[float, float] | None = None  #: hard (min, max) of the cross coordinate (m)
    route_length: float | None = None  #: stops after this distance along the heading (m)
    switching: SwitchingMotion | None = None  #: Markov-switching velocities, or None
    progress_band: float | None = None  #: hard bound on |s - nominal s| (m), or None

    @property
    def velocity(self) -> np.ndarray:
        """The nominal velocity ``speed * (cos heading, sin heading)`` (m/s, world frame)."""
        return self.speed * np.array([math.cos(self.heading), math.sin(self.heading)])

    @property
    def is_plain(self) -> bool:
        """True for the paper's model: heading 0 and no start time, band, route or switching."""
        return (
            self.heading == 0.0
            and self.start_time <= 0.0
            and self.lateral_band is None
            and self.route_length is None
            and self.switching is None
            and self.progress_band is None
        )

    def __post_init__(self) -> None:
        if self.switching is not None and self.progress_band is not None:
            raise ValueError(
                "PedestrianModel: progress_band has no nominal progress to keep "
                "with switching; use one of them"
            )


@dataclass(frozen=True)
class Scenario:
    """The static map of one episode.

    ``drivable`` is a convex polygon: the ego's footprint corners must stay inside it.
    Poses are ``(x, y, θ)`` in metres and radians; ``footprint`` is in the body frame.
    """

    name: str
    drivable: Polygon
    static_obstacles: tuple[Shape, ...]
    start: np.ndarray
    goal: np.ndarray
    footprint: Polygon
    dt: float
    pedestrians: tuple[PedestrianModel, ...] = ()
    goal_tolerance: float = 0.5  #: the goal is reached within this distance of its centre (m)
    extras: dict[str, float] = field(default_factory=dict)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the drivable area (m)."""
        v = self.drivable.vertices
        return (
            float(v[:, 0].min()),
            float(v[:, 0].max()),
            float(v[:, 1].min()),
            float(v[:, 1].max()),
        )


def _ego(length: float, width: float) -> Polygon:
    return Polygon.rectangle(length, width)


def open_area_paper(dt: float = 0.1, length: float = 3.0, width: float = 2.0) -> Scenario:
    """The paper's 12 m × 12 m mixed environment (section IV-A).

    A rectangle (3.0 m × 1.6 m) and a regular pentagon (circumradius 1.4 m) face each other
    across a 2.6 m gap centred at (7, 5) m, perpendicular to the diagonal start→goal route.
    A triangle sits on the bottom, an ellipse (semi-axes 1.2 m × 0.7 m) in the top-left corner.
    The 3 m × 2 m ego fits the gap (0.3 m each side when aligned); its enclosing disk
    (diameter √13 ≈ 3.61 m) does not and must detour around the rectangle's top-left side,
    where the passages are 3.89 m wide.
    """
    n = np.array([-1.0, 1.0]) / math.sqrt(2.0)
    centre = np.array([7.0, 5.0])
    rect_width = 1.6
    rect = Polygon.rectangle(
        3.0, rect_width, center=centre + n * (PAPER_GAP_M / 2 + rect_width / 2), heading=math.pi / 4
    )
    r_pent = 1.4
    apothem = r_pent * math.cos(math.pi / 5)
    # heading puts a vertex at 135° + 36°, so the face between two vertices points along +n
    pent = Polygon.regular(
        5,
        r_pent,
        center=centre - n * (PAPER_GAP_M / 2 + apothem),
        heading=math.atan2(n[1], n[0]) + math.pi / 5,
    )
    tri = Polygon.from_vertices(np.array([[3.6, 0.3], [6.0, 0.3], [4.6, 1.8]]))
    ell = Ellipse.from_axes((1.5, 10.5), (1.2, 0.7), angle=math.pi / 4)
    return Scenario(
        name="open_area_paper",
        drivable=Polygon.rectangle(12.0, 12.0, center=(6.0, 6.0)),
        static_obstacles=(rect, tri, pent, ell),
        start=np.array([2.0, 2.0, math.pi / 4]),
        goal=np.array([10.0, 10.0, math.pi / 4]),
        footprint=_ego(length, width),
        dt=dt,
    )


def narrowest_gap(shapes: Sequence[Shape]) -> float:
    """Smallest pairwise distance (m) between the given obstacles."""
    gaps = [distance(a, b) for i, a in enumerate(shapes) for b in shapes[i + 1 :]]
    return min(gaps) if gaps else math.inf


def open_area_random(
    rng: np.random.Generator,
    dt: float = 0.1,
    length: float = 3.0,
    width: float = 2.0,
    n_obstacles: int = 4,
    corridor_half_width: float = 2.0,
) -> Scenario:
    """A seeded random open area with a guaranteed feasible corridor.

    A corridor start → random waypoint → goal, ``2 * corridor_half_width`` wide (default 4 m,
    wider than the ego's 3.61 m enclosing disk so that it can turn anywhere in it), is kept
    free; convex obstacles (random polygons and ellipses) are sampled outside it.
    """
    start = np.array([2.0, 2.0, math.pi / 4])
    goal = np.array([10.0, 10.0, math.pi / 4])
    waypoint = rng.uniform(4.0, 8.0, size=2)
    corridor = []
    for a, b in ((start[:2], waypoint), (waypoint, goal[:2])):
        seg = b - a
        seg_len = float(np.hypot(*seg))
        corridor.append(
            Polygon.rectangle(
                seg_len + 2 * corridor_half_width,
                2 * corridor_half_width,
                center=(a + b) / 2,
                heading=math.atan2(seg[1], seg[0]),
            )
        )
    obstacles: list[Shape] = []
    attempts = 0
    while len(obstacles) < n_obstacles and attempts < 2000:
        attempts += 1
        c = rng.uniform(1.0, 11.0, size=2)
        kind = rng.integers(0, 3)
        shape: Shape
        if kind == 0:
            k = int(rng.integers(3, 7))
            shape = Polygon.regular(
                k,
                float(rng.uniform(0.7, 1.5)),
                center=c,
                heading=float(rng.uniform(0, 2 * math.pi)),
            )
        elif kind == 1:
            shape = Polygon.rectangle(
                float(rng.uniform(1.0, 3.0)),
                float(rng.uniform(0.8, 2.0)),
                center=c,
                heading=float(rng.uniform(0, math.pi)),
            )
        else:
            shape = Ellipse.from_axes(
                c,
                (float(rng.uniform(0.6, 1.4)), float(rng.uniform(0.4, 0.9))),
                angle=float(rng.uniform(0, math.pi)),
            )
        area = Polygon.rectangle(11.6, 11.6, center=(6.0, 6.0))
        if any(not area.contains(p) for p in _outline(shape)):
            continue
        if any(distance(shape, cor) == 0.0 for cor in corridor):
            continue
        if any(distance(shape, o) < 0.5 for o in obstacles):
            continue
        obstacles.append(shape)
    return Scenario(
        name="open_area_random",
        drivable=Polygon.rectangle(12.0, 12.0, center=(6.0, 6.0)),
        static_obstacles=tuple(obstacles),
        start=start,
        goal=goal,
        footprint=_ego(length, width),
        dt=dt,
        extras={"waypoint_x": float(waypoint[0]), "waypoint_y": float(waypoint[1])},
    )


def _outline(shape: Shape) -> np.ndarray:
    return boundary(shape, 32)


def lane_scenario(
    *,
    dt: float = 0.1,
    lane_width: float = 3.0,
    lane_length: float = 40.0,
    goal_distance: float = 30.0,
    length: float = 3.0,
    width: float = 2.0,
    pedestrians: Sequence[PedestrianModel] = (),
) -> Scenario:
    """A straight lane ``|y| <= lane_width / 2`` from x = -5 m to ``lane_length``."""
    x0, x1 = -5.0, lane_length
    return Scenario(
        name="lane",
        drivable=Polygon.rectangle(x1 - x0, lane_width, center=((x0 + x1) / 2, 0.0)),
        static_obstacles=(),
        start=np.array([0.0, 0.0, 0.0]),
        goal=np.array([goal_distance, 0.0, 0.0]),
        footprint=_ego(length, width),
        dt=dt,
        pedestrians=tuple(pedestrians),
    )


# ------------------------------------------------------------------------------- stress suite
#: free lateral room (m) beyond the ego width that the crowd and erratic bands always leave
PASSING_MARGIN = 0.05
#: the crowd's longitudinal spacing (m): [low, high) of the rearmost pedestrian's x and of
#: the gaps to the next one on the same side and on the other side
CROWD_FIRST_X = (5.0, 8.0)
CROWD_SAME_SIDE_GAP = (1.5, 4.0)
CROWD_OTHER_SIDE_GAP = (12.0, 16.0)
#: the crowd's pace band (m): a pedestrian stays within this of its nominal progress
CROWD_PROGRESS_BAND = 2.0

#: the erratic pedestrian's modes (nominal speed v: along-track velocity multiples of v;
#: cross-track velocities in m/s, +: to the pedestrian's left) and per-step switching matrix
ERRATIC_MODES = ("walk", "stop", "reverse", "step_left", "step_right")
ERRATIC_ALONG = (1.0, 0.0, -0.5, 0.3, 0.3)  # × v
ERRATIC_CROSS = (0.0, 0.0, 0.0, 0.4, -0.4)  # m/s
ERRATIC_TRANSITION = (
    (0.96, 0.02, 0.01, 0.005, 0.005),
    (0.05, 0.93, 0.01, 0.005, 0.005),
    (0.05, 0.03, 0.92, 0.0, 0.0),
    (0.10, 0.02, 0.0, 0.88, 0.0),
    (0.10, 0.02, 0.0, 0.0, 0.88),
)


def lane_band(
    side: float, lane_width: float, ego_width: float, radius: float
) -> tuple[float, float]:
    """The lateral band (m) that keeps a pedestrian of ``radius`` on ``side`` (+1: y > 0) of a
    lane so that the other side always leaves ``ego_width + PASSING_MARGIN`` free: the centre
    stays between ``inner = -half + ego_width + PASSING_MARGIN + radius`` and the kerb line
    ``half`` (mirrored for ``side = -1``)."""
    half = lane_width / 2
    inner = -half + ego_width + PASSING_MARGIN + radius
    return (inner, half) if side > 0 else (-half, -inner)


def crowd_pedestrians(
    rng: np.random.Generator,
    *,
    lane_width: float = 3.0,
    ego_width: float = 2.0,
    radius: float = 0.3,
    count: tuple[int, int] = (2, 3),
    speed: tuple[float, float] = (0.6, 1.2),
    lateral_reversion: float = 0.3,
    process_noise_std: float = 0.05,
    measurement_noise_std: float = 0.1,
) -> tuple[PedestrianModel, ...]:
    """2–3 pedestrians walking along +x on either side of a lane (RaltperLaneCrowd-v0).

    Draws, in this order: the count ``n ~ U{count[0], …, count[1]}``; per pedestrian from the
    rear, its side (±1, fair coin), its lateral line ``|y_ref| ~ U(inner + 0.2, half - r -
    0.05)`` (1.05–1.15 m in the paper lane), its gap to the one behind it (the rearmost:
    ``x ~ U(CROWD_FIRST_X)``; then ``U(CROWD_SAME_SIDE_GAP)`` on the same side,
    ``U(CROWD_OTHER_SIDE_GAP)`` on the other); then ``n`` speeds ``U(speed)``, sorted so
    that the front pedestrian is the fastest. Hard limits: each centre stays in
    :func:`lane_band` of its side and within ``CROWD_PROGRESS_BAND`` of its nominal
    progress ``x_0 + v t``. Guarantees: beside any pedestrian at least
    ``ego_width + PASSING_MARGIN`` of the lane stay free; pedestrians on opposite sides stay
    at least ``12 - 2 · 2 = 8`` m apart along x (the one in front being the faster, their
    nominal gap never shrinks), so at every x at most one of them is beside the ego and the
    ego can pass them one at a time, with 8 m of room to change sides in between.
    """
    half = lane_width / 2
    inner, _ = lane_band(1.0, lane_width, ego_width, radius)
    n = int(rng.integers(count[0], count[1] + 1))
    sides: list[float] = []
    yrefs: list[float] = []
    xs: list[float] = []
    for i in range(n):
        side = 1.0 if rng.random() < 0.5 else -1.0
        yref = side * float(rng.uniform(inner + 0.2, half - radius - 0.05))
        if i == 0:
            x = float(rng.uniform(*CROWD_FIRST_X))
        else:
            gap = CROWD_SAME_SIDE_GAP if side == sides[-1] else CROWD_OTHER_SIDE_GAP
            x = xs[-1] + float(rng.uniform(*gap))
        sides.append(side)
        yrefs.append(yref)
        xs.append(x)
    speeds = np.sort(rng.uniform(speed[0], speed[1], size=n))
    return tuple(
        PedestrianModel(
            start=(xs[i], yrefs[i]),
            radius=radius,
            speed=float(speeds[i]),
            lateral_reference=yrefs[i],
            lateral_reversion=lateral_reversion,
            process_noise_std=process_noise_std,
            measurement_noise_std=measurement_noise_std,
            lateral_band=lane_band(sides[i], lane_width, ego_width, radius),
            progress_band=CROWD_PROGRESS_BAND,
        )
        for i in range(n)
    )


def crossing_pedestrian(
    rng: np.random.Generator,
    *,
    lane_width: float = 3.0,
    radius: float = 0.3,
    crossing_x: tuple[float, float] = (8.0, 20.0),
    speed: tuple[float, float] = (0.8, 1.6),
    start_time: tuple[float, float] = (0.0, 8.0),
    process_noise_std: float = 0.05,
    measurement_noise_std: float = 0.1,
) -> PedestrianModel:
    """A pedestrian who crosses the lane ahead of the ego (RaltperCrossing-v0).

    Draws, in this order: the side it enters from (±1, fair coin), the crossing line
    ``x_c ~ U(crossing_x)``, the walking speed ``U(speed)`` and the time it sets off
    ``U(start_time)``. It stands at ``(x_c, side · (half + radius + 0.2))`` (its disk 0.2 m
    beyond the kerb) until then, walks straight across (heading ``-side · π/2``, a constant
    velocity walk without lateral reversion: the cross-track noise along x is a random
    walk), leaves at the other kerb and walks on, off the drivable area.
    """
    half = lane_width / 2
    side = 1.0 if rng.random() < 0.5 else -1.0
    x_c = float(rng.uniform(*crossing_x))
    v = float(rng.uniform(*speed))
    t0 = float(rng.uniform(*start_time))
    heading = -side * math.pi / 2
    return PedestrianModel(
        start=(x_c, side * (half + radius + 0.2)),
        radius=radius,
        speed=v,
        lateral_reference=-math.sin(heading) * x_c,  # c = p · (-sin h, cos h) = side · x_c
        lateral_reversion=0.0,
        process_noise_std=process_noise_std,
        measurement_noise_std=measurement_noise_std,
        heading=heading,
        start_time=t0,
    )


def erratic_motion(speed: float) -> SwitchingMotion:
    """The erratic pedestrian's :class:`SwitchingMotion` at nominal ``speed`` (m/s):
    :data:`ERRATIC_MODES` with along-track velocities ``ERRATIC_ALONG × speed``, cross-track
    :data:`ERRATIC_CROSS` and the per-step matrix :data:`ERRATIC_TRANSITION`."""
    return SwitchingMotion(
        modes=ERRATIC_MODES,
        velocities=tuple((a * speed, c) for a, c in zip(ERRATIC_ALONG, ERRATIC_CROSS, strict=True)),
        transition=ERRATIC_TRANSITION,
        initial=0,
    )


def _corridor(scenario: Scenario) -> np.ndarray:
    """The start → goal polyline (through the random layout's waypoint when it has one)."""
    pts = [np.asarray(scenario.start[:2], dtype=float)]
    if "waypoint_x" in scenario.extras:
        pts.append(np.array([scenario.extras["waypoint_x"], scenario.extras["waypoint_y"]]))
    pts.append(np.asarray(scenario.goal[:2], dtype=float))
    return np.array(pts)


#: the open-area walkers' route parameters
WALKER_ROUTE_SPAN = (0.2, 0.8)  # where along the start→goal polyline the route crosses it
WALKER_HALF_LENGTH = (2.5, 4.0)  # m, route length on each side of the crossing point
WALKER_SKEW = math.pi / 6  # rad, |route heading - corridor normal| <= this
WALKER_BAND = 0.4  # m, the cross-track band each side of the route line
WALKER_CLEARANCE = 0.1  # m, kept between a route's swept area and every static obstacle
WALKER_EGO_CLEARANCE = 0.5  # m, kept between a route's swept area and the ego at start, goal
WALKER_ATTEMPTS = 200  # draws per walker before giving up on it


def crossing_walkers(
    rng: np.random.Generator,
    scenario: Scenario,
    *,
    count: tuple[int, int] = (1, 3),
    speed: tuple[float, float] = (0.5, 1.2),
    start_time: tuple[float, float] = (0.0, 4.0),
    radius: float = 0.3,
    process_noise_std: float = 0.05,
    measurement_noise_std: float = 0.1,
) -> tuple[PedestrianModel, ...]:
    """1–3 walkers whose straight routes cross the start → goal corridor of an open area
    (RaltperOpenAreaDynamic-v0), never through a static obstacle.

    Draws: the count ``n ~ U{count[0], …, count[1]}``; per walker, until a route fits (at
    most :data:`WALKER_ATTEMPTS` draws, else that walker is dropped): the crossing point
    at a fraction ``U(WALKER_ROUTE_SPAN)`` of the corridor polyline's length, the direction
    ``corridor normal × (±1, fair coin) + U(-WALKER_SKEW, WALKER_SKEW)``, the two half
    lengths ``U(WALKER_HALF_LENGTH)`` behind and ahead of the crossing point; then its speed
    ``U(speed)`` and set-off time ``U(start_time)``. A route fits when its swept area (the
    route line ± ``WALKER_BAND + radius``, ``radius`` beyond either end) lies in the drivable
    area, ``WALKER_CLEARANCE`` from every static obstacle and ``WALKER_EGO_CLEARANCE`` from
    the ego's footprint at the start and at the goal. The walker stands at the route's
    start until its set-off time, walks it at constant velocity (no lateral reversion; the
    cross-track coordinate is held within ``± WALKER_BAND`` of the route line, the
    along-track one within the route) and stands at its end.
    """
    corridor = _corridor(scenario)
    seg = np.diff(corridor, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    total = float(seg_len.sum())
    ego_start = scenario.footprint.transformed(scenario.start)
    ego_goal = scenario.footprint.transformed(scenario.goal)
    n = int(rng.integers(count[0], count[1] + 1))
    walkers: list[PedestrianModel] = []
    for _ in range(n):
        for _attempt in range(WALKER_ATTEMPTS):
            u = float(rng.uniform(*WALKER_ROUTE_SPAN)) * total
            side = 1.0 if rng.random() < 0.5 else -1.0
            skew = float(rng.uniform(-WALKER_SKEW, WALKER_SKEW))
            back, ahead = (float(v) for v in rng.uniform(*WALKER_HALF_LENGTH, size=2))
            j = min(int(np.searchsorted(np.cumsum(seg_len), u)), len(seg) - 1)
            along_u = u - float(np.sum(seg_len[:j]))
            cross_pt = corridor[j] + seg[j] * (along_u / seg_len[j])
            normal = math.atan2(seg[j][1], seg[j][0]) + math.pi / 2
            heading = normal + (0.0 if side > 0 else math.pi) + skew
            d = np.array([math.cos(heading), math.sin(heading)])
            a, b = cross_pt - back * d, cross_pt + ahead * d
            swept = Polygon.rectangle(
                back + ahead + 2 * radius,
                2 * (WALKER_BAND + radius),
                center=(a + b) / 2,
                heading=heading,
            )
            if not all(scenario.drivable.contains(p) for p in swept.vertices):
                continue
            if any(distance(swept, o) < WALKER_CLEARANCE for o in scenario.static_obstacles):
                continue
            if min(distance(swept, ego_start), distance(swept, ego_goal)) < WALKER_EGO_CLEARANCE:
                continue
            break
        else:
            continue
        cref = float(-math.sin(heading) * a[0] + math.cos(heading) * a[1])
        walkers.append(
            PedestrianModel(
                start=(float(a[0]), float(a[1])),
                radius=radius,
                speed=float(rng.uniform(*speed)),
                lateral_reference=cref,
                lateral_reversion=0.0,
                process_noise_std=process_noise_std,
                measurement_noise_std=measurement_noise_std,
                heading=float(math.remainder(heading, 2 * math.pi)),
                start_time=float(rng.uniform(*start_time)),
                lateral_band=(cref - WALKER_BAND, cref + WALKER_BAND),
                route_length=back + ahead,
            )
        )
    return tuple(walkers)


#: draws of a jittered start before falling back to the exact one
JITTER_ATTEMPTS = 100
#: clearance (m) a jittered start footprint keeps from every static obstacle
JITTER_CLEARANCE = 0.1


def jitter_start(
    rng: np.random.Generator, scenario: Scenario, position: float, heading: float
) -> Scenario:
    """``scenario`` with its start moved by ``U(-position, position)`` (m) per coordinate and
    turned by ``U(-heading, heading)`` (rad), redrawn until the footprint lies in the
    drivable area and ``JITTER_CLEARANCE`` from every static obstacle (at most
    ``JITTER_ATTEMPTS`` draws, then the exact start). Draws nothing when both are 0."""
    if position <= 0.0 and heading <= 0.0:
        return scenario
    base = np.asarray(scenario.start, dtype=float)
    for _ in range(JITTER_ATTEMPTS):
        dx, dy = rng.uniform(-position, position, size=2) if position > 0 else (0.0, 0.0)
        dth = float(rng.uniform(-heading, heading)) if heading > 0 else 0.0
        start = np.array([base[0] + dx, base[1] + dy, math.remainder(base[2] + dth, 2 * math.pi)])
        fp = scenario.footprint.transformed(start)
        if not all(scenario.drivable.contains(p) for p in fp.vertices):
            continue
        if any(distance(fp, o) < JITTER_CLEARANCE for o in scenario.static_obstacles):
            continue
        return replace(scenario, start=start)
    return scenario
