"""The observation contract of every raltper_gym env: the keys, defined once, and their spaces.

Every env returns a ``Dict`` observation holding the :data:`BASE_KEYS`; the vehicle envs
(RaltperHighway-v0, RaltperParking-v0) add the :data:`VEHICLE_KEYS`, and every env adds the
:data:`SENSOR_KEYS` when made with ``config={"observation": {"ranges": n}}``, ``n >= 1``
(default 0: no sensor keys, the observation is exactly the base one). The envs build their
spaces with :func:`walker_observation_space` (the differential-drive lane and open-area envs)
or :func:`vehicle_observation_space`, plus :func:`add_sensor_spaces`, and write their
observations with the key constants below; planners read them with the same constants and
check their input with :func:`missing_keys`.

World frame, metres, radians (counter-clockwise from +x, wrapped to ``[-π, π)``) and metres
per second. ``K`` is the number of obstacle slots: ``max_obstacles`` of the walker envs,
``config["obstacles_count"]`` of the vehicle envs. Empty slots hold zeros (and id -1).

| key | constant | shape | dtype | unit | meaning |
|-----|----------|-------|-------|------|---------|
| ``ego`` | :data:`EGO` | (3,) | float32 | m, m, rad | true ego pose ``x, y, θ`` (walkers) |
| | | (4,) | float32 | m, m, rad, m/s | vehicles: true centre pose and speed ``v`` |
| ``goal`` | :data:`GOAL` | (3,) | float32 | m, m, rad | goal pose ``x, y, θ`` |
| ``obstacles`` | :data:`OBSTACLES` | (K, 2) | float32 | m | *measured* centres, true + noise |
| ``obstacles_mask`` | :data:`OBSTACLES_MASK` | (K,) | int8 | 1 | 1 where a slot holds one |
| ``obstacles_heading`` | :data:`OBSTACLES_HEADING` | (K,) | float32 | rad | true car heading |
| ``obstacles_size`` | :data:`OBSTACLES_SIZE` | (K, 2) | float32 | m | car length, width |
| ``obstacles_speed`` | :data:`OBSTACLES_SPEED` | (K,) | float32 | m/s | true car speed |
| ``obstacles_id`` | :data:`OBSTACLES_ID` | (K,) | int64 | 1 | car in the slot (-1: empty) |
| ``ranges`` | :data:`RANGES` | (n,) | float32 | m | range readings, see below |
| ``goal_ego`` | :data:`GOAL_EGO` | (3,) | float32 | m, m, rad | goal in the ego frame |

``ego`` to ``obstacles_mask`` are the :data:`BASE_KEYS`, ``obstacles_heading`` to
``obstacles_id`` the :data:`VEHICLE_KEYS`, ``ranges`` and ``goal_ego`` the
:data:`SENSOR_KEYS`.

The sensor keys (information parity: what a learning agent can see without a map).
``config["observation"]`` holds ``ranges`` (``n``, int, default 0 = off), ``max_range`` (m;
default 10 on the walker envs, 50 on the highway, 20 on the parking lot) and ``dynamic``
(bool, default False). ``ranges[j]`` is the distance from the ego *centre* along the ray at
angle ``θ + 2π j / n`` (ego frame: ray 0 along the heading, ray ``n/4`` to the left) to the
first point of the drivable area's boundary (walls, lane or road edges) or of a static
obstacle (polygons, ellipses, disks, parked cars: exact ray–shape intersections), clipped to
``[0, max_range]``; 0 when the centre is inside an obstacle or off the drivable area. With
``dynamic=True`` the rays also stop at the dynamic obstacles *as observed*: the disks of
radius ``PedestrianModel.radius`` at the measured centres (walkers), the rectangles of the
measured centres with the true size and heading (cars), for the slots whose mask is 1 (so
they carry the same measurement noise and the same ``detection_range`` as ``obstacles``).
``goal_ego`` is :func:`to_ego_frame` of the goal: ``(dx, dy)`` the goal position in the ego
frame (m, x along the heading) and ``dθ`` the goal heading minus the ego heading (rad,
wrapped to ``[-π, π)``), clipped to the ``±`` :func:`goal_ego_bound` box.
``obstacles_mask`` is a ``MultiBinary(K)``; a car's rectangle is ``obstacles_size`` centred at
its position with heading ``obstacles_heading``; its speed is along its heading.

Late detection: the envs with dynamic obstacles take ``config["detection_range"]`` (m,
default None: always observed). A slot then holds its obstacle (mask 1, the measurement)
only on the steps the obstacle's *true* centre is within that distance of the ego centre,
and zeros with mask 0 on the others: masked until it first comes within range, masked again
whenever it leaves range. ``info`` (``clearance``, ``collision``, ``true_obstacles``) always
uses the true positions.

Bounds of the boxes: positions lie in the drivable area's bounding box widened by
:data:`POSITION_MARGIN` on every side (:func:`position_box`; measurements and the ego's
position beyond it are clipped), headings in ``[-π, π]``; the vehicle ego's speed lies in
``speed_range`` widened by :data:`SPEED_MARGIN` (:func:`vehicle_ego_box`), the other cars'
speeds in ``±`` :func:`obstacle_speed_bound`, sizes in ``[0, MAX_SIZE]`` and ids in
``[-1, max_id]``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from raltper_gym.geometry import wrap_angle

__all__ = [
    "BASE_KEYS",
    "EGO",
    "GOAL",
    "GOAL_EGO",
    "MAX_SIZE",
    "OBSTACLES",
    "OBSTACLES_HEADING",
    "OBSTACLES_ID",
    "OBSTACLES_MASK",
    "OBSTACLES_SIZE",
    "OBSTACLES_SPEED",
    "POSITION_MARGIN",
    "RANGES",
    "SENSOR_KEYS",
    "SPEED_MARGIN",
    "VEHICLE_KEYS",
    "add_sensor_spaces",
    "goal_ego_bound",
    "missing_keys",
    "obstacle_speed_bound",
    "position_box",
    "to_ego_frame",
    "vehicle_ego_box",
    "vehicle_observation_space",
    "walker_observation_space",
]

EGO = "ego"
GOAL = "goal"
OBSTACLES = "obstacles"
OBSTACLES_MASK = "obstacles_mask"
OBSTACLES_HEADING = "obstacles_heading"
OBSTACLES_SIZE = "obstacles_size"
OBSTACLES_SPEED = "obstacles_speed"
OBSTACLES_ID = "obstacles_id"
RANGES = "ranges"
GOAL_EGO = "goal_ego"

#: the keys of every env's observation
BASE_KEYS: tuple[str, ...] = (EGO, GOAL, OBSTACLES, OBSTACLES_MASK)
#: the keys the vehicle envs (highway, parking) add to :data:`BASE_KEYS`
VEHICLE_KEYS: tuple[str, ...] = (
    OBSTACLES_HEADING,
    OBSTACLES_SIZE,
    OBSTACLES_SPEED,
    OBSTACLES_ID,
)
#: the keys every env adds with ``config["observation"]["ranges"] >= 1``
SENSOR_KEYS: tuple[str, ...] = (RANGES, GOAL_EGO)

POSITION_MARGIN = 50.0  # m beyond the drivable area that the position boxes still cover
SPEED_MARGIN = 10.0  # m/s beyond speed_range that the vehicle ego's speed box still covers
MAX_SIZE = 100.0  # m, upper bound of the obstacle size box
_MIN_SPEED_BOUND = 100.0  # m/s, the other cars' speed box covers at least ±this

Bounds = tuple[float, float, float, float]
"""``(xmin, xmax, ymin, ymax)`` of the drivable area (m), as :attr:`Scenario.bounds`."""


# ------------------------------------------------------------------------------- boxes
def position_box(bounds: Bounds) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)``, each ``(2,)`` float64 (m): ``bounds`` widened by
    :data:`POSITION_MARGIN`; the envs clip measured positions into it."""
    xmin, xmax, ymin, ymax = bounds
    m = POSITION_MARGIN
    return np.array([xmin - m, ymin - m]), np.array([xmax + m, ymax + m])


