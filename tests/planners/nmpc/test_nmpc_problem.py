"""The NMPC itself: built once, other vehicle models and footprints, warm-start shifting."""

from __future__ import annotations

import functools
import math
from typing import Any

import casadi as ca
import gymnasium as gym
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import raltper_gym  # noqa: F401
from planners import RaltperPolicy
from planners.collision import dual_distance
from planners.nmpc import EllipseSlot, NMPCConfig, NMPCProblem, PolygonSlot
from planners.nmpc.config import Backend
from raltper_gym.dynamics import DifferentialDrive, KinematicBicycle
from raltper_gym.geometry import Ellipse, Polygon, distance


def _drive(
    prob: NMPCProblem,
    x: np.ndarray,
    goal: np.ndarray,
    area: Polygon,
    steps: int,
    ellipses=(),
    polygons=(),
    require_success: bool = True,
) -> list:  # type: ignore[no-untyped-def]
    """A closed loop of ``steps`` solves; without ``require_success`` a failed cycle (the
    planner would fall back) does not move the ego and starts the next solve cold."""
    N, results, prev = prob.N, [], None
    for _ in range(steps):
        if prev is None:
            ref = np.tile(x, (N + 1, 1))
            w0 = prob.initial_guess(ref, np.zeros((N, prob.nu)), ellipses, polygons)
            p, lbg = prob.parameters(x, goal, ref, np.zeros(prob.nu), area, ellipses, polygons)
            res = prob.solve(p, lbg, w0)
        else:
            ref = np.vstack([prev.states[1:], prev.states[-1:]])
            p, lbg = prob.parameters(x, goal, ref, prev.controls[0], area, ellipses, polygons)
            w0 = prob.shift(prev.w, "w")
            w0[prob.w_slice("x0")] = x
            res = prob.solve(p, lbg, w0, prob.shift(prev.lam_g, "g"), prob.shift(prev.lam_x, "w"))
        assert res.success or not require_success, res.status
        results.append(res)
        prev = res if res.success else None
        if res.success:
            x = prob.model.step(x, res.controls[0], prob.config.dt)
    return results


def test_bicycle_with_a_hexagon_footprint_avoids_a_gaussian_car() -> None:
    model = KinematicBicycle(wheelbase=2.5, v_max=8.0)
    hexagon = Polygon.regular(6, 1.3)
    car = Polygon.rectangle(4.0, 1.8)
    N = 15
    cfg = NMPCConfig(horizon=N, n_ellipse_slots=0, n_polygon_slots=1, max_cpu_time=10.0)
    prob = NMPCProblem(model, hexagon, cfg)
    centers = np.column_stack((np.full(N, 12.0), np.full(N, 0.3)))
    covs = np.tile(np.diag([0.09, 0.04]), (N, 1, 1))
    slot = PolygonSlot(car.A, car.b, centers, covs, kappa=2.146, d_min=0.2)
    area = Polygon.rectangle(60.0, 10.0, center=(25.0, 0.0))
    x0 = np.array([0.0, 0.0, 0.0, 5.0])
    results = _drive(prob, x0, np.array([30.0, 0.0]), area, 30, polygons=[slot])
    for res in results[::3]:
        for k in range(1, N + 1):
            # distance to the car ⊕ its κ-risk ellipse, by the exact dual (strong duality)
            world = Polygon.from_halfspaces(car.A, car.b + car.A @ centers[k - 1])
            d = dual_distance(hexagon, res.states[k, :3], world, cov=covs[k - 1], kappa=2.146)
            assert d >= 0.2 - 1e-3
    assert results[-1].states[0, 0] > 14.0  # got past the car


def test_disk_footprint_keeps_radius_plus_d_min() -> None:
    from raltper_gym.geometry import Disk

    N = 10
    prob = NMPCProblem(
        DifferentialDrive(),
        Disk(np.zeros(2), 1.0),
        NMPCConfig(horizon=N, n_ellipse_slots=1, max_cpu_time=10.0),
    )
    ped = EllipseSlot(np.tile([4.0, 0.4], (N, 1)), np.tile(np.eye(2) * 0.01, (N, 1, 1)), 2.0, 0.3)
    area = Polygon.rectangle(20.0, 8.0, center=(5.0, 0.0))
    results = _drive(prob, np.zeros(3), np.array([9.0, 0.0]), area, 25, ellipses=[ped])
    region = Ellipse(np.array([4.0, 0.4]), 4.0 * np.eye(2) * 0.01)
    for res in results:
        for k in range(1, N + 1):
            centre = res.states[k, :2]
            assert distance(Disk(centre, 1.0), region) >= 0.3 - 1e-3


