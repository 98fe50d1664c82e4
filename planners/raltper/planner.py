"""The RALTPER loop for one env: track → predict → risk regions → NMPC → u₀ (paper Algorithm 1).

:class:`RaltperPlanner` drives one environment (one scenario at a time);
:class:`~planners.raltper.policy.RaltperPolicy` wraps one planner per environment index behind
SB3's ``predict``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields, replace
from typing import Any, Literal

import numpy as np

from planners.hybrid_astar import HybridAStar
from planners.nmpc import EllipseSlot, NMPCConfig, NMPCProblem, PlanResult, PolygonSlot
from planners.prediction import MultiObstacleTracker, make_tracker
from planners.raltper.config import RaltperConfig
from planners.risk import allocate_alpha, check_alpha, kappa
from raltper_gym.dynamics import DifferentialDrive, KinematicBicycle, VehicleModel
from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, distance, wrap_angle
from raltper_gym.scenarios import Scenario

__all__ = ["RaltperPlanner"]


# ------------------------------------------------------------------------------- problem cache
_PROBLEMS: dict[tuple[Any, ...], NMPCProblem] = {}


def _problem(model: VehicleModel, footprint: Polygon | Disk, cfg: NMPCConfig) -> NMPCProblem:
    """Build (or reuse) the NLP for this model, footprint and slot layout."""
    shape_key: tuple[Any, ...]
    if isinstance(footprint, Disk):
        shape_key = ("disk", float(footprint.radius))
    else:
        shape_key = ("polygon", np.round(footprint.vertices, 9).tobytes())
    build = tuple((f.name, getattr(cfg, f.name)) for f in fields(cfg) if f.name != "ipopt_options")
    build += (("ipopt_options", tuple(sorted(cfg.ipopt_options.items()))),)
    key = (repr(model), shape_key, build)
    if key not in _PROBLEMS:
        _PROBLEMS[key] = NMPCProblem(model, footprint, cfg)
    return _PROBLEMS[key]


def _unwrap_from(reference: float, angles: np.ndarray) -> np.ndarray:
    """``angles`` unwrapped into a continuous sequence starting near ``reference``."""
    out = np.unwrap(np.asarray(angles, dtype=float))
    return out + 2 * math.pi * np.round((reference - out[0]) / (2 * math.pi))


class RaltperPlanner:
    """The RALTPER loop for one environment (one scenario at a time)."""

    def __init__(
        self,
        model: VehicleModel,
        scenario: Scenario,
        config: RaltperConfig | None = None,
        *,
        n_dynamic: int = 1,
        alpha: float = 0.1,
        dynamic_shape: Literal["disk", "box"] = "disk",
        measurement_noise_std: float | None = None,
    ) -> None:
        self._cycle_kappa = 0.0
        self.model = model
        self.config = cfg = config or RaltperConfig()
        self.alpha = check_alpha(cfg.alpha if cfg.alpha is not None else alpha)
        self.n_dynamic = int(n_dynamic)
        #: "disk": walkers (Gaussian ellipses, d_min = r + margin); "box": cars, rectangles of
        #: the observed size and heading with a Gaussian centre (docs/math.md 3)
        self.dynamic_shape = dynamic_shape
        self._measurement_std = measurement_noise_std
        self.N = int(cfg.horizon)
        self.scenario = scenario
        self.stats = {
            "fallbacks": 0,
            "stalls": 0,
            "replans": 0,
            "solves": 0,
            "failures": 0,
            "cap_hits": 0,
        }
        self.reset(scenario)

    # ------------------------------------------------------------------ episode setup
    def reset(self, scenario: Scenario | None = None) -> None:
        """Start a new episode on ``scenario`` (default: the current one)."""
        if scenario is not None:
            self.scenario = scenario
        sc, cfg = self.scenario, self.config
        self.dt = float(sc.dt)
        fp = sc.footprint
        if cfg.footprint == "disk":
            radius = float(np.max(np.hypot(fp.vertices[:, 0], fp.vertices[:, 1])))
            self.footprint: Polygon | Disk = Disk(np.zeros(2), radius)
            n = 32
            self._plan_footprint = Polygon.regular(n, radius / math.cos(math.pi / n))
        else:
            self.footprint = fp
            self._plan_footprint = fp
        #: why no plan can exist in this scenario (then every step brakes without solving)
        self.infeasible: str | None = None
        if isinstance(self.footprint, Disk):
            room = sc.drivable.inradius(sc.drivable.centroid)
            if self.footprint.radius + cfg.nmpc.drivable_margin > room:
                self.infeasible = (
                    f"the disk footprint (radius {self.footprint.radius:.2f} m) does not fit "
                    f"the drivable area (inradius {room:.2f} m)"
                )
        self._reference_mode = cfg.reference
        if cfg.reference == "auto":
            self._reference_mode = "path" if sc.static_obstacles else "previous"
        self._static_polygons = [s for s in sc.static_obstacles if isinstance(s, Polygon)]
        self._static_ellipses = [s for s in sc.static_obstacles if not isinstance(s, Polygon)]
        n_faces = max([p.A.shape[0] for p in self._static_polygons], default=4)
        boxes = self.dynamic_shape == "box"
        self._n_dyn_ellipses = 0 if boxes else self.n_dynamic
        self._n_dyn_polygons = self.n_dynamic if boxes else 0
        nmpc_cfg = replace(
            cfg.nmpc,
            horizon=self.N,
            dt=self.dt,
            n_ellipse_slots=len(self._static_ellipses) + self._n_dyn_ellipses,
            n_polygon_slots=len(self._static_polygons) + self._n_dyn_polygons,
            polygon_faces=max(cfg.nmpc.polygon_faces, n_faces),
            drivable_faces=max(cfg.nmpc.drivable_faces, sc.drivable.A.shape[0]),
        )
        self.problem = _problem(self.model, self.footprint, nmpc_cfg)
        self._poly_slots = [
            PolygonSlot.static(p, self.N, cfg.static_margin) for p in self._static_polygons
        ]
        self._static_ellipse_slots = [self._static_ellipse_slot(s) for s in self._static_ellipses]
        self._astar_instance: HybridAStar | None = None
        self.tracks = MultiObstacleTracker(self._make_tracker, by_index=True, factory_takes_id=True)
        self._birth_options: dict[int, dict[str, Any]] = {}
        #: the obstacle id each slot's track belongs to (observation key "obstacles_id")
        self._slot_ids: dict[int, int] = {}
        self._prev: PlanResult | None = None
        self._u_prev = np.zeros(self.model.nu)
        self._path: np.ndarray | None = None
        self._seed_from_path = True
        self._progress: list[tuple[float, float]] = []
        self._t = 0.0
        self.last_info: dict[str, Any] = {}

    def _static_ellipse_slot(self, shape: Shape) -> EllipseSlot:
        if isinstance(shape, Disk):
            S = np.eye(2) * shape.radius**2
            c = np.asarray(shape.center, dtype=float)
        elif isinstance(shape, Ellipse):
            S = np.asarray(shape.shape, dtype=float)
            c = np.asarray(shape.center, dtype=float)
        else:
            raise TypeError(f"static ellipse slots take an Ellipse or a Disk, got {shape!r}")
        return EllipseSlot(
            np.tile(c, (self.N, 1)), np.tile(S, (self.N, 1, 1)), 1.0, self.config.static_margin
        )

    def _pedestrian_prior(self, slot: int) -> tuple[float, float, float, dict[str, Any]]:
        """(radius, process σ, measurement σ, tracker options) for a dynamic slot."""
        peds = self.scenario.pedestrians
        opts = dict(self.config.tracker_options)
        if slot < len(peds):
            p = peds[slot]
            if self.config.tracker == "kf":
                opts.setdefault("lateral_reversion", p.lateral_reversion)
                opts.setdefault("lateral_reference", p.lateral_reference)
                opts.setdefault("initial_velocity", (p.speed, 0.0))
            return p.radius, p.process_noise_std, p.measurement_noise_std, opts
        r = 0.1 if self._measurement_std is None else self._measurement_std
        q = self.config.obstacle_process_std
        if self.dynamic_shape == "box":  # cars: speed changes dominate the motion noise
            if self.config.tracker == "kf":
                opts.setdefault("velocity_std", 0.2)
            return 0.0, 0.1 if q is None else q, max(r, 1e-3), opts
        return self.config.obstacle_radius, 0.05 if q is None else q, max(r, 1e-3), opts

    def _make_tracker(self, measurement: np.ndarray, slot: int) -> Any:
        _, q, r, opts = self._pedestrian_prior(slot)
        opts = {**opts, **self._birth_options.get(slot, {})}
        return make_tracker(self.config.tracker, measurement, self.dt, r, q, **opts)

    @property
    def _astar(self) -> HybridAStar:
        """The Hybrid A* of this scenario, built on first use (its grids cost ~10 ms)."""
        if self._astar_instance is None:
            sc = replace(self.scenario, footprint=self._plan_footprint)
            self._astar_instance = HybridAStar.from_scenario(sc, self.config.astar)
        return self._astar_instance

    # ------------------------------------------------------------------ reference path
    def _search_path(self, pose: np.ndarray) -> np.ndarray:
        self.stats["replans"] += 1
        if self.scenario.static_obstacles:
            start = [float(v) for v in pose[:3]]
            approach = self._approach_path(pose)
            if approach is not None:
                res = self._astar.plan(start, [float(v) for v in approach[0]])
                if res.success and len(res.path) >= 2:
                    return np.vstack([np.asarray(res.path, dtype=float), approach[1:]])
            res = self._astar.plan(start, [float(v) for v in self.scenario.goal])
            if res.success and len(res.path) >= 2:
                return np.asarray(res.path, dtype=float)
        # an empty map (or no path): the straight line to the goal is the search's answer
        # no path: a straight line to the goal keeps the NMPC well posed; it will brake if blocked
        g = np.asarray(self.scenario.goal, dtype=float)
        n = max(2, int(np.hypot(*(g[:2] - pose[:2])) / 0.1))
        xy = np.linspace(pose[:2], g[:2], n)
        th = np.full(n, math.atan2(g[1] - pose[1], g[0] - pose[0]))
        return np.column_stack((xy, th))

    def _approach_path(self, pose: np.ndarray) -> np.ndarray | None:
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
        if not self._astar.checker.motion_free(
            float(pre[0]), float(pre[1]), float(g[2]), 0.0, length, self.config.astar.collision_step
        ):
            return None
        n = max(2, math.ceil(length / self.config.astar.path_resolution) + 1)
        xy = pre + np.linspace(0.0, length, n)[:, None] * e
        return np.column_stack((xy, np.full(n, float(g[2]))))

    def _path_reference(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """N+1 states along the Hybrid A* path from the point closest to ``x0``, and controls."""
        assert self._path is not None
        path = self._path
        v_ref = self.config.reference_speed or 0.8 * float(self.model.control_upper[0])
        if isinstance(self.model, KinematicBicycle):
            v_ref = self.config.reference_speed or max(float(x0[3]), 1.0)
        seg = np.hypot(*np.diff(path[:, :2], axis=0).T)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        i0 = int(np.argmin(np.hypot(path[:, 0] - x0[0], path[:, 1] - x0[1])))
        targets = s[i0] + v_ref * self.dt * np.arange(self.N + 1)
        targets = np.minimum(targets, s[-1])
        xs = np.interp(targets, s, path[:, 0])
        ys = np.interp(targets, s, path[:, 1])
        th = _unwrap_from(float(x0[2]), path[:, 2])
        ths = np.interp(targets, s, th)
        states = np.zeros((self.N + 1, self.model.nx))
        states[:, 0], states[:, 1], states[:, 2] = xs, ys, ths
        states[0, :3] = x0[:3]
        controls = np.zeros((self.N, self.model.nu))
        ds = np.diff(targets)
        if isinstance(self.model, DifferentialDrive):
            controls[:, 0] = ds / self.dt
            controls[:, 1] = np.diff(ths) / self.dt
        elif isinstance(self.model, KinematicBicycle):
            # reverse segments of a Hybrid A* path (travel against the heading) go backwards
            step = np.diff(path[:, :2], axis=0)
            fwd = step[:, 0] * np.cos(path[:-1, 2]) + step[:, 1] * np.sin(path[:-1, 2])
            sign = np.where(fwd < 0.0, -1.0, 1.0) if len(fwd) else np.ones(1)
            seg_of = np.clip(np.searchsorted(s, targets[1:], side="left") - 1, 0, len(sign) - 1)
            v = np.concatenate([[float(x0[3])], sign[seg_of] * ds / self.dt])
            states[:, 3] = v
            controls[:, 0] = np.diff(v) / self.dt
        controls = np.clip(controls, self.model.control_lower, self.model.control_upper)
        return states, controls

    # ------------------------------------------------------------------ one control step
    def act(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, Any]]:
        """The control for one (unbatched) observation, with diagnostics."""
        _cfg, _N = self.config, self.N
        ego = np.asarray(obs["ego"], dtype=float)
        if not np.all(np.isfinite(ego)):
            raise ValueError(f"observation 'ego' must be finite, got {ego.tolist()}")
        x0 = np.zeros(self.model.nx)
        x0[: ego.size] = ego[: self.model.nx]
        if self._prev is not None:  # keep θ continuous with the previous plan
            th_prev = float(self._prev.states[1, 2])
            x0[2] = th_prev + wrap_angle(float(x0[2]) - th_prev)
        goal = np.asarray(obs.get("goal", self.scenario.goal), dtype=float)
        if not np.all(np.isfinite(goal)):
            raise ValueError("observation 'goal' must be finite")
        target = self._local_target(x0, goal)

        # 1. track and predict the dynamic obstacles
        slots, preds, radii = self._dynamic_slots(obs)
        if self.infeasible is not None:
            return self._infeasible_step(x0, preds, radii)
        if self.dynamic_shape == "box":
            ell_slots: list[EllipseSlot | None] = list(self._static_ellipse_slots)
            poly_slots: list[PolygonSlot | None] = [*self._poly_slots, *slots]
        else:
            ell_slots = [*self._static_ellipse_slots, *slots]
            poly_slots = list(self._poly_slots)
        shapes: list[Polygon | None] = [*self._static_polygons]
        shapes += [None] * (len(poly_slots) - len(shapes))

        # 2. reference and warm start
        if self._path is None or self._seed_from_path:
            self._path = self._search_path(x0)
        ref_states, ref_controls = self._path_reference(x0)
        if self._prev is None or self._seed_from_path:
            reference = ref_states
            w0 = self.problem.initial_guess(ref_states, ref_controls, ell_slots, poly_slots, shapes)
            lam_g0 = lam_x0 = None
            self._seed_from_path = False
        else:
            prev = self._prev
            shifted = np.vstack([prev.states[1:], prev.states[-1:]])
            reference = shifted if self._reference_mode == "previous" else ref_states
            w0 = self.problem.shift(prev.w, "w")
            w0[self.problem.w_slice("x0")] = x0
            lam_g0 = self.problem.shift(prev.lam_g, "g")
            lam_x0 = self.problem.shift(prev.lam_x, "w")
        reference = reference.copy()
        reference[:, 2] = _unwrap_from(float(x0[2]), reference[:, 2])

        # 3. solve
        p, lbg = self.problem.parameters(
            x0, target, reference, self._u_prev, self.scenario.drivable, ell_slots, poly_slots
        )
        #: what this cycle's NLP was given (for diagnostics and the naive-rebuild benchmark)
        self.last_inputs = {
            "x0": x0,
            "goal": target,
            "reference": reference,
            "ellipses": ell_slots,
            "polygons": poly_slots,
            "w0": w0,
        }
        res = self.problem.solve(p, lbg, w0, lam_g0, lam_x0)
        self.stats["solves"] += 1
        fallback = False
        how = None
        status = res.status
        self.stats["cap_hits"] += int(res.cap_hit)
        if res.feasible:
            u = self.model.clip_control(res.controls[0])
            self._prev = res
            plan, controls = res.states, res.controls
        else:
            self.stats["failures"] += 1
            fallback = True
            self.stats["fallbacks"] += 1
            u, plan, controls, how = self._fallback(x0, ell_slots, poly_slots)
            status = "fallback"
            self._seed_from_path = True  # re-seed the next solve from the path
            self._prev = None
        self._u_prev = u.copy()

        # 4. progress watchdog
        stalled = self._watchdog(x0, goal)

        kap = self._cycle_kappa
        info: dict[str, Any] = {
            "status": status,
            "solver_status": res.status,
            "success": bool(res.feasible),
            "slack": float(res.slack),
            "fallback": fallback,
            "iterations": res.iterations,
            "solve_ms": res.solve_ms,
            "plan": plan,
            "controls": controls,
            "predictions": preds,
            "kappa": kap,
            "d_min": radii,
            "stalled": stalled,
            "fallback_kind": how,  # None, "shifted" (previous plan, re-checked) or "brake"
            "risk_ellipses": self._risk_ellipses(preds, kap),
        }
        self._t += self.dt
        self.last_info = info
        return u, info

    def _local_target(self, x0: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The goal moved back along its heading to at most ``local_target_distance`` ahead.

        With the goal pose ``(x_g, y_g, θ_g)`` and ``s`` the ego's distance behind the goal
        along ``(cos θ_g, sin θ_g)``, the target is ``goal − max(0, s − D) (cos θ_g, sin θ_g)``
        (m): on a road whose goal heading is the road's direction, a point D ahead of the ego
        on the goal lane (with ``local_target_past_goal`` also when ``s < D``). A goal without
        a heading is clamped along the straight line instead.
        """
        d_max = self.config.local_target_distance
        if d_max is None:
            return goal
        g = np.asarray(goal, dtype=float)
        if g.size >= 3:
            e = np.array([math.cos(float(g[2])), math.sin(float(g[2]))])
        else:
            gap = g[:2] - x0[:2]
            e = gap / max(float(np.hypot(*gap)), 1e-9)
        behind = float(e @ (g[:2] - x0[:2]))
        if behind <= d_max and not self.config.local_target_past_goal:
            return g
        out = g.copy()
        out[:2] = g[:2] - (behind - d_max) * e
        return out

    def _infeasible_step(
        self, x0: np.ndarray, preds: dict[str, np.ndarray], radii: np.ndarray
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Brake without solving: the scenario admits no plan for this footprint."""
        self.stats["fallbacks"] += 1
        u = self.model.stopping_control(x0, self.dt)
        info: dict[str, Any] = {
            "status": "fallback",
            "solver_status": "infeasible_footprint",
            "success": False,
            "fallback": True,
            "iterations": 0,
            "solve_ms": 0.0,
            "plan": np.array([x0, self.model.step(x0, u, self.dt)]),
            "controls": u[None],
            "predictions": preds,
            "kappa": self._cycle_kappa,
            "d_min": radii,
            "stalled": False,
            "fallback_kind": "brake",
            "risk_ellipses": [],
            "message": self.infeasible,
        }
        self._t += self.dt
        self.last_info = info
        return u, info

    def _step_alpha(self, n_observed: int) -> float:
        """The α of each chance constraint: per step and obstacle (paper), split over the
        horizon and the slots (``risk_allocation="horizon"``), or the risk budget β split over
        the horizon and the ``n_observed`` obstacles (Boole, docs/math.md 5)."""
        cfg = self.config
        if cfg.risk_budget is not None:
            return float(cfg.risk_budget) / (self.N * max(1, n_observed))
        return allocate_alpha(self.alpha, self.N, max(1, self.n_dynamic), cfg.risk_allocation)

    def _kappa(self, n_observed: int = 1) -> float:
        cfg = self.config
        if not cfg.risk_aware:
            return 0.0
        return kappa(self._step_alpha(n_observed), cfg.risk_bound)

    def _dynamic_slots(
        self, obs: dict[str, np.ndarray]
    ) -> tuple[list[Any], dict[str, np.ndarray], np.ndarray]:
        cfg, N = self.config, self.N
        meas = np.asarray(obs.get("obstacles", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
        mask = np.asarray(obs.get("obstacles_mask", np.ones(len(meas))), dtype=bool).reshape(-1)
        if not np.all(np.isfinite(meas[mask])):
            raise ValueError("observation 'obstacles' must be finite where obstacles_mask is 1")
        meas, mask = meas[: self.n_dynamic], mask[: self.n_dynamic]
        boxes = self.dynamic_shape == "box"
        if "obstacles_id" in obs:
            # a slot whose obstacle changed (sticky slots, highway) restarts its track: the new
            # obstacle must not inherit the old one's position and velocity estimates
            ids = np.asarray(obs["obstacles_id"]).reshape(-1)[: self.n_dynamic]
            for i in range(len(meas)):
                new_id = int(ids[i]) if mask[i] else -1
                if self._slot_ids.get(i, new_id) != new_id:
                    self.tracks.drop(i)
                self._slot_ids[i] = new_id
        if boxes:
            heading = np.asarray(obs["obstacles_heading"], dtype=float).reshape(-1)
            size = np.asarray(obs["obstacles_size"], dtype=float).reshape(-1, 2)
            speed = np.asarray(obs.get("obstacles_speed", np.zeros(len(meas))), dtype=float)
            live = self.tracks.tracks
            for i in range(len(meas)):
                if not mask[i] or i in live:
                    continue
                v = float(speed.reshape(-1)[i])
                h = float(heading[i])
                if self.config.tracker == "kf":
                    self._birth_options[i] = {
                        "initial_velocity": (v * math.cos(h), v * math.sin(h))
                    }
                else:  # CTRV trackers: start at the observed heading and speed
                    self._birth_options[i] = {"initial_heading": h, "initial_speed": v}
        self.tracks.update(meas, mask)
        kap = self._cycle_kappa = self._kappa(int(np.count_nonzero(mask)))
        slots: list[Any] = [None] * self.n_dynamic
        means, covs, radii = [], [], []
        for tid, pred in self.tracks.predict(N, self.dt):
            if tid >= self.n_dynamic or not mask[tid]:
                continue
            r = self._pedestrian_prior(tid)[0]
            if cfg.risk_aware:
                d_min = r + cfg.margin
                cov = pred.covs
            else:  # mean predictions, a fixed buffer (0 for the plain nominal MPC)
                d_min = r + cfg.nominal_margin
                cov = np.zeros_like(pred.covs)
            if boxes:
                body = Polygon.rectangle(
                    float(size[tid, 0]), float(size[tid, 1]), heading=float(heading[tid])
                )
                slots[tid] = PolygonSlot(body.A, body.b, pred.means, cov, kap, d_min)
            else:
                slots[tid] = EllipseSlot(pred.means, cov, kap, d_min)
            means.append(pred.means)
            covs.append(pred.covs)
            radii.append(d_min)
        preds = {
            "means": np.array(means).reshape(-1, N, 2),
            "covs": np.array(covs).reshape(-1, N, 2, 2),
        }
        return slots, preds, np.array(radii, dtype=float)

    def _risk_ellipses(self, preds: dict[str, np.ndarray], kap: float) -> list[Ellipse]:
        out = []
        k = max(kap, 1e-3)
        for means, covs in zip(preds["means"], preds["covs"], strict=True):
            for m, c in zip(means, covs, strict=True):
                out.append(Ellipse(m, k**2 * (c + 1e-9 * np.eye(2))))
        return out

    # ------------------------------------------------------------------ safety nets
    def _plan_is_safe(
        self,
        states: np.ndarray,
        ell_slots: Sequence[EllipseSlot | None],
        poly_slots: Sequence[PolygonSlot | None] = (),
    ) -> bool:
        """Exact check of a state sequence (steps 1..) against the current constraints."""
        sc = self.scenario
        for k, x in enumerate(states):
            body = self.footprint
            pose = x[:3]
            if isinstance(body, Disk):
                ego: Polygon | Disk = Disk(pose[:2], body.radius)
                corners = np.atleast_2d(pose[:2])
                inner = body.radius
            else:
                ego = body.transformed(pose)
                corners = ego.vertices
                inner = 0.0
            if np.any(corners @ sc.drivable.A.T > sc.drivable.b - inner + 1e-6):
                return False
            for poly in self._static_polygons:
                if distance(ego, poly) < self.config.static_margin - 1e-3:
                    return False
            for slot in ell_slots:
                if slot is None:
                    continue
                kk = min(k, len(slot.means) - 1)
                S = slot.kappa**2 * slot.covs[kk] + 1e-9 * np.eye(2)
                if distance(ego, Ellipse(slot.means[kk], S)) < slot.d_min - 1e-3:
                    return False
            for j, pslot in enumerate(poly_slots):
                if pslot is None or j < len(self._static_polygons):
                    continue
                kk = min(k, len(pslot.centers) - 1)
                # the car at its mean, each face pushed out by its κ-σ risk margin
                c = pslot.centers[kk]
                grow = pslot.kappa * np.sqrt(
                    np.einsum("ij,jk,ik->i", pslot.A, pslot.covs[kk], pslot.A)
                )
                car = Polygon.from_halfspaces(pslot.A, pslot.b + pslot.A @ c + grow)
                if distance(ego, car) < pslot.d_min - 1e-3:
                    return False
        return True

    def _fallback(
        self,
        x0: np.ndarray,
        ell_slots: Sequence[EllipseSlot | None],
        poly_slots: Sequence[PolygonSlot | None] = (),
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        """Shifted previous plan if it is still safe against the new predictions, else brake."""
        prev = self._prev
        if prev is not None and prev.controls.shape[0] > 1:
            states, controls = prev.states[1:], prev.controls[1:]
            if np.hypot(*(states[0, :2] - x0[:2])) < 0.05 and self._plan_is_safe(
                states[1:], ell_slots, poly_slots
            ):
                return self.model.clip_control(controls[0]), states, controls, "shifted"
        u = self.model.stopping_control(x0, self.dt)
        states = np.array([x0, self.model.step(x0, u, self.dt)])
        return u, states, u[None], "brake"

    def _watchdog(self, x0: np.ndarray, goal: np.ndarray) -> bool:
        d = float(np.hypot(*(x0[:2] - goal[:2])))
        self._progress.append((self._t, d))
        if d <= self.scenario.goal_tolerance:
            self._progress.clear()
            return False
        t_first, d_first = self._progress[0]
        if self._t - t_first >= self.config.stall_time_s:
            if d_first - d < self.config.stall_progress_m:
                self.stats["stalls"] += 1
                self._seed_from_path = True
                self._path = None
                self._progress.clear()
                return True
            while self._progress and self._t - self._progress[0][0] > self.config.stall_time_s:
                self._progress.pop(0)
        return False
