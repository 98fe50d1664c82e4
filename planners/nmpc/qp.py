"""The QP solvers behind the SQP-RTI backend (:class:`~planners.nmpc.backends.SqpRtiBackend`).

Each solves the RTI step's QP (:class:`QPData`)

    min ½ dᵀ H d + gᵀ d   s.t.  lba ≤ A d ≤ uba,  lbx ≤ d ≤ ubx

given the nonzeros of ``H`` and ``A`` in the column-major order of their fixed sparsity
patterns (CasADi's), and returns the step with its multipliers in CasADi's convention
(positive where an upper bound is active), or None when the QP fails:

* :class:`PiqpQP` (``qp_solver="piqp"``) — PIQP through its own package, one persistent
  sparse solver: the problem is set up once (ordering and symbolic factorisation of the KKT
  system) and every later QP only updates the values (PIQP's ``update``), keeping the
  set-up's scaling (:data:`PIQP_PACKAGE_SETTINGS`). The same algorithm and tolerances as
  CasADi's PIQP plugin, whose interface sets the solver up anew on every call; measured on
  the RTI's recorded QPs, the same steps to 3e-11 with the scaling computed anew on every
  update, to PIQP's tolerance (within 3e-5) with it kept, and ≈ 30 % less time
  (docs/benchmarks.md). With ``NMPCConfig.qp_screen`` (the default) it leaves the
  inequality rows far from their bounds out of the QP and checks the step against them
  (re-solving with any it violates): the whole QP's step from a smaller QP, 28–40 % less
  time on the recorded QPs. With ``NMPCConfig.qp_far_blocks`` (the default) it also leaves
  out the distance blocks far from their obstacles — their rows *and* their duals' columns —
  and gives those duals a least-norm step that keeps their rows (:class:`BlockShape`).
  Without the package it warns once and uses :class:`ConicQP`.
* :class:`ConicQP` — CasADi's ``conic`` plugins: ``"piqp-casadi"``, ``"hpipm"`` (with the
  OCP structure) and ``"osqp"``.

Rows with no bound at all (the rows of an empty obstacle slot) are zeroed with bounds ±1 in
both, as CasADi's PIQP plugin would make them, so that the two PIQP paths solve one QP.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np
import scipy.sparse as sps

from planners.nmpc.config import NMPCConfig

__all__ = [
    "BlockShape",
    "ConicQP",
    "DistanceRows",
    "PiqpQP",
    "QPData",
    "RecordingQP",
    "RtiQP",
    "make_qp",
]

#: PIQP's tolerances for the RTI step: 1e-6, not PIQP's default 1e-8 (≈ 10 % faster); the
#: duality-gap test keeps PIQP's default (loosening it changes the steps by up to 5e-4)
PIQP_SETTINGS: dict[str, float] = {"eps_abs": 1e-6, "eps_rel": 1e-7}
#: :class:`PiqpQP` only (CasADi's plugin has no such option and sets PIQP up on every call):
#: an update keeps the set-up's Ruiz scaling instead of computing it anew. Measured on the
#: recorded RTI QPs (one recording per env, interleaved with the default, two passes): 5–6 %
#: less time a QP (lane 1.37 → 1.28 ms, open area 3.09 → 2.90, highway 1.05 → 1.00), the same
#: PIQP iterations, steps within 1.7e-5 (the solver's tolerance) of the rescaled ones
PIQP_PACKAGE_SETTINGS: dict[str, float | bool] = {"preconditioner_reuse_on_update": True}

#: CasADi's HPIPM interface does not converge with infinite bounds (the highway's RTI QPs: 31
#: of 40 stopped at its iteration limit or its minimum step; so do bounds of ±1e8), so they
#: become ±HPIPM_BOUND for it (then 60 of 60 QPs of each env converged, their steps PIQP's
#: to 1.2e-4); a step or a row value beyond HPIPM_BOUND / 2 is reported as failed
HPIPM_BOUND = 1e4

#: far blocks (PiqpQP): the set left out is chosen anew (a new setup of PIQP) when this share
#: of all blocks more could leave; measured on the recorded RTI QPs, median ms a QP: open area
#: 4.87 (0.1) against 5.37 (kept while valid) and 4.86 (0.05), highway 2.21, 2.49, 2.15
FAR_REFRESH = 0.1
#: far blocks: fewer blocks than this in the problem, or far in a QP, and none is left out —
#: the bookkeeping (≈ 0.1–0.3 ms a QP here) then costs what the smaller QP saves (measured
#: on the recorded RTI QPs: the lane, 30 blocks, 1.55 → 1.68 ms a QP with them left out; the
#: crowded lane, 90 blocks, 2.98 → 2.14; the open area, 150, 4.31 → 3.20; the highway, 100,
#: 3.12 → 1.72)
FAR_MIN_BLOCKS = 40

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


class DistanceRows(Protocol):
    """What :class:`PiqpQP` needs of a distance block
    (:class:`planners.nmpc.backends.DistanceBlock` is one): its rows and its duals' columns."""

    @property
    def rows(self) -> np.ndarray: ...
    @property
    def lam(self) -> np.ndarray: ...
    @property
    def mu(self) -> np.ndarray: ...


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
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows with both bounds infinite become zero rows with bounds ±1; also returns which
    rows those are (``free``: no bound at all)."""
    free = np.isneginf(lba) & np.isposinf(uba)
    if not free.any():
        return a, lba, uba, free
    a = a.copy()
    a[free[a_rows]] = 0.0
    return a, np.where(free, -1.0, lba), np.where(free, 1.0, uba), free


class ConicQP:
    """A CasADi ``conic`` plugin: ``"piqp"`` (named ``"piqp-casadi"`` here), ``"hpipm"``
    (``stages``: the problem's :class:`~planners.nmpc.problem.StageStructure`; infinite
    bounds become ±:data:`HPIPM_BOUND`) or ``"osqp"``."""

    def __init__(self, plugin: str, h_sp: Any, a_sp: Any, stages: Any = None) -> None:
        self._args = (plugin, h_sp, a_sp, stages)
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

    # a conic Function of a plugin without serialisation (HPIPM's) does not unpickle: a copy
    # or an unpickled one builds its own from the same arguments (the plugins keep no state
    # between QPs: each call passes its warm start)
    def __getstate__(self) -> dict[str, Any]:
        return {"args": self._args}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(*state["args"])  # type: ignore[misc]

    def solve(self, qp: QPData) -> Step | None:
        a, lba, uba, _ = _bound_free_rows(qp.a, qp.lba, qp.uba, self._a_rows)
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


def _nonzero_positions(
    a_rows: np.ndarray, a_cols: np.ndarray, n: int, rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    """The index in ``A``'s nonzeros of each entry ``(rows, cols)`` (broadcast), −1 where
    the pattern has none."""
    key = a_rows * n + a_cols
    order = np.argsort(key)
    want = rows * n + cols
    at = np.minimum(np.searchsorted(key[order], want), len(key) - 1)
    found = key[order][at] == want
    return np.where(found, order[at], -1)


def _psd_solve(gram: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``gram⁻¹ r`` for a stack of small symmetric positive semi-definite matrices, and which
    of them are singular (determinant below 1e-10 after scaling by the largest entry; their
    rows of the result are zero)."""
    scale = np.maximum(np.abs(gram).max(axis=(1, 2)), 1e-300)
    if gram.shape[1] == 2:  # the common case (a block's two equalities): closed form
        g00, g01, g11 = (gram[:, i, j] / scale for i, j in ((0, 0), (0, 1), (1, 1)))
        det = g00 * g11 - g01 * g01
        singular = np.abs(det) < 1e-10
        det = np.where(singular, 1.0, det) * scale**2
        x = (
            np.stack(
                (
                    gram[:, 1, 1] * r[:, 0] - gram[:, 0, 1] * r[:, 1],
                    gram[:, 0, 0] * r[:, 1] - gram[:, 0, 1] * r[:, 0],
                ),
                axis=1,
            )
            / det[:, None]
        )
        x[singular] = 0.0
        return x, singular
    singular = np.abs(np.linalg.det(gram / scale[:, None, None])) < 1e-10
    gram = np.where(singular[:, None, None], np.eye(gram.shape[1]), gram)
    x = np.linalg.solve(gram, r[:, :, None])[:, :, 0]
    x[singular] = 0.0
    return x, singular


