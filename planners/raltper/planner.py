"""The RALTPER loop for one env: track → predict → risk regions → NMPC → u₀ (paper Algorithm 1).

One control cycle of :meth:`RaltperPlanner.act`:

1. read the ego pose and the goal (a far goal becomes a local target);
2. track and predict the dynamic obstacles (:mod:`planners.raltper.tracking`);
3. take the reference (the Hybrid A* path, or the previous plan shifted) and a warm start;
4. solve the NMPC (soft constraints: feasible by construction, the slack reported);
5. decide what to execute (:mod:`planners.raltper.safety`, docs/math.md 8): a plan that
   meets every constraint (no slack, and the exact-geometry check passes) runs only if braking
   from its next state keeps the risk constraints against the current predictions over the
   contingency horizon; otherwise, if braking from *now* is verified, the planner brakes
   (it declines to enter a manoeuvre the predictions cannot support: it waits). A solve
   without a feasible plan is solved once more, cold, from the verified contingency (the kept
   one, braking, backing off, an evasive one): its plan is then treated as the cycle's own;
   failing that the verified contingency runs, else, of braking, the kept contingency, the
   soft plan and the evasive continuations, the one whose first likely failure comes last;
6. watch progress (a stall re-seeds the search).

:class:`~planners.raltper.policy.RaltperPolicy` wraps one planner per environment index
behind SB3's ``predict``.
"""

from __future__ import annotations

import copy
import math
import time
import warnings
from dataclasses import fields, replace
from typing import Any, Literal

import numpy as np

from planners.nmpc import EllipseSlot, NMPCConfig, NMPCProblem, PlanResult, PolygonSlot
from planners.raltper.config import RaltperConfig
from planners.raltper.reference import ReferencePath, local_target, unwrap_from
from planners.raltper.safety import Contingency, ProgressWatchdog, SafetyCheck, continuation
from planners.raltper.tracking import CycleObstacles, ObstacleTracks, estimate_now
from planners.risk import allocate_alpha, check_alpha
from raltper_gym.dynamics import DifferentialDrive, VehicleModel
from raltper_gym.envs.observation import EGO, GOAL
from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, point_distance, wrap_angle
from raltper_gym.scenarios import Scenario

__all__ = ["STATS_KEYS", "RaltperPlanner"]


def slot_means(slot: EllipseSlot | PolygonSlot) -> np.ndarray:
    """The predicted centres of a slot, ``(steps, 2)``."""
    return np.asarray(slot.means if isinstance(slot, EllipseSlot) else slot.centers)


#: the counts of :attr:`RaltperPlanner.stats` (one episode; the evaluation sums them)
STATS_KEYS = (
    "solves",  # NMPC solves
    "failures",  # solves without a feasible plan (slack, solver failure or exact check)
    "fallbacks",  # steps that ran something else than a solved plan after a failure
    "contingencies",  # fallbacks that ran a verified contingency
    "soft_plans",  # fallbacks that ran the soft NLP's plan (nothing verified; slack > 0)
    "brakes",  # fallbacks that braked (nothing verified and braking ranked first, or no
    # plan exists for the footprint)
    "continuations",  # fallbacks that ran an unverified kept, backing-off or evasive one
    "waits",  # feasible plans declined: braking from their next state was not verified
    "unverified",  # plans run although no braking contingency could be verified
    "check_failures",  # solved plans the exact-geometry check rejected
    "reseeds",  # failed solves re-solved from the verified contingency into a feasible plan
    "reseed_waits",  # of the reseeds, those declined as a wait (the rest ran as the plan)
    "cap_hits",  # solves the CPU safety cap stopped
    "stalls",  # progress-watchdog stalls
    "replans",  # Hybrid A* searches
    "dropouts",  # non-finite obstacle measurements treated as not observed
    "interventions",  # proposals (safety-filter mode) replaced by a solved plan
)

#: the count of each unverified fallback decision (with ``contingencies``, the fallbacks)
_FALLBACK_COUNTS = {"soft": "soft_plans", "brake": "brakes", "continuation": "continuations"}

# ------------------------------------------------------------------------------- problem cache
_PROBLEMS: dict[tuple[Any, ...], NMPCProblem] = {}
#: CPU times (ms) of the first warm-started solves of each problem (the speed test)
_TEST_SOLVES: dict[int, list[float]] = {}
_N_TEST_SOLVES = 5


