"""Episode metrics computed from the info stream of a rollout, and confidence intervals.

Nothing here knows about planners: :func:`episode_metrics` reads the ``info`` dicts the envs
return on every step (``is_success``, ``collision``, ``offroad``, ``cost``, ``clearance``,
``time``), the commanded actions and the ego poses, so any policy is measured alike.

    infos, actions, poses = [], [], [obs["ego"]]
    while not (terminated or truncated):
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        infos.append(info); actions.append(action); poses.append(obs["ego"])
    m = episode_metrics(infos, actions, env.unwrapped.dt, poses=poses)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["EpisodeMetrics", "clopper_pearson", "episode_metrics"]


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

    ``mean_abs_jerk`` is the mean of ``|Δ^jerk_order u₀| / dt^jerk_order`` over the episode
    (m/s³), from the commanded (not the measured) controls; NaN when the episode has fewer
    than ``jerk_order + 1`` steps. ``time_to_goal_s`` and ``duration_s`` read
    ``info["time"]`` when the env provides it, else ``(k + 1) · dt``.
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
    )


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
