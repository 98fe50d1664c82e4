"""The solver backends: one NLP, the same API; sqp-rti's split and its safeguard."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import RaltperConfig, RaltperPolicy
from planners.nmpc import BACKENDS, EllipseSlot, NMPCConfig, NMPCProblem
from planners.nmpc.backends import FatropBackend, IpoptBackend, SqpRtiBackend
from raltper_gym.dynamics import DifferentialDrive
from raltper_gym.geometry import Polygon

N = 10
AREA = Polygon.rectangle(30.0, 8.0, center=(10.0, 0.0))
GOAL = np.array([12.0, 0.0])


def _problem(backend: str, **kw: Any) -> NMPCProblem:
    kw = {"n_ellipse_slots": 1, **kw}
    cfg = NMPCConfig(horizon=N, backend=backend, **kw)  # type: ignore[arg-type]
    return NMPCProblem(DifferentialDrive(), Polygon.rectangle(3.0, 2.0), cfg)


def _walker(x: float = 5.0, y: float = 0.4) -> EllipseSlot:
    return EllipseSlot(np.tile([x, y], (N, 1)), np.tile(np.eye(2) * 0.01, (N, 1, 1)), 2.0, 0.35)


class _FailingQP:
    """A QP solver that reports a failure on a QP that ``real``, the backend's own, solves."""

    name = "failing"

    def __init__(self, real: Any) -> None:
        self.real = real

    def solve(self, *args: Any) -> Any:
        assert self.real.solve(*args) is not None  # the real QP solves it
        return None  # and this one reports a failure


def _cycle(
    prob: NMPCProblem, x: np.ndarray, prev: Any = None, slots: list[EllipseSlot] | None = None
) -> tuple[Any, ...]:
    """(p, lbg, w0, lam_g0, lam_x0) of one control cycle, warm from ``prev`` (``slots``: the
    walkers; default one beside the path)."""
    slots = [_walker()] if slots is None else slots
    if prev is None:
        ref = np.tile(x, (N + 1, 1))
        ref[:, 0] += 0.15 * np.arange(N + 1)
        w0 = prob.initial_guess(ref, np.tile([1.5, 0.0], (N, 1)), slots)
        p, lbg = prob.parameters(x, GOAL, ref, np.zeros(2), AREA, slots)
        return p, lbg, w0, None, None
    ref = np.vstack([prev.states[1:], prev.states[-1:]])
    p, lbg = prob.parameters(x, GOAL, ref, prev.controls[0], AREA, slots)
    w0 = prob.shift(prev.w, "w")
    w0[prob.w_slice("x0")] = x
    return p, lbg, w0, prob.shift(prev.lam_g, "g"), prob.shift(prev.lam_x, "w")


def test_every_backend_drives_the_lane_without_collision() -> None:
    """A short lane episode per backend, through the unchanged planner and policy."""
    for backend in BACKENDS:
        env = gym.make("RaltperLane-v0")
        policy = RaltperPolicy.from_env(env, RaltperConfig(nmpc=NMPCConfig(backend=backend)))
        obs, _ = env.reset(seed=0)
        solved = 0
        for _ in range(200):
            action, _ = policy.predict(obs)
            solved += int(policy.last_info[0]["success"])
            obs, _, term, trunc, info = env.step(action)
            assert not info["collision"], backend
            if term or trunc:
                break
        assert info["is_success"], backend
        planner = policy._planners[0]
        assert planner is not None and planner.problem.config.backend == backend
        assert solved >= 0.8 * planner.stats["solves"], backend


def test_sqp_rti_rescue_drives_the_lane() -> None:
    """With one QP a cycle and ``rti_rescue``, the cycles the QP leaves violated are solved by
    warm IPOPT in the closed loop: the lane episode ends at the goal, without collision, with
    rescued plans executed and every rescue's result reported under its own status."""
    env = gym.make("RaltperLane-v0")
    nmpc = NMPCConfig(
        backend="sqp-rti", rti_hessian="gauss-newton", rti_max_iter=1, rti_rescue=True
    )
    policy = RaltperPolicy.from_env(env, RaltperConfig(nmpc=nmpc))
    obs, _ = env.reset(seed=0)
    statuses: list[str] = []
    for _ in range(250):
        action, _ = policy.predict(obs)
        li = policy.last_info[0]
        statuses.append(li["status"])
        obs, _, term, trunc, info = env.step(action)
        assert not info["collision"]
        if term or trunc:
            break
    assert info["is_success"]
    rescued = [s for s in statuses if s.startswith("rti_rescue:")]
    assert rescued and "rti_solved" in statuses
    assert all(s != "rti_constraints_violated" for s in statuses)


