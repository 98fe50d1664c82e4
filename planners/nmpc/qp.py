"""The QP solvers behind the SQP-RTI backend (:class:`~planners.nmpc.backends.SqpRtiBackend`).

Each solves the RTI step's QP (:class:`QPData`)

    min ½ dᵀ H d + gᵀ d   s.t.  lba ≤ A d ≤ uba,  lbx ≤ d ≤ ubx

given the nonzeros of ``H`` and ``A`` in the column-major order of their fixed sparsity
patterns (CasADi's), and returns the step with its multipliers in CasADi's convention
(positive where an upper bound is active), or None when the QP fails:

* :class:`PiqpQP` (``qp_solver="piqp"``) — PIQP through its own package, one persistent
  sparse solver: the problem is set up once (ordering and symbolic factorisation of the KKT
  system) and every later QP only updates the values (PIQP's ``update``). The same algorithm
  and settings as CasADi's PIQP plugin, whose interface sets the solver up anew on every
  call; measured on the RTI's recorded QPs, the same steps to 3e-11 and ≈ 30 % less time
  (README "Solver backends"). With ``NMPCConfig.qp_screen`` (the default) it leaves the
  inequality rows far from their bounds out of the QP and checks the step against them
  (re-solving with any it violates): the whole QP's step from a smaller QP, 28–40 % less
  time on the recorded QPs. Without the package it warns once and uses :class:`ConicQP`.
* :class:`ConicQP` — CasADi's ``conic`` plugins: ``"piqp-casadi"``, ``"hpipm"`` (with the
  OCP structure) and ``"osqp"``.

Rows with no bound at all (the rows of an empty obstacle slot) are zeroed with bounds ±1 in
both, as CasADi's PIQP plugin would make them, so that the two PIQP paths solve one QP.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np
import scipy.sparse as sps

from planners.nmpc.config import NMPCConfig

__all__ = ["ConicQP", "PiqpQP", "QPData", "RecordingQP", "RtiQP", "make_qp"]

#: PIQP's tolerances for the RTI step: 1e-6, not PIQP's default 1e-8 (≈ 10 % faster); the
#: duality-gap test keeps PIQP's default (loosening it changes the steps by up to 5e-4)
PIQP_SETTINGS: dict[str, float] = {"eps_abs": 1e-6, "eps_rel": 1e-7}

#: CasADi's HPIPM interface does not converge with infinite bounds (the highway's RTI QPs: 31
#: of 40 stopped at its iteration limit or its minimum step; so do bounds of ±1e8), so they
#: become ±HPIPM_BOUND for it (then 60 of 60 QPs of each env converged, their steps PIQP's
#: to 1.2e-4); a step or a row value beyond HPIPM_BOUND / 2 is reported as failed
HPIPM_BOUND = 1e4

Step = tuple[np.ndarray, np.ndarray, np.ndarray]  # (d, lam_a, lam_x)


@dataclass(frozen=True)
class QPData:
    """One QP of the RTI: the nonzeros of ``H`` and ``A`` (in their patterns' column-major
    order), the gradient, the bounds, and the multipliers of the previous iterate (a warm
    start for the solvers that take one)."""

    h: np.ndarray
    g: np.ndarray
    a: np.ndarray
    lba: np.ndarray
    uba: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lam_a0: np.ndarray
    lam_x0: np.ndarray


class RtiQP(Protocol):
    """A QP solver of the RTI: :class:`QPData` in, ``(d, lam_a, lam_x)`` or None out."""

    name: str

    def solve(self, qp: QPData) -> Step | None: ...


class RecordingQP:
    """An :class:`RtiQP` that keeps every QP it is given (``qps``) and hands it on to
    ``inner``: put in a backend's place (``backend.qp = RecordingQP(backend.qp)``) to record
    the QPs of a run, for benchmarks and diagnostics."""

    def __init__(self, inner: RtiQP) -> None:
        self.inner = inner
        self.name: str = inner.name
        self.qps: list[QPData] = []

    def solve(self, qp: QPData) -> Step | None:
        self.qps.append(qp)
        return self.inner.solve(qp)


def _row_values(
    a: np.ndarray, rows: np.ndarray, cols: np.ndarray, d: np.ndarray, m: int
) -> np.ndarray:
    """``A d`` from the nonzeros ``a`` of ``A`` at ``(rows, cols)`` (``m`` rows)."""
    return np.bincount(rows, weights=a * d[cols], minlength=m)


def _bound_free_rows(
    a: np.ndarray, lba: np.ndarray, uba: np.ndarray, a_rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows with both bounds infinite become zero rows with bounds ±1."""
    free = np.isneginf(lba) & np.isposinf(uba)
    if not free.any():
        return a, lba, uba
    a = a.copy()
    a[free[a_rows]] = 0.0
    return a, np.where(free, -1.0, lba), np.where(free, 1.0, uba)