def test_policy_steps_never_rebuild_the_nlp(monkeypatch: pytest.MonkeyPatch) -> None:
    env = gym.make("RaltperLane-v0", config={"max_steps": 20})
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs)  # builds (or fetches) the problem
    calls = []
    real = ca.nlpsol
    monkeypatch.setattr(ca, "nlpsol", lambda *a, **k: calls.append(a) or real(*a, **k))
    for _ in range(10):
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
    obs, _ = env.reset(seed=1)  # a new episode reuses the same NLP too
    policy.predict(obs, episode_start=np.array([True]))
    assert calls == []
    other = RaltperPolicy.from_env(gym.make("RaltperLane-v0"))
    other.predict(env.reset(seed=2)[0])
    assert other._planners[0].problem is policy._planners[0].problem  # type: ignore[union-attr]


def test_shift_moves_every_stage_one_step() -> None:
    N = 5
    prob = NMPCProblem(
        DifferentialDrive(), Polygon.rectangle(3.0, 2.0), NMPCConfig(horizon=N, n_ellipse_slots=1)
    )
    w = np.arange(prob.n_w, dtype=float)
    s = prob.shift(w, "w")
    for k in range(N):
        np.testing.assert_array_equal(s[prob.w_slice(f"x{k}")], w[prob.w_slice(f"x{k + 1}")])
    for k in range(N - 1):
        np.testing.assert_array_equal(s[prob.w_slice(f"u{k}")], w[prob.w_slice(f"u{k + 1}")])
    # the duals and slacks of stage k (constraints on x_k) exist for k = 1..N
    for k in range(1, N):
        for name in (f"e0_lam{k}", f"e0_mu{k}", f"s_e0_{k}", f"s_area{k}"):
            nxt = name[: -len(str(k))] + str(k + 1)
            np.testing.assert_array_equal(s[prob.w_slice(name)], w[prob.w_slice(nxt)])
    np.testing.assert_array_equal(s[prob.w_slice(f"u{N - 1}")], w[prob.w_slice(f"u{N - 1}")])
    np.testing.assert_array_equal(s[prob.w_slice(f"e0_lam{N}")], w[prob.w_slice(f"e0_lam{N}")])


def test_variables_and_constraints_are_in_stage_order() -> None:
    """Per stage: x_k, u_k, then that stage's auxiliaries; constraints: the gap-closing
    dynamics of stage k, then stage k's path constraints (docs/math.md 6)."""
    N = 4
    prob = NMPCProblem(
        DifferentialDrive(), Polygon.rectangle(3.0, 2.0), NMPCConfig(horizon=N, n_ellipse_slots=1)
    )
    order = ["x0", "u0"]
    for k in range(1, N + 1):
        order += [f"x{k}"] + ([f"u{k}"] if k < N else [])
        order += [f"e0_lam{k}", f"e0_mu{k}", f"s_e0_{k}", f"s_area{k}"]
    starts = [int(prob.w_slice(name)[0]) for name in order]
    assert starts == sorted(starts)
    assert int(prob.w_slice(order[-1])[-1]) == prob.n_w - 1
    rows = ["dyn0", "init"]
    for k in range(1, N + 1):
        rows += ([f"dyn{k}"] if k < N else []) + [f"area{k}", f"e0_{k}"]
    firsts = [int(prob.g_slice(name)[0]) for name in rows]
    assert firsts == sorted(firsts)
    assert int(prob.g_slice(rows[-1])[-1]) == prob.n_g - 1


