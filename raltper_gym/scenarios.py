"""Scenario dataclasses and builders: the static map of an episode.

A :class:`Scenario` is everything a planner may read as a map prior: the drivable area, the
static obstacle shapes, start and goal poses, the ego footprint and the models of the dynamic
obstacles. Environments build one per episode (``env.unwrapped.scenario``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from raltper_gym.geometry import Ellipse, Polygon, Shape, boundary, distance

__all__ = [
    "PAPER_GAP_M",
    "PedestrianModel",
    "Scenario",
    "lane_scenario",
    "narrowest_gap",
    "open_area_paper",
    "open_area_random",
]

#: Designed width (m) of the narrowest free gap of the paper's open area (rectangle-pentagon).
PAPER_GAP_M = 2.6


@dataclass(frozen=True)
class PedestrianModel:
    """A walking pedestrian: a disk whose centre follows a noisy constant-velocity motion.

    True motion per step ``dt``: ``x += speed * dt + w_x`` and
    ``y += lateral_reversion * (lateral_reference - y) + w_y``, ``w ~ N(0, process_noise_std²)``;
    measurements add ``N(0, measurement_noise_std²)`` to each coordinate.
    """

    start: tuple[float, float]  #: initial centre (m)
    radius: float = 0.3  #: disk radius (m)
    speed: float = 1.0  #: walking speed along +x (m/s)
    lateral_reference: float = 1.1  #: lateral line the pedestrian keeps to (m)
    lateral_reversion: float = 0.3  #: fraction of the lateral offset corrected per step, in [0, 1)
    process_noise_std: float = 0.05  #: motion noise per step and coordinate (m)
    measurement_noise_std: float = 0.1  #: measurement noise per coordinate (m)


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