def test_backends_solve_the_same_nlp() -> None:
    """IPOPT on the base layout and fatrop / sqp-rti on the carried one agree on the plan."""
    x = np.zeros(3)
    ref_prob = _problem("ipopt")
    res = ref_prob.solve(*_cycle(ref_prob, x))
    assert res.success
    for backend in ("fatrop", "sqp-rti"):
        prob = _problem(backend)
        assert prob.n_w == ref_prob.n_w + 2 * (N - 1)  # u_last1 … u_last{N-1}
        assert prob.n_p == ref_prob.n_p  # the same parameters
        st = prob.stage_structure()
        assert sum(st.nx) + sum(st.nu) == prob.n_w
        assert sum(st.nx[1:]) + sum(st.ng) == prob.n_g
        first = prob.solve(*_cycle(prob, x))  # a cold start (sqp-rti: IPOPT on its layout)
        assert first.success, (backend, first.status)
        np.testing.assert_allclose(first.controls, res.controls, atol=2e-3)
        np.testing.assert_allclose(first.states, res.states, atol=2e-3)
        for k in range(1, N):  # the carried control is the previous one
            np.testing.assert_allclose(
                first.w[prob.w_slice(f"u_last{k}")], first.controls[k - 1], atol=1e-6
            )


def test_ipopt_gives_cold_solves_their_own_iteration_budget() -> None:
    """``max_iter_cold`` bounds the solves IPOPT starts without multipliers and ``max_iter``
    the warm-started ones: with a budget of 2, the cold start runs out of iterations; with
    ``max_iter_cold`` it converges, and the warm start from its shifted plan keeps to 2."""
    x = np.zeros(3)
    tight = _problem("ipopt", max_iter=2)
    cold = tight.solve(*_cycle(tight, x))
    assert not cold.success and cold.status == "Maximum_Iterations_Exceeded"
    assert cold.iterations == 2
    both = _problem("ipopt", max_iter=2, max_iter_cold=300)
    first = both.solve(*_cycle(both, x))
    assert first.success and first.iterations > 2
    x1 = DifferentialDrive().step(x, first.controls[0], both.config.dt)
    warm = both.solve(*_cycle(both, x1, first))
    assert warm.iterations <= 2
    assert both.config.replace(max_iter_cold=None).max_iter_cold is None


def test_sqp_rti_splits_preparation_and_feedback() -> None:
    prob = _problem("sqp-rti")
    x = np.zeros(3)
    prev = prob.solve(*_cycle(prob, x))
    x = prob.model.step(x, prev.controls[0], 0.1)
    p, lbg, w0, lam_g0, lam_x0 = _cycle(prob, x, prev)
    one = prob.solve(p, lbg, w0, lam_g0, lam_x0)
    assert one.success and one.status == "rti_solved" and one.iterations == 1
    assert one.prep_ms > 0 and one.feedback_ms > 0
    assert one.solve_ms == pytest.approx(one.prep_ms + one.feedback_ms)
    # prepared with a predicted x0 (the plan's x1), fed back the measured one: the same QP
    predicted = p.copy()
    predicted[prob._p_index["x0"]] = prev.states[1]
    prob.prepare(predicted, lbg, w0, lam_g0, lam_x0)
    split = prob.feedback(x)
    np.testing.assert_allclose(split.w, one.w, atol=1e-7)
    with pytest.raises(ValueError, match="sqp-rti"):
        _problem("ipopt").prepare(p, lbg, w0)


def test_sqp_rti_reports_a_failed_qp() -> None:
    prob = _problem("sqp-rti")
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    x = np.zeros(3)
    prev = prob.solve(*_cycle(prob, x))
    real = backend.qp

    backend.qp = _FailingQP(real)
    res = prob.solve(*_cycle(prob, x, prev))
    assert not res.success and not res.feasible
    assert res.status == "rti_qp_failed"


def test_sqp_rti_rejects_an_iterate_that_violates_the_constraints() -> None:
    """One iteration from a guess far from the dynamics: the step leaves g violated, and the
    result says so (g evaluated at the returned iterate)."""
    prob = _problem("sqp-rti", rti_max_iter=1)
    x = np.zeros(3)
    prev = prob.solve(*_cycle(prob, x))
    p, lbg, w0, lam_g0, lam_x0 = _cycle(prob, x, prev)
    bent = w0.copy()
    for k in range(1, N + 1):  # a heading error that grows along the plan
        bent[prob.w_slice(f"x{k}")[2]] += 0.1 * k
    res = prob.solve(p, lbg, bent, lam_g0, lam_x0)
    assert not res.success and res.status == "rti_constraints_violated"
    g = prob.backend._eval(res.w, p)[1]  # type: ignore[attr-defined]
    worst = max(np.max(lbg - g), np.max(g - prob._ubg))
    assert worst > prob.config.constr_viol_tol
    # with a budget of further iterations the same start converges
    more = replace(prob.config, rti_max_iter=4)
    prob4 = NMPCProblem(prob.model, prob.footprint, more)
    res4 = prob4.solve(p, lbg, bent, lam_g0, lam_x0)
    assert res4.success and 1 < res4.iterations <= 4