def test_parameter_errors_name_the_fix() -> None:
    N = 5
    prob = NMPCProblem(
        DifferentialDrive(), Polygon.rectangle(3.0, 2.0), NMPCConfig(horizon=N, n_ellipse_slots=1)
    )
    area = Polygon.rectangle(20.0, 8.0)
    slot = EllipseSlot(np.zeros((N, 2)), np.tile(np.eye(2), (N, 1, 1)), 1.0, 0.3)
    with pytest.raises(ValueError, match="n_ellipse_slots"):
        prob.parameters(
            np.zeros(3), np.ones(2), np.zeros((N + 1, 3)), np.zeros(2), area, [slot, slot]
        )
    with pytest.raises(ValueError, match="reference must have shape"):
        prob.parameters(np.zeros(3), np.ones(2), np.zeros((N, 3)), np.zeros(2), area, [slot])
    with pytest.raises(ValueError, match="horizon"):
        NMPCConfig(horizon=0)
    with pytest.raises(TypeError, match="footprint"):
        NMPCProblem(DifferentialDrive(), "rectangle")  # type: ignore[arg-type]


def test_progress_watchdog_reports_a_stall() -> None:
    """A standing pedestrian in the middle of the lane blocks it: the watchdog notices."""
    env = gym.make(
        "RaltperLane-v0",
        config={
            "pedestrian_y": 0.0,
            "pedestrian_x": 7.0,
            "pedestrian_speed": 0.0,
            "max_steps": 120,
        },
    )
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    stalled = False
    for _ in range(120):
        action, _ = policy.predict(obs)
        stalled |= policy.last_info[0]["stalled"]
        obs, _, term, trunc, info = env.step(action)
        assert not info["collision"]
        if term or trunc:
            break
    stats = policy.stats()[0]
    assert stalled and stats["stalls"] >= 1
    assert stats["replans"] >= 2  # re-seeded after the stall
    assert math.hypot(*(obs["ego"][:2] - np.array([7.0, 0.0]))) > 1.5 + 0.3


@functools.lru_cache(maxsize=1)
def _dual_problem() -> tuple[NMPCProblem, Any]:
    prob = NMPCProblem(
        DifferentialDrive(),
        Polygon.rectangle(3.0, 2.0),
        NMPCConfig(horizon=3, n_ellipse_slots=1, n_polygon_slots=1),
    )
    nlp = prob._nlp
    return prob, ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-8.0, 8.0),
    y=st.floats(-8.0, 8.0),
    theta=st.floats(-math.pi, math.pi),
    sx=st.floats(0.05, 0.6),
    sy=st.floats(0.05, 0.6),
    kappa=st.floats(0.5, 3.0),
)
def test_geometric_duals_meet_the_dual_rows_and_give_the_distance(
    x: float, y: float, theta: float, sx: float, sy: float, kappa: float
) -> None:
    """The duals :meth:`NMPCProblem.geometric_duals` puts in a distance block meet its dual
    rows exactly (``‖λ‖ = 1``, ``Gᵀμ + Rᵀλ = 0``), and the distance row is then the true
    distance to the risk ellipse (an ellipse slot) or the polygon (a static polygon slot),
    less d_min: the dual is optimal at the pose."""
    prob, gfun = _dual_problem()
    N, pose = prob.N, np.array([x, y, theta])
    ego = Polygon.rectangle(3.0, 2.0).transformed(pose)
    cov = np.diag([sx**2, sy**2])
    risk = Ellipse(np.zeros(2), kappa**2 * cov)
    box = Polygon.rectangle(1.5, 1.0, center=(6.0, -5.0))
    assume(distance(ego, risk) > 0.05 and distance(ego, box) > 0.05)
    walker = EllipseSlot(np.zeros((N, 2)), np.tile(cov, (N, 1, 1)), kappa, 0.2)
    static = PolygonSlot.static(box, N, 0.3)
    area = Polygon.rectangle(40.0, 40.0)
    ref = np.tile(pose, (N + 1, 1))
    p, _ = prob.parameters(pose, np.zeros(2), ref, np.zeros(2), area, [walker], [static])
    w = prob.initial_guess(ref, np.zeros((N, 2)))  # duals zero: every dual row off
    blocks = {b.name: b for b in prob.distance_blocks()}
    for name, target in (("e0_2", distance(ego, risk) - 0.2), ("p0_2", distance(ego, box) - 0.3)):
        block = blocks[name]
        assert (block.kind, block.slot, block.stage) == (name[0], 0, 2)
        np.testing.assert_array_equal(block.rows, prob.g_slice(name))
        g = np.asarray(gfun(prob.geometric_duals(w, p, block), p)).ravel()
        rows = g[block.rows]
        assert rows[0] == pytest.approx(target, abs=1e-4)  # the ε under the root: ≤ κ·1e-5
        assert rows[1] == pytest.approx(1.0, abs=1e-9)  # ‖λ‖² (‖Aᵀλ‖² for the polygon)
        np.testing.assert_allclose(rows[2:], 0.0, atol=1e-9)


