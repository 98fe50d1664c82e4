"""The RALTPER nonlinear MPC (paper eq. 26, MATH.md 6), built once and solved many times.

The NLP is an SX graph with multiple shooting and RK4 (from :mod:`raltper_gym.dynamics`),
solved by IPOPT (MUMPS). It is built once per (vehicle model, footprint, horizon, number of
obstacle slots); the initial state, goal, reference path, control memory, weights, drivable
area, obstacle means, covariances, shapes, κ and d_min are all parameters, and an empty slot
is switched off through the bounds of its distance rows. A control step only sets values,
warm-starts and solves (do-mpc's ``setup()`` / ``make_step()`` split).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from planners.collision import (
    DEFAULT_EPS,
    ConstraintBlock,
    ellipse_block,
    ellipse_dual_guess,
    polygon_block,
    polygon_dual_guess,
)
from raltper_gym.dynamics import KinematicBicycle, VehicleModel
from raltper_gym.geometry import Disk, Ellipse, Polygon

__all__ = [
    "EllipseSlot",
    "NMPCConfig",
    "NMPCProblem",
    "PlanResult",
    "PolygonSlot",
]

_SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
_PAD_OFFSET = 1.0  # m, how far outside a polygon its padding faces lie


@dataclass
class NMPCConfig:
    """Settings of the NMPC; the structural ones (marked *build*) fix the NLP's shape."""

    horizon: int = 20  #: *build* N, steps
    dt: float = 0.1  #: *build* step (s)
    n_ellipse_slots: int = 1  #: *build* slots for Gaussian or fixed ellipses
    n_polygon_slots: int = 0  #: *build* slots for (Gaussian) convex polygons
    polygon_faces: int = 5  #: *build* faces per polygon slot (fewer are padded)
    drivable_faces: int = 4  #: *build* half-spaces of the drivable area (fewer are padded)
    smooth: bool = False  #: *build* smooth pair instead of sqrt(· + ε) (MATH.md 2)
    eps: float = DEFAULT_EPS  #: *build* ε under the square root (m²)
    w_ref: float = 1.0  #: α₁, jump penalty to the reference P_k (per m² / rad²)
    w_goal: float = 0.05  #: α₂, goal attraction (per m²)
    w_u: float = 0.05  #: α₃, control effort (per unit²)
    w_du: float = 0.5  #: α₃ᵇ, control smoothness (per unit² of change)
    drivable_margin: float = 0.02  #: corners keep this far inside the drivable area (m)
    tol: float = 1e-4  #: IPOPT tol
    acceptable_tol: float = 1e-3  #: IPOPT acceptable_tol
    acceptable_iter: int = 3  #: IPOPT acceptable_iter
    constr_viol_tol: float = 1e-4  #: IPOPT constr_viol_tol and acceptable_constr_viol_tol
    max_iter: int = 200  #: IPOPT max_iter
    max_cpu_time: float | None = None  #: CPU cap per solve (s); None = 80 % of dt
    warm_start_multipliers: bool = True  #: pass shifted multipliers (lam_g, lam_x) to IPOPT
    ipopt_options: dict[str, Any] = field(default_factory=dict)  #: extra IPOPT options

    def __post_init__(self) -> None:
        if int(self.horizon) < 1:
            raise ValueError(f"horizon must be >= 1 step, got {self.horizon}")
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0 s, got {self.dt}")
        for name in ("n_ellipse_slots", "n_polygon_slots"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0")
        if self.polygon_faces < 3 or self.drivable_faces < 1:
            raise ValueError("polygon_faces must be >= 3 and drivable_faces >= 1")


@dataclass(frozen=True)
class EllipseSlot:
    """One ellipse obstacle over the horizon: ``means`` (N, 2), ``covs`` (N, 2, 2) (Σ).

    For a fixed ellipse pass its shape matrix as every ``covs[k]`` and ``kappa = 1``.
    """

    means: np.ndarray
    covs: np.ndarray
    kappa: float
    d_min: float


@dataclass(frozen=True)
class PolygonSlot:
    """One convex polygon ``{o : A (o − c_k) ≤ b}`` with ``c_k ~ N(centers[k], covs[k])``.

    A static polygon has ``A, b`` in the world frame, ``centers = 0`` and ``covs = 0``.
    """

    A: np.ndarray
    b: np.ndarray
    centers: np.ndarray
    covs: np.ndarray
    kappa: float
    d_min: float

    @classmethod
    def static(cls, polygon: Polygon, horizon: int, d_min: float) -> PolygonSlot:
        """A deterministic polygon in the world frame."""
        return cls(
            polygon.A, polygon.b, np.zeros((horizon, 2)), np.zeros((horizon, 2, 2)), 0.0, d_min
        )


@dataclass
class PlanResult:
    """The outcome of one solve."""

    success: bool  #: IPOPT reported success (or an acceptable level)
    status: str  #: IPOPT return status
    iterations: int
    solve_ms: float  #: wall time of the solver call (ms)
    states: np.ndarray  #: (N+1, nx)
    controls: np.ndarray  #: (N, nu)
    cost: float
    w: np.ndarray  #: the full primal solution (for warm starts)
    lam_g: np.ndarray
    lam_x: np.ndarray


class NMPCProblem:
    """The NLP of paper eq. (26) for one vehicle, footprint, horizon and slot layout."""

    def __init__(
        self, model: VehicleModel, footprint: Polygon | Disk, config: NMPCConfig | None = None
    ):
        if not isinstance(footprint, (Polygon, Disk)):
            raise TypeError(
                f"footprint must be a raltper_gym.geometry Polygon or Disk, got {footprint!r}"
            )
        self.model = model
        self.footprint = footprint
        self.config = cfg = config or NMPCConfig()
        N, nx, nu = int(cfg.horizon), model.nx, model.nu
        self.N, self.nx, self.nu = N, nx, nu
        if isinstance(footprint, Disk):
            # a disk footprint is its centre point (B = {0}: g = 0) inflated by its radius,
            # which is added to every d_min and kept off the drivable area's edges
            G = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
            gv = np.zeros(4)
            V = np.zeros((1, 2))
            self.radius = float(footprint.radius)
        else:
            G = np.asarray(footprint.A, dtype=float)
            gv = np.asarray(footprint.b, dtype=float)
            V = np.asarray(footprint.vertices, dtype=float)
            self.radius = 0.0
        self._G, self._g = G, gv
        mg = G.shape[0]
        ne, npoly, mo, md = (
            cfg.n_ellipse_slots,
            cfg.n_polygon_slots,
            cfg.polygon_faces,
            cfg.drivable_faces,
        )

        # ---------------------------------------------------------------- parameters
        P: list[Any] = []
        self._p_index: dict[str, slice] = {}

        def param(name: str, rows: int, cols: int = 1) -> Any:
            sym = ca.SX.sym(name, rows, cols)
            start = sum(int(p.numel()) for p in P)
            P.append(ca.vec(sym))
            self._p_index[name] = slice(start, start + rows * cols)
            return sym

        x0 = param("x0", nx)
        goal = param("goal", 2)
        ref = param("ref", nx, N + 1)
        u_prev = param("u_prev", nu)
        wts = param("weights", 4)
        Ad = param("drivable_A", md, 2)
        bd = param("drivable_b", md)
        e_par = []
        for j in range(ne):
            e_par.append(
                (
                    param(f"e{j}_mean", 2, N),
                    param(f"e{j}_cov", 3, N),
                    param(f"e{j}_kappa", 1),
                    param(f"e{j}_dmin", 1),
                )
            )
        p_par = []
        for j in range(npoly):
            p_par.append(
                (
                    param(f"p{j}_A", mo, 2),
                    param(f"p{j}_b", mo),
                    param(f"p{j}_center", 2, N),
                    param(f"p{j}_cov", 3, N),
                    param(f"p{j}_kappa", 1),
                    param(f"p{j}_dmin", 1),
                )
            )
        self.n_p = sum(int(p.numel()) for p in P)

        # ---------------------------------------------------------------- variables
        W: list[Any] = []
        self._w_index: dict[str, np.ndarray] = {}
        lbw: list[float] = []
        ubw: list[float] = []
        self._w_count = 0

        def var(name: str, rows: int, lb: Any, ub: Any) -> Any:
            sym = ca.SX.sym(name, rows)
            W.append(sym)
            self._w_index[name] = np.arange(self._w_count, self._w_count + rows)
            self._w_count += rows
            lbw.extend(np.broadcast_to(np.asarray(lb, dtype=float), (rows,)).tolist())
            ubw.extend(np.broadcast_to(np.asarray(ub, dtype=float), (rows,)).tolist())
            return sym

        x_lb, x_ub = self._state_bounds()
        X = [var(f"x{k}", nx, x_lb, x_ub) for k in range(N + 1)]
        U = [var(f"u{k}", nu, model.control_lower, model.control_upper) for k in range(N)]
        LE = [[var(f"e{j}_lam{k}", 2, -1.0, 1.0) for k in range(N)] for j in range(ne)]
        ME = [[var(f"e{j}_mu{k}", mg, 0.0, math.inf) for k in range(N)] for j in range(ne)]
        LP = [[var(f"p{j}_lam{k}", mo, 0.0, math.inf) for k in range(N)] for j in range(npoly)]
        MP = [[var(f"p{j}_mu{k}", mg, 0.0, math.inf) for k in range(N)] for j in range(npoly)]

        # ---------------------------------------------------------------- cost
        w_ref, w_goal, w_u, w_du = wts[0], wts[1], wts[2], wts[3]
        J = 0
        for k in range(1, N):
            d = X[k] - ref[:, k]
            J += w_ref * ca.dot(d, d)
        for k in range(1, N + 1):
            d = X[k][:2] - goal
            J += w_goal * ca.dot(d, d)
        scale = ca.DM(1.0 / np.maximum(np.abs(model.control_upper), 1e-6))
        for k in range(N):
            uk = U[k] * scale
            J += w_u * ca.dot(uk, uk)
            du = (U[k] - (u_prev if k == 0 else U[k - 1])) * scale
            J += w_du * ca.dot(du, du)

        # ---------------------------------------------------------------- constraints
        con = ConstraintBlock()
        self._g_index: dict[str, np.ndarray] = {}

        def add(name: str, block: ConstraintBlock) -> None:
            start = len(con.g)
            con.extend(block)
            self._g_index[name] = np.arange(start, len(con.g))
            self._g_index[name + "/distance"] = np.array(
                [start + r for r in block.distance_rows], dtype=int
            )

        b0 = ConstraintBlock()
        b0.add(X[0] - x0, 0.0, 0.0)
        add("init", b0)
        for k in range(N):
            bk = ConstraintBlock()
            bk.add(X[k + 1] - model.step_casadi(X[k], U[k], cfg.dt), 0.0, 0.0)
            add(f"dyn{k}", bk)
        for k in range(1, N + 1):
            t, th = X[k][0:2], X[k][2]
            c, s = ca.cos(th), ca.sin(th)
            bk = ConstraintBlock()
            for v in V:
                corner = ca.vertcat(t[0] + c * v[0] - s * v[1], t[1] + s * v[0] + c * v[1])
                bk.add(ca.mtimes(Ad, corner) - bd, -math.inf, -cfg.drivable_margin - self.radius)
            add(f"area{k}", bk)
        for j, (mean, cov, kap, dmin) in enumerate(e_par):
            for k in range(N):
                t, th = X[k + 1][0:2], X[k + 1][2]
                S = ca.vertcat(ca.horzcat(cov[0, k], cov[1, k]), ca.horzcat(cov[1, k], cov[2, k]))
                blk = ellipse_block(
                    t,
                    th,
                    LE[j][k],
                    ME[j][k],
                    G,
                    gv,
                    mean[:, k],
                    S,
                    kap,
                    dmin + self.radius,
                    eps=cfg.eps,
                    smooth=cfg.smooth,
                )
                add(f"e{j}_{k}", blk)
        for j, (A, b, cen, cov, kap, dmin) in enumerate(p_par):
            for k in range(N):
                t, th = X[k + 1][0:2], X[k + 1][2]
                S = ca.vertcat(ca.horzcat(cov[0, k], cov[1, k]), ca.horzcat(cov[1, k], cov[2, k]))
                blk = polygon_block(
                    t,
                    th,
                    LP[j][k],
                    MP[j][k],
                    G,
                    gv,
                    A,
                    b,
                    dmin + self.radius,
                    center=cen[:, k],
                    cov=S,
                    kappa=kap,
                    eps=cfg.eps,
                    smooth=cfg.smooth,
                )
                add(f"p{j}_{k}", blk)

        # dual guesses use the body polygon (a disk's centre: a tiny square with the same G)
        self._guess_body = (
            footprint if isinstance(footprint, Polygon) else Polygon.rectangle(1e-6, 1e-6)
        )
        self.n_w = self._w_count
        self.n_g = len(con.g)
        self._lbw = np.array(lbw)
        self._ubw = np.array(ubw)
        self._lbg = np.array(con.lbg)
        self._ubg = np.array(con.ubg)
        self._ne, self._npoly, self._mo, self._md, self._mg = ne, npoly, mo, md, mg
        nlp = {"x": ca.vertcat(*W), "p": ca.vertcat(*P), "f": J, "g": ca.vertcat(*con.g)}
        cpu = cfg.max_cpu_time if cfg.max_cpu_time is not None else 0.8 * cfg.dt
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": cfg.tol,
            "ipopt.acceptable_tol": cfg.acceptable_tol,
            "ipopt.acceptable_iter": cfg.acceptable_iter,
            "ipopt.constr_viol_tol": cfg.constr_viol_tol,
            "ipopt.acceptable_constr_viol_tol": cfg.constr_viol_tol,
            "ipopt.max_iter": cfg.max_iter,
            "ipopt.max_cpu_time": cpu,
            "ipopt.linear_solver": "mumps",
        }
        for key, value in cfg.ipopt_options.items():
            opts[key if "." in key else f"ipopt.{key}"] = value
        self._opts = opts
        self._nlp = nlp
        self._solver = ca.nlpsol("raltper_nmpc", "ipopt", nlp, opts)
        self._solver_warm: Any = None
        if cfg.warm_start_multipliers:
            wopts = dict(opts)
            wopts.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.warm_start_bound_push": 1e-6,
                    "ipopt.warm_start_mult_bound_push": 1e-6,
                    "ipopt.mu_init": 1e-3,
                }
            )
            self._solver_warm = ca.nlpsol("raltper_nmpc_warm", "ipopt", nlp, wopts)

    # ------------------------------------------------------------------------ layout helpers
    def _state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb = -np.inf * np.ones(self.model.nx)
        ub = np.inf * np.ones(self.model.nx)
        if isinstance(self.model, KinematicBicycle):
            lb[3], ub[3] = self.model.v_min, self.model.v_max
        return lb, ub

    def w_slice(self, name: str) -> np.ndarray:
        """Indices of variable block ``name`` (``x3``, ``u0``, ``e0_lam4``, ...) in ``w``."""
        return self._w_index[name]

    def states_of(self, w: np.ndarray) -> np.ndarray:
        """``(N+1, nx)`` states of a primal vector."""
        return np.stack([w[self._w_index[f"x{k}"]] for k in range(self.N + 1)])

    def controls_of(self, w: np.ndarray) -> np.ndarray:
        """``(N, nu)`` controls of a primal vector."""
        return np.stack([w[self._w_index[f"u{k}"]] for k in range(self.N)])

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
        p[ix["x0"]] = np.asarray(x0, dtype=float)
        p[ix["goal"]] = np.asarray(goal, dtype=float)[:2]
        ref = np.asarray(reference, dtype=float)
        if ref.shape != (N + 1, self.nx):
            raise ValueError(f"reference must have shape ({N + 1}, {self.nx}), got {ref.shape}")
        p[ix["ref"]] = ref.T.ravel(order="F")  # column k is the state at step k
        p[ix["u_prev"]] = np.asarray(u_prev, dtype=float)
        w = (cfg.w_ref, cfg.w_goal, cfg.w_u, cfg.w_du) if weights is None else weights
        p[ix["weights"]] = np.asarray(w, dtype=float)
        A, b = _pad_halfspaces(drivable.A, drivable.b, self._md)
        p[ix["drivable_A"]] = A.ravel(order="F")
        p[ix["drivable_b"]] = b
        for j in range(self._ne):
            slot = ellipses[j] if j < len(ellipses) else None
            rows = np.concatenate([self._g_index[f"e{j}_{k}/distance"] for k in range(N)])
            if slot is None:
                p[ix[f"e{j}_mean"]] = 1e3
                p[ix[f"e{j}_cov"]] = np.tile([1.0, 0.0, 1.0], N)
                lbg[rows] = -np.inf
                continue
            means = np.asarray(slot.means, dtype=float)
            covs = np.asarray(slot.covs, dtype=float)
            if means.shape != (N, 2) or covs.shape != (N, 2, 2):
                raise ValueError(
                    f"ellipse slot {j}: means must be ({N}, 2) and covs ({N}, 2, 2), got "
                    f"{means.shape} and {covs.shape}"
                )
            p[ix[f"e{j}_mean"]] = means.ravel()
            p[ix[f"e{j}_cov"]] = np.column_stack(
                (covs[:, 0, 0], covs[:, 0, 1], covs[:, 1, 1])
            ).ravel()
            p[ix[f"e{j}_kappa"]] = slot.kappa
            p[ix[f"e{j}_dmin"]] = slot.d_min
        for j in range(self._npoly):
            poly = polygons[j] if j < len(polygons) else None
            rows = np.concatenate([self._g_index[f"p{j}_{k}/distance"] for k in range(N)])
            if poly is None:
                A, b = _pad_halfspaces(np.array([[1.0, 0.0]]), np.array([-1e3]), self._mo)
                p[ix[f"p{j}_A"]] = A.ravel(order="F")
                p[ix[f"p{j}_b"]] = b
                lbg[rows] = -np.inf
                continue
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
            p[ix[f"p{j}_cov"]] = np.column_stack(
                (covs[:, 0, 0], covs[:, 0, 1], covs[:, 1, 1])
            ).ravel()
            p[ix[f"p{j}_kappa"]] = poly.kappa
            p[ix[f"p{j}_dmin"]] = poly.d_min
        return p, lbg

    # ------------------------------------------------------------------------ warm starts
    def initial_guess(
        self,
        states: np.ndarray,
        controls: np.ndarray,
        ellipses: Sequence[EllipseSlot | None] = (),
        polygons: Sequence[PolygonSlot | None] = (),
        static_polygons: Sequence[Polygon | None] = (),
    ) -> np.ndarray:
        """A primal guess from a state/control trajectory with geometric dual guesses."""
        w = np.zeros(self.n_w)
        for k in range(self.N + 1):
            w[self._w_index[f"x{k}"]] = states[k]
        for k in range(self.N):
            w[self._w_index[f"u{k}"]] = controls[k]
        for j in range(self._ne):
            slot = ellipses[j] if j < len(ellipses) else None
            for k in range(self.N):
                pose = states[k + 1][:3]
                if slot is None:
                    lam, mu = np.zeros(2), np.zeros(self._mg)
                else:
                    S = slot.kappa**2 * slot.covs[k]
                    try:
                        obst = Ellipse(slot.means[k], S + 1e-12 * np.eye(2))
                        lam, mu = ellipse_dual_guess(self._guess_body, pose, obst)
                    except ValueError:
                        lam, mu = ellipse_dual_guess(self._guess_body, pose, mean=slot.means[k])
                w[self._w_index[f"e{j}_lam{k}"]] = lam
                w[self._w_index[f"e{j}_mu{k}"]] = mu
        for j in range(self._npoly):
            poly = polygons[j] if j < len(polygons) else None
            shape = static_polygons[j] if j < len(static_polygons) else None
            for k in range(self.N):
                pose = states[k + 1][:3]
                if poly is None:
                    continue
                world = shape
                if world is None:
                    world = Polygon.from_halfspaces(poly.A, poly.b + poly.A @ poly.centers[k])
                lam, mu = polygon_dual_guess(self._guess_body, pose, world)
                # the world polygon may order its faces differently: match by normal
                order = np.argmax(world.A @ np.asarray(poly.A, dtype=float).T, axis=1)
                lam_full = np.zeros(self._mo)
                np.add.at(lam_full, order, lam)
                w[self._w_index[f"p{j}_lam{k}"]] = lam_full
                w[self._w_index[f"p{j}_mu{k}"]] = mu
        return w

    def shift(self, vec: np.ndarray, kind: str) -> np.ndarray:
        """Shift a primal (``kind="w"``) or constraint-multiplier (``"g"``) vector one step.

        Stage k takes stage k+1's values; the last stage keeps its own. The initial state and
        state 0 are left for the caller to overwrite.
        """
        out = vec.copy()
        index = self._w_index if kind == "w" else self._g_index
        groups: list[list[str]] = []
        if kind == "w":
            groups.append([f"x{k}" for k in range(self.N + 1)])
            groups.append([f"u{k}" for k in range(self.N)])
            for j in range(self._ne):
                groups.append([f"e{j}_lam{k}" for k in range(self.N)])
                groups.append([f"e{j}_mu{k}" for k in range(self.N)])
            for j in range(self._npoly):
                groups.append([f"p{j}_lam{k}" for k in range(self.N)])
                groups.append([f"p{j}_mu{k}" for k in range(self.N)])
        else:
            groups.append([f"dyn{k}" for k in range(self.N)])
            groups.append([f"area{k}" for k in range(1, self.N + 1)])
            for j in range(self._ne):
                groups.append([f"e{j}_{k}" for k in range(self.N)])
            for j in range(self._npoly):
                groups.append([f"p{j}_{k}" for k in range(self.N)])
        for names in groups:
            for a, b in itertools.pairwise(names):
                out[index[a]] = vec[index[b]]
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
        """Solve once from the primal guess ``w0`` (and multipliers, when given)."""
        args: dict[str, Any] = {
            "x0": w0,
            "p": p,
            "lbx": self._lbw,
            "ubx": self._ubw,
            "lbg": lbg,
            "ubg": self._ubg,
        }
        solver = self._solver
        if lam_g0 is not None and lam_x0 is not None and self._solver_warm is not None:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = lam_x0
            solver = self._solver_warm
        t0 = time.perf_counter()
        sol = solver(**args)
        ms = 1e3 * (time.perf_counter() - t0)
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        w = np.asarray(sol["x"]).ravel()
        ok = bool(stats.get("success", False)) or status in _SUCCESS
        if not np.all(np.isfinite(w)):
            ok = False
        return PlanResult(
            success=ok,
            status=status,
            iterations=int(stats.get("iter_count", -1)),
            solve_ms=ms,
            states=self.states_of(w),
            controls=self.controls_of(w),
            cost=float(sol["f"]),
            w=w,
            lam_g=np.asarray(sol["lam_g"]).ravel(),
            lam_x=np.asarray(sol["lam_x"]).ravel(),
        )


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