def vehicle_ego_box(bounds: Bounds, speed_range: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)``, each ``(4,)`` float64, of the vehicle ego ``(x [m], y [m], θ [rad],
    v [m/s])``: :func:`position_box`, ``[-π, π]`` and ``speed_range`` widened by
    :data:`SPEED_MARGIN`."""
    (x_lo, y_lo), (x_hi, y_hi) = position_box(bounds)
    v_lo = float(speed_range[0]) - SPEED_MARGIN
    v_hi = float(speed_range[1]) + SPEED_MARGIN
    return np.array([x_lo, y_lo, -math.pi, v_lo]), np.array([x_hi, y_hi, math.pi, v_hi])


def obstacle_speed_bound(speed_range: Sequence[float]) -> float:
    """The bound (m/s) of the other cars' speed box ``[-bound, bound]``: the widened
    ``speed_range``'s largest magnitude, at least 100 m/s."""
    v_lo = float(speed_range[0]) - SPEED_MARGIN
    v_hi = float(speed_range[1]) + SPEED_MARGIN
    return max(abs(v_lo), abs(v_hi), _MIN_SPEED_BOUND)


# ------------------------------------------------------------------------------- spaces
def _obstacles_box(bounds: Bounds, k: int) -> spaces.Box:
    low, high = position_box(bounds)
    return spaces.Box(
        np.tile(low, (k, 1)).astype(np.float32),
        np.tile(high, (k, 1)).astype(np.float32),
        dtype=np.float32,
    )


