"""sqp-rti's QP solvers: PIQP's own package against CasADi's plugins, on the RTI's QPs."""

from __future__ import annotations

import copy
import functools
import sys
import warnings
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.nmpc import NMPCConfig, NMPCProblem
from planners.nmpc import qp as qp_module
from planners.nmpc.backends import SqpRtiBackend
from planners.nmpc.qp import ConicQP, PiqpQP, QPData, RecordingQP, make_qp
from tests.planners.nmpc.test_backends import _cycle, _problem


def _rti_qps(
    n_cycles: int = 4, slots: list[Any] | None = None, **kw: Any
) -> tuple[NMPCProblem, list[QPData]]:
    """The QPs a short sqp-rti closed loop solves (each QP's arguments, as given); ``kw``:
    the problem's config (default: the exact Hessian), ``slots``: the walkers."""
    prob = _problem("sqp-rti", **{"rti_hessian": "exact", **kw})
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    real = backend.qp
    assert isinstance(real, PiqpQP)  # the default, with the package installed
    backend.qp = spy = RecordingQP(real)
    x = np.zeros(3)
    prev = prob.solve(*_cycle(prob, x, slots=slots))  # cold: IPOPT
    for _ in range(n_cycles):
        prev = prob.solve(*_cycle(prob, x, prev, slots))
        assert prev.success
        x = prev.states[1]
    assert spy.name == real.name and len(spy.qps) >= n_cycles
    return prob, spy.qps


def _kkt_residual(prob: NMPCProblem, backend: SqpRtiBackend, q: QPData, step: Any) -> float:
    """‖H d + g + Aᵀ λ_a + λ_x‖∞ (CasADi's sign convention for the multipliers)."""
    d, lam_a, lam_x = step
    h = np.asarray(ca.DM(backend._h_sp, q.h).full())
    a = np.asarray(ca.DM(backend._a_sp, q.a).full())
    free = np.isneginf(q.lba) & np.isposinf(q.uba)
    a[free] = 0.0
    return float(np.max(np.abs(h @ d + q.g + a.T @ lam_a + lam_x)))