@pytest.mark.parametrize("signed", [False, True])
def test_geometric_duals_of_an_empty_polygon_slot(signed: bool) -> None:
    """An empty polygon slot is parked on one face that bounds no polygon (a parking lot with
    fewer parked cars than slots): its geometric duals are :meth:`initial_guess`'s — zero,
    or with ``signed_distance`` unit duals on the parked face — and meet the block's dual
    rows exactly, instead of failing to build a polygon (sqp-rti's dual repair asks for
    them wherever a step leaves a block's rows off)."""
    N, pose = 3, np.array([1.0, -0.5, 0.3])
    cfg = NMPCConfig(horizon=N, n_polygon_slots=1, signed_distance=signed)
    prob = NMPCProblem(DifferentialDrive(), Polygon.rectangle(3.0, 2.0), cfg)
    gfun = ca.Function("g", [prob._nlp["x"], prob._nlp["p"]], [prob._nlp["g"]])
    ref = np.tile(pose, (N + 1, 1))
    area = Polygon.rectangle(40.0, 40.0)
    p, lbg = prob.parameters(pose, np.zeros(2), ref, np.zeros(2), area, [], [])
    w = prob.initial_guess(ref, np.zeros((N, 2)))
    blocks = {b.name: b for b in prob.distance_blocks()}
    for k in range(1, N + 1):
        block = blocks[f"p0_{k}"]
        assert np.all(np.isneginf(lbg[block.rows[:1]]))  # its distance row is off
        out = prob.geometric_duals(w, p, block)
        rows = np.asarray(gfun(out, p)).ravel()[block.rows]
        assert rows[1] == pytest.approx(1.0 if signed else 0.0, abs=1e-9)  # ‖Aᵀλ‖²
        np.testing.assert_allclose(rows[2:], 0.0, atol=1e-9)
        np.testing.assert_array_equal(
            np.delete(out, np.r_[block.lam, block.mu]), np.delete(w, np.r_[block.lam, block.mu])
        )


@pytest.mark.parametrize("signed", [True, False])
def test_a_soft_plans_slack_is_its_depth_in_the_risk_region(signed: bool) -> None:
    """A walker's risk region over the ego's start: no plan meets the constraint at the
    first stages. With ``signed_distance`` each stage's slack is how far the
    footprint is from meeting it, ``d_min`` minus the signed distance (exact geometry,
    by the signed dual), so the penalty measures the depth and the plan leaves the region;
    with ``‖λ‖ ≤ 1`` (the default) a slack of ``d_min + κ sqrt(ε)`` covers any depth
    (docs/math.md 7)."""
    N, kap, d_min = 10, 2.0, 0.3
    body = Polygon.rectangle(1.0, 0.6)
    cfg = NMPCConfig(horizon=N, n_ellipse_slots=1, max_cpu_time=10.0, signed_distance=signed)
    prob = NMPCProblem(DifferentialDrive(), body, cfg)
    mean, cov = np.array([0.4, 0.3]), np.eye(2) * 0.16
    ped = EllipseSlot(np.tile(mean, (N, 1)), np.tile(cov, (N, 1, 1)), kap, d_min)
    area = Polygon.rectangle(20.0, 8.0, center=(5.0, 0.0))
    x, goal = np.zeros(3), np.array([9.0, 0.0])
    ref = np.tile(x, (N + 1, 1))
    w0 = prob.initial_guess(ref, np.zeros((N, prob.nu)), [ped])
    p, lbg = prob.parameters(x, goal, ref, np.zeros(prob.nu), area, [ped])
    res = prob.solve(p, lbg, w0)
    assert res.success, res.status
    region = Ellipse(mean, kap**2 * cov)
    short = np.array(
        [d_min - dual_distance(body, res.states[k], region, signed=True) for k in range(1, N + 1)]
    )
    slacks = np.array([res.w[prob.w_slice(f"s_e0_{k}")][0] for k in range(1, N + 1)])
    assert short[0] > d_min + 0.2  # the first stage is inside the region, deeply
    if signed:
        np.testing.assert_allclose(slacks, np.maximum(short, 0.0), atol=2e-3)
        assert res.slack == pytest.approx(short.max(), abs=2e-3)
    else:  # the slack saturates: it says nothing of the depth
        assert res.slack <= d_min + kap * math.sqrt(cfg.eps) + 1e-4
        assert short.max() > res.slack + 0.2


