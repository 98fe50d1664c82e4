"""Episode metrics computed from the info stream of a rollout, and confidence intervals.

Nothing here knows about planners: :func:`episode_metrics` reads the ``info`` dicts the envs
return on every step (``is_success``, ``collision``, ``offroad``, ``cost``, ``clearance``,
``distance_to_goal``, ``time``), the commanded actions and the ego poses, so any policy is
measured alike.

    obs, info0 = env.reset(seed=0)
    infos, actions, poses = [], [], [obs["ego"]]
    while not (terminated or truncated):
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        infos.append(info); actions.append(action); poses.append(obs["ego"])
    m = episode_metrics(infos, actions, env.unwrapped.dt, poses=poses, initial_info=info0)

Besides the paper's measures (success, collision, clearance, path length, jerk of the command)
it computes the field-standard ones, each a pure function with its own docstring:
:func:`min_time_to_collision` (constant-velocity TTC from consecutive clearances),
:func:`jerk_violations` (nuPlan's comfort limits on longitudinal and total jerk of the ego's
motion), :func:`route_progress` (fraction of the start-to-goal distance covered) and the
number of steps off the drivable area.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = [
    "MAX_JERK_MPS3",
    "MAX_LON_JERK_MPS3",
    "EpisodeMetrics",
    "clopper_pearson",
    "episode_metrics",
    "jerk_violations",
    "min_time_to_collision",
    "route_progress",
]

#: nuPlan's comfort limit on the longitudinal jerk, |d a_lon / dt| (m/s³)
MAX_LON_JERK_MPS3 = 4.13
#: nuPlan's comfort limit on the magnitude of the jerk vector, |d³p / dt³| (m/s³)
MAX_JERK_MPS3 = 8.37


@dataclass(frozen=True)
class EpisodeMetrics:
    """What one episode measured. Times in s, lengths in m."""

    success: bool  #: the goal was reached (``info["is_success"]`` on some step)
    collision: bool  #: the ego touched an obstacle (true geometry) on some step
    offroad: bool  #: a footprint corner left the drivable area on some step
    cost: float  #: sum of ``info["cost"]`` over the steps (1 per unsafe step)
    time_to_goal_s: float  #: time of the first successful step (s); NaN if never reached
    duration_s: float  #: time of the last step (s)
    path_length_m: float  #: length of the ego's (x, y) polyline (m); NaN without poses
    min_clearance_m: float  #: smallest ``info["clearance"]`` (m); inf with nothing to hit
    mean_abs_jerk: float  #: mean |jerk| of the commanded linear motion; see episode_metrics
    lane_departures: int  #: number of times the ego went from on-road to off-road
    steps: int  #: number of env steps
    offroad_steps: int = 0  #: steps with ``info["offroad"]`` (outside the drivable area)
    min_ttc_s: float = math.inf  #: smallest constant-velocity TTC (s); see min_time_to_collision
    lon_jerk_violations: int = 0  #: steps with |longitudinal jerk| > MAX_LON_JERK_MPS3
    jerk_violations: int = 0  #: steps with |jerk vector| > MAX_JERK_MPS3
    progress: float = (
        math.nan
    )  #: fraction of the start-to-goal distance covered; see route_progress

    def as_dict(self) -> dict[str, Any]:
        """The metrics as a plain dict (field name -> value)."""
        return asdict(self)


def _flag(info: Mapping[str, Any], key: str) -> bool:
    return bool(info.get(key, False))


def episode_metrics(
    infos: Sequence[Mapping[str, Any]],
    actions: Sequence[Any] | np.ndarray,
    dt: float,
    *,
    poses: Sequence[Any] | np.ndarray | None = None,
    jerk_order: int = 2,
    initial_info: Mapping[str, Any] | None = None,
) -> EpisodeMetrics:
    """Metrics of one episode.

    Args:
        infos: the ``info`` dict of every ``env.step`` (not the one of ``reset``), in order.
        actions: the commanded control of every step, ``(T, nu)``; column 0 is the linear
            command (speed ``v`` in m/s for the differential-drive envs, acceleration in m/s²
            for a bicycle).
        dt: control period (s).
        poses: ego poses, ``(T + 1, ≥ 2)`` (the reset pose, then one per step; x, y in m),
            for the path length. ``None`` gives a NaN path length.
        jerk_order: how many finite differences of column 0 of ``actions`` make a jerk:
            2 when it commands a speed (jerk = Δ²v / dt², the default, for ``(v, ω)``),
            1 when it commands an acceleration (jerk = Δa / dt).
        initial_info: the ``info`` of ``env.reset``, for the start distance of
            :func:`route_progress` (its ``distance_to_goal``); ``None`` gives a NaN progress.

    ``mean_abs_jerk`` is the mean of ``|Δ^jerk_order u₀| / dt^jerk_order`` over the episode
    (m/s³), from the commanded (not the measured) controls; NaN when the episode has fewer
    than ``jerk_order + 1`` steps. ``time_to_goal_s`` and ``duration_s`` read
    ``info["time"]`` when the env provides it, else ``(k + 1) · dt``. ``min_ttc_s``,
    ``lon_jerk_violations`` / ``jerk_violations`` and ``progress`` are
    :func:`min_time_to_collision`, :func:`jerk_violations` (of ``poses``; 0 without them) and
    :func:`route_progress`.
    """
    if not float(dt) > 0:
        raise ValueError(f"dt must be > 0 s, got {dt!r}")
    if jerk_order not in (1, 2):
        raise ValueError(
            f"jerk_order must be 1 (acceleration command) or 2 (speed), got {jerk_order}"
        )
    steps = len(infos)
    u = np.asarray(actions, dtype=float)
    if u.ndim == 1:  # one scalar command per step
        u = u.reshape(-1, 1)
    if len(u) != steps:
        raise ValueError(f"need one action per info: got {len(u)} actions and {steps} infos")

    def time_of(k: int) -> float:
        t = infos[k].get("time")
        return float(t) if t is not None else (k + 1) * float(dt)

    success_steps = [k for k, info in enumerate(infos) if _flag(info, "is_success")]
    time_to_goal = time_of(success_steps[0]) if success_steps else math.nan
    duration = time_of(steps - 1) if steps else 0.0

    offroad = [_flag(info, "offroad") for info in infos]
    departures = sum(1 for k, o in enumerate(offroad) if o and (k == 0 or not offroad[k - 1]))

    clearances = [float(info["clearance"]) for info in infos if "clearance" in info]
    min_clearance = min(clearances) if clearances else math.inf

    if poses is None:
        path_length = math.nan
    else:
        xy = np.asarray(poses, dtype=float).reshape(len(poses), -1)[:, :2]
        path_length = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0

    if steps > jerk_order and u.size:
        jerk = np.diff(u[:, 0], n=jerk_order) / float(dt) ** jerk_order
        mean_abs_jerk = float(np.mean(np.abs(jerk)))
    else:
        mean_abs_jerk = math.nan

    times = [time_of(k) for k in range(steps)]
    lon_viol, total_viol = (0, 0) if poses is None else jerk_violations(poses, dt)
    d_start = None if initial_info is None else initial_info.get("distance_to_goal")
    d_end = infos[-1].get("distance_to_goal") if steps else d_start

    return EpisodeMetrics(
        success=bool(success_steps),
        collision=any(_flag(info, "collision") for info in infos),
        offroad=any(offroad),
        cost=float(sum(float(info.get("cost", 0.0)) for info in infos)),
        time_to_goal_s=time_to_goal,
        duration_s=duration,
        path_length_m=path_length,
        min_clearance_m=min_clearance,
        mean_abs_jerk=mean_abs_jerk,
        lane_departures=departures,
        steps=steps,
        offroad_steps=sum(offroad),
        min_ttc_s=min_time_to_collision(
            [float(info.get("clearance", math.inf)) for info in infos], times
        ),
        lon_jerk_violations=lon_viol,
        jerk_violations=total_viol,
        progress=route_progress(d_start, d_end),
    )


def min_time_to_collision(
    clearances: Sequence[float] | np.ndarray, times: Sequence[float]
) -> float:
    """The smallest constant-velocity time-to-collision of an episode (s).

    With ``c_k`` the clearance after step ``k`` (``info["clearance"]``: true distance from the
    ego footprint to the nearest obstacle, m) at time ``t_k``, the closing speed over step
    ``k ≥ 1`` is ``r_k = (c_{k-1} − c_k) / (t_k − t_{k-1})`` and, when ``r_k > 0``,
    ``TTC_k = c_k / r_k``: the time until contact if the gap kept closing at that speed. The
    result is ``min_k TTC_k``; 0 on a step in contact (``c_k <= 0``); ``inf`` when the gap
    never closes or a clearance is not finite (nothing to hit). The nearest obstacle may
    change between steps; the rate is that of the nearest-obstacle distance either way.
    """
    c = np.asarray(clearances, dtype=float)
    t = np.asarray(times, dtype=float)
    if c.shape != t.shape:
        raise ValueError(f"need one time per clearance: got {t.shape} and {c.shape}")
    if c.size and np.any(c <= 0.0):
        return 0.0
    if c.size < 2:
        return math.inf
    prev, now, dt = c[:-1], c[1:], np.diff(t)
    ok = np.isfinite(prev) & np.isfinite(now) & (dt > 0) & (now < prev)
    if not np.any(ok):
        return math.inf
    rate = (prev[ok] - now[ok]) / dt[ok]
    return float(np.min(now[ok] / rate))


def jerk_violations(
    poses: Sequence[Any] | np.ndarray,
    dt: float,
    *,
    max_lon_jerk: float = MAX_LON_JERK_MPS3,
    max_jerk: float = MAX_JERK_MPS3,
) -> tuple[int, int]:
    """Steps whose ego jerk exceeds nuPlan's comfort limits: ``(longitudinal, total)``.

    From the poses ``p_k = (x, y, θ)`` (``T + 1`` of them, one per step, m and rad) by finite
    differences without smoothing: velocity ``v_k = (p_{k+1} − p_k) / dt``, longitudinal speed
    ``s_k = v_k · (cos θ_k, sin θ_k)``; longitudinal jerk ``Δ²s / dt²``, total jerk
    ``|Δ³p| / dt³`` (the magnitude of the jerk vector). Counts the values whose magnitude
    exceeds ``max_lon_jerk`` (4.13 m/s³) and ``max_jerk`` (8.37 m/s³). nuPlan smooths the
    signals with a Savitzky–Golay filter first; these are the raw differences, so a speed
    command that jumps (a differential drive) shows up as it is.
    """
    if not float(dt) > 0:
        raise ValueError(f"dt must be > 0 s, got {dt!r}")
    p = np.asarray(poses, dtype=float).reshape(len(poses), -1)
    if len(p) < 4:
        return 0, 0
    xy = p[:, :2]
    vel = np.diff(xy, axis=0) / dt  # (T, 2)
    lon = 0
    if p.shape[1] >= 3:
        head = np.stack([np.cos(p[:-1, 2]), np.sin(p[:-1, 2])], axis=1)
        s = np.sum(vel * head, axis=1)
        lon = int(np.sum(np.abs(np.diff(s, n=2)) / dt**2 > max_lon_jerk))
    jerk = np.diff(xy, n=3, axis=0) / dt**3
    total = int(np.sum(np.hypot(jerk[:, 0], jerk[:, 1]) > max_jerk))
    return lon, total


def route_progress(start_distance: float | None, end_distance: float | None) -> float:
    """Fraction of the start-to-goal distance covered: ``1 − d_end / d_start``.

    ``d`` is ``info["distance_to_goal"]`` (m) at reset and after the last step. 1 at the goal
    centre, 0 where it started, negative when it ended farther away than it started; NaN when
    a distance is unknown or the start is at the goal.
    """
    if start_distance is None or end_distance is None:
        return math.nan
    d0, d1 = float(start_distance), float(end_distance)
    if not (math.isfinite(d0) and math.isfinite(d1)) or d0 <= 0.0:
        return math.nan
    return 1.0 - d1 / d0


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper–Pearson) confidence interval of a rate: ``k`` events in ``n`` trials.

    ``clopper_pearson(0, 100)`` is ``(0.0, 0.0362)``. With ``n = 0`` nothing is known and
    the interval is ``(0.0, 1.0)``.
    """
    from scipy.stats import beta

    k, n = int(k), int(n)
    if n < 0 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if n == 0:
        return 0.0, 1.0
    tail = (1.0 - confidence) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(tail, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - tail, k + 1, n - k))
    return lo, hi
