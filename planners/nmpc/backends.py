"""The NLP solvers behind :meth:`NMPCProblem.solve`: IPOPT, fatrop and SQP-RTI.

Every backend takes the same inputs (parameters, ``lbg``, a primal guess and, for a warm
start, multipliers) and returns the same :class:`~planners.nmpc.config.PlanResult`, so the
planner does not know which one runs (README "Solver backends"):

* :class:`IpoptBackend` — IPOPT with MUMPS, a cold and a multiplier-warm-started instance
  (the reference; unchanged from before the backends existed);
* :class:`FatropBackend` — fatrop, an interior point method whose linear algebra is a
  Riccati recursion over the stages (``structure_detection="manual"`` with the stage sizes
  of :meth:`NMPCProblem.stage_structure`); it takes a primal warm start only;
* :class:`SqpRtiBackend` — the real-time iteration: linearise at the shifted previous
  solution (:meth:`~SqpRtiBackend.prepare`, before the measurement), solve one QP when the
  measured state arrives (:meth:`~SqpRtiBackend.feedback`; the QP solvers are in
  :mod:`planners.nmpc.qp`), then check the new iterate: a
  failed QP, or a constraint violated by more than ``constr_viol_tol`` at the iterate (g
  evaluated there), after ``rti_max_iter`` iterations, gives ``success=False``, so the
  planner's fallback runs. With ``rti_dual_repair``, before the check, a distance block the
  step left violated gets the geometric duals of its new pose where they reduce its
  violation (the poses are not touched). With ``rti_rescue`` a cycle whose iterations end
  without an accepted iterate is solved by IPOPT warm-started from the same guess and
  multipliers before ``success=False``. A cold start (no multipliers) is solved to
  convergence by IPOPT.

With ``NMPCConfig.codegen`` each backend compiles its functions to C once
(:mod:`planners.nmpc.codegen`) and loads them from the cache afterwards.
"""

from __future__ import annotations

import math
import re
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Protocol

import casadi as ca
import numpy as np

from planners.nmpc import codegen, qp
from planners.nmpc.config import CAP_STATUS, SUCCESS_STATUSES, NMPCConfig, PlanResult

__all__ = [
    "DistanceBlock",
    "FatropBackend",
    "IpoptBackend",
    "SolverBackend",
    "SqpRtiBackend",
    "StageStructure",
    "make_backend",
]


@dataclass(frozen=True)
class StageStructure:
    """Stage sizes of the NLP (``N + 1`` stages), as fatrop's and HPIPM's ``N, nx, nu, ng``."""

    N: int
    nx: tuple[int, ...]  #: states of stage k (the gap-closing rows into it)
    nu: tuple[int, ...]  #: controls and auxiliaries of stage k (the last stage's too)
    ng: tuple[int, ...]  #: path constraints of stage k


@dataclass(frozen=True, eq=False)
class DistanceBlock:
    """One distance constraint of the NLP: obstacle slot ``slot`` of kind ``kind`` (``"e"``
    an ellipse slot, ``"p"`` a polygon slot) at stage ``stage`` (1 … N). Its rows depend only
    on ``x_stage``, its own duals and its own slack."""

    kind: str
    slot: int
    stage: int
    rows: np.ndarray  #: its constraint rows in ``g`` (the distance bound, then the dual rows)
    lam: np.ndarray  #: the columns of its dual λ in ``w``
    mu: np.ndarray  #: the columns of its dual μ in ``w``

    @property
    def name(self) -> str:
        """The block's name in ``g`` (``e0_4``, ``p1_2``, …)."""
        return f"{self.kind}{self.slot}_{self.stage}"