class ConicQP:
    """A CasADi ``conic`` plugin: ``"piqp"`` (named ``"piqp-casadi"`` here), ``"hpipm"``
    (``stages``: the problem's :class:`~planners.nmpc.problem.StageStructure`; infinite
    bounds become ±:data:`HPIPM_BOUND`) or ``"osqp"``."""

    def __init__(self, plugin: str, h_sp: Any, a_sp: Any, stages: Any = None) -> None:
        self.name: str = "piqp-casadi" if plugin == "piqp" else plugin
        opts: dict[str, Any] = {"print_time": False, "error_on_fail": False}
        if plugin == "piqp":
            opts["piqp"] = dict(PIQP_SETTINGS)
        elif plugin == "hpipm":
            st = stages
            # CasADi's HPIPM has no controls at the last stage: a stage with no state ends it
            opts.update(
                {
                    "N": st.N + 1,
                    "nx": [*st.nx, 0],
                    "nu": [*st.nu, 0],
                    "ng": [*st.ng, 0],
                    "hpipm": {"mode": "balance", "iter_max": 50},
                }
            )
        else:  # osqp
            opts["osqp"] = {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polish": True}
        self._h_sp, self._a_sp = h_sp, a_sp
        self._a_rows, self._a_cols = (np.asarray(v, dtype=int) for v in a_sp.get_triplet())
        self._bound = HPIPM_BOUND if plugin == "hpipm" else None
        self._qp = ca.conic("raltper_rti_qp", plugin, {"h": h_sp, "a": a_sp}, opts)

    def solve(self, qp: QPData) -> Step | None:
        a, lba, uba = _bound_free_rows(qp.a, qp.lba, qp.uba, self._a_rows)
        lbx, ubx = qp.lbx, qp.ubx
        big = self._bound
        if big is not None:
            lba, uba, lbx, ubx = (np.clip(v, -big, big) for v in (lba, uba, lbx, ubx))
        sol = self._qp(
            h=ca.DM(self._h_sp, qp.h),
            g=qp.g,
            a=ca.DM(self._a_sp, a),
            lba=lba,
            uba=uba,
            lbx=lbx,
            ubx=ubx,
            lam_a0=qp.lam_a0,
            lam_x0=qp.lam_x0,
        )
        if not self._qp.stats().get("success", False):
            return None
        d = np.asarray(sol["x"]).ravel()
        if big is not None:
            ad = _row_values(a, self._a_rows, self._a_cols, d, len(lba))
            if max(np.max(np.abs(d), initial=0.0), np.max(np.abs(ad), initial=0.0)) > big / 2:
                return None  # the step reached for a bound that is not there
        return d, np.asarray(sol["lam_a"]).ravel(), np.asarray(sol["lam_x"]).ravel()


def _csc(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> tuple[Any, np.ndarray]:
    """A CSC matrix of the pattern and, for each of its stored entries, the index of the
    input entry that lands there (so that ``M.data[:] = values[order]``)."""
    m = sps.csc_matrix((np.arange(1, len(rows) + 1, dtype=float), (rows, cols)), shape=shape)
    m.sort_indices()
    order = m.data.astype(int) - 1
    return m, order


class PiqpQP:
    """PIQP's sparse solver, set up on the first QP and updated in place afterwards.

    PIQP's form is ``A x = b`` (the rows whose bounds are equal), ``h_l ≤ G x ≤ h_u`` (the
    others) and ``x_l ≤ x ≤ x_u``, with the upper triangle of ``P``; the multipliers map
    back as ``lam_a = y`` on the equality rows, ``z_u − z_l`` on the others and
    ``lam_x = z_bu − z_bl``. A change in which rows are equalities sets the solver up anew.
    PIQP is an interior point method: it takes no multiplier warm start.

    ``screen`` (a distance in the rows' units; None: off) leaves out of the QP the
    inequality rows whose bounds are farther than ``screen`` from the linearisation point
    (``d = 0``), and checks the step against them: where it violates one (by more than
    PIQP's ``eps_abs``) the QP is solved again with the violated rows in (and with every row
    where the screened QP fails). A step that meets
    the rows left out minimises the whole QP too (a convex QP: a minimiser of a relaxation
    that is feasible for the whole problem is one of its minimisers), with zero multipliers
    on them (docs/math.md 6). The rows left out stay out, and the solver is only updated,
    while every one of them stays at least ``screen / 2`` away; otherwise the set is chosen
    anew (a new setup).
    """

    def __init__(self, h_sp: Any, a_sp: Any, screen: float | None = None) -> None:
        import piqp  # the caller checked that it imports

        if screen is not None and not screen > 0:
            raise ValueError(f"screen must be > 0 or None, got {screen}")
        self.name = "piqp" if screen is None else f"piqp, screen {screen:g}"
        self._piqp = piqp
        self._h_sp, self._a_sp, self.screen = h_sp, a_sp, screen
        self.n, self.m = int(h_sp.size1()), int(a_sp.size1())
        hr, hc = (np.asarray(v, dtype=int) for v in h_sp.get_triplet())
        self._a_rows, self._a_cols = (np.asarray(v, dtype=int) for v in a_sp.get_triplet())
        upper = np.flatnonzero(hr <= hc)
        self._P, order = _csc(hr[upper], hc[upper], (self.n, self.n))
        self._p_take = upper[order]
        self._solver: Any = None
        self._eq: np.ndarray | None = None
        self._kept: np.ndarray | None = None  #: the inequality rows in the QP (screening)
        #: QPs solved, solver set-ups, and re-solves (screening: with the violated rows
        #: added, or with every row after the screened QP failed)
        self.counts = {"qps": 0, "setups": 0, "resolves": 0}

    # PIQP's solver is not copyable: a copy or an unpickled one sets up its own on its first QP
    def __getstate__(self) -> dict[str, Any]:
        return {"h_sp": self._h_sp, "a_sp": self._a_sp, "screen": self.screen}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["h_sp"], state["a_sp"], state.get("screen"))  # type: ignore[misc]

    def _setup_pattern(self, eq: np.ndarray, kept: np.ndarray) -> None:
        """The equality rows ``eq`` as PIQP's ``A``, the inequality rows ``kept`` as ``G``."""
        rows, cols = self._a_rows, self._a_cols
        self._eq, self._kept = eq, kept
        self._rows_eq, self._rows_in = np.flatnonzero(eq), np.flatnonzero(kept)
        index = np.empty(self.m, dtype=int)
        index[self._rows_eq] = np.arange(len(self._rows_eq))
        index[self._rows_in] = np.arange(len(self._rows_in))
        on_eq = np.flatnonzero(eq[rows])
        on_in = np.flatnonzero(kept[rows])
        self._A, order = _csc(index[rows[on_eq]], cols[on_eq], (len(self._rows_eq), self.n))
        self._a_take = on_eq[order]
        self._G, order = _csc(index[rows[on_in]], cols[on_in], (len(self._rows_in), self.n))
        self._g_take = on_in[order]
        self._solver = None

    def _rows_to_keep(self, qp: QPData, eq: np.ndarray) -> np.ndarray:
        """The inequality rows of this QP: all of them, or (screening) the previous set while
        every row outside it stays ``screen / 2`` from its bounds, else those within
        ``screen`` of theirs."""
        if self.screen is None:
            return ~eq
        margin = np.minimum(-qp.lba, qp.uba)  # at d = 0; inf for a row with no bound
        prev = self._kept
        if (
            prev is not None
            and self._eq is not None
            and np.array_equal(eq, self._eq)
            and bool(np.all(margin[~eq & ~prev] >= 0.5 * self.screen))
        ):
            return prev
        return ~eq & (margin < self.screen)

    def solve(self, qp: QPData) -> Step | None:
        a, lba, uba = _bound_free_rows(qp.a, qp.lba, qp.uba, self._a_rows)
        eq = lba == uba
        kept = self._rows_to_keep(qp, eq)
        self.counts["qps"] += 1
        while True:
            if (
                self._eq is None
                or self._kept is None
                or not np.array_equal(eq, self._eq)
                or not np.array_equal(kept, self._kept)
            ):
                self._setup_pattern(eq, kept)
            step = self._solve_kept(qp, a, lba, uba)
            out = ~eq & ~kept
            if self.screen is None or not out.any():
                return step
            if step is None:  # the screened QP failed: the whole one decides
                self.counts["resolves"] += 1
                kept = ~eq
                continue
            ad = _row_values(a, self._a_rows, self._a_cols, step[0], self.m)
            tol = PIQP_SETTINGS["eps_abs"]
            violated = out & ((ad < lba - tol) | (ad > uba + tol))
            if not violated.any():
                return step
            self.counts["resolves"] += 1
            kept = kept | violated

    def _solve_kept(
        self, qp: QPData, a: np.ndarray, lba: np.ndarray, uba: np.ndarray
    ) -> Step | None:
        piqp = self._piqp
        P, A, G = self._P, self._A, self._G
        P.data[:] = qp.h[self._p_take]
        A.data[:] = a[self._a_take]
        G.data[:] = a[self._g_take]
        b, h_l, h_u = lba[self._rows_eq], lba[self._rows_in], uba[self._rows_in]
        g = np.asarray(qp.g, dtype=float).ravel()
        lbx, ubx = qp.lbx, qp.ubx
        if self._solver is None:
            solver = piqp.SparseSolver()
            solver.settings.verbose = False
            for key, value in PIQP_SETTINGS.items():
                setattr(solver.settings, key, value)
            solver.setup(P, g, A, b, G, h_l, h_u, lbx, ubx)
            self._solver = solver
            self.counts["setups"] += 1
        else:
            self._solver.update(P=P, c=g, A=A, b=b, G=G, h_l=h_l, h_u=h_u, x_l=lbx, x_u=ubx)
        if self._solver.solve() != piqp.PIQP_SOLVED:
            return None
        res = self._solver.result
        d = np.array(res.x)
        lam_a = np.zeros(self.m)  # rows left out: inactive, zero multipliers
        lam_a[self._rows_eq] = res.y
        lam_a[self._rows_in] = res.z_u - res.z_l
        return d, lam_a, res.z_bu - res.z_bl


_WARNED: set[str] = set()


def make_qp(config: NMPCConfig, h_sp: Any, a_sp: Any, stages: Any) -> RtiQP:
    """The QP solver ``config.qp_solver`` names (``"piqp"`` without the package: a warning,
    then CasADi's PIQP plugin, the same algorithm, slower)."""
    if config.qp_solver == "piqp":
        try:
            import piqp  # noqa: F401
        except ImportError:
            if "piqp" not in _WARNED:
                _WARNED.add("piqp")
                warnings.warn(
                    "qp_solver='piqp' runs PIQP through its own package, which is not "
                    "installed (pip install 'piqp>=0.7,<0.8'); using CasADi's PIQP plugin "
                    "instead (the same steps, ≈ 30 % slower)",
                    RuntimeWarning,
                    stacklevel=3,
                )
            return ConicQP("piqp", h_sp, a_sp, stages)
        return PiqpQP(h_sp, a_sp, config.qp_screen)
    plugin = "piqp" if config.qp_solver == "piqp-casadi" else config.qp_solver
    return ConicQP(plugin, h_sp, a_sp, stages)