def walker_observation_space(bounds: Bounds, k: int) -> spaces.Dict:
    """The :data:`BASE_KEYS` space of the differential-drive envs: ``ego`` and ``goal`` poses
    ``(3,)`` and ``k`` obstacle slots, for a drivable area of ``bounds``."""
    low, high = position_box(bounds)
    pose_low = np.array([low[0], low[1], -math.pi], dtype=np.float32)
    pose_high = np.array([high[0], high[1], math.pi], dtype=np.float32)
    return spaces.Dict(
        {
            EGO: spaces.Box(pose_low, pose_high, dtype=np.float32),
            GOAL: spaces.Box(pose_low, pose_high, dtype=np.float32),
            OBSTACLES: _obstacles_box(bounds, k),
            OBSTACLES_MASK: spaces.MultiBinary(k),
        }
    )


def vehicle_observation_space(
    bounds: Bounds, k: int, speed_range: Sequence[float], max_id: int
) -> spaces.Dict:
    """The :data:`BASE_KEYS` + :data:`VEHICLE_KEYS` space of the highway-env envs: ``ego``
    ``(x, y, θ, v)``, ``goal`` ``(x, y, θ)`` and ``k`` car slots, for a drivable area of
    ``bounds``, ego speeds in ``speed_range`` (m/s) and car ids up to ``max_id``."""
    ego_low, ego_high = vehicle_ego_box(bounds, speed_range)
    speed = obstacle_speed_bound(speed_range)
    f32 = np.float32
    return spaces.Dict(
        {
            EGO: spaces.Box(ego_low.astype(f32), ego_high.astype(f32), dtype=f32),
            GOAL: spaces.Box(ego_low[:3].astype(f32), ego_high[:3].astype(f32), dtype=f32),
            OBSTACLES: _obstacles_box(bounds, k),
            OBSTACLES_MASK: spaces.MultiBinary(k),
            OBSTACLES_HEADING: spaces.Box(-math.pi, math.pi, shape=(k,), dtype=f32),
            OBSTACLES_SIZE: spaces.Box(0.0, MAX_SIZE, shape=(k, 2), dtype=f32),
            OBSTACLES_SPEED: spaces.Box(-speed, speed, shape=(k,), dtype=f32),
            OBSTACLES_ID: spaces.Box(-1, max_id, shape=(k,), dtype=np.int64),
        }
    )


def goal_ego_bound(bounds: Bounds) -> float:
    """The bound (m) of ``goal_ego``'s ``dx, dy``: the diagonal of :func:`position_box`."""
    low, high = position_box(bounds)
    return float(math.hypot(*(high - low)))


def add_sensor_spaces(space: spaces.Dict, bounds: Bounds, n: int, max_range: float) -> spaces.Dict:
    """``space`` with the :data:`SENSOR_KEYS` added: ``ranges`` ``Box(0, max_range, (n,))`` and
    ``goal_ego`` ``Box([-g, -g, -π], [g, g, π])`` with ``g =`` :func:`goal_ego_bound`."""
    g = goal_ego_bound(bounds)
    f32 = np.float32
    extra = {
        RANGES: spaces.Box(0.0, float(max_range), shape=(int(n),), dtype=f32),
        GOAL_EGO: spaces.Box(
            np.array([-g, -g, -math.pi], dtype=f32), np.array([g, g, math.pi], dtype=f32), dtype=f32
        ),
    }
    return spaces.Dict({**space.spaces, **extra})


def to_ego_frame(
    ego: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray
) -> np.ndarray:
    """``target = (x, y, θ)`` in the frame of ``ego = (x, y, θ, ...)`` (world frame, m, rad):
    ``(dx, dy)`` = ``R(-θ_ego) (p_target - p_ego)`` and ``dθ = θ_target - θ_ego`` wrapped to
    ``[-π, π)``; ``(3,)`` float64."""
    ex, ey, eth = float(ego[0]), float(ego[1]), float(ego[2])
    dx, dy = float(target[0]) - ex, float(target[1]) - ey
    c, s = math.cos(eth), math.sin(eth)
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(float(target[2]) - eth)])


# ------------------------------------------------------------------------------- checks
def missing_keys(observation: Any, keys: Iterable[str] = BASE_KEYS) -> tuple[str, ...]:
    """The names in ``keys`` that ``observation`` lacks, in the order of ``keys``; empty when
    it has them all.

    ``observation`` is an observation dict (single or batched) or a ``spaces.Dict``; anything
    that is not a mapping lacks every key (e.g. a flattened array).
    """
    present = observation.spaces if isinstance(observation, spaces.Dict) else observation
    if not isinstance(present, Mapping):
        return tuple(keys)
    return tuple(key for key in keys if key not in present)