class NMPCProblem(Protocol):
    """What a backend uses of :class:`planners.nmpc.problem.NMPCProblem` (structurally, so
    that the problem may import its backends without an import cycle)."""

    config: NMPCConfig
    n_w: int
    n_g: int
    _nlp: dict[str, Any]
    _lbw: np.ndarray
    _ubw: np.ndarray
    _ubg: np.ndarray
    _p_index: dict[str, slice]

    def stage_structure(self) -> StageStructure: ...
    def w_slice(self, name: str) -> np.ndarray: ...
    def g_slice(self, name: str) -> np.ndarray: ...
    def states_of(self, w: np.ndarray) -> np.ndarray: ...
    def controls_of(self, w: np.ndarray) -> np.ndarray: ...
    def slack_of(self, w: np.ndarray) -> float: ...
    def distance_blocks(self) -> list[DistanceBlock]: ...
    def geometric_duals(self, w: np.ndarray, p: np.ndarray, block: DistanceBlock) -> np.ndarray: ...
    def ellipse_duals_function(self) -> Any: ...
    def ellipse_dual_inputs(
        self, w: np.ndarray, p: np.ndarray, blocks: Sequence[DistanceBlock]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


#: the oracle functions an ``nlpsol`` loads from a compiled library
_ORACLE = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")


class SolverBackend(ABC):
    """One way of solving the NLP of an :class:`NMPCProblem`."""

    name: ClassVar[str]
    #: how the functions were obtained: "off" (no codegen), "compiled", "cached" or
    #: "fallback" (codegen asked for, no compiler: uncompiled functions)
    codegen_status: str = "off"

    def __init__(self, problem: NMPCProblem) -> None:
        self.problem = problem
        self.config = problem.config

    @abstractmethod
    def solve(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> PlanResult:
        """Solve from the primal guess ``w0`` (and multipliers, for a warm start)."""

    def _key(self, *extra: Any) -> str:
        """What defines this backend's compiled functions (the codegen cache key)."""
        nlp = self.problem._nlp
        fn = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
        return "\n".join([self.name, repr(extra), fn.serialize()])

    def _result(
        self,
        w: np.ndarray,
        lam_g: np.ndarray,
        lam_x: np.ndarray,
        *,
        success: bool,
        status: str,
        iterations: int,
        cost: float,
        prep_ms: float,
        feedback_ms: float,
        cap_hit: bool = False,
    ) -> PlanResult:
        prob = self.problem
        finite = bool(np.all(np.isfinite(w)))
        return PlanResult(
            success=success and finite,
            status=status,
            iterations=iterations,
            solve_ms=prep_ms + feedback_ms,
            states=prob.states_of(w),
            controls=prob.controls_of(w),
            cost=cost,
            w=w,
            lam_g=lam_g,
            lam_x=lam_x,
            slack=prob.slack_of(w) if finite else math.inf,
            cap_hit=cap_hit,
            prep_ms=prep_ms,
            feedback_ms=feedback_ms,
        )

    def _nlpsol_result(
        self, sol: dict[str, Any], stats: dict[str, Any], ms: float, *, success: bool
    ) -> PlanResult:
        """The :class:`PlanResult` of one ``nlpsol`` call (``sol``, its ``stats()``, ``ms``)."""
        status = str(stats.get("return_status", "unknown"))
        return self._result(
            np.asarray(sol["x"]).ravel(),
            np.asarray(sol["lam_g"]).ravel(),
            np.asarray(sol["lam_x"]).ravel(),
            success=success,
            status=status,
            iterations=int(stats.get("iter_count", -1)),
            cost=float(sol["f"]),
            prep_ms=0.0,
            feedback_ms=ms,
            cap_hit=status == CAP_STATUS,
        )


def _nlpsol_from_library(
    backend: SolverBackend, solver: Any, plugin: str, opts: dict[str, Any], key: str
) -> tuple[Any, str]:
    """``solver`` rebuilt from its compiled oracle functions, and the codegen status."""
    nlp = backend.problem._nlp
    oracle = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])
    functions = [oracle]
    functions += [solver.get_function(n) for n in _ORACLE if solver.has_function(n)]
    lib = codegen.compiled_library(f"raltper_{plugin}", functions, key, backend.config.codegen_dir)
    if lib is None:
        return solver, "fallback"
    return ca.nlpsol(solver.name(), plugin, str(lib.path), opts), lib.how