#: backends whose solver keeps state from one solve to the next (sqp-rti's persistent PIQP
#: solver, set up on its first QP, and its far-block and row-pattern memory): each planner
#: solves with its own copy of the cached problem, so that its actions do not depend on
#: the other planners of the process (another env of a vector env, an earlier episode)
_STATEFUL_BACKENDS = frozenset({"sqp-rti"})


def _problem(model: VehicleModel, footprint: Polygon | Disk, cfg: NMPCConfig) -> NMPCProblem:
    """Build (or reuse) the NLP for this model, footprint and slot layout (the cached one,
    never solved itself where the backend keeps state: see :func:`_own_problem`)."""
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


def _own_problem(template: NMPCProblem) -> NMPCProblem:
    """The problem a planner solves: the cached ``template`` itself for a backend without
    state between solves (IPOPT, fatrop: shared, as built), else a copy of it, made before
    it ever solved (so with a solver that is set up on the planner's own first QP)."""
    if template.config.backend in _STATEFUL_BACKENDS:
        return copy.deepcopy(template)
    return template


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
        self.model = model
        self.config = cfg = config or RaltperConfig()
        self.alpha = check_alpha(cfg.alpha if cfg.alpha is not None else alpha)
        self.n_dynamic = int(n_dynamic)
        #: "disk": walkers (Gaussian ellipses, d_min = r + margin); "box": cars, rectangles of
        #: the observed size and heading with a Gaussian centre (docs/math.md 3)
        self.dynamic_shape = dynamic_shape
        self._measurement_std = measurement_noise_std
        self.N = int(cfg.horizon)
        self.M = cfg.contingency_horizon if cfg.contingency else self.N
        self.scenario = scenario
        self.stats = dict.fromkeys(STATS_KEYS, 0)
        self.reset(scenario)

    # ------------------------------------------------------------------ episode setup
    def reset(self, scenario: Scenario | None = None) -> None:
        """Start a new episode on ``scenario`` (default: the current one)."""
        if scenario is not None:
            self.scenario = scenario
        sc, cfg = self.scenario, self.config
        self.dt = float(sc.dt)
        fp = sc.footprint
        plan_footprint = fp
        if cfg.footprint == "disk":
            radius = float(np.max(np.hypot(fp.vertices[:, 0], fp.vertices[:, 1])))
            self.footprint: Polygon | Disk = Disk(np.zeros(2), radius)
            n = 32
            plan_footprint = Polygon.regular(n, radius / math.cos(math.pi / n))
        else:
            self.footprint = fp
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
        static_ellipses = [s for s in sc.static_obstacles if not isinstance(s, Polygon)]
        n_faces = max([p.A.shape[0] for p in self._static_polygons], default=4)
        boxes = self.dynamic_shape == "box"
        asked = cfg.nmpc.dt
        if "dt" in cfg.nmpc.explicit_fields and asked != NMPCConfig.dt and asked != self.dt:
            raise ValueError(
                f"RaltperConfig.nmpc.dt={asked!r} is not used: the NMPC steps at the env's "
                f"dt ({self.dt} s); set the env's config['dt'] instead"
            )
        nmpc_cfg = replace(
            cfg.nmpc,
            horizon=self.N,
            dt=self.dt,
            n_ellipse_slots=len(static_ellipses) + (0 if boxes else self.n_dynamic),
            n_polygon_slots=len(self._static_polygons) + (self.n_dynamic if boxes else 0),
            polygon_faces=max(cfg.nmpc.polygon_faces, n_faces),
            drivable_faces=max(cfg.nmpc.drivable_faces, sc.drivable.A.shape[0]),
        )
        template = _problem(self.model, self.footprint, nmpc_cfg)
        self.problem = _own_problem(template)
        self._speed_key = id(template)  # the speed test counts per built problem
        self._poly_slots = [
            PolygonSlot.static(p, self.N, cfg.static_margin) for p in self._static_polygons
        ]
        self._static_ellipse_slots = [self._static_ellipse_slot(s) for s in static_ellipses]
        self.reference = ReferencePath(self.model, sc, cfg, plan_footprint, self.N, self.dt)
        self.safety = SafetyCheck(sc, self.footprint, cfg.static_margin)
        self.obstacles = ObstacleTracks(
            cfg,
            sc,
            self.dt,
            self.n_dynamic,
            self.dynamic_shape,
            self._measurement_std,
            self._step_alpha,
            ego_speed=self.model.max_speed,
            ego_reach=self.safety.reach,
        )
        self.watchdog = ProgressWatchdog(cfg.stall_time_s, cfg.stall_progress_m, sc.goal_tolerance)
        #: backing off and the evasive continuations (fixed by the model and M)
        self._evasive = [*self._retreat(), *self._escapes()]
        self._prev: PlanResult | None = None
        self._stored: Contingency | None = None
        #: whether this cycle's decision was a wait (a feasible plan declined)
        self._waited = False
        self._u_prev = np.zeros(self.model.nu)
        self._seed_from_path = True
        self._checked_input = False
        self._t = 0.0
        self.last_info: dict[str, Any] = {}

    @property
    def tracks(self) -> Any:
        """The multi-obstacle tracker of the episode."""
        return self.obstacles.tracks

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

    def _step_alpha(self, n_observed: int) -> float:
        """The α of each chance constraint: per step and obstacle (paper), split over the
        horizon and the slots (``risk_allocation="horizon"``), or the risk budget β split over
        the horizon and the ``n_observed`` obstacles (Boole, docs/math.md 5)."""
        cfg = self.config
        if cfg.risk_budget is not None:
            return float(cfg.risk_budget) / (self.N * max(1, n_observed))
        return allocate_alpha(self.alpha, self.N, max(1, self.n_dynamic), cfg.risk_allocation)

    # ------------------------------------------------------------------ input checks
    def _state_of(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        ego = np.asarray(obs[EGO], dtype=float)
        if not np.all(np.isfinite(ego)):
            raise ValueError(f"observation 'ego' must be finite, got {ego.tolist()}")
        goal = np.asarray(obs.get(GOAL, self.scenario.goal), dtype=float)
        if not np.all(np.isfinite(goal)):
            raise ValueError(f"observation 'goal' must be finite, got {goal.tolist()}")
        if not self._checked_input:
            self._check_fits_scenario(ego, goal)
            self._checked_input = True
        x0 = np.zeros(self.model.nx)
        x0[: ego.size] = ego[: self.model.nx]
        if self._prev is not None:  # keep θ continuous with the previous plan
            th_prev = float(self._prev.states[1, 2])
            x0[2] = th_prev + wrap_angle(float(x0[2]) - th_prev)
        return x0, goal

    def _check_fits_scenario(self, ego: np.ndarray, goal: np.ndarray) -> None:
        """``ValueError`` when the first observation of an episode cannot come from the
        scenario the planner was given: the goal outside its drivable area, or the ego
        farther outside it than one control step could carry a footprint corner."""
        area = self.scenario.drivable
        tol = self.scenario.goal_tolerance
        if np.max(area.A @ goal[:2] - area.b) > tol:
            raise ValueError(
                f"the observation does not match the env this policy was built for: its goal "
                f"{np.round(goal[:2], 2).tolist()} lies outside the scenario's drivable area "
                f"(bounds {np.round(self.scenario.bounds, 2).tolist()}); build the policy with "
                "from_env(env) on the env it acts in"
            )
        reach = float(np.max(np.hypot(*self.scenario.footprint.vertices.T)))
        reach += float(np.max(np.abs(self.model.control_upper))) * self.dt + 0.5
        if np.max(area.A @ ego[:2] - area.b) > reach:
            raise ValueError(
                f"the observation does not match the env this policy was built for: the ego "
                f"at {np.round(ego[:2], 2).tolist()} is outside the scenario's drivable area; "
                "build the policy with from_env(env) on the env it acts in"
            )

    # ------------------------------------------------------------------ one control step
    def act(
        self, obs: dict[str, np.ndarray], proposal: np.ndarray | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The control for one (unbatched) observation, with diagnostics.

        ``proposal`` (a control, e.g. an RL agent's action) makes the planner a safety
        filter: the proposal is kept (``last_info["decision"] == "proposal"``) when a
        risk-feasible continuation starts with it — the exact check passes at the state it
        leads to, and a continuation from there (braking, or holding it) verifies over the
        contingency horizon; otherwise the NMPC is solved with the proposal as the reference
        of ``u₀`` (the ``Δu₀`` cost pulls ``u₀`` towards it) and its plan is executed as
        usual (``"intervened": True``).
        """
        x0, goal = self._state_of(obs)
        target = local_target(
            x0, goal, self.config.local_target_distance, self.config.local_target_past_goal
        )
        obstacles = self.obstacles.update(obs, self.N, self.M)
        self.stats["dropouts"] += obstacles.dropouts
        if proposal is not None:
            proposal = self.model.clip_control(np.asarray(proposal, dtype=float).reshape(-1))
            kept = self._keep_proposal(x0, proposal, obstacles)
            if kept is not None:
                return kept
            self._u_prev = proposal  # the proposal is the reference of u0
            self.stats["interventions"] += 1
        if self.infeasible is not None:
            return self._infeasible_step(x0, obstacles)
        res = self._solve(x0, target, obstacles)
        res, u, plan, controls, decision = self._decide(x0, res, obstacles)
        self._u_prev = u.copy()
        stalled = self.watchdog(self._t, float(np.hypot(*(x0[:2] - goal[:2]))))
        if stalled:
            self.stats["stalls"] += 1
            self._seed_from_path = True
            self.reference.path = None
            self.reference.keep_clear(self._standing_disks(x0, obstacles))
        info = self._info(res, obstacles, plan, controls, decision, stalled=stalled)
        info["intervened"] = proposal is not None
        self._t += self.dt
        self.last_info = info
        return u, info

    def _standing_disks(self, x0: np.ndarray, obstacles: CycleObstacles) -> list[Ellipse]:
        """The standing pedestrians as disks for the path search after a stall
        (``RaltperConfig.stall_avoidance``): a pedestrian is standing when its predicted
        motion over the horizon stays within its risk radius ``r = d_min + κ σ`` (``σ`` the
        largest standard deviation of its mid-horizon prediction: the risk region a pass
        beside it meets) — a tracker's velocity estimate lags a stop, so a walker who
        stopped is predicted to creep on for a while. Its disk is centred at its current
        estimate, of radius ``r`` plus its predicted motion to mid-horizon (the creep stays
        inside), at most the room between it and the ego's footprint less the search's
        collision margin and 0.1 m (the search starts from the ego); one with less room than
        ``d_min`` is left out. Empty for cars and on a map without static obstacles (no
        search)."""
        if (
            not self.config.stall_avoidance
            or self.dynamic_shape != "disk"
            or not self.scenario.static_obstacles
        ):
            return []
        body = self.footprint.transformed(x0[:3])
        margin = self.config.astar.collision_margin + 0.1
        disks: list[Ellipse] = []
        for means, covs, d_min in zip(
            obstacles.means, obstacles.covs, obstacles.d_min, strict=True
        ):
            rows = len(means)
            if rows < 2:
                continue
            here = estimate_now(means)
            sigma = math.sqrt(max(float(np.linalg.eigvalsh(covs[rows // 2])[-1]), 0.0))
            risk = float(d_min) + obstacles.kappa * sigma
            if float(np.hypot(*(means[-1] - here))) > risk:
                continue  # walking: its prediction leaves its risk region
            creep = float(np.hypot(*(means[rows // 2] - here)))
            room = point_distance(body, here) - margin
            radius = min(risk + creep, room)
            if radius > float(d_min):
                disks.append(Ellipse(np.asarray(here, dtype=float), radius**2 * np.eye(2)))
        return disks

    def _keep_proposal(
        self, x0: np.ndarray, proposal: np.ndarray, obstacles: CycleObstacles
    ) -> tuple[np.ndarray, dict[str, Any]] | None:
        """``(proposal, info)`` when a verified continuation starts with ``proposal``."""
        x1 = self.model.step(x0, proposal, self.dt)
        hold = np.repeat(proposal[None], self.M, axis=0)
        nothing = np.zeros((0, self.model.nu))
        after, _ = self._verified(
            x1, [("brake", nothing), ("hold", hold)], obstacles, start_is_step=True
        )
        if after is None:
            return None
        self._stored = after
        self._u_prev = proposal.copy()
        self._prev = None  # a next solve starts from the path reference, not a plan not followed
        plan = np.vstack([x0, after.states])
        controls = np.vstack([proposal[None], after.controls])
        info = self._info(None, obstacles, plan, controls, "proposal")
        self._t += self.dt
        self.last_info = info
        return proposal, info

    def _solve(self, x0: np.ndarray, target: np.ndarray, obstacles: CycleObstacles) -> PlanResult:
        if self.dynamic_shape == "box":
            ell_slots: list[EllipseSlot | None] = list(self._static_ellipse_slots)
            poly_slots: list[PolygonSlot | None] = [*self._poly_slots, *obstacles.slots]  # type: ignore[list-item]
        else:
            ell_slots = [*self._static_ellipse_slots, *obstacles.slots]  # type: ignore[list-item]
            poly_slots = list(self._poly_slots)
        shapes: list[Polygon | None] = [*self._static_polygons]
        shapes += [None] * (len(poly_slots) - len(shapes))
        # reference and warm start
        if self.reference.path is None or self._seed_from_path:
            self.reference.search(x0)
            self.stats["replans"] += 1
        ref_states, ref_controls = self.reference.sample(x0)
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
        reference[:, 2] = unwrap_from(float(x0[2]), reference[:, 2])
        p, lbg = self.problem.parameters(
            x0, target, reference, self._u_prev, self.scenario.drivable, ell_slots, poly_slots
        )
        #: what this cycle's NLP was given (for diagnostics and the benchmarks)
        self.last_inputs: dict[str, Any] = {
            "x0": x0,
            "goal": target,
            "reference": reference,
            "ellipses": ell_slots,
            "polygons": poly_slots,
            "w0": w0,
            "p": p,
            "lbg": lbg,
            "lam_g0": lam_g0,
            "lam_x0": lam_x0,
        }
        return self._run_solver(p, lbg, w0, lam_g0, lam_x0)

    def _run_solver(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None,
        lam_x0: np.ndarray | None,
    ) -> PlanResult:
        cpu0 = time.process_time()
        res = self.problem.solve(p, lbg, w0, lam_g0, lam_x0)
        cpu_ms = 1e3 * (time.process_time() - cpu0)
        self.stats["solves"] += 1
        self.stats["cap_hits"] += int(res.cap_hit)
        # the first warm-started solves are the test solves: warn once per problem when their
        # median CPU time exceeds the control period (a horizon too long for real-time use;
        # CPU, not wall, time, so that a busy machine does not raise it)
        if lam_g0 is not None:
            self._check_speed(cpu_ms)
        return res

    def _solve_from(self, x0: np.ndarray, cont: Contingency, first: PlanResult) -> PlanResult:
        """This cycle's NLP solved again, cold, from a verified contingency from ``x0`` (its
        states and controls over the horizon, the duals from the geometry): a trajectory that
        meets the risk constraints, from which the solver finds a feasible plan where the
        warm start led it to a slack (docs/math.md 8). Its time, iterations and cap hit
        include the failed solve's ``first``."""
        inputs = self.last_inputs
        states = np.vstack([x0, cont.states])[: self.N + 1]
        controls = cont.controls[: self.N]
        shapes: list[Polygon | None] = [*self._static_polygons]
        shapes += [None] * (len(inputs["polygons"]) - len(shapes))
        w0 = self.problem.initial_guess(
            states, controls, inputs["ellipses"], inputs["polygons"], shapes
        )
        res = self._run_solver(inputs["p"], inputs["lbg"], w0, None, None)
        return replace(
            res,
            iterations=first.iterations + res.iterations,
            solve_ms=first.solve_ms + res.solve_ms,
            cap_hit=first.cap_hit or res.cap_hit,
        )

    def _check_speed(self, cpu_ms: float) -> None:
        seen = _TEST_SOLVES.setdefault(self._speed_key, [])
        if len(seen) >= _N_TEST_SOLVES:
            return
        seen.append(cpu_ms)
        if len(seen) == _N_TEST_SOLVES and float(np.median(seen)) > 1e3 * self.dt:
            warnings.warn(
                f"warm-started NMPC solves take {np.median(seen):.0f} ms of CPU (median of "
                f"{_N_TEST_SOLVES}), longer than the control period ({1e3 * self.dt:.0f} ms) "
                f"at horizon {self.N}: choose a shorter horizon or a faster solver backend "
                "for real-time use",
                RuntimeWarning,
                stacklevel=4,
            )

    # ------------------------------------------------------------------ what to execute
    def _verified(
        self,
        start: np.ndarray,
        heads: list[tuple[str, np.ndarray]],
        obstacles: CycleObstacles,
        *,
        start_is_step: bool,
    ) -> tuple[Contingency | None, Contingency | None]:
        """The first of the continuations from ``start`` (each: a kind and the controls it
        applies before braking) that passes the long check, and the first one (unverified).

        ``start_is_step``: ``start`` is plan step 1 (its contingency covers steps 1..M with
        ``start`` itself checked first), else the current state (steps 1..M after it). A
        contingency's ``controls`` are the ones to apply from ``start``; its ``states`` the
        checked ones (row ``k`` against prediction row ``k``).
        """
        steps = self.M - 1 if start_is_step else self.M
        first: Contingency | None = None
        for kind, head in heads:
            states, controls = continuation(self.model, start, head, steps, self.dt)
            if start_is_step:
                states = np.vstack([start, states])
            ok = self.safety.check(states, obstacles, long=True, stop_early=True).ok
            cont = Contingency(kind, states, controls, ok)
            if ok:
                return cont, first or cont
            first = first or cont
        return None, first

    def _passes(self, res: PlanResult, obstacles: CycleObstacles) -> bool:
        """A feasible plan (no slack) that the exact-geometry check passes."""
        if not res.feasible:
            return False
        if not self.safety.check(res.states[1:], obstacles).ok:
            self.stats["check_failures"] += 1
            return False
        return True

    def _after(
        self, res: PlanResult, obstacles: CycleObstacles
    ) -> tuple[Contingency | None, Contingency | None]:
        """The verified contingency after a feasible plan's ``u₀`` (and the first one)."""
        # after u0: the plan's own remaining controls, then braking; braking at once; the
        # plan then holding its last control (an evasive continuation: e.g. driving on after
        # a pass rather than stopping in front of the walker just overtaken); the evasive ones
        nothing = np.zeros((0, self.model.nu))
        hold = np.repeat(res.controls[-1:], self.M, axis=0)
        heads = [
            ("plan", res.controls[1:]),
            ("brake", nothing),
            ("hold", np.vstack([res.controls[1:], hold])),
            *self._evasive,
        ]
        return self._verified(res.states[1], heads, obstacles, start_is_step=True)

    def _decide(
        self, x0: np.ndarray, res: PlanResult, obstacles: CycleObstacles
    ) -> tuple[PlanResult, np.ndarray, np.ndarray, np.ndarray, str]:
        """``(the solve, u, plan states, plan controls, decision)``; the solve is ``res`` or
        its re-solve from the verified contingency; decision is "plan" (the solved plan),
        "contingency" (the verified contingency: the plan was declined or failed), "soft"
        (the least-violating soft plan), "brake" or "continuation" (an unverified one: the
        kept contingency, backing off or an evasive one; see the module docstring)."""
        cfg, model, dt = self.config, self.model, self.dt
        self._waited = False
        feasible = self._passes(res, obstacles)
        stored, self._stored = self._stored, None
        nothing = np.zeros((0, model.nu))
        first: Contingency | None = None
        if feasible:
            self._prev = res
            if not cfg.contingency:
                return res, model.clip_control(res.controls[0]), res.states, res.controls, "plan"
            after, first = self._after(res, obstacles)
            if after is not None:
                self._stored = after
                return res, model.clip_control(res.controls[0]), res.states, res.controls, "plan"
        else:
            self.stats["failures"] += 1
            self._seed_from_path = True  # re-seed the next solve from the path
            self._prev = None
        # the plan failed, or no contingency after it verifies: is there one from here?
        now: Contingency | None = None
        if cfg.contingency:
            heads = [] if stored is None else [(stored.kind, stored.controls)]
            now, _ = self._verified(
                x0, [*heads, ("brake", nothing), *self._evasive], obstacles, start_is_step=False
            )
        reseeded = False
        if now is not None and not feasible and cfg.reseed:
            # a trajectory that meets the constraints exists: solve again from it
            again = self._solve_from(x0, now, res)
            if self._passes(again, obstacles):
                res, feasible, reseeded = again, True, True
                self.stats["reseeds"] += 1
                self._prev, self._seed_from_path = res, False
                after, first = self._after(res, obstacles)
                if after is not None:
                    self._stored = after
                    u = model.clip_control(res.controls[0])
                    return res, u, res.states, res.controls, "plan"
            else:  # the step's solve time and iterations include the re-solve
                res = replace(
                    res, iterations=again.iterations, solve_ms=again.solve_ms, cap_hit=again.cap_hit
                )
        if now is not None:
            self.stats["waits" if feasible else "contingencies"] += 1
            self.stats["reseed_waits"] += int(reseeded)
            self.stats["fallbacks"] += int(not feasible)
            self._waited = feasible
            self._stored = Contingency(now.kind, now.states, now.controls[1:], True)
            return res, now.controls[0], np.vstack([x0, now.states]), now.controls, "contingency"
        if feasible:  # no contingency verifies, from here or after the plan: run the plan
            self.stats["unverified"] += 1
            self._stored = first
            return res, model.clip_control(res.controls[0]), res.states, res.controls, "plan"
        # nothing verified and no feasible plan: of braking, the kept contingency, the soft
        # NLP's plan and the evasive continuations, run the one whose first certain or likely
        # failure (leaving the drivable area, a static obstacle, an obstacle's predicted
        # mean) comes last, then the one clear of every risk region longest over the
        # horizon, then the one with the largest worst margin; ties go to braking
        self.stats["fallbacks"] += 1
        options = [("brake", *continuation(model, x0, nothing, self.N, dt))]
        if stored is not None and len(stored.controls):
            options.append((stored.kind, *continuation(model, x0, stored.controls, self.N, dt)))
        if res.success and np.all(np.isfinite(res.controls)):
            options.append(("soft", res.states[1:], res.controls))
        for kind, head in self._evasive:
            options.append((kind, *continuation(model, x0, head, self.N, dt)))
        best, best_score = options[0], self._score(options[0][1], obstacles)
        for option in options[1:]:
            score = self._score(option[1], obstacles)
            if score > best_score:
                best, best_score = option, score
        kind, states, controls = best
        decision = kind if kind in ("soft", "brake") else "continuation"
        self.stats[_FALLBACK_COUNTS[decision]] += 1
        if kind != "soft":
            self._stored = Contingency(kind, states, controls[1:], False)
        return res, model.clip_control(controls[0]), np.vstack([x0, states]), controls, decision

    def _retreat(self) -> list[tuple[str, np.ndarray]]:
        """The backing-off continuation, for a vehicle whose control is a speed and that can
        reverse (the differential drive): back straight along the heading at half its
        reverse speed bound for half the contingency horizon, then stop — the escape from a
        walker who turns round into the ego's path, where braking in place is hit. Empty for
        other models."""
        model = self.model
        if not isinstance(model, DifferentialDrive) or not model.v_min < 0.0:
            return []
        back = np.zeros((max(1, self.M // 2), model.nu))
        back[:, 0] = 0.5 * model.v_min
        return [("retreat", back)]

    def _escapes(self) -> list[tuple[str, np.ndarray]]:
        """The evasive continuations of a vehicle that commands its speed (the differential
        drive): each speed of ``(v_min/2, v_max/2, v_max, v_min)`` with each yaw rate of
        ``(−ω_max, 0, ω_max)`` held for half the contingency horizon, and each held for a
        quarter of it, then braking (backing off straight at ``v_min/2`` for half is
        :meth:`_retreat`) — the ways out of a walker's path when braking in place is hit,
        the shorter ones where a longer one meets a static obstacle, full reverse where a
        walker walks at the ego faster than half of it. Empty for other models."""
        model = self.model
        if not isinstance(model, DifferentialDrive):
            return []
        half = max(1, self.M // 2)
        # full reverse last: a verified slower escape is preferred (the first verified runs)
        speeds = (0.5 * model.v_min, 0.5 * model.v_max, model.v_max, model.v_min)
        heads = []
        for steps in dict.fromkeys((half, max(1, self.M // 4))):
            for v in (v for v in speeds if v != 0.0):
                for omega in (-model.omega_max, 0.0, model.omega_max):
                    if v == 0.5 * model.v_min < 0.0 and omega == 0.0 and steps == half:
                        continue  # the retreat
                    heads.append(("escape", np.tile([v, omega], (steps, 1))))
        return heads

    def _score(self, states: np.ndarray, obstacles: CycleObstacles) -> tuple[float, ...]:
        """``(first likely failure, first certain failure, first step into a risk region,
        worst margin)`` of ``states`` (steps 1…; larger is safer). A certain failure leaves
        the drivable area or comes closer than ``static_margin`` to a static obstacle; a
        likely one is a certain one or closer than ``d_min`` to an obstacle's predicted mean
        (:meth:`SafetyCheck.first_contact`): braking where a walker is predicted to walk into
        the ego ranks below stepping out of its way."""
        check = self.safety.check(states, obstacles)
        hard = math.inf if check.first_hard_violation is None else float(check.first_hard_violation)
        first = math.inf if check.first_violation is None else float(check.first_violation)
        contact = self.safety.first_contact(states, obstacles)
        likely = min(hard, math.inf if contact is None else float(contact))
        return likely, hard, first, check.worst_margin

    def _info(
        self,
        res: PlanResult | None,
        obstacles: CycleObstacles,
        plan: np.ndarray,
        controls: np.ndarray,
        decision: str,
        *,
        stalled: bool = False,
        solver_status: str | None = None,
        ellipses: bool = True,
    ) -> dict[str, Any]:
        """The step's diagnostics (``last_info``); ``res`` None when no NLP was solved."""
        fallback = decision not in ("plan", "proposal")
        status = solver_status or ("not_solved" if res is None else res.status)
        return {
            "status": "fallback" if fallback else ("proposal" if res is None else status),
            "solver_status": status,
            "success": not fallback,
            "slack": math.nan if res is None else float(res.slack),
            "fallback": fallback,
            "fallback_kind": decision if fallback else None,
            "decision": decision,
            "wait": decision == "contingency" and self._waited,
            "intervened": False,
            "iterations": 0 if res is None else res.iterations,
            "solve_ms": 0.0 if res is None else res.solve_ms,
            "cap_hit": res is not None and bool(res.cap_hit),
            "plan": plan,
            "controls": controls,
            "predictions": {"means": obstacles.means, "covs": obstacles.covs},
            "kappa": obstacles.kappa,
            "alpha_step": obstacles.step_alpha,
            "d_min": obstacles.d_min,
            "obstacle_slots": obstacles.slot_ids,
            "dropouts": obstacles.dropouts,
            "stalled": stalled,
            "risk_ellipses": obstacles.risk_ellipses() if ellipses else [],
            "contingency": self._contingency_info(obstacles),
        }

    def _contingency_info(self, obstacles: CycleObstacles) -> dict[str, Any] | None:
        """The contingency kept after this cycle: its kind, the states it was checked at (plan
        steps 1, 2, … of this cycle: ``states[k]`` against prediction row ``k``), whether it
        passed, and the predictions it was checked against."""
        cont = self._stored
        if cont is None or not len(cont.states):
            return None
        states, verified = cont.states, cont.verified
        n = len(states)
        means = [slot_means(slot)[:n] for slot, _ in obstacles.long]
        covs = [np.asarray(slot.covs)[:n] for slot, _ in obstacles.long]
        return {
            "kind": cont.kind,
            "states": states,
            "verified": bool(verified),
            "means": np.array(means).reshape(-1, n, 2),
            "covs": np.array(covs).reshape(-1, n, 2, 2),
            "kappa": obstacles.kappa,
            "d_min": obstacles.d_min,
        }

    def _infeasible_step(
        self, x0: np.ndarray, obstacles: CycleObstacles
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Brake without solving: the scenario admits no plan for this footprint."""
        self.stats["fallbacks"] += 1
        self.stats["brakes"] += 1
        u = self.model.stopping_control(x0, self.dt)
        plan = np.array([x0, self.model.step(x0, u, self.dt)])
        info = self._info(
            None,
            obstacles,
            plan,
            u[None],
            "brake",
            solver_status="infeasible_footprint",
            ellipses=False,
        )
        info["message"] = self.infeasible
        self._t += self.dt
        self.last_info = info
        return u, info
