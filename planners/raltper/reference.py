"""The reference of the NMPC: the Hybrid A* path (paper Algorithm 1, line 4) and the local target.

:class:`ReferencePath` searches the path once per episode (and again after a stall or a
failed solve), samples ``N + 1`` reference states along it at the reference speed, and moves a
far goal to a local target (Algorithm 1, "get local target").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from planners.hybrid_astar import HybridAStar
from planners.raltper.config import RaltperConfig
from raltper_gym.dynamics import DifferentialDrive, KinematicBicycle, VehicleModel
from raltper_gym.geometry import Ellipse, Polygon
from raltper_gym.scenarios import Scenario

__all__ = ["ReferencePath", "local_target", "unwrap_from"]


def unwrap_from(reference: float, angles: np.ndarray) -> np.ndarray:
    """``angles`` unwrapped into a continuous sequence starting near ``reference``."""
    out = np.unwrap(np.asarray(angles, dtype=float))
    return out + 2 * math.pi * np.round((reference - out[0]) / (2 * math.pi))


def local_target(
    x0: np.ndarray, goal: np.ndarray, distance: float | None, past_goal: bool
) -> np.ndarray:
    """The goal moved back along its heading to at most ``distance`` ahead of the ego.

    With the goal pose ``(x_g, y_g, θ_g)`` and ``s`` the ego's distance behind the goal
    along ``(cos θ_g, sin θ_g)``, the target is ``goal − max(0, s − D) (cos θ_g, sin θ_g)``
    (m): on a road whose goal heading is the road's direction, a point D ahead of the ego
    on the goal lane (with ``past_goal`` also when ``s < D``). A goal without a heading is
    clamped along the straight line instead. ``distance=None`` returns the goal.
    """
    if distance is None:
        return goal
    g = np.asarray(goal, dtype=float)
    if g.size >= 3:
        e = np.array([math.cos(float(g[2])), math.sin(float(g[2]))])
    else:
        gap = g[:2] - x0[:2]
        e = gap / max(float(np.hypot(*gap)), 1e-9)
    behind = float(e @ (g[:2] - x0[:2]))
    if behind <= distance and not past_goal:
        return g
    out = g.copy()
    out[:2] = g[:2] - (behind - distance) * e
    return out


class ReferencePath:
    """The Hybrid A* path of one episode and the reference states sampled along it."""

    def __init__(
        self,
        model: VehicleModel,
        scenario: Scenario,
        config: RaltperConfig,
        plan_footprint: Polygon,
        horizon: int,
        dt: float,
    ) -> None:
        self.model = model
        self.scenario = scenario
        self.config = config
        self._plan_footprint = plan_footprint
        self.N, self.dt = int(horizon), float(dt)
        self._astar_instance: HybridAStar | None = None
        self._avoiding_instance: HybridAStar | None = None
        #: disks the searches keep clear of besides the static obstacles (:meth:`keep_clear`)
        self.avoid: tuple[Ellipse, ...] = ()
        self.path: np.ndarray | None = None
        self.searches = 0

    @property
    def astar(self) -> HybridAStar:
        """The Hybrid A* of this scenario, built on first use (its grids cost ~10 ms)."""
        if self._astar_instance is None:
            self._astar_instance = self._hybrid_astar()
        return self._astar_instance

    def _hybrid_astar(self, extra: tuple[Ellipse, ...] = ()) -> HybridAStar:
        """A Hybrid A* of the planning footprint among the static obstacles and ``extra``."""
        sc = self.scenario
        sc = replace(
            sc, footprint=self._plan_footprint, static_obstacles=(*sc.static_obstacles, *extra)
        )
        return HybridAStar.from_scenario(sc, self.config.astar)

    def keep_clear(self, disks: Sequence[Ellipse]) -> None:
        """Make the next searches keep clear of ``disks`` as well (e.g. the pedestrians that
        stood in the way at a stall, :class:`~planners.raltper.planner.RaltperPlanner`): a
        search first looks for a path around them and the static obstacles, and only when
        there is none for one around the static obstacles alone. Empty: the static ones
        only. Applies where the path is searched (a map with static obstacles)."""
        self.avoid = tuple(disks)
        self._avoiding_instance = None

    def search(self, pose: np.ndarray) -> np.ndarray:
        """Search the path from ``pose`` (a straight line to the goal on an empty map or when
        no path exists, which keeps the NMPC well posed; it brakes if blocked)."""
        self.searches += 1
        self.path = self._search(pose)
        return self.path

    def _search(self, pose: np.ndarray) -> np.ndarray:
        if self.scenario.static_obstacles:
            if self.avoid:
                path = self._search_with(self._avoiding(), pose)
                if path is not None:
                    return path
            path = self._search_with(self.astar, pose)
            if path is not None:
                return path
        g = np.asarray(self.scenario.goal, dtype=float)
        n = max(2, int(np.hypot(*(g[:2] - pose[:2])) / 0.1))
        xy = np.linspace(pose[:2], g[:2], n)
        th = np.full(n, math.atan2(g[1] - pose[1], g[0] - pose[0]))
        return np.column_stack((xy, th))

    def _avoiding(self) -> HybridAStar:
        """The Hybrid A* of the static obstacles and the :attr:`avoid` disks."""
        if self._avoiding_instance is None:
            self._avoiding_instance = self._hybrid_astar(self.avoid)
        return self._avoiding_instance

    def _search_with(self, astar: HybridAStar, pose: np.ndarray) -> np.ndarray | None:
        """``astar``'s path from ``pose`` to the goal (through its approach, if one is set and
        free), or None when it finds none."""
        start = [float(v) for v in pose[:3]]
        approach = self._approach_path(astar, pose)
        if approach is not None:
            res = astar.plan(start, [float(v) for v in approach[0]])
            if res.success and len(res.path) >= 2:
                return np.vstack([np.asarray(res.path, dtype=float), approach[1:]])
        res = astar.plan(start, [float(v) for v in self.scenario.goal])
        if res.success and len(res.path) >= 2:
            return np.asarray(res.path, dtype=float)
        return None

    def _approach_path(self, astar: HybridAStar, pose: np.ndarray) -> np.ndarray | None:
        """The straight ``goal_approach_m`` into the goal pose (its first pose is where the
        search should end), or None: no approach set, no goal heading, the ego already on
        the approach line's last stretch, or the straight motion not free."""
        length = self.config.goal_approach_m
        g = np.asarray(self.scenario.goal, dtype=float).reshape(-1)
        if length <= 0.0 or g.size < 3:
            return None
        e = np.array([math.cos(float(g[2])), math.sin(float(g[2]))])
        if float(np.hypot(*(g[:2] - pose[:2]))) <= length:
            return None
        pre = g[:2] - length * e
        step = self.config.astar.collision_step
        if not astar.checker.motion_free(
            float(pre[0]), float(pre[1]), float(g[2]), 0.0, length, step
        ):
            return None
        n = max(2, math.ceil(length / self.config.astar.path_resolution) + 1)
        xy = pre + np.linspace(0.0, length, n)[:, None] * e
        return np.column_stack((xy, np.full(n, float(g[2]))))

    def sample(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """N+1 states along the path from the point closest to ``x0``, and N controls."""
        assert self.path is not None, "search() first"
        path, N, dt, model = self.path, self.N, self.dt, self.model
        v_ref = self.config.reference_speed or 0.8 * float(model.control_upper[0])
        if isinstance(model, KinematicBicycle):
            v_ref = self.config.reference_speed or max(float(x0[3]), 1.0)
        seg = np.hypot(*np.diff(path[:, :2], axis=0).T)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        i0 = int(np.argmin(np.hypot(path[:, 0] - x0[0], path[:, 1] - x0[1])))
        targets = s[i0] + v_ref * dt * np.arange(N + 1)
        targets = np.minimum(targets, s[-1])
        xs = np.interp(targets, s, path[:, 0])
        ys = np.interp(targets, s, path[:, 1])
        ths = np.interp(targets, s, unwrap_from(float(x0[2]), path[:, 2]))
        states = np.zeros((N + 1, model.nx))
        states[:, 0], states[:, 1], states[:, 2] = xs, ys, ths
        states[0, :3] = x0[:3]
        controls = np.zeros((N, model.nu))
        ds = np.diff(targets)
        if isinstance(model, DifferentialDrive):
            controls[:, 0] = ds / dt
            controls[:, 1] = np.diff(ths) / dt
        elif isinstance(model, KinematicBicycle):
            # reverse segments of a Hybrid A* path (travel against the heading) go backwards
            step = np.diff(path[:, :2], axis=0)
            fwd = step[:, 0] * np.cos(path[:-1, 2]) + step[:, 1] * np.sin(path[:-1, 2])
            sign = np.where(fwd < 0.0, -1.0, 1.0) if len(fwd) else np.ones(1)
            seg_of = np.clip(np.searchsorted(s, targets[1:], side="left") - 1, 0, len(sign) - 1)
            v = np.concatenate([[float(x0[3])], sign[seg_of] * ds / dt])
            states[:, 3] = v
            controls[:, 0] = np.diff(v) / dt
        return states, np.clip(controls, model.control_lower, model.control_upper)