@pytest.mark.parametrize("backend", ["ipopt", "fatrop", "sqp-rti"])
def test_every_backend_keeps_the_distance_with_signed_duals(backend: Backend) -> None:
    """``signed_distance`` (unit duals) on each backend, a second slot empty (its unit duals
    parked): in a closed loop towards a walker beside the path every solved plan keeps each
    footprint ``d_min`` from the walker's risk region (exact geometry) with no slack. A
    failed cycle (sqp-rti's iterate still violating a row after its budget; the planner
    would fall back) starts the next one cold, as in the planner."""
    N, kap, d_min = 10, 2.0, 0.3
    body = Polygon.rectangle(1.0, 0.6)
    cfg = NMPCConfig(
        horizon=N, n_ellipse_slots=2, max_cpu_time=10.0, signed_distance=True, backend=backend
    )
    prob = NMPCProblem(DifferentialDrive(), body, cfg)
    mean, cov = np.array([3.0, 0.9]), np.eye(2) * 0.04
    slots = [EllipseSlot(np.tile(mean, (N, 1)), np.tile(cov, (N, 1, 1)), kap, d_min), None]
    area = Polygon.rectangle(20.0, 6.0, center=(5.0, 0.0))
    region = Ellipse(mean, kap**2 * cov)
    goal = np.array([7.0, 0.0])
    results = _drive(prob, np.zeros(3), goal, area, 30, ellipses=slots, require_success=False)
    solved = [res for res in results if res.success]
    for res in solved:
        assert res.slack <= 1e-4
        for k in range(1, N + 1):
            assert distance(body.transformed(res.states[k]), region) >= d_min - 1e-3
    assert len(solved) >= 20
    # it drove towards the walker (a failed cycle does not move it)
    assert solved[-1].states[1, 0] > 1.0


def test_parameters_and_solve_name_a_vector_of_the_wrong_size() -> None:
    """A wrong shape is a ValueError naming the argument: numpy's broadcast error named none,
    a goal of one number was broadcast to both coordinates, and a w0 or p of another length
    raised CasADi's RuntimeError from inside the solver call."""
    cfg = NMPCConfig(horizon=4, n_ellipse_slots=0)
    prob = NMPCProblem(DifferentialDrive(), Polygon.rectangle(1.0, 0.5), cfg)
    area = Polygon.rectangle(20.0, 6.0)
    x0, goal, ref, u = np.zeros(3), np.array([5.0, 0.0]), np.zeros((5, 3)), np.zeros(2)
    bad = {
        "x0": ((np.zeros(4), goal, ref, u), r"x0 must have shape \(3,\)"),
        "goal": ((x0, [1.0], ref, u), r"goal must be \(x, y\)"),
        "u_prev": ((x0, goal, ref, np.zeros(3)), r"u_prev must have shape \(2,\)"),
        "reference": ((x0, goal, np.zeros((4, 3)), u), r"reference must have shape \(5, 3\)"),
    }
    for args, message in bad.values():
        with pytest.raises(ValueError, match=message):
            prob.parameters(*args, area)
    with pytest.raises(ValueError, match=r"weights .* must have shape \(5,\)"):
        prob.parameters(x0, goal, ref, u, area, weights=(1.0, 2.0, 3.0))
    p, lbg = prob.parameters(x0, goal, ref, u, area)
    w0 = prob.initial_guess(ref, np.zeros((4, 2)))
    for args, name in (((p[:-1], lbg, w0), "p"), ((p, lbg, w0[:-1]), "w0")):
        with pytest.raises(ValueError, match=rf"{name} has \d+ entries, this problem's has"):
            prob.solve(*args)
    with pytest.raises(ValueError, match="lam_g0 has 1 entries"):
        prob.solve(p, lbg, w0, np.zeros(1))
    assert prob.solve(p, lbg, w0).success