@pytest.mark.parametrize("reuse_scaling", [False, True])
def test_piqp_package_and_casadi_plugin_solve_the_same_qps(
    reuse_scaling: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The persistent solver (set up once, then updated) gives CasADi's PIQP steps and
    multipliers, QP after QP, where it computes the scaling anew on every update as the
    plugin does; keeping the set-up's scaling (the default) changes only how PIQP gets to
    the same KKT point: the first QP (the set-up) is the plugin's, the later ones solve the
    same QPs to the solver's tolerance. Both satisfy stationarity in CasADi's convention."""
    settings = {"preconditioner_reuse_on_update": reuse_scaling}
    monkeypatch.setattr(qp_module, "PIQP_PACKAGE_SETTINGS", settings)
    prob, qps = _rti_qps()
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    assert len(qps) >= 4
    direct = PiqpQP(backend._h_sp, backend._a_sp)
    plugin = ConicQP("piqp", backend._h_sp, backend._a_sp)
    assert plugin.name == "piqp-casadi"
    solvers = set()
    for i, q in enumerate(qps):
        mine, theirs = direct.solve(q), plugin.solve(q)
        assert mine is not None and theirs is not None
        assert direct._solver.settings.preconditioner_reuse_on_update is reuse_scaling
        if i == 0 or not reuse_scaling:
            for got, want in zip(mine, theirs, strict=True):
                np.testing.assert_allclose(got, want, atol=1e-7, rtol=1e-7)
        else:  # another scaling: the same QP solved to PIQP's eps_abs (1e-6)
            np.testing.assert_allclose(mine[0], theirs[0], atol=1e-4)
        assert _kkt_residual(prob, backend, q, mine) < 1e-5
        assert _kkt_residual(prob, backend, q, theirs) < 1e-5
        solvers.add(id(direct._solver))
    assert len(solvers) == 1  # set up once: every later QP was an update


def _full_kkt_residual(
    prob: NMPCProblem, backend: SqpRtiBackend, q: QPData, step: Any
) -> tuple[float, float]:
    """Stationarity and the largest violation of any row or bound, on the whole QP."""
    d = step[0]
    a = np.asarray(ca.DM(backend._a_sp, q.a).full())
    free = np.isneginf(q.lba) & np.isposinf(q.uba)
    a[free] = 0.0
    ad = a @ d
    viol = max(
        float(np.max(np.maximum(q.lba - ad, 0.0), initial=0.0)),
        float(np.max(np.maximum(ad - q.uba, 0.0), initial=0.0)),
        float(np.max(np.maximum(q.lbx - d, 0.0), initial=0.0)),
        float(np.max(np.maximum(d - q.ubx, 0.0), initial=0.0)),
    )
    return _kkt_residual(prob, backend, q, step), viol


@pytest.mark.parametrize("screen", [0.3, 1e-9])
def test_screened_qp_gives_the_whole_qps_step(screen: float) -> None:
    """Rows far from their bounds are left out, the step still solves the whole QP: it
    meets every row (those left out carry zero multipliers) and stationarity holds with
    the whole A. With a tiny screen the rows that become active were left out at first:
    the solver notices the violation and solves again with them in."""
    prob, qps = _rti_qps()
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    full = PiqpQP(backend._h_sp, backend._a_sp)
    screened = PiqpQP(backend._h_sp, backend._a_sp, screen)
    n_in = int(np.sum(qps[0].lba != qps[0].uba))
    for q in qps:
        want, got = full.solve(q), screened.solve(q)
        assert want is not None and got is not None
        assert len(screened._rows_in) < n_in  # a smaller QP
        np.testing.assert_allclose(got[0], want[0], atol=1e-4)
        left_out = (q.lba != q.uba) & ~screened._kept
        assert np.all(got[1][left_out] == 0.0)
        stationarity, violation = _full_kkt_residual(prob, backend, q, got)
        assert stationarity < 1e-5 and violation < 1e-5
    assert screened.counts["qps"] == len(qps)
    if screen < 1e-6:
        assert screened.counts["resolves"] >= 1
    else:  # the set is kept while the rows left out stay far: mostly updates
        assert screened.counts["setups"] < len(qps)


def test_a_failed_screened_qp_is_solved_whole(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where PIQP fails on the screened QP, the whole QP is solved before giving up."""
    prob, qps = _rti_qps(1)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    screened = PiqpQP(backend._h_sp, backend._a_sp, 0.3)
    n_in = int(np.sum(qps[0].lba != qps[0].uba))
    real = PiqpQP._solve_kept
    sizes: list[int] = []

    def fail_when_screened(self: PiqpQP, *args: Any) -> Any:
        sizes.append(len(self._rows_in))
        return None if len(self._rows_in) < n_in else real(self, *args)

    monkeypatch.setattr(PiqpQP, "_solve_kept", fail_when_screened)
    got = screened.solve(qps[0])
    want = PiqpQP(backend._h_sp, backend._a_sp).solve(qps[0])  # patched too: every row
    assert got is not None and want is not None
    np.testing.assert_allclose(got[0], want[0], atol=1e-9)
    assert sizes[0] < n_in and sizes[1] == n_in and screened.counts["resolves"] == 1


def test_the_backend_screens_as_configured() -> None:
    on = _problem("sqp-rti").backend
    off = _problem("sqp-rti", qp_screen=None).backend
    assert isinstance(on, SqpRtiBackend) and isinstance(off, SqpRtiBackend)
    assert isinstance(on.qp, PiqpQP) and on.qp.screen == NMPCConfig().qp_screen
    assert isinstance(off.qp, PiqpQP) and off.qp.screen is None


def test_piqp_sets_up_anew_when_the_equality_rows_change() -> None:
    """A row that turns from an inequality into an equality changes PIQP's A and G: the
    solver is rebuilt and the step honours the new equality."""
    prob, qps = _rti_qps(1)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    direct = PiqpQP(backend._h_sp, backend._a_sp)
    q = qps[0]
    first = direct.solve(q)
    assert first is not None
    solver = direct._solver
    a = np.asarray(ca.DM(backend._a_sp, q.a).full())
    # an inequality row held at the value the first step gives it: still feasible
    rows = np.flatnonzero((q.lba < q.uba) & np.isfinite(q.lba))
    row = int(rows[np.argmin(a[rows] @ first[0] - q.lba[rows])])
    lba, uba = q.lba.copy(), q.uba.copy()
    lba[row] = uba[row] = float(a[row] @ first[0]) + 0.01
    q = replace(q, lba=lba, uba=uba)
    step = direct.solve(q)
    assert step is not None and direct._solver is not solver
    assert a[row] @ step[0] == pytest.approx(lba[row], abs=1e-6)
    assert step[1][row] != 0.0  # the new equality carries a multiplier


@pytest.mark.parametrize("name", ["hpipm", "osqp"])
def test_casadi_qp_plugins_agree_with_piqp(name: str) -> None:
    prob, qps = _rti_qps(1)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    cfg = prob.config.replace(qp_solver=name)
    other = make_qp(cfg, backend._h_sp, backend._a_sp, prob.stage_structure())
    assert isinstance(other, ConicQP) and other.name == name
    direct = PiqpQP(backend._h_sp, backend._a_sp)
    for q in qps[:2]:
        want, got = direct.solve(q), other.solve(q)
        assert want is not None and got is not None
        np.testing.assert_allclose(got[0], want[0], atol=1e-3)


def test_casadi_hpipm_gets_finite_bounds_and_fails_a_step_that_reaches_one() -> None:
    """CasADi's HPIPM does not converge with infinite bounds: they reach it as ±HPIPM_BOUND,
    and a step that goes beyond half of that (a bound that is not there) is a failure."""
    from planners.nmpc import qp as qp_module

    prob, qps = _rti_qps(1)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    hpipm = ConicQP("hpipm", backend._h_sp, backend._a_sp, prob.stage_structure())
    q = qps[0]
    assert np.isinf(q.ubx).any() and np.isinf(q.uba).any()  # the QPs have one-sided bounds
    want = PiqpQP(backend._h_sp, backend._a_sp).solve(q)
    real, seen = hpipm._qp, []

    class Fake:
        def __init__(self, x: np.ndarray) -> None:
            self.x = x

        def __call__(self, **kw: Any) -> dict[str, Any]:
            seen.append(kw)
            out = real(**kw)
            return {**out, "x": ca.DM(self.x)}

        def stats(self) -> dict[str, Any]:
            return real.stats()

    assert want is not None
    hpipm._qp = Fake(want[0])  # type: ignore[assignment]
    got = hpipm.solve(q)
    assert got is not None
    np.testing.assert_array_equal(got[0], want[0])
    for key in ("lba", "uba", "lbx", "ubx"):
        bound = np.asarray(seen[-1][key], dtype=float)
        assert np.all(np.abs(bound) <= qp_module.HPIPM_BOUND), key
    free = np.flatnonzero(np.isposinf(q.ubx))[0]
    far = want[0].copy()
    far[free] = 0.6 * qp_module.HPIPM_BOUND
    hpipm._qp = Fake(far)  # type: ignore[assignment]
    assert hpipm.solve(q) is None


def test_without_the_piqp_package_the_casadi_plugin_runs_with_a_warning(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from planners.nmpc import qp as qp_module

    monkeypatch.setitem(sys.modules, "piqp", None)  # import piqp raises ImportError
    monkeypatch.setattr(qp_module, "_WARNED", set())
    with pytest.warns(RuntimeWarning, match="pip install .piqp"):
        prob = _problem("sqp-rti")
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    assert isinstance(backend.qp, ConicQP) and backend.qp.name == "piqp-casadi"
    x = np.zeros(3)
    prev = prob.solve(*_cycle(prob, x))
    assert prob.solve(*_cycle(prob, x, prev)).success  # the plugin's RTI step
    # warned once per process, not per problem
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_qp(NMPCConfig(), backend._h_sp, backend._a_sp, prob.stage_structure())


def test_a_pickled_piqp_solver_sets_itself_up_again() -> None:
    """A copy sets its PIQP solver up from the QP the original's was set up with, so that it
    keeps the same scaling on its updates and solves the later QPs exactly as the original;
    an unused one has no solver to set up. With the screen and with the far blocks too."""
    import copy
    import pickle

    prob, qps = _rti_qps(3)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    unused = pickle.loads(pickle.dumps(PiqpQP(backend._h_sp, backend._a_sp, 0.5)))
    assert unused.screen == 0.5 and unused._solver is None
    crowd, crowd_qps = _crowd_qps(4)  # 50 distance blocks: the far blocks leave the QPs
    cases = [
        (PiqpQP(backend._h_sp, backend._a_sp, None), qps),
        (PiqpQP(backend._h_sp, backend._a_sp, 0.3), qps),
        (
            PiqpQP(
                crowd.backend._h_sp,  # type: ignore[attr-defined]
                crowd.backend._a_sp,  # type: ignore[attr-defined]
                0.3,
                crowd.distance_blocks(),
            ),
            crowd_qps,
        ),
    ]
    assert cases[2][0].shapes
    for direct, seq in cases:
        assert direct.solve(seq[0]) is not None
        twins = [pickle.loads(pickle.dumps(direct)), copy.deepcopy(direct)]
        assert all(t._solver is not None for t in twins)
        for qp in seq[1:]:
            want = direct.solve(qp)
            assert want is not None
            for twin in twins:
                got = twin.solve(qp)
                assert got is not None
                for a, b in zip(got, want, strict=True):
                    np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------------- far blocks
def _crowd_qps(n_cycles: int = 4) -> tuple[NMPCProblem, list[QPData]]:
    """The QPs of a short Gauss–Newton sqp-rti loop with five walkers (50 distance blocks,
    over ``FAR_MIN_BLOCKS``): one beside the path, four far from it."""
    from tests.planners.nmpc.test_backends import _walker

    walkers = [_walker(5.0, 0.4), *(_walker(4.0 * i, 3.2) for i in range(1, 5))]
    return _rti_qps(n_cycles, walkers, rti_hessian="gauss-newton", n_ellipse_slots=5)


@pytest.mark.parametrize("screen", [0.3, 1e-9])
def test_far_blocks_give_the_step_of_the_qp_without_their_proximal_term(screen: float) -> None:
    """The blocks far from their walkers leave the QP with their duals: the step meets every
    row and bound of the whole QP, and it is a KKT point of the QP in which the duals left
    out have no Hessian entry (docs/math.md 6). With a tiny screen nearly every block is
    left out at first; those whose completion fails a row come back and the QP is solved
    again."""
    prob, qps = _crowd_qps()
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    assert len(prob.distance_blocks()) >= qp_module.FAR_MIN_BLOCKS
    far = PiqpQP(backend._h_sp, backend._a_sp, screen, prob.distance_blocks())
    assert far.shapes and far.name.endswith("far blocks")
    hr, hc = (np.asarray(v, dtype=int) for v in backend._h_sp.get_triplet())
    for q in qps:
        step = far.solve(q)
        assert step is not None
        assert far._cols is not None
        left_out = ~far._cols
        assert left_out.any()  # a smaller QP: columns went
        assert np.all(step[2][left_out] == 0.0)
        # the QP without the proximal term on the duals left out
        h = q.h.copy()
        h[(hr == hc) & left_out[hr]] = 0.0
        stationarity, violation = _full_kkt_residual(prob, backend, replace(q, h=h), step)
        assert stationarity < 1e-5 and violation < 1e-5
    assert far.counts["qps"] == len(qps) and far.counts["blocks_out"] > 0
    if screen < 1e-6:
        assert far.counts["resolves"] >= 1


def test_far_blocks_stay_out_only_where_the_bookkeeping_pays() -> None:
    """Too few blocks in the problem (the one-walker lane of the other tests) or the exact
    Hessian (it couples the duals with the heading): none is left out."""
    few = _problem("sqp-rti", rti_hessian="gauss-newton").backend
    exact = _problem("sqp-rti", rti_hessian="exact", n_ellipse_slots=5).backend
    many = _problem("sqp-rti", rti_hessian="gauss-newton", n_ellipse_slots=5).backend
    off = _problem(
        "sqp-rti", rti_hessian="gauss-newton", n_ellipse_slots=5, qp_far_blocks=False
    ).backend
    for backend, shapes in ((few, False), (exact, False), (many, True), (off, False)):
        assert isinstance(backend, SqpRtiBackend) and isinstance(backend.qp, PiqpQP)
        assert bool(backend.qp.shapes) is shapes
    assert isinstance(exact, SqpRtiBackend)
    with pytest.raises(ValueError, match="coupled in the Hessian"):
        PiqpQP(exact._h_sp, exact._a_sp, 0.3, exact.problem.distance_blocks())


def test_a_pickled_piqp_solver_keeps_its_far_blocks() -> None:
    import pickle

    prob, qps = _crowd_qps(1)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    far = PiqpQP(backend._h_sp, backend._a_sp, 0.3, prob.distance_blocks())
    twin = pickle.loads(pickle.dumps(far))
    assert len(twin.shapes) == len(far.shapes)
    want, got = far.solve(qps[0]), twin.solve(qps[0])
    assert want is not None and got is not None
    np.testing.assert_allclose(got[0], want[0], atol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_psd_solve_matches_numpy_and_flags_singular_matrices(n: int) -> None:
    rng = np.random.default_rng(n)
    M = rng.normal(size=(40, n, 6)) * rng.uniform(1e-3, 1e3, size=(40, 1, 1))
    M[:5, -1] = 0.0  # rank-deficient: singular
    gram, r = M @ M.transpose(0, 2, 1), rng.normal(size=(40, n))
    x, singular = qp_module._psd_solve(gram, r)
    assert np.all(singular[:5]) and not np.any(singular[5:])
    want = np.linalg.solve(gram[5:], r[5:, :, None])[:, :, 0]
    np.testing.assert_allclose(x[5:], want, rtol=1e-8, atol=1e-12 * np.abs(want).max())
    assert np.all(x[:5] == 0.0)


@functools.lru_cache(maxsize=1)
def _crowd_cached() -> tuple[NMPCProblem, list[QPData]]:
    return _crowd_qps(3)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 3), st.floats(0.0, 0.5), st.integers(0, 2**16))
def test_a_completed_far_block_meets_every_row_and_bound_of_its_block(
    which: int, scale: float, seed: int
) -> None:
    """Whatever primal step the QP gives (drawn), a block the completion accepts has dual steps
    that close its equalities, keep its other rows and its duals' bounds; a block it refuses
    keeps zero dual steps (it goes back to the QP)."""
    prob, qps = _crowd_cached()
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    q = qps[which % len(qps)]
    solver = PiqpQP(backend._h_sp, backend._a_sp, 0.3, prob.distance_blocks())
    a, lba, uba, free = qp_module._bound_free_rows(q.a, q.lba, q.uba, solver._a_rows)
    eq = lba == uba
    tol = qp_module.PIQP_SETTINGS["eps_abs"]
    duals = np.zeros(solver.n, dtype=bool)
    for shape in solver.shapes:
        duals[shape.cols.ravel()] = True
    rng = np.random.default_rng(seed)
    d = np.where(duals, 0.0, scale * rng.normal(size=solver.n))
    d = np.clip(d, q.lbx, q.ubx)
    ad = qp_module._row_values(a, solver._a_rows, solver._a_cols, d, solver.m)
    margin = np.minimum(-lba, uba)
    accepted = 0
    for shape in solver.shapes:
        shape.far(eq, margin, np.zeros(solver.n, dtype=bool), free, 0.3, tol)  # the pattern
        sel = np.arange(len(shape.rows))
        ok = shape.complete(sel, a, lba, uba, ad, q, d, free)
        after = qp_module._row_values(a, solver._a_rows, solver._a_cols, d, solver.m)
        for b in sel[ok]:
            rows, cols = shape.rows[b], shape.cols[b]
            assert np.all(after[rows] >= lba[rows] - tol) and np.all(after[rows] <= uba[rows] + tol)
            e = rows[eq[rows]]
            np.testing.assert_allclose(after[e], lba[e], atol=1e-9)
            assert np.all(d[cols] >= q.lbx[cols] - 1e-12) and np.all(d[cols] <= q.ubx[cols] + 1e-12)
        assert np.all(d[shape.cols[sel[~ok]]] == 0.0)
        accepted += int(ok.sum())
    assert accepted >= 1  # the blocks of the four far walkers take any such step


def test_far_blocks_learn_the_row_pattern_from_a_block_in_use() -> None:
    """A first QP in which every walker slot is empty (their rows carry no bounds at all)
    leaves every block out — their duals' step is zero — without fixing the blocks' row
    pattern: once walkers are there, the far ones leave the QP."""
    prob, qps = _crowd_cached()
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    blocks = prob.distance_blocks()
    solver = PiqpQP(backend._h_sp, backend._a_sp, 0.3, blocks)
    rows = np.concatenate([b.rows for b in blocks])
    lba, uba = qps[0].lba.copy(), qps[0].uba.copy()
    lba[rows], uba[rows] = -np.inf, np.inf
    empty = replace(qps[0], lba=lba, uba=uba)
    step = solver.solve(empty)
    assert step is not None and solver.counts["blocks_out"] == len(blocks)
    duals = np.concatenate([np.concatenate([b.lam, b.mu]) for b in blocks])
    assert np.all(step[0][duals] == 0.0)
    want = PiqpQP(backend._h_sp, backend._a_sp, 0.3).solve(empty)
    assert want is not None  # the same QP with the blocks in: the same step
    np.testing.assert_allclose(step[0], want[0], atol=1e-4)
    assert all(shape.eq is None for shape in solver.shapes)
    assert solver.solve(qps[1]) is not None
    assert len(blocks) < solver.counts["blocks_out"] < 2 * len(blocks)
    for shape in solver.shapes:
        assert shape.eq is not None and shape.eq.any()


@pytest.mark.parametrize("name", ["hpipm", "osqp", "piqp-casadi"])
def test_casadi_qp_plugins_survive_pickle_and_deepcopy(name: str) -> None:
    """HPIPM's conic Function does not deserialise ('Plugin "hpipm" does not support
    deserialize' when a pickled sqp-rti policy was loaded): a copy builds its own from the
    same arguments and solves the same QPs."""
    import pickle

    prob, qps = _rti_qps(1)
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    cfg = prob.config.replace(qp_solver=name)
    qp = make_qp(cfg, backend._h_sp, backend._a_sp, prob.stage_structure())
    assert isinstance(qp, ConicQP)
    want = qp.solve(qps[0])
    assert want is not None
    for twin in (pickle.loads(pickle.dumps(qp)), copy.deepcopy(qp)):
        assert twin.name == name and twin._qp is not qp._qp
        got = twin.solve(qps[0])
        assert got is not None
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
