"""Settings, per-solve inputs and results of the RALTPER NMPC (docs/math.md section 6).

:class:`NMPCConfig` holds the solver settings; the fields marked *build* fix the NLP's shape
(a change builds another problem), the others are parameters or solver options. The obstacle
slots (:class:`EllipseSlot`, :class:`PolygonSlot`) are what one control cycle puts into the
problem; :class:`PlanResult` is what a solve returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from planners.collision import DEFAULT_EPS
from planners.layered import LayeredConfig
from raltper_gym.geometry import Polygon

__all__ = [
    "BACKENDS",
    "QP_SOLVERS",
    "SUCCESS_STATUSES",
    "Backend",
    "EllipseSlot",
    "NMPCConfig",
    "PlanResult",
    "PolygonSlot",
    "QpSolver",
]

#: the NLP solvers of :class:`NMPCConfig.backend` (docs: README, "Solver backends")
Backend = Literal["ipopt", "fatrop", "sqp-rti"]
#: the QP solvers sqp-rti can use: "piqp" through its own package (a persistent solver),
#: "piqp-casadi" (CasADi's PIQP plugin: the same QPs to PIQP's tolerance, set up on every
#: QP), CasADi's "hpipm" and "osqp" (:mod:`planners.nmpc.qp`)
QpSolver = Literal["piqp", "piqp-casadi", "hpipm", "osqp"]
BACKENDS: tuple[str, ...] = get_args(Backend)
QP_SOLVERS: tuple[str, ...] = get_args(QpSolver)

#: IPOPT return statuses that count as a solved problem
SUCCESS_STATUSES = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})
#: IPOPT's status when the CPU safety cap stopped a solve
CAP_STATUS = "Maximum_CpuTime_Exceeded"


@dataclass
class NMPCConfig(LayeredConfig):
    """Settings of the NMPC; the structural ones (marked *build*) fix the NLP's shape.

    Budgets are deterministic: a solve stops after ``max_iter`` IPOPT iterations.
    ``max_cpu_time`` is only a safety cap far above a normal solve (a solve that hits it is
    counted in the planner's ``cap_hits``); set it to a fraction of ``dt`` for real-time
    behaviour, at the price of results that depend on how busy the machine is.
    """

    horizon: int = 20  #: *build* N, steps
    dt: float = 0.1  #: *build* step (s)
    n_ellipse_slots: int = 1  #: *build* slots for Gaussian or fixed ellipses
    n_polygon_slots: int = 0  #: *build* slots for (Gaussian) convex polygons
    polygon_faces: int = 5  #: *build* faces per polygon slot (fewer are padded)
    drivable_faces: int = 4  #: *build* half-spaces of the drivable area (fewer are padded)
    smooth: bool = False  #: *build* smooth pair instead of sqrt(· + ε) (docs/math.md 2)
    eps: float = DEFAULT_EPS  #: *build* ε under the square root (m²)
    #: *build* soft distance and drivable-area constraints: one slack per obstacle slot and
    #: stage, one per stage for the drivable area, with an exact L1 penalty (docs/math.md 7),
    #: so that the NLP is feasible by construction
    soft: bool = True
    #: *build* unit dual directions (λ/‖λ‖ with 1/2 ≤ ‖λ‖² ≤ 2; for fatrop ‖λ‖² = 1;
    #: planners.collision): the distance bound is then the signed distance, so that a soft
    #: plan's slack is how deep its footprint is in a risk region or an obstacle and the
    #: penalty grows with the depth; with ``≤ 1`` (the paper's, the default) the bound is
    #: never below 0 and a slack never needs more than ``d_min``, however deep. Feasible
    #: plans are the same (docs/math.md 7). Off by default: measured (docs/benchmarks.md,
    #: "The stress suite"), fewer fallbacks in the open area with walkers but fewer episodes
    #: reaching the goal, and the paper's open area stalls at the gap
    signed_distance: bool = False
    w_ref: float = 1.0  #: α₁, jump penalty to the reference P_k (per m² / rad²)
    w_goal: float = 0.05  #: α₂, goal attraction (per m²)
    w_u: float = 0.05  #: α₃, control effort (per unit²)
    w_du: float = 0.5  #: α₃ᵇ, control smoothness (per unit² of change)
    #: ρ, the exact penalty per metre of slack (cost units per m); larger than any constraint
    #: multiplier of a feasible problem, so the slack is zero whenever a feasible plan exists
    slack_penalty: float = 1e4
    #: *build* the drivable-area slacks cost this many times ρ (> 1: a plan that cannot meet
    #: both gives up the risk margin before the drivable area). 1 by default: a larger weight
    #: worsens the NLP's scaling (fatrop and sqp-rti then stop at visibly different points
    #: than IPOPT), and the planner never executes a soft plan that leaves the drivable area
    #: anyway (docs/math.md 8)
    drivable_slack_factor: float = 1.0
    drivable_margin: float = 0.02  #: corners keep this far inside the drivable area (m)
    tol: float = 1e-4  #: IPOPT tol
    acceptable_tol: float = 1e-3  #: IPOPT acceptable_tol
    acceptable_iter: int = 3  #: IPOPT acceptable_iter
    constr_viol_tol: float = 1e-4  #: IPOPT constr_viol_tol and acceptable_constr_viol_tol
    max_iter: int = 200  #: IPOPT iterations per solve: the deterministic budget
    #: IPOPT iterations of a cold solve (no multipliers: the first of an episode, one seeded
    #: from the path after a failure, a re-solve from a contingency), which needs more than a
    #: warm-started one; None: ``max_iter``
    max_iter_cold: int | None = None
    #: CPU safety cap per solve (s); None: no cap. By default far above what ``max_iter``
    #: iterations cost, so that the iteration budget ends a solve, not the machine's load:
    #: in the open area with walkers a cold solve that runs its 200 iterations takes 1–2 s
    #: of CPU, longer on a busy machine
    max_cpu_time: float | None = 20.0
    warm_start_multipliers: bool = True  #: pass shifted multipliers (lam_g, lam_x) to IPOPT
    ipopt_options: dict[str, Any] = field(default_factory=dict)  #: extra IPOPT options
    #: *build* the solver (README "Solver backends"): "ipopt" (IPOPT + MUMPS, the reference),
    #: "fatrop" (structure-exploiting interior point, the same tolerances and ``max_iter``)
    #: or "sqp-rti" (one SQP iteration per control step from the shifted previous solution,
    #: QP by ``qp_solver``; a cold start, without multipliers, is solved by IPOPT). The two
    #: structured backends carry ``u_{k-1}`` as a state (``u_last{k}``), an exact
    #: reformulation that makes the cost stage-separable
    backend: Backend = "ipopt"
    #: *build* compile the NLP's functions to C once and load them from a cached shared
    #: library (keyed by a hash of the problem; no compiler: a warning, uncompiled functions)
    codegen: bool = False
    #: folder of the codegen cache; None: ``$RALTPER_CACHE_DIR``, else ``~/.cache/raltper_gym``
    codegen_dir: str | None = None
    qp_solver: QpSolver = "piqp"  #: *build* sqp-rti's QP solver (measured: docs/benchmarks.md)
    #: *build* ``qp_solver="piqp"``: leave out of each QP the inequality rows whose bounds are
    #: farther than this (in the rows' own units: m for the distance and drivable-area rows)
    #: from the linearisation point, check the step against them and solve again with any it
    #: violates — the same step to PIQP's tolerance, a smaller QP (planners.nmpc.qp.PiqpQP;
    #: measured: docs/benchmarks.md); None: every row
    qp_screen: float | None = 0.3
    #: *build* with ``qp_screen``: also leave out of each QP the distance blocks far from
    #: their obstacles — their rows and their duals — and give those duals the least-norm
    #: step that keeps their rows (planners.nmpc.qp.BlockShape; docs/math.md 6): the step of
    #: the QP in which those duals carry no proximal term, a smaller QP again
    qp_far_blocks: bool = True
    #: *build* sqp-rti's Hessian: "gauss-newton" (the cost's, constraint curvature ignored)
    #: or "exact" (the Lagrangian's at the shifted multipliers, eigenvalues clipped per block)
    rti_hessian: Literal["gauss-newton", "exact"] = "exact"
    #: sqp-rti's SQP iterations per control step, at most: the first is the real-time
    #: iteration; the others run only while the iterate violates a constraint by more than
    #: ``constr_viol_tol`` (a deterministic budget, like ``max_iter``)
    rti_max_iter: int = 5
    #: sqp-rti: where a QP step leaves a distance block's rows violated, put the geometric
    #: duals of the new pose in (they meet the dual rows exactly) before the iterate is
    #: checked, so that a pose far enough from the obstacle needs no second QP. Off by
    #: default: fewer QPs and fallbacks, but the accepted iterates are less converged and the
    #: closed loop slower to the goal (measured: docs/benchmarks.md)
    rti_dual_repair: bool = False
    #: sqp-rti: where the real-time iterations end without an accepted iterate (a failed
    #: QP, or a constraint still violated after ``rti_max_iter``), solve the cycle's NLP with
    #: IPOPT warm-started from the same shifted guess and multipliers before giving
    #: ``success=False`` (the planner's fallback runs only if IPOPT fails too). Off: the
    #: planner's fallback at once, whose re-solve is IPOPT's cold start from the contingency
    #: (measured: docs/benchmarks.md)
    rti_rescue: bool = False
    fatrop_mu_init: float = 0.1  #: fatrop's initial barrier parameter (it has no dual warm start)

    def __post_init__(self) -> None:
        # the settings with messages of their own first (these checks take any type)
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown NMPC backend {self.backend!r}; valid: {', '.join(BACKENDS)}")
        if self.qp_solver not in QP_SOLVERS:
            raise ValueError(
                f"unknown sqp-rti qp_solver {self.qp_solver!r}; valid: {', '.join(QP_SOLVERS)}"
            )
        if self.rti_hessian not in ("gauss-newton", "exact"):
            raise ValueError(
                f"rti_hessian must be 'gauss-newton' or 'exact', got {self.rti_hessian!r}"
            )
        if not isinstance(self.qp_far_blocks, bool):
            raise TypeError(f"qp_far_blocks must be a bool, got {self.qp_far_blocks!r}")
        if self.qp_screen is not None:
            if isinstance(self.qp_screen, bool) or not isinstance(self.qp_screen, int | float):
                raise TypeError(f"qp_screen must be a number or None, got {self.qp_screen!r}")
            if not self.qp_screen > 0:
                raise ValueError(f"qp_screen must be > 0 or None, got {self.qp_screen!r}")
        for name in ("codegen", "rti_dual_repair", "rti_rescue"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.codegen_dir is not None and not isinstance(self.codegen_dir, str):
            raise TypeError(f"codegen_dir must be a path string or None, got {self.codegen_dir!r}")
        # every field against its annotation (ints, numbers, bools, ...), naming the field
        self._check_types()
        _check_ipopt_options(self.ipopt_options)
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1 step, got {self.horizon}")
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0 s, got {self.dt}")
        for name in ("n_ellipse_slots", "n_polygon_slots"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0")
        if self.polygon_faces < 3 or self.drivable_faces < 1:
            raise ValueError("polygon_faces must be >= 3 and drivable_faces >= 1")
        for name in ("w_ref", "w_goal", "w_u", "w_du", "drivable_margin"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("eps", "tol", "acceptable_tol", "constr_viol_tol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.acceptable_iter < 0:
            raise ValueError(f"acceptable_iter must be >= 0, got {self.acceptable_iter}")
        if not self.slack_penalty > 0:
            raise ValueError(f"slack_penalty must be > 0, got {self.slack_penalty}")
        if not self.drivable_slack_factor >= 1:
            raise ValueError(
                f"drivable_slack_factor must be >= 1, got {self.drivable_slack_factor}"
            )
        if self.max_cpu_time is not None and not self.max_cpu_time > 0:
            raise ValueError(f"max_cpu_time must be > 0 s or None, got {self.max_cpu_time}")
        if self.max_iter < 1:
            raise ValueError(f"max_iter must be >= 1, got {self.max_iter}")
        if self.max_iter_cold is not None and self.max_iter_cold < 1:
            raise ValueError(f"max_iter_cold must be >= 1 or None, got {self.max_iter_cold}")
        if self.rti_max_iter < 1:
            raise ValueError(f"rti_max_iter must be an int >= 1, got {self.rti_max_iter!r}")
        if not self.fatrop_mu_init > 0:
            raise ValueError(f"fatrop_mu_init must be > 0, got {self.fatrop_mu_init}")


def _check_ipopt_options(options: dict[Any, Any]) -> None:
    """IPOPT options are named by strings and take a string, an int or a finite number
    (IPOPT itself checks the names and their types when the solver is built)."""
    for key, value in options.items():
        if not isinstance(key, str) or not key:
            raise TypeError(
                f"NMPCConfig.ipopt_options keys must be IPOPT option names (strings), got {key!r}"
            )
        if isinstance(value, bool) or not isinstance(value, str | int | float | np.number):
            raise TypeError(
                f"NMPCConfig.ipopt_options[{key!r}] must be a string, an int or a number "
                f"(IPOPT's option types; 'yes'/'no' for its switches), got {value!r} "
                f"({type(value).__name__})"
            )
        if not isinstance(value, str) and not np.isfinite(value):
            raise ValueError(f"NMPCConfig.ipopt_options[{key!r}] must be finite, got {value!r}")


@dataclass(frozen=True)
class EllipseSlot:
    """One ellipse obstacle over the horizon: ``means`` (N, 2), ``covs`` (N, 2, 2) (Σ).

    Row ``k`` is the obstacle at plan step ``k + 1``. For a fixed ellipse pass its shape
    matrix as every ``covs[k]`` and ``kappa = 1``.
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

    success: bool  #: the solver reported success (sqp-rti: QP solved, constraints met)
    status: str  #: the solver's return status
    iterations: int  #: NLP iterations (sqp-rti: SQP iterations, a cold start fatrop's)
    solve_ms: float  #: wall time of the solver call (ms); sqp-rti: ``prep_ms + feedback_ms``
    states: np.ndarray  #: (N+1, nx)
    controls: np.ndarray  #: (N, nu)
    cost: float
    w: np.ndarray  #: the full primal solution (for warm starts)
    lam_g: np.ndarray
    lam_x: np.ndarray
    #: largest slack of the soft constraints (m); 0 for a plan that meets every constraint
    slack: float = 0.0
    cap_hit: bool = False  #: the CPU safety cap stopped the solve
    #: sqp-rti: the preparation phase (linearisation at the shifted guess) (ms); else 0
    prep_ms: float = 0.0
    #: the feedback phase, after the measurement: the QP and the constraint check (ms);
    #: ``solve_ms`` for the other backends
    feedback_ms: float = 0.0

    @property
    def feasible(self) -> bool:
        """Solved, and no soft constraint needed its slack (1e-4 m tolerance)."""
        return self.success and self.slack <= 1e-4
