"""The RALTPER nonlinear MPC (paper eq. 26, docs/math.md 6–7), built once and solved many times.

The NLP is an SX graph with multiple shooting and RK4 (from :mod:`raltper_gym.dynamics`),
solved by IPOPT (MUMPS). :class:`NMPCProblem` builds it in named steps, as do-mpc's
``setup()`` → ``_prepare_nlp`` → ``_create_nlp``:

1. :meth:`~NMPCProblem._declare_parameters` — everything that changes between cycles: the
   initial state, goal, reference, control memory, weights, drivable area, and per obstacle
   slot its means, covariances, shape, κ and d_min;
2. :meth:`~NMPCProblem._declare_variables` — in *stage order*: per stage ``k`` the state
   ``x_k``, the control ``u_k`` and that stage's auxiliaries (the dual variables of its
   distance constraints and, for a soft problem, its slacks);
3. :meth:`~NMPCProblem._build_cost` — paper eq. (22) with squared norms, plus the exact L1
   penalty on the slacks;
4. :meth:`~NMPCProblem._build_constraints` — in stage order: per stage the gap-closing
   dynamics, then that stage's path constraints (initial state, corners in the drivable
   area, dual distance constraints);
5. :meth:`~NMPCProblem._create_solvers` — ``nlpsol`` once (a cold and a warm-started IPOPT).

It is built once per (vehicle model, footprint, horizon, slot layout); a control step only
sets parameter values, warm-starts and solves (do-mpc's ``setup()`` / ``make_step()``). An
empty slot is switched off through the bounds of its distance rows.
"""

from __future__ import annotations

import copy
import io
import itertools
import math
import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planners.collision import (
    ConstraintBlock,
    ellipse_block,
    ellipse_dual_guess,
    ellipse_duals_function,
    footprint_duals,
    polygon_block,
    polygon_dual_guess,
)
from planners.nmpc.backends import DistanceBlock, SqpRtiBackend, StageStructure, make_backend
from planners.nmpc.config import (
    EllipseSlot,
    NMPCConfig,
    PlanResult,
    PolygonSlot,
)
from raltper_gym.dynamics import KinematicBicycle, VehicleModel
from raltper_gym.geometry import Disk, Ellipse, Polygon

__all__ = ["DistanceBlock", "NMPCProblem", "StageStructure"]

_PAD_OFFSET = 1.0  # m, how far outside a polygon its padding faces lie
#: where an empty obstacle slot is parked (its mean at (1e3, 1e3), its polygon x ≤ −1e3)
_PARKED = 1e3
_PARKED_FACE = np.array([1.0, 0.0])
_WEIGHTS = ("w_ref", "w_goal", "w_u", "w_du", "slack_penalty")


@dataclass(frozen=True)
class _Body:
    """The ego footprint as the constraints see it: ``B = {y : G y ≤ g}``, corners ``V``.

    A disk footprint is its centre point (``g = 0``) inflated by its radius, which is added to
    every d_min and kept off the drivable area's edges.
    """

    G: np.ndarray
    g: np.ndarray
    corners: np.ndarray
    radius: float

    @classmethod
    def of(cls, footprint: Polygon | Disk) -> _Body:
        if isinstance(footprint, Disk):
            G = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
            return cls(G, np.zeros(4), np.zeros((1, 2)), float(footprint.radius))
        return cls(
            np.asarray(footprint.A, float),
            np.asarray(footprint.b, float),
            np.asarray(footprint.vertices, float),
            0.0,
        )


class _Blocks:
    """Named, contiguous blocks of a stacked vector (variables, parameters or constraints)."""

    def __init__(self) -> None:
        self.exprs: list[Any] = []
        self.index: dict[str, np.ndarray] = {}
        self.size = 0

    def add(self, name: str, expr: Any) -> None:
        n = int(expr.numel())
        self.exprs.append(ca.vec(expr))
        self.index[name] = np.arange(self.size, self.size + n)
        self.size += n


