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
  (README "Solver backends"). Without the package it warns once and uses :class:`ConicQP`.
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

__all__ = ["ConicQP", "PiqpQP", "QPData", "RtiQP", "make_qp"]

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
            ad = np.bincount(self._a_rows, weights=a * d[self._a_cols], minlength=len(lba))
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
    """

    name = "piqp"

    def __init__(self, h_sp: Any, a_sp: Any) -> None:
        import piqp  # the caller checked that it imports

        self._piqp = piqp
        self._h_sp, self._a_sp = h_sp, a_sp
        self.n, self.m = int(h_sp.size1()), int(a_sp.size1())
        hr, hc = (np.asarray(v, dtype=int) for v in h_sp.get_triplet())
        self._a_rows, self._a_cols = (np.asarray(v, dtype=int) for v in a_sp.get_triplet())
        upper = np.flatnonzero(hr <= hc)
        self._P, order = _csc(hr[upper], hc[upper], (self.n, self.n))
        self._p_take = upper[order]
        self._solver: Any = None
        self._eq: np.ndarray | None = None

    # PIQP's solver is not copyable: a copy or an unpickled one sets up its own on its first QP
    def __getstate__(self) -> dict[str, Any]:
        return {"h_sp": self._h_sp, "a_sp": self._a_sp}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["h_sp"], state["a_sp"])  # type: ignore[misc]

    def _setup_pattern(self, eq: np.ndarray) -> None:
        rows, cols = self._a_rows, self._a_cols
        self._eq = eq
        self._rows_eq, self._rows_in = np.flatnonzero(eq), np.flatnonzero(~eq)
        index = np.empty(self.m, dtype=int)
        index[self._rows_eq] = np.arange(len(self._rows_eq))
        index[self._rows_in] = np.arange(len(self._rows_in))
        on_eq = np.flatnonzero(eq[rows])
        on_in = np.flatnonzero(~eq[rows])
        self._A, order = _csc(index[rows[on_eq]], cols[on_eq], (len(self._rows_eq), self.n))
        self._a_take = on_eq[order]
        self._G, order = _csc(index[rows[on_in]], cols[on_in], (len(self._rows_in), self.n))
        self._g_take = on_in[order]
        self._solver = None

    def solve(self, qp: QPData) -> Step | None:
        piqp = self._piqp
        a, lba, uba = _bound_free_rows(qp.a, qp.lba, qp.uba, self._a_rows)
        h, lbx, ubx = qp.h, qp.lbx, qp.ubx
        eq = lba == uba
        if self._eq is None or not np.array_equal(eq, self._eq):
            self._setup_pattern(eq)
        P, A, G = self._P, self._A, self._G
        P.data[:] = h[self._p_take]
        A.data[:] = a[self._a_take]
        G.data[:] = a[self._g_take]
        b, h_l, h_u = lba[self._rows_eq], lba[self._rows_in], uba[self._rows_in]
        g = np.asarray(qp.g, dtype=float).ravel()
        if self._solver is None:
            solver = piqp.SparseSolver()
            solver.settings.verbose = False
            for key, value in PIQP_SETTINGS.items():
                setattr(solver.settings, key, value)
            solver.setup(P, g, A, b, G, h_l, h_u, lbx, ubx)
            self._solver = solver
        else:
            self._solver.update(P=P, c=g, A=A, b=b, G=G, h_l=h_l, h_u=h_u, x_l=lbx, x_u=ubx)
        if self._solver.solve() != piqp.PIQP_SOLVED:
            return None
        res = self._solver.result
        d = np.array(res.x)
        lam_a = np.empty(self.m)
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
        return PiqpQP(h_sp, a_sp)
    plugin = "piqp" if config.qp_solver == "piqp-casadi" else config.qp_solver
    return ConicQP(plugin, h_sp, a_sp, stages)