def test_sqp_rti_rescues_a_failed_iteration_with_warm_ipopt() -> None:
    """With ``rti_rescue`` the cycle whose one iteration leaves g violated (the bent guess
    above) is solved by IPOPT warm-started from the same guess and multipliers: the result
    is IPOPT's own warm solve from that start, its iterations and time added to the QP's."""
    prob = _problem("sqp-rti", rti_max_iter=1, rti_rescue=True)
    x = np.zeros(3)
    prev = prob.solve(*_cycle(prob, x))
    assert prev.success and prev.status == "Solve_Succeeded"  # the cold start: IPOPT's
    p, lbg, w0, lam_g0, lam_x0 = _cycle(prob, x, prev)
    bent = w0.copy()
    for k in range(1, N + 1):
        bent[prob.w_slice(f"x{k}")[2]] += 0.1 * k
    res = prob.solve(p, lbg, bent, lam_g0, lam_x0)
    ipopt = IpoptBackend(prob).solve(p, lbg, bent, lam_g0, lam_x0)
    assert ipopt.success
    assert res.success and res.status == f"rti_rescue:{ipopt.status}"
    g = prob.backend._eval(res.w, p)[1]  # type: ignore[attr-defined]
    assert max(np.max(lbg - g), np.max(g - prob._ubg)) <= prob.config.constr_viol_tol
    np.testing.assert_allclose(res.w, ipopt.w, atol=1e-8)
    assert res.iterations == 1 + ipopt.iterations
    assert res.solve_ms == pytest.approx(res.prep_ms + res.feedback_ms)
    assert res.feedback_ms > 0 and res.prep_ms > 0
    # a failed QP is rescued too; without the rescue the same cycle fails
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    backend.qp = _FailingQP(backend.qp)
    rescued = prob.solve(p, lbg, w0, lam_g0, lam_x0)
    assert rescued.success and rescued.status.startswith("rti_rescue:")
    plain = _problem("sqp-rti", rti_max_iter=1)
    plain.solve(*_cycle(plain, x))
    plain.backend.qp = _FailingQP(plain.backend.qp)  # type: ignore[attr-defined]
    failed = plain.solve(p, lbg, w0, lam_g0, lam_x0)
    assert not failed.success and failed.status == "rti_qp_failed"
    # a rescue that fails too reports the failure, so the planner's fallback runs
    short = _problem("sqp-rti", rti_max_iter=1, rti_rescue=True, max_iter=1, max_iter_cold=300)
    short.solve(*_cycle(short, x))
    lost = short.solve(p, lbg, bent, lam_g0, lam_x0)
    assert not lost.success and lost.status == "rti_rescue:Maximum_Iterations_Exceeded"
    assert lost.iterations == 2


def test_sqp_rti_repairs_the_duals_a_step_leaves_off() -> None:
    """A QP step whose poses are fine but whose distance duals are off (here: the real step
    with every λ scaled by 1.3, so ``‖λ‖² ≤ 1`` fails by far more than ``constr_viol_tol``):
    with ``rti_dual_repair`` the geometric duals at the step's poses make it an accepted
    one-QP iterate with the step's poses and controls; without, the iterate is rejected."""
    outcomes = {}
    for repair in (False, True):
        prob = _problem("sqp-rti", rti_max_iter=1, rti_dual_repair=repair)
        backend = prob.backend
        assert isinstance(backend, SqpRtiBackend)
        x = np.zeros(3)
        prev = prob.solve(*_cycle(prob, x))
        cycle = _cycle(prob, prob.model.step(x, prev.controls[0], 0.1), prev)
        exact = prob.solve(*cycle)
        assert exact.success and exact.iterations == 1
        lam = np.concatenate([prob.w_slice(f"e0_lam{k}") for k in range(1, N + 1)])
        real = backend._qp_step

        def bent(lin: dict[str, Any], real: Any = real, lam: np.ndarray = lam) -> Any:
            w, lam_g, lam_x = real(lin)
            w = w.copy()
            w[lam] *= 1.3
            return w, lam_g, lam_x

        backend._qp_step = bent  # type: ignore[method-assign]
        res = prob.solve(*cycle)
        outcomes[repair] = res
        if repair:
            assert res.success and res.status == "rti_solved" and res.iterations == 1
            np.testing.assert_allclose(res.states, exact.states, atol=1e-12)
            np.testing.assert_allclose(res.controls, exact.controls, atol=1e-12)
            lam_norm = np.linalg.norm(res.w[lam].reshape(N, 2), axis=1)
            np.testing.assert_allclose(lam_norm, 1.0, atol=1e-9)  # the geometric duals
        else:
            assert not res.success and res.status == "rti_constraints_violated"
    assert outcomes[True].slack == outcomes[False].slack  # slacks are not touched