class NMPCProblem:
    """The NLP of paper eq. (26) for one vehicle, footprint, horizon and slot layout."""

    def __init__(
        self, model: VehicleModel, footprint: Polygon | Disk, config: NMPCConfig | None = None
    ) -> None:
        if not isinstance(footprint, Polygon | Disk):
            raise TypeError(
                f"footprint must be a raltper_gym.geometry Polygon or Disk, got {footprint!r}"
            )
        self.model = model
        self.footprint = footprint
        self.config = cfg = config or NMPCConfig()
        self.N, self.nx, self.nu = int(cfg.horizon), model.nx, model.nu
        self._body = _Body.of(footprint)
        self.radius = self._body.radius
        self._ne, self._npoly = int(cfg.n_ellipse_slots), int(cfg.n_polygon_slots)
        self._mo, self._md, self._mg = cfg.polygon_faces, cfg.drivable_faces, len(self._body.g)
        # dual guesses use the body polygon (a disk's centre: a tiny square with the same G)
        #: carry u_{k-1} as a state ``u_last{k}`` so that the cost is stage-separable (the
        #: structure-exploiting backends need a block-diagonal Hessian)
        self._lifted = cfg.backend != "ipopt"
        #: the unit duals of ``signed_distance`` (planners.collision): the band for IPOPT and
        #: sqp-rti, the equality ‖λ‖² = 1 for fatrop (its solves failed with the band)
        self._unit_duals = (
            ("equality" if cfg.backend == "fatrop" else "band") if cfg.signed_distance else None
        )
        self._guess_body = (
            footprint if isinstance(footprint, Polygon) else Polygon.rectangle(1e-6, 1e-6)
        )
        self._declare_parameters()
        self._declare_variables()
        cost = self._build_cost()
        self._build_constraints()
        self._create_solvers(cost)

    # CasADi pickles SX expressions only inside its pickle context (they share one
    # serialisation): a pickled problem — and so a policy that has planned — carries its
    # state as one blob, pickled and unpickled inside the context, with the references back
    # to the problem (its backend's) kept as references; a deep copy copies as before
    def __getstate__(self) -> dict[str, Any]:
        buf = io.BytesIO()
        pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
        pickler.persistent_id = lambda obj: "problem" if obj is self else None  # type: ignore[method-assign]
        with ca.global_pickle_context():
            pickler.dump(self.__dict__)
        return {"blob": buf.getvalue()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        unpickler = pickle.Unpickler(io.BytesIO(state["blob"]))
        unpickler.persistent_load = lambda pid: self  # type: ignore[method-assign]
        with ca.global_unpickle_context():
            self.__dict__.update(unpickler.load())

    def __deepcopy__(self, memo: dict[int, Any]) -> NMPCProblem:
        twin = type(self).__new__(type(self))
        memo[id(self)] = twin
        twin.__dict__.update(copy.deepcopy(self.__dict__, memo))
        return twin

    # ------------------------------------------------------------------------ 1. parameters
    def _declare_parameters(self) -> None:
        N, nx, nu = self.N, self.nx, self.nu
        P = _Blocks()
        self._par: dict[str, Any] = {}

        def param(name: str, rows: int, cols: int = 1) -> None:
            sym = ca.SX.sym(name, rows, cols)
            P.add(name, sym)
            self._par[name] = sym

        param("x0", nx)
        param("goal", 2)
        param("ref", nx, N + 1)
        param("u_prev", nu)
        param("weights", len(_WEIGHTS))
        param("drivable_A", self._md, 2)
        param("drivable_b", self._md)
        for j in range(self._ne):
            param(f"e{j}_mean", 2, N)
            param(f"e{j}_cov", 3, N)
            param(f"e{j}_kappa", 1)
            param(f"e{j}_dmin", 1)
        for j in range(self._npoly):
            param(f"p{j}_A", self._mo, 2)
            param(f"p{j}_b", self._mo)
            param(f"p{j}_center", 2, N)
            param(f"p{j}_cov", 3, N)
            param(f"p{j}_kappa", 1)
            param(f"p{j}_dmin", 1)
        self._P = P
        self._p_index = {k: slice(int(v[0]), int(v[-1]) + 1) for k, v in P.index.items()}
        self.n_p = P.size

    # ------------------------------------------------------------------------ 2. variables
    def _declare_variables(self) -> None:
        """Stage-ordered: ``x_k, u_k`` and stage ``k``'s auxiliaries, for ``k = 0 … N``.

        Stage ``k ≥ 1`` holds the duals ``(λ, μ)`` of the distance constraints on ``x_k`` and,
        when soft, one slack per obstacle slot and one for the drivable area.
        """
        N, cfg, mg, mo = self.N, self.config, self._mg, self._mo
        W = _Blocks()
        lb: list[float] = []
        ub: list[float] = []
        self._var: dict[str, Any] = {}
        #: per-stage block names, by group, for shifting warm starts
        self._w_groups: dict[str, list[str]] = {}

        def var(name: str, rows: int, low: Any, high: Any, group: str) -> None:
            sym = ca.SX.sym(name, rows)
            W.add(name, sym)
            self._var[name] = sym
            lb.extend(np.broadcast_to(np.asarray(low, dtype=float), (rows,)).tolist())
            ub.extend(np.broadcast_to(np.asarray(high, dtype=float), (rows,)).tolist())
            self._w_groups.setdefault(group, []).append(name)

        x_lb, x_ub = self._state_bounds()
        self._slack_names: list[str] = []
        for k in range(N + 1):
            var(f"x{k}", self.nx, x_lb, x_ub, "x")
            if self._lifted and 1 <= k < N:
                var(f"u_last{k}", self.nu, -math.inf, math.inf, "u_last")
            if k < N:
                var(f"u{k}", self.nu, self.model.control_lower, self.model.control_upper, "u")
            if k == 0:
                continue
            for j in range(self._ne):
                var(f"e{j}_lam{k}", 2, -1.0, 1.0, f"e{j}_lam")
                var(f"e{j}_mu{k}", mg, 0.0, math.inf, f"e{j}_mu")
            for j in range(self._npoly):
                var(f"p{j}_lam{k}", mo, 0.0, math.inf, f"p{j}_lam")
                var(f"p{j}_mu{k}", mg, 0.0, math.inf, f"p{j}_mu")
            if cfg.soft:
                slacks = [(f"s_e{j}_{k}", f"s_e{j}") for j in range(self._ne)]
                slacks += [(f"s_p{j}_{k}", f"s_p{j}") for j in range(self._npoly)]
                slacks.append((f"s_area{k}", "s_area"))
                for name, group in slacks:
                    var(name, 1, 0.0, math.inf, group)
                    self._slack_names.append(name)
        self._W = W
        self._w_index = W.index
        self.n_w = W.size
        self._lbw, self._ubw = np.array(lb), np.array(ub)
        self._slack_index = (
            np.concatenate([W.index[n] for n in self._slack_names])
            if self._slack_names
            else np.zeros(0, dtype=int)
        )
        #: the states' and the controls' columns of ``w``, stage by stage (one fancy index in
        #: states_of / controls_of instead of a stack of N slices: ≈ 0.1 ms less a result)
        self._x_cols = np.stack([W.index[f"x{k}"] for k in range(self.N + 1)])
        self._u_cols = np.stack([W.index[f"u{k}"] for k in range(self.N)])

    def _state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb = -np.inf * np.ones(self.model.nx)
        ub = np.inf * np.ones(self.model.nx)
        if isinstance(self.model, KinematicBicycle):
            lb[3], ub[3] = self.model.v_min, self.model.v_max
        return lb, ub

    def _slack(self, name: str) -> Any:
        return self._var[name] if self.config.soft else 0.0

    # ------------------------------------------------------------------------ 3. cost
    def _build_cost(self) -> Any:
        """``J = α₁ Σ‖x_k − P_k‖² + α₂ Σ‖p_k − s_G‖² + α₃ (Σ‖u_k‖² + Σ‖Δu_k‖²) + ρ Σ s``
        (the drivable-area slacks weighted ``drivable_slack_factor`` times more)."""
        N, par, var = self.N, self._par, self._var
        w = par["weights"]
        w_ref, w_goal, w_u, w_du, rho = (w[i] for i in range(len(_WEIGHTS)))
        ref, goal, u_prev = par["ref"], par["goal"], par["u_prev"]
        J: Any = 0
        for k in range(1, N):
            d = var[f"x{k}"] - ref[:, k]
            J += w_ref * ca.dot(d, d)
        for k in range(1, N + 1):
            d = var[f"x{k}"][:2] - goal
            J += w_goal * ca.dot(d, d)
        scale = ca.DM(1.0 / np.maximum(np.abs(self.model.control_upper), 1e-6))
        for k in range(N):
            uk = var[f"u{k}"] * scale
            J += w_u * ca.dot(uk, uk)
            last = u_prev if k == 0 else var[f"u_last{k}" if self._lifted else f"u{k - 1}"]
            du = (var[f"u{k}"] - last) * scale
            J += w_du * ca.dot(du, du)
        area = self.config.drivable_slack_factor
        for name in self._slack_names:
            J += (area * rho if name.startswith("s_area") else rho) * var[name]
        return J

    # ------------------------------------------------------------------------ 4. constraints
    def _build_constraints(self) -> None:
        """Stage-ordered: per stage ``k`` the gap-closing dynamics ``x_{k+1} − F(x_k, u_k)``
        (``k < N``), then stage ``k``'s path constraints (``k = 0``: the initial state;
        ``k ≥ 1``: the corners in the drivable area and the distance constraints)."""
        N = self.N
        con = ConstraintBlock()
        self._g_index: dict[str, np.ndarray] = {}
        self._g_groups: dict[str, list[str]] = {}

        def add(name: str, block: ConstraintBlock, group: str | None = None) -> None:
            start = len(con.g)
            con.extend(block)
            self._g_index[name] = np.arange(start, len(con.g))
            self._g_index[name + "/distance"] = np.array(
                [start + r for r in block.distance_rows], dtype=int
            )
            if group is not None:
                self._g_groups.setdefault(group, []).append(name)

        for k in range(N + 1):
            if k < N:
                add(f"dyn{k}", self._dynamics(k), "dyn")
            if self._lifted and k + 1 < N:
                carry = ConstraintBlock()
                carry.add(self._var[f"u_last{k + 1}"] - self._var[f"u{k}"], 0.0, 0.0)
                add(f"carry{k}", carry, "carry")
            if k == 0:
                init = ConstraintBlock()
                init.add(self._var["x0"] - self._par["x0"], 0.0, 0.0)
                add("init", init)
                continue
            add(f"area{k}", self._drivable(k), "area")
            for j in range(self._ne):
                add(f"e{j}_{k}", self._ellipse(j, k), f"e{j}")
            for j in range(self._npoly):
                add(f"p{j}_{k}", self._polygon(j, k), f"p{j}")
        self._con = con
        self.n_g = len(con.g)
        self._lbg, self._ubg = np.array(con.lbg), np.array(con.ubg)

    def _dynamics(self, k: int) -> ConstraintBlock:
        var = self._var
        block = ConstraintBlock()
        step = self.model.step_casadi(var[f"x{k}"], var[f"u{k}"], self.config.dt)
        block.add(var[f"x{k + 1}"] - step, 0.0, 0.0)
        return block

    def _drivable(self, k: int) -> ConstraintBlock:
        """Every footprint corner at ``x_k`` inside the drivable area (softened by ``s_area``)."""
        x = self._var[f"x{k}"]
        A, b = self._par["drivable_A"], self._par["drivable_b"]
        c, s = ca.cos(x[2]), ca.sin(x[2])
        upper = -self.config.drivable_margin - self.radius
        slack = self._slack(f"s_area{k}")
        block = ConstraintBlock()
        for v in self._body.corners:
            corner = ca.vertcat(x[0] + c * v[0] - s * v[1], x[1] + s * v[0] + c * v[1])
            block.add(ca.mtimes(A, corner) - b - slack, -math.inf, upper)
        return block

    @staticmethod
    def _cov(par: Any, k: int) -> Any:
        return ca.vertcat(ca.horzcat(par[0, k], par[1, k]), ca.horzcat(par[1, k], par[2, k]))

    def _ellipse(self, j: int, k: int) -> ConstraintBlock:
        """Paper eq. (26) for ellipse slot ``j`` at stage ``k`` (its row ``k − 1``)."""
        par, var, cfg, body = self._par, self._var, self.config, self._body
        x = var[f"x{k}"]
        return ellipse_block(
            x[0:2],
            x[2],
            var[f"e{j}_lam{k}"],
            var[f"e{j}_mu{k}"],
            body.G,
            body.g,
            par[f"e{j}_mean"][:, k - 1],
            self._cov(par[f"e{j}_cov"], k - 1),
            par[f"e{j}_kappa"],
            par[f"e{j}_dmin"] + self.radius,
            eps=cfg.eps,
            smooth=cfg.smooth,
            slack=self._slack(f"s_e{j}_{k}"),
            unit_duals=self._unit_duals,
        )

    def _polygon(self, j: int, k: int) -> ConstraintBlock:
        """docs/math.md 3 for polygon slot ``j`` at stage ``k`` (its row ``k − 1``)."""
        par, var, cfg, body = self._par, self._var, self.config, self._body
        x = var[f"x{k}"]
        return polygon_block(
            x[0:2],
            x[2],
            var[f"p{j}_lam{k}"],
            var[f"p{j}_mu{k}"],
            body.G,
            body.g,
            par[f"p{j}_A"],
            par[f"p{j}_b"],
            par[f"p{j}_dmin"] + self.radius,
            center=par[f"p{j}_center"][:, k - 1],
            cov=self._cov(par[f"p{j}_cov"], k - 1),
            kappa=par[f"p{j}_kappa"],
            eps=cfg.eps,
            smooth=cfg.smooth,
            slack=self._slack(f"s_p{j}_{k}"),
            unit_duals=self._unit_duals,
        )

    # ------------------------------------------------------------------------ 5. solvers
    def _create_solvers(self, cost: Any) -> None:
        """The NLP, and the backend that solves it (:mod:`planners.nmpc.backends`)."""
        self._nlp = {
            "x": ca.vertcat(*self._W.exprs),
            "p": ca.vertcat(*self._P.exprs),
            "f": cost,
            "g": ca.vertcat(*self._con.g),
        }
        self.backend = make_backend(self)

    def stage_structure(self) -> StageStructure:
        """The stage sizes of the NLP, for the structure-exploiting solvers.

        Stage ``k`` (0 … N) has its state ``x_k`` (with ``u_last{k}``, 1 ≤ k < N, when the
        controls are carried) and its controls ``u_k`` plus stage ``k``'s auxiliaries; its
        rows are the gap-closing dynamics into stage k+1 (``dyn{k}``, ``carry{k}``), then
        its path constraints. Needs the carried layout (``backend != "ipopt"``): with
        ``u_{k−1}`` in the cost of stage k the Hessian couples neighbouring stages.
        """
        if not self._lifted:
            raise ValueError(
                "stage_structure needs the stage-separable layout of the structured backends "
                "(NMPCConfig.backend 'fatrop' or 'sqp-rti')"
            )
        N, wi, gi = self.N, self._w_index, self._g_index
        starts = [int(wi[f"x{k}"][0]) for k in range(N + 1)] + [self.n_w]
        nx = [self.nx + (self.nu if 1 <= k < N else 0) for k in range(N + 1)]
        nu = [starts[k + 1] - starts[k] - nx[k] for k in range(N + 1)]
        # rows of stage k: from dyn{k} (k < N) to the next stage's dyn; stage N's path rows
        # start with area{N}
        first = [int(gi[f"dyn{k}"][0]) for k in range(N)] + [int(gi[f"area{N}"][0]), self.n_g]
        ng = [first[k + 1] - first[k] - (nx[k + 1] if k < N else 0) for k in range(N + 1)]
        ng[N] = self.n_g - first[N]
        if N >= 1:
            ng[N - 1] = first[N] - first[N - 1] - nx[N]
        return StageStructure(N, tuple(nx), tuple(nu), tuple(ng))

    # ------------------------------------------------------------------------ layout helpers
    def w_slice(self, name: str) -> np.ndarray:
        """Indices of variable block ``name`` (``x3``, ``u0``, ``e0_lam4``, ...) in ``w``."""
        return self._w_index[name]

    def g_slice(self, name: str) -> np.ndarray:
        """Indices of constraint block ``name`` (``init``, ``dyn3``, ``area2``, ``e0_4``, ...)."""
        return self._g_index[name]

    def states_of(self, w: np.ndarray) -> np.ndarray:
        """``(N+1, nx)`` states of a primal vector."""
        return np.asarray(w)[self._x_cols]

    def controls_of(self, w: np.ndarray) -> np.ndarray:
        """``(N, nu)`` controls of a primal vector."""
        return np.asarray(w)[self._u_cols]

    def slack_of(self, w: np.ndarray) -> float:
        """Largest slack of a primal vector (m); 0 for a hard problem."""
        return float(np.max(w[self._slack_index], initial=0.0))

    # ------------------------------------------------------------------------ parameters
    def parameters(
        self,
        x0: np.ndarray,
        goal: np.ndarray,
        reference: np.ndarray,
        u_prev: np.ndarray,
        drivable: Polygon,
        ellipses: Sequence[EllipseSlot | None] = (),
        polygons: Sequence[PolygonSlot | None] = (),
        weights: Sequence[float] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The parameter vector and the lower bounds ``lbg`` (inactive slots switched off)."""
        cfg, N = self.config, self.N
        if len(ellipses) > self._ne or len(polygons) > self._npoly:
            raise ValueError(
                f"this NMPC was built with {self._ne} ellipse and {self._npoly} polygon slots; "
                f"got {len(ellipses)} ellipses and {len(polygons)} polygons — build it with "
                "more slots (NMPCConfig.n_ellipse_slots / n_polygon_slots)"
            )
        p = np.zeros(self.n_p)
        lbg = self._lbg.copy()
        ix = self._p_index
        p[ix["x0"]] = _shaped("x0", x0, (self.nx,))
        goal_xy = _shaped("goal", goal)
        if goal_xy.ndim != 1 or goal_xy.size < 2:
            raise ValueError(
                f"goal must be (x, y) or a pose (x, y, ...), got shape {goal_xy.shape}"
            )
        p[ix["goal"]] = goal_xy[:2]
        ref = _shaped("reference", reference, (N + 1, self.nx))
        p[ix["ref"]] = ref.T.ravel(order="F")  # column k is the state at step k
        p[ix["u_prev"]] = _shaped("u_prev", u_prev, (self.nu,))
        if weights is None:
            weights = tuple(float(getattr(cfg, name)) for name in _WEIGHTS)
        elif len(weights) == len(_WEIGHTS) - 1:  # (w_ref, w_goal, w_u, w_du)
            weights = (*weights, cfg.slack_penalty)
        p[ix["weights"]] = _shaped(
            f"weights (the {len(_WEIGHTS) - 1} or {len(_WEIGHTS)} of {', '.join(_WEIGHTS)})",
            weights,
            (len(_WEIGHTS),),
        )
        A, b = _pad_halfspaces(drivable.A, drivable.b, self._md)
        p[ix["drivable_A"]] = A.ravel(order="F")
        p[ix["drivable_b"]] = b
        for j in range(self._ne):
            self._ellipse_parameters(j, ellipses[j] if j < len(ellipses) else None, p, lbg)
        for j in range(self._npoly):
            self._polygon_parameters(j, polygons[j] if j < len(polygons) else None, p, lbg)
        return p, lbg

    def _distance_rows(self, prefix: str) -> np.ndarray:
        return np.concatenate(
            [self._g_index[f"{prefix}_{k}/distance"] for k in range(1, self.N + 1)]
        )

    def _ellipse_parameters(
        self, j: int, slot: EllipseSlot | None, p: np.ndarray, lbg: np.ndarray
    ) -> None:
        N, ix = self.N, self._p_index
        if slot is None:
            p[ix[f"e{j}_mean"]] = _PARKED
            p[ix[f"e{j}_cov"]] = np.tile([1.0, 0.0, 1.0], N)
            lbg[self._distance_rows(f"e{j}")] = -np.inf
            return
        means = np.asarray(slot.means, dtype=float)
        covs = np.asarray(slot.covs, dtype=float)
        if means.shape != (N, 2) or covs.shape != (N, 2, 2):
            raise ValueError(
                f"ellipse slot {j}: means must be ({N}, 2) and covs ({N}, 2, 2), got "
                f"{means.shape} and {covs.shape}"
            )
        p[ix[f"e{j}_mean"]] = means.ravel()
        p[ix[f"e{j}_cov"]] = np.column_stack((covs[:, 0, 0], covs[:, 0, 1], covs[:, 1, 1])).ravel()
        p[ix[f"e{j}_kappa"]] = slot.kappa
        p[ix[f"e{j}_dmin"]] = slot.d_min

    def _polygon_parameters(
        self, j: int, poly: PolygonSlot | None, p: np.ndarray, lbg: np.ndarray
    ) -> None:
        ix = self._p_index
        if poly is None:
            A, b = _pad_halfspaces(_PARKED_FACE[None], np.array([-_PARKED]), self._mo)
            p[ix[f"p{j}_A"]] = A.ravel(order="F")
            p[ix[f"p{j}_b"]] = b
            lbg[self._distance_rows(f"p{j}")] = -np.inf
            return
        if poly.A.shape[0] > self._mo:
            raise ValueError(
                f"polygon slot {j} has {poly.A.shape[0]} faces; this NMPC was built for at "
                f"most {self._mo} (NMPCConfig.polygon_faces)"
            )
        A, b = _pad_halfspaces(poly.A, poly.b, self._mo)
        p[ix[f"p{j}_A"]] = A.ravel(order="F")
        p[ix[f"p{j}_b"]] = b
        p[ix[f"p{j}_center"]] = np.asarray(poly.centers, dtype=float).ravel()
        covs = np.asarray(poly.covs, dtype=float)
        p[ix[f"p{j}_cov"]] = np.column_stack((covs[:, 0, 0], covs[:, 0, 1], covs[:, 1, 1])).ravel()
        p[ix[f"p{j}_kappa"]] = poly.kappa
        p[ix[f"p{j}_dmin"]] = poly.d_min

    # ------------------------------------------------------------------------ warm starts
    def initial_guess(
        self,
        states: np.ndarray,
        controls: np.ndarray,
        ellipses: Sequence[EllipseSlot | None] = (),
        polygons: Sequence[PolygonSlot | None] = (),
        static_polygons: Sequence[Polygon | None] = (),
    ) -> np.ndarray:
        """A primal guess from a state/control trajectory with geometric dual guesses
        (slacks start at zero)."""
        w = np.zeros(self.n_w)
        for k in range(self.N + 1):
            w[self._w_index[f"x{k}"]] = states[k]
        for k in range(self.N):
            w[self._w_index[f"u{k}"]] = controls[k]
            if self._lifted and k >= 1:
                w[self._w_index[f"u_last{k}"]] = controls[k - 1]
        for j in range(self._ne):
            slot = ellipses[j] if j < len(ellipses) else None
            for k in range(1, self.N + 1):
                lam, mu = self._ellipse_guess(slot, states[k][:3], k - 1)
                w[self._w_index[f"e{j}_lam{k}"]] = lam
                w[self._w_index[f"e{j}_mu{k}"]] = mu
        for j in range(self._npoly):
            poly = polygons[j] if j < len(polygons) else None
            if poly is None and not self.config.signed_distance:
                continue  # an empty slot's duals stay zero
            shape = static_polygons[j] if j < len(static_polygons) else None
            for k in range(1, self.N + 1):
                lam, mu = self._polygon_guess(poly, shape, states[k][:3], k - 1)
                w[self._w_index[f"p{j}_lam{k}"]] = lam
                w[self._w_index[f"p{j}_mu{k}"]] = mu
        return w

    def _ellipse_guess(
        self, slot: EllipseSlot | None, pose: np.ndarray, row: int
    ) -> tuple[np.ndarray, np.ndarray]:
        if slot is None:
            if not self.config.signed_distance:
                return np.zeros(2), np.zeros(self._mg)
            # an empty slot's unit duals (its distance row is off): towards the parked mean
            return ellipse_dual_guess(self._guess_body, pose, mean=np.full(2, _PARKED))
        return self._ellipse_dual(slot.means[row], slot.covs[row], slot.kappa, pose)

    def _ellipse_dual(
        self, mean: np.ndarray, cov: np.ndarray, kappa: float, pose: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        try:
            obst = Ellipse(mean, _risk_shape(cov, kappa))
            return ellipse_dual_guess(self._guess_body, pose, obst)
        except ValueError:
            return ellipse_dual_guess(self._guess_body, pose, mean=mean)

    def _polygon_guess(
        self, poly: PolygonSlot | None, shape: Polygon | None, pose: np.ndarray, row: int
    ) -> tuple[np.ndarray, np.ndarray]:
        if poly is None:  # an empty slot's unit duals (its distance row is off): parked face
            return self._parked_polygon_dual(pose)
        world = shape
        if world is None:
            world = Polygon.from_halfspaces(poly.A, poly.b + poly.A @ poly.centers[row])
        return self._polygon_dual(np.asarray(poly.A, dtype=float), world, pose)

    def _parked_polygon(self, p: np.ndarray, j: int) -> bool:
        """Whether polygon slot ``j`` of parameters ``p`` is empty (:meth:`parameters`
        parks it: every face ``x ≤ −1e3``, padded)."""
        A = p[self._p_index[f"p{j}_A"]].reshape(self._mo, 2, order="F")
        b = p[self._p_index[f"p{j}_b"]]
        return bool(np.all(A == _PARKED_FACE) and b[0] == -_PARKED)

    def _parked_polygon_dual(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit duals for an empty polygon slot: λ on its first (parked) face ``x ≤ −1e3``."""
        lam = np.zeros(self._mo)
        lam[0] = 1.0
        return lam, footprint_duals(self._guess_body, pose, _PARKED_FACE)

    def _polygon_dual(
        self, A: np.ndarray, world: Polygon, pose: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        lam, mu = polygon_dual_guess(self._guess_body, pose, world)
        # the world polygon may order its faces differently: match by normal (a padding
        # face repeats the last face's normal: argmax takes the face itself)
        order = np.argmax(world.A @ A.T, axis=1)
        lam_full = np.zeros(self._mo)
        np.add.at(lam_full, order, lam)
        return lam_full, mu

    def distance_blocks(self) -> list[DistanceBlock]:
        """The distance-constraint blocks (``e{j}_{k}``, ``p{j}_{k}``, k = 1 … N) in stage
        order: each one's rows and dual columns (:class:`DistanceBlock`)."""
        wi = self._w_index
        return [
            DistanceBlock(
                kind,
                j,
                k,
                self._g_index[f"{kind}{j}_{k}"],
                wi[f"{kind}{j}_lam{k}"],
                wi[f"{kind}{j}_mu{k}"],
            )
            for k in range(1, self.N + 1)
            for kind, n in (("e", self._ne), ("p", self._npoly))
            for j in range(n)
        ]

    def geometric_duals(self, w: np.ndarray, p: np.ndarray, block: DistanceBlock) -> np.ndarray:
        """``w`` with the duals ``(λ, μ)`` of distance block ``block`` (one of
        :meth:`distance_blocks`) replaced by the geometric ones at the pose ``x_k`` of ``w``
        and the obstacle of ``p`` (:meth:`initial_guess`'s; for an ellipse the optimal dual,
        for a Gaussian-centre polygon the deterministic polygon's; for an empty polygon slot,
        whose parked face bounds no polygon, :meth:`initial_guess`'s too). Returns a copy."""
        j, k = block.slot, block.stage
        ix, wi, N = self._p_index, self._w_index, self.N
        pose = w[wi[f"x{k}"]][:3]
        if block.kind == "p" and self._parked_polygon(p, j):
            if self.config.signed_distance:
                lam, mu = self._parked_polygon_dual(pose)
            else:  # zero duals, as initial_guess leaves them: every dual row holds exactly
                lam, mu = np.zeros(self._mo), np.zeros(self._mg)
        elif block.kind == "e":
            lam, mu = self._ellipse_dual(*self._ellipse_row(p, j, k), pose)
        else:
            A = p[ix[f"p{j}_A"]].reshape(self._mo, 2, order="F")
            center = p[ix[f"p{j}_center"]].reshape(N, 2)[k - 1]
            world = Polygon.from_halfspaces(A, p[ix[f"p{j}_b"]] + A @ center)
            lam, mu = self._polygon_dual(A, world, pose)
        out = w.copy()
        out[block.lam] = lam
        out[block.mu] = mu
        return out

    def ellipse_duals_function(self) -> Any:
        """The compiled-able form of :meth:`geometric_duals` for ellipse blocks
        (:func:`planners.collision.ellipse_duals_function` of this problem's footprint): called
        with :meth:`ellipse_dual_inputs`, it returns every block's ``(λ, μ)`` as columns."""
        return ellipse_duals_function(self._guess_body)

    def ellipse_dual_inputs(
        self, w: np.ndarray, p: np.ndarray, blocks: Sequence[DistanceBlock]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(poses, means, S)`` of ellipse blocks ``blocks``, one column each: the pose
        ``x_k`` of ``w``, the predicted mean and ``κ² Σ + 10⁻¹² I`` (as ``S₁₁, S₁₂, S₂₂``) of
        ``p`` — the inputs of :meth:`ellipse_duals_function`, as :meth:`geometric_duals`
        builds them."""
        poses = np.empty((3, len(blocks)))
        means = np.empty((2, len(blocks)))
        S = np.empty((3, len(blocks)))
        for i, block in enumerate(blocks):
            if block.kind != "e":
                raise ValueError(f"block {block.name} is not an ellipse block")
            poses[:, i] = w[self._w_index[f"x{block.stage}"]][:3]
            mean, cov, kappa = self._ellipse_row(p, block.slot, block.stage)
            shape = _risk_shape(cov, kappa)
            means[:, i], S[:, i] = mean, (shape[0, 0], shape[0, 1], shape[1, 1])
        return poses, means, S

    def _ellipse_row(self, p: np.ndarray, j: int, k: int) -> tuple[np.ndarray, np.ndarray, float]:
        """Ellipse slot ``j``'s predicted mean, covariance and κ at stage ``k`` of ``p``."""
        ix, N = self._p_index, self.N
        c = p[ix[f"e{j}_cov"]].reshape(N, 3)[k - 1]
        mean = p[ix[f"e{j}_mean"]].reshape(N, 2)[k - 1]
        return mean, np.array([[c[0], c[1]], [c[1], c[2]]]), float(p[ix[f"e{j}_kappa"]][0])

    def shift(self, vec: np.ndarray, kind: str) -> np.ndarray:
        """Shift a primal (``kind="w"``) or constraint-multiplier (``"g"``) vector one step.

        Stage k takes stage k+1's values; the last stage keeps its own. The initial state and
        state 0 are left for the caller to overwrite.
        """
        if kind not in ("w", "g"):
            raise ValueError(f"kind must be 'w' or 'g', got {kind!r}")
        out = vec.copy()
        index = self._w_index if kind == "w" else self._g_index
        groups = self._w_groups if kind == "w" else self._g_groups
        for names in groups.values():
            for a, b in itertools.pairwise(names):
                out[index[a]] = vec[index[b]]
        return out

    def translate(self, source: NMPCProblem, vec: np.ndarray, kind: str) -> np.ndarray:
        """``vec`` of ``source``'s layout in this problem's (the same NLP, another backend).

        ``kind``: ``"w"`` (a primal vector: ``u_last{k}`` takes ``u_{k−1}``), ``"lam_x"``,
        ``"lam_g"`` or ``"lbg"`` (the ``carry`` rows, equalities, get 0). Blocks are matched by
        name, so a problem built for IPOPT can warm-start one built for fatrop and back.
        """
        if kind not in ("w", "lam_x", "lam_g", "lbg"):
            raise ValueError(f"kind must be 'w', 'lam_x', 'lam_g' or 'lbg', got {kind!r}")
        primal = kind in ("w", "lam_x")
        mine = self._w_index if primal else self._g_index
        theirs = source._w_index if primal else source._g_index
        out = np.zeros(self.n_w if primal else self.n_g)
        for name, ix in mine.items():
            if name.endswith("/distance"):
                continue
            if name in theirs:
                out[ix] = vec[theirs[name]]
            elif kind == "w" and name.startswith("u_last"):
                out[ix] = vec[theirs[f"u{int(name[6:]) - 1}"]]
        return out

    # ------------------------------------------------------------------------ solve
    def solve(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> PlanResult:
        """Solve once from the primal guess ``w0`` (and multipliers, when given), with the
        configured backend (``NMPCConfig.backend``)."""
        self._check_sizes(p, lbg, w0, lam_g0, lam_x0)
        return self.backend.solve(p, lbg, w0, lam_g0, lam_x0)

    def _check_sizes(self, p: Any, lbg: Any, w0: Any, lam_g0: Any, lam_x0: Any) -> None:
        """``ValueError`` naming a vector of another length than this problem's (CasADi's
        message for it names none of them)."""
        for name, vec, size in (
            ("p", p, self.n_p),
            ("lbg", lbg, self.n_g),
            ("w0", w0, self.n_w),
            ("lam_g0", lam_g0, self.n_g),
            ("lam_x0", lam_x0, self.n_w),
        ):
            if vec is not None and np.size(vec) != size:
                raise ValueError(
                    f"{name} has {np.size(vec)} entries, this problem's has {size} "
                    "(parameters() and initial_guess() build them)"
                )

    def prepare(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> float:
        """sqp-rti's preparation phase: linearise at ``w0`` before the measurement arrives
        (``p`` holds the predicted initial state); returns its time (ms)."""
        backend = self.backend
        if not isinstance(backend, SqpRtiBackend):
            raise ValueError(
                "prepare/feedback split the sqp-rti backend's step; this problem's backend is "
                f"{self.config.backend!r} (NMPCConfig(backend='sqp-rti'))"
            )
        self._check_sizes(p, lbg, w0, lam_g0, lam_x0)
        return backend.prepare(p, lbg, w0, lam_g0, lam_x0)

    def feedback(self, x0: np.ndarray) -> PlanResult:
        """sqp-rti's feedback phase: the QP of the last :meth:`prepare` for the measured
        initial state ``x0``, and the constraint check of the new iterate."""
        backend = self.backend
        if not isinstance(backend, SqpRtiBackend):
            raise ValueError(
                "prepare/feedback split the sqp-rti backend's step; this problem's backend is "
                f"{self.config.backend!r} (NMPCConfig(backend='sqp-rti'))"
            )
        return backend.feedback(x0)


def _shaped(name: str, value: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float array of ``shape`` (when given); else ``ValueError`` naming
    ``name`` (numpy's broadcast error names nothing, and a goal of one number was broadcast
    to both coordinates). Non-finite entries pass: the solver reports them."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers, got {value!r}") from None
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def _risk_shape(cov: np.ndarray, kappa: float) -> np.ndarray:
    """The shape matrix ``κ² Σ + 10⁻¹² I`` of a κ-risk ellipse (kept positive definite)."""
    return kappa**2 * np.asarray(cov, dtype=float) + 1e-12 * np.eye(2)


def _pad_halfspaces(A: np.ndarray, b: np.ndarray, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Pad ``A o ≤ b`` to ``rows`` rows with redundant faces.

    Each extra row repeats the last face moved ``_PAD_OFFSET`` outwards: it leaves the set
    unchanged, and its dual multiplier is strictly worse than the face it copies, so the dual
    optimum stays unique (an exact duplicate would leave a flat direction that slows IPOPT).
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    if A.shape[0] > rows:
        raise ValueError(f"{A.shape[0]} half-spaces do not fit in {rows} rows")
    if A.shape[0] < rows:
        extra = rows - A.shape[0]
        A = np.vstack([A, np.repeat(A[-1:], extra, axis=0)])
        b = np.concatenate([b, np.repeat(b[-1:] + _PAD_OFFSET, extra)])
    return A, b