# ---------------------------------------------------------------------------------- IPOPT
def _ipopt_nlpsol(
    name: str, nlp: dict[str, Any], opts: dict[str, Any], user: dict[str, Any]
) -> Any:
    """``ca.nlpsol(name, "ipopt", nlp, opts)``; an option of ``user``
    (``NMPCConfig.ipopt_options``) that IPOPT refuses — an unknown name, a value of the wrong
    type — raises ``ValueError`` naming it instead of CasADi's ``RuntimeError``."""
    try:
        return ca.nlpsol(name, "ipopt", nlp, opts)
    except RuntimeError as err:
        if not user:
            raise
        # CasADi's message: "<file>:<line>: Error calling ...", then the cause's lines
        lines = [re.sub(r"^\S*:\d+: ", "", line.strip()) for line in str(err).splitlines()]
        reason = " ".join(line for line in lines[1:] if line) or str(err)
        raise ValueError(
            f"NMPCConfig.ipopt_options {user!r} were refused by IPOPT ({reason}); check the "
            "names and types against IPOPT's option list "
            "(https://coin-or.github.io/Ipopt/OPTIONS.html)"
        ) from err


class IpoptBackend(SolverBackend):
    """IPOPT (MUMPS): a cold instance and one warm-started with the shifted multipliers."""

    name = "ipopt"

    def __init__(self, problem: NMPCProblem, *, warm: bool = True) -> None:
        """``warm=False``: only the cold instance (sqp-rti's cold starts)."""
        super().__init__(problem)
        cfg = self.config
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
            "ipopt.linear_solver": "mumps",
        }
        if cfg.max_cpu_time is not None:
            opts["ipopt.max_cpu_time"] = float(cfg.max_cpu_time)
        for key, value in cfg.ipopt_options.items():
            opts[key if "." in key else f"ipopt.{key}"] = value
        wopts = dict(opts)
        if cfg.max_iter_cold is not None:
            opts["ipopt.max_iter"] = int(cfg.max_iter_cold)
        self.opts = opts
        nlp = problem._nlp
        self.solver = _ipopt_nlpsol("raltper_nmpc", nlp, opts, cfg.ipopt_options)
        self.solver_warm: Any = None
        if cfg.warm_start_multipliers and warm:
            wopts.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.warm_start_bound_push": 1e-6,
                    "ipopt.warm_start_mult_bound_push": 1e-6,
                    "ipopt.mu_init": 1e-3,
                }
            )
            self.solver_warm = _ipopt_nlpsol("raltper_nmpc_warm", nlp, wopts, cfg.ipopt_options)
        if cfg.codegen:
            key = self._key(sorted(opts.items(), key=str))
            self.solver, self.codegen_status = _nlpsol_from_library(
                self, self.solver, "ipopt", opts, key
            )
            if self.solver_warm is not None and self.codegen_status != "fallback":
                self.solver_warm, _ = _nlpsol_from_library(
                    self, self.solver_warm, "ipopt", wopts, key
                )

    def solve(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> PlanResult:
        prob = self.problem
        args: dict[str, Any] = {
            "x0": w0,
            "p": p,
            "lbx": prob._lbw,
            "ubx": prob._ubw,
            "lbg": lbg,
            "ubg": prob._ubg,
        }
        solver = self.solver
        if lam_g0 is not None and lam_x0 is not None and self.solver_warm is not None:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = lam_x0
            solver = self.solver_warm
        t0 = time.perf_counter()
        sol = solver(**args)
        ms = 1e3 * (time.perf_counter() - t0)
        stats = solver.stats()
        ok = bool(stats.get("success", False)) or stats.get("return_status") in SUCCESS_STATUSES
        return self._nlpsol_result(sol, stats, ms, success=ok)


# ---------------------------------------------------------------------------------- fatrop
class FatropBackend(SolverBackend):
    """fatrop with the stage structure given (``structure_detection="manual"``).

    The stages are :meth:`NMPCProblem.stage_structure`'s: stage ``k`` holds ``x_k`` (and
    ``u_last{k}``) as its state, ``u_k`` and stage ``k``'s auxiliaries as its controls; the
    terminal stage's auxiliaries are its controls (fatrop allows ``nu_N > 0``). fatrop takes
    a primal warm start only (its multipliers start from its own least-squares estimate).
    """

    name = "fatrop"

    def __init__(self, problem: NMPCProblem) -> None:
        super().__init__(problem)
        cfg = self.config
        st = problem.stage_structure()
        self.opts: dict[str, Any] = {
            "structure_detection": "manual",
            "N": st.N,
            "nx": list(st.nx),
            "nu": list(st.nu),
            "ng": list(st.ng),
            "print_time": False,
            "fatrop": {
                "print_level": 0,
                "tol": cfg.tol,
                "tol_acceptable": cfg.acceptable_tol,
                "acceptable_iter": cfg.acceptable_iter,
                "constr_viol_tol": cfg.constr_viol_tol,
                "max_iter": cfg.max_iter,
                "mu_init": cfg.fatrop_mu_init,
            },
        }
        self.solver = ca.nlpsol("raltper_nmpc_fatrop", "fatrop", problem._nlp, self.opts)
        if cfg.codegen:
            key = self._key(sorted(self.opts.items(), key=str))
            self.solver, self.codegen_status = _nlpsol_from_library(
                self, self.solver, "fatrop", self.opts, key
            )

    def solve(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> PlanResult:
        prob = self.problem
        t0 = time.perf_counter()
        sol = self.solver(x0=w0, p=p, lbx=prob._lbw, ubx=prob._ubw, lbg=lbg, ubg=prob._ubg)
        ms = 1e3 * (time.perf_counter() - t0)
        stats = self.solver.stats()
        return self._nlpsol_result(sol, stats, ms, success=bool(stats.get("success", False)))


# ---------------------------------------------------------------------------------- SQP-RTI
class _Buffered:
    """A CasADi function evaluated in place (``Function.buffer``): dense numpy inputs, its
    outputs' nonzeros written into preallocated arrays, no ``DM`` on the way (the conversions
    were almost all of the lane's 0.5–0.6 ms linearisation; the compiled functions take 6 µs)."""

    def __init__(self, f: Any) -> None:
        self.function = f  #: the CasADi function itself
        self._buf, self._run = f.buffer()
        self._n_in = [int(f.nnz_in(i)) for i in range(f.n_in())]
        self._out = [np.zeros(int(f.nnz_out(i))) for i in range(f.n_out())]
        for i, out in enumerate(self._out):
            self._buf.set_res(i, out.data)

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """The outputs' nonzeros (copies) at the dense inputs ``args``."""
        keep = [np.ascontiguousarray(a, dtype=float).ravel() for a in args]
        for i, (a, n) in enumerate(zip(keep, self._n_in, strict=True)):
            if a.size != n:
                raise ValueError(f"input {i} has {a.size} entries, the function takes {n}")
            self._buf.set_arg(i, a.data)
        self._run()
        return [out.copy() for out in self._out]

    # the buffer is CasADi's (not copyable): a copy or an unpickled one makes its own
    def __getstate__(self) -> dict[str, Any]:
        return {"f": self.function}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["f"])  # type: ignore[misc]


class _BlockConvexifier:
    """Clip the eigenvalues of a sparse symmetric matrix block by block (numpy, batched).

    The blocks are the connected components of the sparsity pattern (for the NMPC's
    Lagrangian Hessian: one per stage, often smaller), grouped by size so that one
    ``numpy.linalg.eigh`` call handles all blocks of a size.
    """

    def __init__(self, sp: Any, margin: float) -> None:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        rows, cols = (np.asarray(v, dtype=int) for v in sp.get_triplet())
        n = int(sp.size1())
        graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
        _, label = connected_components(graph, directed=False)
        where = {(int(r), int(c)): i for i, (r, c) in enumerate(zip(rows, cols, strict=True))}
        members: dict[int, list[int]] = {}
        for v, lab in enumerate(label):
            members.setdefault(int(lab), []).append(v)
        by_size: dict[int, list[list[int]]] = {}
        for block in members.values():
            by_size.setdefault(len(block), []).append(block)
        self.nnz = len(rows)
        self.margin = margin
        self.groups: list[np.ndarray] = []  # (blocks, s, s) nonzero positions, nnz = absent
        for size, blocks in by_size.items():
            idx = np.full((len(blocks), size, size), self.nnz, dtype=int)
            for b, block in enumerate(blocks):
                for i, r in enumerate(block):
                    for j, c in enumerate(block):
                        idx[b, i, j] = where.get((r, c), self.nnz)
            self.groups.append(idx)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        ext = np.append(values, 0.0)
        out = ext.copy()
        for idx in self.groups:
            eig, vec = np.linalg.eigh(ext[idx])
            eig = np.maximum(eig, self.margin)
            out[idx] = (vec * eig[:, None, :]) @ np.swapaxes(vec, 1, 2)
        return out[: self.nnz]


class SqpRtiBackend(SolverBackend):
    """The real-time iteration: one QP per control step from the shifted previous solution.

    :meth:`prepare` evaluates, at the primal guess ``w̄`` (the shifted previous solution),
    the cost gradient, the constraints ``g(w̄)``, their Jacobian and the Hessian
    (``rti_hessian``); :meth:`feedback` then solves

        min ½ dᵀ H d + ∇fᵀ d   s.t.  lbg − g(w̄) ≤ J d ≤ ubg − g(w̄),  lbw − w̄ ≤ d ≤ ubw − w̄

    with the measured initial state (it enters only the initial-state rows ``x_0 − x̂_0``,
    linearly, so the linearisation does not depend on it), takes the full step and checks
    ``g`` at ``w̄ + d``. :meth:`solve` is both in a row.
    """

    name = "sqp-rti"

    def __init__(self, problem: NMPCProblem) -> None:
        super().__init__(problem)
        cfg = self.config
        nlp = problem._nlp
        w, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        lam = ca.SX.sym("lam_g", problem.n_g)
        jac = ca.jacobian(g, w)
        grad = ca.gradient(f, w)
        lagrangian = f + ca.dot(lam, g) if cfg.rti_hessian == "exact" else f
        hess = ca.hessian(lagrangian, w)[0]
        # the diagonal in the pattern: the convexifier and the QP see every variable
        hess = hess + ca.SX(ca.Sparsity.diag(problem.n_w))
        # dense gradient and g: evaluated into numpy arrays by their nonzeros (_Buffered)
        grad, g_dense, f_dense = ca.densify(grad), ca.densify(g), ca.densify(f)
        prep = ca.Function("rti_prep", [w, p, lam], [grad, g_dense, jac, hess])
        evaluate = ca.Function("rti_eval", [w, p], [f_dense, g_dense])
        self._h_sp, self._a_sp = hess.sparsity(), jac.sparsity()
        # the dual repair's geometric ellipse duals, one expression for any number of blocks
        duals = problem.ellipse_duals_function() if cfg.rti_dual_repair else None
        if cfg.codegen:
            key = self._key(cfg.rti_hessian)
            functions = [prep, evaluate] if duals is None else [prep, evaluate, duals]
            lib = codegen.compiled_library("raltper_rti", functions, key, cfg.codegen_dir)
            if lib is None:
                self.codegen_status = "fallback"
            else:
                prep = ca.external("rti_prep", str(lib.path))
                evaluate = ca.external("rti_eval", str(lib.path))
                if duals is not None:
                    duals = ca.external("ellipse_duals", str(lib.path))
                self.codegen_status = lib.how
        self._ellipse_duals = duals
        self._prep, self._eval = _Buffered(prep), _Buffered(evaluate)
        self._convexify = (
            _BlockConvexifier(self._h_sp, 1e-6) if cfg.rti_hessian == "exact" else None
        )
        # the distance blocks (the repair's and the QP's far-block unit) and their rows
        # stacked, with each block's offset, for one reduceat over them
        self._blocks = problem.distance_blocks()
        self.qp = qp.make_qp(
            cfg, self._h_sp, self._a_sp, problem.stage_structure(), list(self._blocks)
        )
        self._init_rows = problem.g_slice("init")
        self._x0_cols = problem.w_slice("x0")
        self._p_x0 = problem._p_index["x0"]
        #: IPOPT for the cold starts (and, with ``rti_rescue``, the rescues: warm-started)
        self._ipopt: IpoptBackend | None = None
        self._prepared: dict[str, Any] | None = None
        sizes = [len(b.rows) for b in self._blocks]
        self._block_rows = np.concatenate([b.rows for b in self._blocks] or [np.zeros(0, int)])
        self._block_start = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)

    # ------------------------------------------------------------------ the two phases
    def prepare(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> float:
        """Linearise at ``w0`` (before the measurement); returns the time it took (ms)."""
        t0 = time.perf_counter()
        lam_g = np.zeros(self.problem.n_g) if lam_g0 is None else lam_g0
        lam_x = np.zeros(self.problem.n_w) if lam_x0 is None else lam_x0
        self._prepared = self._linearise(p, lbg, w0, lam_g, lam_x)
        ms = 1e3 * (time.perf_counter() - t0)
        self._prepared["prep_ms"] = ms
        return ms

    def _linearise(
        self, p: np.ndarray, lbg: np.ndarray, w: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray
    ) -> dict[str, Any]:
        grad, g, jac, hess = self._prep(w, p, lam_g)
        if self._convexify is not None:
            hess = self._convexify(hess)
        return {
            "p": p,
            "lbg": lbg,
            "w": w,
            "lam_g": lam_g,
            "lam_x": lam_x,
            "grad": grad,
            "g": g,
            "jac": jac,
            "hess": hess,
        }

    def feedback(self, x0: np.ndarray | None = None) -> PlanResult:
        """Solve the prepared QP for the measured initial state ``x0`` (default: the one in
        the prepared parameters), check the iterate, and return it."""
        if self._prepared is None:
            raise RuntimeError("SqpRtiBackend.feedback needs a prepare() first")
        lin, self._prepared = self._prepared, None
        cfg = self.config
        t0 = time.perf_counter()
        prep_ms = float(lin.get("prep_ms", 0.0))
        p = lin["p"]
        if x0 is not None:
            p = p.copy()
            p[self._p_x0] = x0
            # g(w̄) of the initial-state rows is x̄_0 − x̂_0: linear in the measurement
            lin["g"][self._init_rows] = lin["w"][self._x0_cols] - np.asarray(x0, dtype=float)
        iterations, status = 0, "rti_qp_failed"
        start = lin
        w, lam_g, lam_x = lin["w"], lin["lam_g"], lin["lam_x"]
        cost, ok = math.nan, False
        while True:
            step = self._qp_step(lin)
            iterations += 1
            if step is None:
                status, ok = "rti_qp_failed", False
                break
            w, lam_g, lam_x = step
            f, g = self._eval(w, p)
            cost = float(f[0])
            if cfg.rti_dual_repair:
                w, g = self._repair_duals(w, p, g, lin["lbg"])
            viol = self._violation(w, g, lin["lbg"])
            ok = viol <= cfg.constr_viol_tol
            status = "rti_solved" if ok else "rti_constraints_violated"
            if ok or iterations >= cfg.rti_max_iter:
                break
            lin = self._linearise(p, lin["lbg"], w, lam_g, lam_x)
        ms = 1e3 * (time.perf_counter() - t0)
        if not ok and cfg.rti_rescue:
            rescue = self._ipopt_backend().solve(
                p, start["lbg"], start["w"], start["lam_g"], start["lam_x"]
            )
            return replace(
                rescue,
                status=f"rti_rescue:{rescue.status}",
                iterations=iterations + rescue.iterations,
                solve_ms=prep_ms + ms + rescue.solve_ms,
                prep_ms=prep_ms,
                feedback_ms=ms + rescue.solve_ms,
            )
        return self._result(
            w,
            lam_g,
            lam_x,
            success=ok,
            status=status,
            iterations=iterations,
            cost=cost,
            prep_ms=prep_ms,
            feedback_ms=ms,
        )

    def _qp_step(self, lin: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        prob = self.problem
        w, g = lin["w"], lin["g"]
        step = self.qp.solve(
            qp.QPData(
                h=lin["hess"],
                g=lin["grad"],
                a=lin["jac"],
                lba=lin["lbg"] - g,
                uba=prob._ubg - g,
                lbx=prob._lbw - w,
                ubx=prob._ubw - w,
                lam_a0=lin["lam_g"],
                lam_x0=lin["lam_x"],
            )
        )
        if step is None:
            return None
        d, lam_g, lam_x = step
        if not np.all(np.isfinite(d)):
            return None
        return w + d, lam_g, lam_x

    def _repair_duals(
        self, w: np.ndarray, p: np.ndarray, g: np.ndarray, lbg: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(w, g)`` with the geometric duals in every distance block that the QP step left
        violated by more than ``constr_viol_tol``, where they reduce its violation.

        The linearised step leaves the duals' nonlinear rows (``‖λ‖² ≤ 1``, ``Gᵀμ + Rᵀλ = 0``
        and the distance bound) slightly off even when the new pose is far enough from the
        obstacle. The dual of the closest points at the new pose satisfies the first two
        exactly and, for an ellipse, makes the distance bound the true distance, so the
        iterate meets the constraints without another QP. A block's rows depend only on its
        pose, duals and slack, so blocks are repaired one by one; poses, controls and slacks
        are not touched, and the iterate is accepted under the unchanged test.
        """
        prob, tol = self.problem, self.config.constr_viol_tol
        if not self._blocks:
            return w, g
        viol = self._row_violation(g, lbg)
        worst = np.maximum.reduceat(viol[self._block_rows], self._block_start)
        bad = [self._blocks[i] for i in np.flatnonzero(worst > tol)]
        if not bad:
            return w, g
        ellipses = [b for b in bad if b.kind == "e"]
        new = w.copy()
        if ellipses and self._ellipse_duals is not None:
            lam, mu = self._ellipse_duals(*prob.ellipse_dual_inputs(w, p, ellipses))
            lam, mu = np.asarray(lam), np.asarray(mu)
            for i, block in enumerate(ellipses):
                new[block.lam], new[block.mu] = lam[:, i], mu[:, i]
        for block in bad:
            if block.kind != "e" or self._ellipse_duals is None:
                new = prob.geometric_duals(new, p, block)
        g_new = self._eval(new, p)[1]
        viol_new = self._row_violation(g_new, lbg)
        for block in bad:
            rows = block.rows
            if not float(np.max(viol_new[rows])) < float(np.max(viol[rows])):
                for cols in (block.lam, block.mu):
                    new[cols] = w[cols]
                g_new[rows] = g[rows]
        return new, g_new

    def _row_violation(self, g: np.ndarray, lbg: np.ndarray) -> np.ndarray:
        """How far each row of ``g`` is outside ``[lbg, ubg]`` (≤ 0 inside)."""
        return np.maximum(lbg - g, g - self.problem._ubg)

    def _violation(self, w: np.ndarray, g: np.ndarray, lbg: np.ndarray) -> float:
        prob = self.problem
        viol_g = self._row_violation(g, lbg)
        viol_w = np.maximum(prob._lbw - w, w - prob._ubw)
        worst = max(float(np.max(viol_g, initial=0.0)), float(np.max(viol_w, initial=0.0)))
        return worst if np.isfinite(worst) else math.inf

    def _ipopt_backend(self) -> IpoptBackend:
        """The IPOPT of the cold starts and rescues, built on first use."""
        if self._ipopt is None:
            self._ipopt = IpoptBackend(self.problem, warm=self.config.rti_rescue)
        return self._ipopt

    # ------------------------------------------------------------------ one call
    def solve(
        self,
        p: np.ndarray,
        lbg: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
    ) -> PlanResult:
        if lam_g0 is None or lam_x0 is None:
            # a cold start: no previous solution to iterate from, so solve to convergence
            # (IPOPT: fatrop failed 299 of 300 cold starts in the paper open area)
            return self._ipopt_backend().solve(p, lbg, w0)
        self.prepare(p, lbg, w0, lam_g0, lam_x0)
        return self.feedback()


def make_backend(problem: NMPCProblem) -> SolverBackend:
    """The backend ``problem.config.backend`` names."""
    kinds: dict[str, type[SolverBackend]] = {
        "ipopt": IpoptBackend,
        "fatrop": FatropBackend,
        "sqp-rti": SqpRtiBackend,
    }
    return kinds[problem.config.backend](problem)