class BlockShape:
    """The distance blocks of one shape (rows, λ and μ sizes), stacked so that
    :class:`PiqpQP` checks and completes all of them at once.

    A block's rows are its distance bound, ``‖Aᵀλ‖² ≤ 1`` and the equalities
    ``Gᵀμ + R(θ)ᵀAᵀλ = 0``; its duals appear in no other row and, in the cost, at most on
    the Hessian's diagonal (the proximal term). Far from its obstacle (every row that
    involves more than its λ at least the screen from its bounds, the rows on λ alone inside
    theirs, no cost gradient on its duals) a block is left out of the QP with its duals;
    after the step its duals get the least-norm step that closes the linearised equalities
    (:meth:`complete`), with the rows on λ alone and the duals' bounds held where that step
    would cross them. The step is kept if every row of the block then holds (docs/math.md 6).
    """

    def __init__(
        self, blocks: Sequence[DistanceRows], a_rows: np.ndarray, a_cols: np.ndarray, n: int
    ) -> None:
        self.rows = np.array([b.rows for b in blocks], dtype=int).reshape(len(blocks), -1)
        self.lam = np.array([b.lam for b in blocks], dtype=int).reshape(len(blocks), -1)
        self.mu = np.array([b.mu for b in blocks], dtype=int).reshape(len(blocks), -1)
        self.cols = np.concatenate([self.lam, self.mu], axis=1)
        # which block each row and each dual column belongs to (−1: none of this shape)
        m = int(a_rows.max(initial=-1)) + 1
        row_of = np.full(max(m, int(self.rows.max(initial=-1)) + 1), -1)
        row_of[self.rows] = np.arange(len(blocks))[:, None]
        lam_of = np.full(n, -1)
        lam_of[self.lam] = np.arange(len(blocks))[:, None]
        dual_of = np.full(n, -1)
        dual_of[self.cols] = np.arange(len(blocks))[:, None]
        owner = row_of[a_rows]
        if np.any((dual_of[a_cols] >= 0) & (owner != dual_of[a_cols])):
            raise ValueError("a distance block's duals appear in rows outside the block")
        # the rows on the block's λ alone (‖Aᵀλ‖² ≤ 1): they need only hold at d = 0 to be
        # left out, the completion keeps them
        other = np.bincount(
            a_rows, weights=(lam_of[a_cols] != owner).astype(float), minlength=len(row_of)
        )
        self.lam_only = other[self.rows] == 0
        self.z_pos = _nonzero_positions(
            a_rows, a_cols, n, self.rows[:, :, None], self.cols[:, None, :]
        )
        self.eq: np.ndarray | None = None  #: which of a block's rows are equalities

    def far(
        self,
        eq: np.ndarray,
        margin: np.ndarray,
        col_bad: np.ndarray,
        free: np.ndarray,
        screen: float,
        tol: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Which blocks may be left out of this QP, at the screen and at half of it
        (``margin``: each row's distance to its bounds at ``d = 0``; ``col_bad``: the
        columns with a cost gradient or outside their bounds at ``d = 0``; ``free``: the
        rows with no bound at all). A block whose rows are all free (an empty obstacle slot)
        may always be left out: its duals' step is zero."""
        eq_r = eq[self.rows]
        empty = np.all(free[self.rows], axis=1)
        usable = ~np.any(col_bad[self.cols], axis=1)
        idle = empty & usable
        if self.eq is None:  # the pattern of a block in use
            used = np.flatnonzero(~empty & eq_r.any(axis=1))
            if len(used):
                self.eq = eq_r[used[0]].copy()
        if self.eq is None:
            return idle, idle.copy()
        m = margin[self.rows]
        # the rows on λ alone need only hold at d = 0; the others set the distance
        lam_rows = self.lam_only & ~eq_r
        nearest = np.where(eq_r | lam_rows, np.inf, m).min(axis=1)
        wrong = (eq_r != self.eq) | (lam_rows & (m < -tol))
        ok = usable & ~empty & ~np.any(wrong, axis=1)
        return idle | (ok & (nearest >= screen)), idle | (ok & (nearest >= 0.5 * screen))

    def complete(
        self,
        sel: np.ndarray,
        a: np.ndarray,
        lba: np.ndarray,
        uba: np.ndarray,
        ad: np.ndarray,
        qp: QPData,
        d: np.ndarray,
        free: np.ndarray,
    ) -> np.ndarray:
        """Write into ``d`` the dual steps of the blocks ``sel`` (``ad``: ``A d`` with zero
        dual steps): the least-norm step that closes the linearised equalities, with the
        rows on λ alone and the duals' bounds held where the step would cross them (an
        active-set loop, for the blocks that need it); zero for a block whose rows are all
        ``free`` (no bounds). Returns which blocks got a step with which every one of their
        rows holds (to PIQP's ``eps_abs``)."""
        done = np.ones(len(sel), dtype=bool)
        used = ~np.all(free[self.rows[sel]], axis=1)
        if not used.any():
            return done
        assert self.eq is not None
        tol = PIQP_SETTINGS["eps_abs"]
        sel = sel[used]
        rows, cols = self.rows[sel], self.cols[sel]
        pos = self.z_pos[sel]
        M = np.where(pos >= 0, a[np.maximum(pos, 0)], 0.0)  # B × rows × duals
        lo, hi = qp.lbx[cols], qp.ubx[cols]
        base, low_r, up_r = ad[rows], lba[rows], uba[rows]
        # the first pass: the equalities alone, every dual free
        e = np.flatnonzero(self.eq)
        me = M[:, e, :]
        y, singular = _psd_solve(me @ me.transpose(0, 2, 1), low_r[:, e] - base[:, e])
        ok = ~singular
        step = (y[:, None, :] @ me)[:, 0, :]
        value = base + (M @ step[:, :, None])[:, :, 0]
        within = (value >= low_r) & (value <= up_r)
        inside = np.all((step >= lo) & (step <= hi), axis=1)
        inside &= np.all(within | ~self.lam_only[sel], axis=1)
        again = np.flatnonzero(ok & ~inside)
        if len(again):
            s, v, k = self._active_set(
                M[again], base[again], low_r[again], up_r[again], lo[again], hi[again], sel[again]
            )
            step[again], value[again] = s, v
            ok[again] = k
        ok &= np.all((value >= low_r - tol) & (value <= up_r + tol), axis=1)
        d[cols[ok]] = step[ok]
        done[used] = ok
        return done

    def _active_set(
        self,
        M: np.ndarray,
        base: np.ndarray,
        low_r: np.ndarray,
        up_r: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        which: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The dual steps of the blocks ``which`` (their indices in this shape), whose
        equality-only step crossed a bound: rows on λ alone and duals that would cross a bound
        are held there, until none does."""
        assert self.eq is not None
        lam_only = self.lam_only[which]
        active = np.broadcast_to(self.eq, base.shape).copy()
        target = np.where(active, low_r, 0.0)
        held = np.zeros(lo.shape)  # the steps of the duals held at a bound
        free = np.ones(lo.shape, dtype=bool)
        ok = np.ones(len(which), dtype=bool)
        step, value = held, base
        for _ in range(base.shape[1] + lo.shape[1] + 1):
            use = np.flatnonzero(active.any(axis=0))  # the rows active in some block
            on = active[:, use]
            ma = M[:, use, :] * on[:, :, None]
            mf = ma * free[:, None, :]
            r = np.where(on, target[:, use] - base[:, use] - (ma @ held[:, :, None])[:, :, 0], 0.0)
            gram = mf @ mf.transpose(0, 2, 1) + np.eye(len(use)) * ~on[:, :, None]
            y, singular = _psd_solve(gram, r)
            ok &= ~singular
            step = held + (y[:, None, :] @ mf)[:, 0, :]
            value = base + (M @ step[:, :, None])[:, :, 0]
            over, under = value > up_r, value < low_r
            rows_out = lam_only & ~active & (over | under) & ok[:, None]
            low, high = free & (step < lo), free & (step > hi)
            cols_out = (low | high) & ok[:, None]
            if not (rows_out.any() or cols_out.any()):
                break
            active |= rows_out
            target = np.where(rows_out, np.where(over, up_r, low_r), target)
            held = np.where(cols_out, np.where(low, lo, hi), held)
            free &= ~cols_out
        else:
            ok &= ~np.any((step < lo) | (step > hi), axis=1)
        return step, value, ok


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

    ``blocks`` (with a screen; the problem's distance blocks) also leaves out the blocks far
    from their obstacles, rows and duals (:class:`BlockShape`): the step of the QP in which
    those duals have no proximal term (docs/math.md 6), their μ completed after the solve;
    a block whose completion fails any of its rows joins the QP again.
    """

    def __init__(
        self,
        h_sp: Any,
        a_sp: Any,
        screen: float | None = None,
        blocks: Sequence[DistanceRows] | None = None,
    ) -> None:
        import piqp  # the caller checked that it imports

        if screen is not None and not screen > 0:
            raise ValueError(f"screen must be > 0 or None, got {screen}")
        self._piqp = piqp
        self._h_sp, self._a_sp, self.screen = h_sp, a_sp, screen
        self.n, self.m = int(h_sp.size1()), int(a_sp.size1())
        hr, hc = (np.asarray(v, dtype=int) for v in h_sp.get_triplet())
        self._a_rows, self._a_cols = (np.asarray(v, dtype=int) for v in a_sp.get_triplet())
        self._h_rows, self._h_cols = hr, hc
        # too few blocks for the bookkeeping to pay (FAR_MIN_BLOCKS): none is left out
        self._blocks = list(blocks or []) if screen is not None else []
        if len(self._blocks) < FAR_MIN_BLOCKS:
            self._blocks = []
        self.shapes = self._block_shapes(self._blocks)
        self.name = "piqp" if screen is None else f"piqp, screen {screen:g}"
        if self.shapes:
            self.name += " + far blocks"
        self._solver: Any = None
        self._setup_args: tuple[Any, ...] | None = None  #: what the live solver was set up with
        self._eq: np.ndarray | None = None
        self._kept: np.ndarray | None = None  #: the inequality rows in the QP (screening)
        self._cols: np.ndarray | None = None  #: the columns in the QP (far blocks: not theirs)
        self._far: list[np.ndarray] | None = None  #: per shape, the blocks left out
        self._eq_all: np.ndarray | None = None  #: the previous QP's equality rows
        self._rows_out: np.ndarray | None = None  #: the previous QP's far blocks' rows
        #: QPs solved, solver set-ups, re-solves (screening: with the violated rows added,
        #: or with every row after the screened QP failed; far blocks: with the blocks whose
        #: completion failed), and the far blocks left out, summed over the QPs
        self.counts = {"qps": 0, "setups": 0, "resolves": 0, "blocks_out": 0}

    def _block_shapes(self, blocks: Sequence[DistanceRows]) -> list[BlockShape]:
        """The blocks grouped by shape; each block's duals may carry Hessian entries only on
        the diagonal (else the blocks are not left out: ValueError)."""
        if not blocks:
            return []
        duals = np.zeros(self.n, dtype=bool)
        for b in blocks:
            duals[b.lam] = duals[b.mu] = True
        hr, hc = self._h_rows, self._h_cols
        if np.any((hr != hc) & (duals[hr] | duals[hc])):
            raise ValueError("a distance block's duals are coupled in the Hessian")
        by_shape: dict[tuple[int, int, int], list[DistanceRows]] = {}
        for b in blocks:
            by_shape.setdefault((len(b.rows), len(b.lam), len(b.mu)), []).append(b)
        return [BlockShape(bs, self._a_rows, self._a_cols, self.n) for bs in by_shape.values()]

    # PIQP's solver is not copyable: a copy or an unpickled one sets its own up again from the
    # QP the original's was set up with, and so keeps that set-up's scaling on its updates
    # (PIQP_PACKAGE_SETTINGS) and solves every later QP as the original does
    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if k not in ("_piqp", "_solver")}
        # deep, for a shallow copy too: the set-up's matrices are written in place on updates
        return copy.deepcopy(state)

    def __setstate__(self, state: dict[str, Any]) -> None:
        import piqp

        self.__dict__.update(state)
        self._piqp, self._solver = piqp, None
        if self._setup_args is not None:
            self._solver = self._new_solver(*self._setup_args)

    def _new_solver(self, *args: Any) -> Any:
        """A PIQP solver set up with ``args`` (``setup``'s), which are kept for copies."""
        solver = self._piqp.SparseSolver()
        solver.settings.verbose = False
        for key, value in {**PIQP_SETTINGS, **PIQP_PACKAGE_SETTINGS}.items():
            setattr(solver.settings, key, value)
        solver.setup(*args)
        self._setup_args = tuple(a.copy() for a in args)
        return solver

    def _setup_pattern(self, eq: np.ndarray, kept: np.ndarray, cols: np.ndarray) -> None:
        """The equality rows ``eq`` as PIQP's ``A``, the inequality rows ``kept`` as ``G``,
        on the columns ``cols``."""
        rows, a_cols = self._a_rows, self._a_cols
        self._eq, self._kept, self._cols = eq, kept, cols
        self._rows_eq, self._rows_in = np.flatnonzero(eq), np.flatnonzero(kept)
        self._col_idx = np.flatnonzero(cols)
        index = np.empty(self.m, dtype=int)
        index[self._rows_eq] = np.arange(len(self._rows_eq))
        index[self._rows_in] = np.arange(len(self._rows_in))
        col_index = np.full(self.n, -1)
        col_index[self._col_idx] = np.arange(len(self._col_idx))
        nk = len(self._col_idx)
        on_eq = np.flatnonzero(eq[rows] & cols[a_cols])
        on_in = np.flatnonzero(kept[rows] & cols[a_cols])
        self._A, order = _csc(
            index[rows[on_eq]], col_index[a_cols[on_eq]], (len(self._rows_eq), nk)
        )
        self._a_take = on_eq[order]
        self._G, order = _csc(
            index[rows[on_in]], col_index[a_cols[on_in]], (len(self._rows_in), nk)
        )
        self._g_take = on_in[order]
        hr, hc = self._h_rows, self._h_cols
        upper = np.flatnonzero((hr <= hc) & cols[hr] & cols[hc])
        self._P, order = _csc(col_index[hr[upper]], col_index[hc[upper]], (nk, nk))
        self._p_take = upper[order]
        self._solver = self._setup_args = None

    def _far_blocks(
        self, qp: QPData, eq: np.ndarray, margin: np.ndarray, free: np.ndarray
    ) -> list[np.ndarray]:
        """The blocks to leave out: the previous ones while each stays far at half the
        screen, unless :data:`FAR_REFRESH` of all blocks more are far at the screen (a new
        set, a new setup); else those far at the screen."""
        assert self.screen is not None
        tol = PIQP_SETTINGS["eps_abs"]
        g = np.asarray(qp.g, dtype=float).ravel()
        col_bad = (g != 0.0) | (qp.lbx > tol) | (qp.ubx < -tol)
        both = [s.far(eq, margin, col_bad, free, self.screen, tol) for s in self.shapes]
        new = [f for f, _ in both]
        prev = self._far
        if prev is not None and self._eq_all is not None and np.array_equal(eq, self._eq_all):
            stay = all(bool(np.all(half[p])) for p, (_, half) in zip(prev, both, strict=True))
            gain = sum(int(f.sum()) for f in new) - sum(int(p.sum()) for p in prev)
            if stay and gain < FAR_REFRESH * sum(len(f) for f in new):
                return [p.copy() for p in prev]
        if sum(int(f.sum()) for f in new) < FAR_MIN_BLOCKS:
            return [np.zeros_like(f) for f in new]
        return new

    def _rows_to_keep(
        self, qp: QPData, eq: np.ndarray, margin: np.ndarray, out: np.ndarray
    ) -> np.ndarray:
        """The inequality rows of this QP, of those not in a block left out (``out``): all
        of them, or (screening) the previous set while every row outside it stays
        ``screen / 2`` from its bounds, else those within ``screen`` of theirs."""
        rows = ~eq & ~out
        if self.screen is None:
            return rows
        prev = self._kept
        if (
            prev is not None
            and self._eq_all is not None
            and self._rows_out is not None
            and np.array_equal(eq, self._eq_all)
            and np.array_equal(out, self._rows_out)
            and bool(np.all(margin[rows & ~prev] >= 0.5 * self.screen))
        ):
            return prev
        return rows & (margin < self.screen)

    def _left_out(self, far: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The rows and the columns of the blocks ``far``."""
        rows = np.zeros(self.m, dtype=bool)
        cols = np.ones(self.n, dtype=bool)
        for f, s in zip(far, self.shapes, strict=True):
            rows[s.rows[f]] = True
            cols[s.cols[f]] = False
        return rows, cols

    def solve(self, qp: QPData) -> Step | None:
        a, lba, uba, free = _bound_free_rows(qp.a, qp.lba, qp.uba, self._a_rows)
        eq = lba == uba
        margin = np.minimum(-lba, uba)  # at d = 0; inf for a row with no bound
        far = self._far_blocks(qp, eq, margin, free) if self.shapes else []
        rows_out, cols = self._left_out(far)
        kept = self._rows_to_keep(qp, eq, margin, rows_out)
        self.counts["qps"] += 1
        tol = PIQP_SETTINGS["eps_abs"]
        while True:
            eq_in = eq & ~rows_out
            if (
                self._eq is None
                or self._kept is None
                or self._cols is None
                or not np.array_equal(eq_in, self._eq)
                or not np.array_equal(kept, self._kept)
                or not np.array_equal(cols, self._cols)
            ):
                self._setup_pattern(eq_in, kept, cols)
            self._eq_all, self._rows_out, self._far = eq, rows_out, far
            step = self._solve_kept(qp, a, lba, uba)
            out = ~eq & ~rows_out & ~kept
            if self.screen is None or not (out.any() or rows_out.any()):
                return step
            if step is None:  # the screened QP failed: the whole one decides
                self.counts["resolves"] += 1
                far = [np.zeros_like(f) for f in far]
                rows_out, cols = self._left_out(far)
                kept = ~eq
                continue
            d = step[0]
            ad = _row_values(a, self._a_rows, self._a_cols, d, self.m)
            failed = False
            for f, shape in zip(far, self.shapes, strict=True):
                sel = np.flatnonzero(f)
                if len(sel):
                    ok = shape.complete(sel, a, lba, uba, ad, qp, d, free)
                    f[sel[~ok]] = False
                    failed |= not ok.all()
            # the rows left out by the screen: far blocks' duals are not on them
            violated = out & ((ad < lba - tol) | (ad > uba + tol))
            if not (violated.any() or failed):
                self.counts["blocks_out"] += sum(int(f.sum()) for f in far)
                return step
            new_out, new_cols = self._left_out(far)
            # the blocks whose completion failed come back with their rows (screened like
            # any other), and the violated rows join
            self.counts["resolves"] += 1
            back = rows_out & ~new_out
            kept = kept | violated | (back & ~eq & (margin < self.screen))
            rows_out, cols = new_out, new_cols

    def _solve_kept(
        self, qp: QPData, a: np.ndarray, lba: np.ndarray, uba: np.ndarray
    ) -> Step | None:
        piqp = self._piqp
        P, A, G = self._P, self._A, self._G
        P.data[:] = qp.h[self._p_take]
        A.data[:] = a[self._a_take]
        G.data[:] = a[self._g_take]
        b, h_l, h_u = lba[self._rows_eq], lba[self._rows_in], uba[self._rows_in]
        ci = self._col_idx
        g = np.asarray(qp.g, dtype=float).ravel()[ci]
        lbx, ubx = qp.lbx[ci], qp.ubx[ci]
        if self._solver is None:
            self._solver = self._new_solver(P, g, A, b, G, h_l, h_u, lbx, ubx)
            self.counts["setups"] += 1
        else:
            self._solver.update(P=P, c=g, A=A, b=b, G=G, h_l=h_l, h_u=h_u, x_l=lbx, x_u=ubx)
        if self._solver.solve() != piqp.PIQP_SOLVED:
            return None
        res = self._solver.result
        d = np.zeros(self.n)  # the duals of blocks left out: completed by the caller
        d[ci] = res.x
        lam_a = np.zeros(self.m)  # rows left out: inactive, zero multipliers
        lam_a[self._rows_eq] = res.y
        lam_a[self._rows_in] = res.z_u - res.z_l
        lam_x = np.zeros(self.n)
        lam_x[ci] = res.z_bu - res.z_bl
        return d, lam_a, lam_x


_WARNED: set[str] = set()


def make_qp(
    config: NMPCConfig,
    h_sp: Any,
    a_sp: Any,
    stages: Any,
    blocks: Sequence[DistanceRows] | None = None,
) -> RtiQP:
    """The QP solver ``config.qp_solver`` names (``"piqp"`` without the package: a warning,
    then CasADi's PIQP plugin, the same algorithm, slower); ``blocks``: the problem's
    distance blocks, left out where far with ``config.qp_far_blocks``."""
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
        # the exact Hessian couples the duals with the heading: no block is left out there
        gauss_newton = config.rti_hessian == "gauss-newton"
        use = config.qp_far_blocks and config.qp_screen is not None and gauss_newton
        far = blocks if use else None
        return PiqpQP(h_sp, a_sp, config.qp_screen, far)
    plugin = "piqp" if config.qp_solver == "piqp-casadi" else config.qp_solver
    return ConicQP(plugin, h_sp, a_sp, stages)