def test_backend_classes_are_chosen_by_name() -> None:
    kinds = {"ipopt": IpoptBackend, "fatrop": FatropBackend, "sqp-rti": SqpRtiBackend}
    for name, cls in kinds.items():
        assert type(_problem(name).backend) is cls
    with pytest.raises(ValueError, match="stage-separable"):
        _problem("ipopt").stage_structure()


def test_sqp_rti_evaluates_its_functions_in_place() -> None:
    """The buffered evaluation (numpy in, nonzeros out) gives the CasADi call's values."""
    prob = _problem("sqp-rti", rti_hessian="exact")
    backend = prob.backend
    assert isinstance(backend, SqpRtiBackend)
    rng = np.random.default_rng(3)
    p, _, w0, _, _ = _cycle(prob, np.zeros(3))
    w, lam = w0 + 0.1 * rng.standard_normal(prob.n_w), rng.standard_normal(prob.n_g)
    want = backend._prep.function(w, p, lam)
    got = backend._prep(w, p, lam)
    for g, dm in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, np.asarray(dm.nonzeros()))
    assert got[0].size == prob.n_w and got[1].size == prob.n_g  # dense gradient and g
    f, g = backend._eval(w, p)
    f_dm, g_dm = backend._eval.function(w, p)
    assert f[0] == float(f_dm)
    np.testing.assert_array_equal(g, np.asarray(g_dm).ravel())
    got[1][:] = np.nan  # copies: the next evaluation does not see the caller's changes
    assert np.isfinite(backend._prep(w, p, lam)[1]).all()
    with pytest.raises(ValueError, match="entries"):
        backend._eval(w[:-1], p)


@pytest.mark.parametrize("backend", ["ipopt", "sqp-rti"])
def test_a_policy_that_has_planned_survives_pickle(backend: str) -> None:
    """CasADi pickles SX expressions only inside its pickle context: the NMPC problem pickles
    its state inside it (its backend's references back to it kept), so a policy that has
    planned can be pickled (multiprocessing, joblib) and the copy acts as the original."""
    import pickle

    env = gym.make("RaltperLane-v0")
    cfg = RaltperConfig(nmpc=NMPCConfig(backend=backend, rti_hessian="gauss-newton"))  # type: ignore[arg-type]
    policy = RaltperPolicy.from_env(env, cfg)
    obs, _ = env.reset(seed=0)
    for _ in range(8):
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    twin = pickle.loads(pickle.dumps(policy))
    problem = twin._planners[0].problem
    assert problem is not policy._planners[0].problem and problem.backend.problem is problem
    for _ in range(3):
        a, _ = policy.predict(obs)
        b, _ = twin.predict(obs)
        np.testing.assert_allclose(a, b, atol=1e-9)
        obs, *_ = env.step(a)


def test_an_sqp_rti_policy_survives_deepcopy() -> None:
    """The in-place buffers and PIQP's solver are rebuilt in the copy (PIQP's from the QP the
    original's was set up with, so with its scaling), which then acts as the original does
    (SB3-style code deep-copies policies)."""
    import copy

    env = gym.make("RaltperLane-v0")
    cfg = RaltperConfig(nmpc=NMPCConfig(backend="sqp-rti", rti_hessian="gauss-newton"))
    policy = RaltperPolicy.from_env(env, cfg)
    obs, _ = env.reset(seed=0)
    # past the episode's first cycles, which fall back to IPOPT's cold solves here
    for _ in range(8):
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    twin = copy.deepcopy(policy)
    statuses = []
    for _ in range(3):
        a, _ = policy.predict(obs)
        b, _ = twin.predict(obs)
        np.testing.assert_allclose(a, b, atol=1e-9)
        statuses.append(policy._planners[0].last_info["status"])
        obs, *_ = env.step(a)
    assert twin._planners[0] is not policy._planners[0]
    # the compared cycles are real-time iterations: PIQP's solver copied, not IPOPT's
    assert all(str(s).startswith("rti_") for s in statuses), statuses
