"""The safety nets: the exact check, the braking contingency, and a closed loop in which every
kept contingency is risk-feasible (checked here independently with the exact geometry)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import raltper_gym  # noqa: F401
from planners import RaltperPolicy
from planners.raltper.safety import ProgressWatchdog, SafetyCheck, braking, continuation
from raltper_gym.dynamics import DifferentialDrive, KinematicBicycle
from raltper_gym.geometry import Ellipse, Polygon, distance
from raltper_gym.scenarios import lane_scenario


def test_braking_stops_a_differential_drive_at_once_and_a_bicycle_within_its_bounds() -> None:
    states, controls = braking(DifferentialDrive(), np.array([1.0, 2.0, 0.3]), 5, 0.1)
    np.testing.assert_allclose(states, np.tile([1.0, 2.0, 0.3], (5, 1)))
    np.testing.assert_allclose(controls, 0.0)
    bike = KinematicBicycle(a_min=-5.0)
    states, controls = braking(bike, np.array([0.0, 0.0, 0.0, 2.0]), 10, 0.1)
    assert np.all(controls[:, 0] >= bike.a_min - 1e-12) and np.all(controls[:, 1] == 0.0)
    assert states[3, 3] == pytest.approx(0.0, abs=1e-12)  # 2 m/s at 5 m/s² in 0.4 s
    assert np.all(np.diff(states[:, 0]) >= -1e-12)  # never reverses
    np.testing.assert_allclose(states[4:, :3], np.tile(states[3, :3], (6, 1)))


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=30, deadline=None)
def test_a_continuation_is_its_step_by_step_rollout(seed: int) -> None:
    """Property: a continuation (a drawn head of controls, then braking) equals, bit for bit,
    the model stepped one control at a time — also where it stops early at a standstill and
    fills the remaining steps."""
    rng = np.random.default_rng(seed)
    for model, x in (
        (DifferentialDrive(), np.array([*rng.uniform(0, 10, 2), rng.uniform(-3, 3)])),
        (KinematicBicycle(), np.array([*rng.uniform(0, 10, 2), *rng.uniform([-3, 0], [3, 4])])),
    ):
        head = rng.uniform(-3, 3, (int(rng.integers(0, 12)), model.nu))
        steps, dt = int(rng.integers(1, 60)), 0.1
        states, controls = continuation(model, x, head, steps, dt)
        s = x
        for k in range(steps):
            u = model.clip_control(head[k]) if k < len(head) else model.stopping_control(s, dt)
            s = model.step(s, u, dt)
            assert states[k].tobytes() == s.tobytes() and controls[k].tobytes() == u.tobytes()


def test_exact_check_reports_the_first_violating_step() -> None:
    sc = lane_scenario(lane_width=3.0, lane_length=40.0)
    check = SafetyCheck(sc, sc.footprint, static_margin=0.05)
    states = np.column_stack([np.linspace(1, 5, 5), np.zeros(5), np.zeros(5)])
    assert check.check(states, None).ok
    states[3, 1] = 1.2  # step 4 puts the 2 m wide ego over the lane edge
    result = check.check(states, None)
    assert not result.ok and result.first_violation == 4 and result.worst_margin < 0
    assert result.first_hard_violation == 4  # the lane edge: a certain failure


def test_watchdog_counts_a_stall_without_progress() -> None:
    dog = ProgressWatchdog(window_s=1.0, progress_m=0.3, goal_tolerance=0.5)
    stalls = [dog(0.1 * k, 10.0) for k in range(12)]
    assert stalls.count(True) == 1
    dog.reset()
    assert not any(dog(0.1 * k, 10.0 - 0.1 * k) for k in range(30))


def _assert_risk_feasible(contingency: dict, scenario, footprint: Polygon) -> int:
    """Every state of a kept contingency clears every κ-ellipse by d_min (exact distance)."""
    states, means, covs = contingency["states"], contingency["means"], contingency["covs"]
    kap = contingency["kappa"]
    area = scenario.drivable
    for k, x in enumerate(states):
        ego = footprint.transformed(x[:3])
        assert np.all(ego.vertices @ area.A.T <= area.b + 1e-3), k
        for i in range(means.shape[0]):
            region = Ellipse(means[i, k], kap**2 * covs[i, k] + 1e-9 * np.eye(2))
            assert distance(ego, region) >= contingency["d_min"][i] - 1e-3, (k, i)
    return len(states)


@pytest.mark.slow
def test_the_kept_contingency_is_risk_feasible_on_every_step_of_a_closed_loop() -> None:
    """Paper lane: every kept contingency that the planner calls verified clears every
    κ-ellipse at every state (checked here independently with the exact geometry), and a
    contingency is verified on every step away from the start and the goal."""
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
    obs, _ = env.reset(seed=1)
    checked = steps = 0
    unverified_midway = []
    while True:
        action, _ = policy.predict(obs)
        diag = policy.last_info[0]
        cont = diag["contingency"]
        assert cont is not None and cont["kind"] in ("plan", "brake", "hold", "retreat", "escape")
        if cont["verified"]:
            checked += _assert_risk_feasible(cont, scenario, scenario.footprint)
        elif steps >= 5 and np.hypot(*(obs["ego"][:2] - obs["goal"][:2])) > 5.0:
            unverified_midway.append(steps)
        steps += 1
        obs, _, term, trunc, info = env.step(action)
        assert not info["collision"]
        if term or trunc:
            break
    stats = policy.stats()[0]
    assert info["is_success"]
    assert checked >= (steps - stats["unverified"]) * (policy.config.contingency_horizon - 1)
    # unverified at the start only (one measurement leaves the walker's speed uncertain by
    # ~1 m/s, so its predicted region overtakes any stop within 6 s) and at the goal (the ego
    # stops at the lane centre, in the path of the walker it overtook)
    assert unverified_midway == [], unverified_midway


def test_bounding_circles_never_change_the_verdict() -> None:
    """The check skips exact distances only where bounding circles are > 1 m apart: on random
    states its verdict and first violation equal a brute-force exact check."""
    from planners.nmpc import EllipseSlot, PolygonSlot
    from planners.raltper.tracking import CycleObstacles
    from raltper_gym.scenarios import open_area_paper

    sc = open_area_paper()
    check = SafetyCheck(sc, sc.footprint, static_margin=0.05)
    rng = np.random.default_rng(3)
    n = 12
    walker = EllipseSlot(
        np.tile([6.0, 6.0], (n, 1)), np.tile(0.04 * np.eye(2), (n, 1, 1)), 2.0, 0.35
    )
    body = Polygon.rectangle(3.0, 1.5, heading=0.4)
    car = PolygonSlot(
        body.A, body.b, np.tile([4.0, 8.0], (n, 1)), np.tile(0.02 * np.eye(2), (n, 1, 1)), 2.0, 0.2
    )
    obstacles = CycleObstacles(
        [],
        [(walker, None), (car, None)],
        np.zeros((0, n, 2)),  # type: ignore[list-item]
        np.zeros((0, n, 2, 2)),
        np.zeros(0),
        np.zeros(0, int),
        2.0,
        0.1,
        0,
    )
    for _ in range(40):
        states = np.column_stack(
            [rng.uniform(1, 11, n), rng.uniform(1, 11, n), rng.uniform(-3, 3, n)]
        )
        fast = check.check(states, obstacles, long=True)
        margins = []
        for x in states:
            ego = sc.footprint.transformed(x)
            # the drivable area to the envs' 1e-6 m (the others to 1e-3 m, below)
            m = [float(np.min(sc.drivable.b - ego.vertices @ sc.drivable.A.T)) - 1e-3 + 1e-6]
            m += [distance(ego, s) - 0.05 for s in sc.static_obstacles]
            m.append(
                distance(ego, Ellipse(walker.means[0], 4.0 * walker.covs[0] + 1e-9 * np.eye(2)))
                - 0.35
            )
            grow = 2.0 * np.sqrt(np.einsum("ij,jk,ik->i", car.A, car.covs[0], car.A))
            inflated = Polygon.from_halfspaces(car.A, car.b + car.A @ car.centers[0] + grow)
            m.append(distance(ego, inflated) - 0.2)
            margins.append(min(m))
        bad = [k + 1 for k, m in enumerate(margins) if m < -1e-3]
        assert fast.ok == (not bad)
        assert fast.first_violation == (bad[0] if bad else None)


def _moving_slots(rng: np.random.Generator, rows: int) -> tuple[Any, Any]:
    """A walker and a car whose means drift and whose covariances grow over ``rows`` rows."""
    from planners.nmpc import EllipseSlot, PolygonSlot

    t = np.arange(rows)[:, None]
    walker_means = rng.uniform(2, 10, 2) + t * rng.uniform(-0.3, 0.3, 2)
    root = rng.normal(0.0, 0.1, (2, 2))
    walker_covs = (1 + 0.3 * t[:, :, None]) * (root @ root.T + 0.01 * np.eye(2))
    walker = EllipseSlot(walker_means, walker_covs, float(rng.uniform(0.5, 3)), 0.35)
    body = Polygon.rectangle(3.0, 1.5, heading=float(rng.uniform(-3, 3)))
    car_means = rng.uniform(2, 10, 2) + t * rng.uniform(-0.3, 0.3, 2)
    car_covs = (1 + t[:, :, None]) * 0.01 * np.eye(2)
    car = PolygonSlot(body.A, body.b, car_means, car_covs, float(rng.uniform(0.5, 3)), 0.2)
    return walker, car


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=30, deadline=None)
def test_the_check_equals_a_brute_force_exact_check(seed: int) -> None:
    """Property: on random states and moving, growing risk regions with fewer prediction rows
    than states (the last row holds), the check's verdict, first violation and first
    certain failure are a brute-force exact check's, and its worst margin is the exact worst
    one wherever that is within 1 m (beyond, a lower bound above 1 m); ``first_contact`` is
    the first step within d_min of a predicted mean."""
    from planners.raltper.tracking import CycleObstacles
    from raltper_gym.scenarios import open_area_paper

    rng = np.random.default_rng(seed)
    sc = open_area_paper()
    walls_only = rng.random() < 0.5  # then the risk regions decide more of the verdicts
    if walls_only:
        sc = replace(sc, static_obstacles=())
    check = SafetyCheck(sc, sc.footprint, static_margin=0.05)
    n, rows = int(rng.integers(1, 9)), int(rng.integers(1, 12))
    walker, car = _moving_slots(rng, rows)
    obstacles = CycleObstacles(
        [],
        [(walker, None), (car, None)],  # type: ignore[list-item]
        np.zeros((0, rows, 2)),
        np.zeros((0, rows, 2, 2)),
        np.zeros(0),
        np.zeros(0, int),
        1.0,
        0.1,
        0,
    )
    low = 2.5 if walls_only else 1.0
    xy = rng.uniform(low, 12 - low, (n, 2))
    states = np.column_stack([xy, rng.uniform(-3, 3, n)])

    def regions(kappa_w: float, kappa_c: float, k: int) -> tuple[Ellipse, Polygon]:
        r = min(k, rows - 1)
        ellipse = Ellipse(walker.means[r], kappa_w**2 * walker.covs[r] + 1e-9 * np.eye(2))
        grow = kappa_c * np.sqrt(np.einsum("ij,jk,ik->i", car.A, car.covs[r], car.A))
        return ellipse, Polygon.from_halfspaces(car.A, car.b + car.A @ car.centers[r] + grow)

    hard, risky, contact = [], [], []
    for k, x in enumerate(states):
        ego = sc.footprint.transformed(x)
        m = [float(np.min(sc.drivable.b - ego.vertices @ sc.drivable.A.T)) - 1e-3 + 1e-6]
        m += [distance(ego, s) - 0.05 for s in sc.static_obstacles]
        hard.append(min(m))
        ellipse, inflated = regions(walker.kappa, car.kappa, k)
        risky.append(min([*m, distance(ego, ellipse) - 0.35, distance(ego, inflated) - 0.2]))
        mean_walker, mean_car = regions(0.0, 0.0, k)
        contact.append(min(distance(ego, mean_walker) - 0.35, distance(ego, mean_car) - 0.2))

    def first(margins: list[float]) -> int | None:
        return next((k + 1 for k, m in enumerate(margins) if m < -1e-3), None)

    fast = check.check(states, obstacles, long=True)
    assert fast.ok == (first(risky) is None)
    assert fast.first_violation == first(risky)
    assert fast.first_hard_violation == first(hard)
    worst = min(risky)
    if worst <= 1.0:
        assert fast.worst_margin == worst
    else:
        assert 1.0 < fast.worst_margin <= worst
    assert check.first_contact(states, obstacles) == first(contact)
    early = check.check(states, obstacles, long=True, stop_early=True)
    assert early.first_violation == first(risky)


def test_a_corner_a_millimetre_off_the_lane_fails_the_check() -> None:
    """The drivable area is checked to the envs' own tolerance: a corner 0.5 mm outside
    ends an episode, so it must not pass (the other margins keep the NLP's 1 mm slack)."""
    sc = lane_scenario(lane_width=3.0, lane_length=40.0)
    check = SafetyCheck(sc, sc.footprint, static_margin=0.05)
    inside = np.array([[5.0, 1.5 - 1.0 - 1e-4, 0.0]])  # corners 0.1 mm inside the lane edge
    outside = np.array([[5.0, 1.5 - 1.0 + 5e-4, 0.0]])  # 0.5 mm outside
    assert check.check(inside, None).ok
    assert not check.check(outside, None).ok


def _lane_planner() -> tuple[Any, Any]:
    """The paper lane's env and its planner after one step (seed 0)."""
    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs)
    planner = policy.planners[0]
    assert planner is not None
    return env, planner


def _one_walker(planner: Any, means: np.ndarray, covs: np.ndarray, **extra: Any) -> Any:
    """The cycle's obstacles for one walker (κ = 1, d_min 0.35 m) predicted over the
    contingency horizon as ``means`` / ``covs``."""
    from planners.nmpc import EllipseSlot
    from planners.prediction import ObstaclePrediction
    from planners.raltper.tracking import CycleObstacles

    n = planner.N
    return CycleObstacles(
        slots=[EllipseSlot(means[:n], covs[:n], 1.0, 0.35)],
        long=[(EllipseSlot(means, covs, 1.0, 0.35), ObstaclePrediction(means, covs))],
        means=means[None, :n],
        covs=covs[None, :n],
        d_min=np.array([0.35]),
        slot_ids=np.array([0]),
        kappa=1.0,
        step_alpha=0.1,
        dropouts=0,
        **extra,
    )


def test_backing_off_verifies_where_braking_in_place_is_hit() -> None:
    """A walker on the ego's line walks towards it: braking in place is hit within the
    contingency horizon, backing off (the differential drive's "retreat") is not."""
    env, planner = _lane_planner()
    m = planner.M
    steps = np.arange(1, m + 1)[:, None]
    # 3.5 m ahead on the ego's line (y = 0), walking at 0.5 m/s towards it: it reaches
    # x = 0.5 m, within the stopped ego's front (x = 1.5 m), and not an ego backed off to -3 m
    means = np.array([3.5, 0.0]) + steps * planner.dt * np.array([-0.5, 0.0])
    obstacles = _one_walker(planner, means, np.repeat((0.01 * np.eye(2))[None], m, axis=0))
    x0 = np.zeros(3)
    nothing = np.zeros((0, 2))
    brake, first = planner._verified(x0, [("brake", nothing)], obstacles, start_is_step=False)
    assert brake is None and first is not None and first.kind == "brake"
    kinds = [kind for kind, _ in planner._retreat()]
    assert kinds == ["retreat"]
    escape, _ = planner._verified(x0, planner._retreat(), obstacles, start_is_step=False)
    assert escape is not None and escape.kind == "retreat"
    assert escape.states[-1, 0] < x0[0] - 1.0  # it backed off
    env.close()


def test_following_a_walker_keeps_a_gap_its_stopping_cannot_close() -> None:
    """A walker 2 m ahead on the ego's line walks away at 1 m/s: braking after a step at
    2 m/s clears the predicted walker, but not the walker had it stopped now (the stop
    hypothesis); with the hypothesis off it verifies."""
    import dataclasses

    from planners.nmpc import EllipseSlot

    env, planner = _lane_planner()
    m = planner.M
    steps = np.arange(1, m + 1)[:, None]
    # the ego front is at x = 1.5 m, 1.7 m after a step at 2 m/s; the walker (d_min 0.35 m,
    # κσ 0.01 m) is at 2.0 m now, 2.1 m after a step: a 0.04 m gap to the predicted walker's
    # reach at step 1 that only grows, and -0.06 m to the walker stopped at 2.0 m
    means = np.array([2.0, 0.0]) + steps * planner.dt * np.array([1.0, 0.0])
    covs = np.repeat((1e-4 * np.eye(2))[None], m, axis=0)
    stopped = EllipseSlot(np.tile([2.0, 0.0], (m, 1)), covs, 1.0, 0.35)
    obstacles = _one_walker(planner, means, covs, stopped=[stopped])
    x1 = planner.model.step(np.zeros(3), np.array([2.0, 0.0]), planner.dt)
    brake = [("brake", np.zeros((0, 2)))]
    held, first = planner._verified(x1, brake, obstacles, start_is_step=True)
    assert held is None and first is not None
    free, _ = planner._verified(
        x1, brake, dataclasses.replace(obstacles, stopped=[]), start_is_step=True
    )
    assert free is not None and free.kind == "brake"
    env.close()


def _oncoming_walker(planner: Any, speed: float = 1.0) -> tuple[np.ndarray, Any]:
    """The ego at ``(10, 0, 0)`` (front at x = 11.5 m) and a walker 4 m ahead on its line
    walking towards it at ``speed`` m/s under a wide prediction (σ = 3 m: every continuation
    is in its risk region from step 1)."""
    m = planner.M
    steps = np.arange(1, m + 1)[:, None]
    means = np.array([14.0, 0.0]) + steps * planner.dt * np.array([-speed, 0.0])
    covs = np.repeat((9.0 * np.eye(2))[None], m, axis=0)
    return np.array([10.0, 0.0, 0.0]), _one_walker(planner, means, covs)


def _failed_solve(n: int) -> Any:
    """A solve of horizon ``n`` without a plan (the NaN plan of a failed IPOPT run)."""
    from planners.nmpc import PlanResult

    return PlanResult(
        success=False,
        status="failed",
        iterations=0,
        solve_ms=0.0,
        states=np.full((n + 1, 3), np.nan),
        controls=np.full((n, 2), np.nan),
        cost=np.nan,
        w=np.zeros(0),
        lam_g=np.zeros(0),
        lam_x=np.zeros(0),
        slack=np.inf,
    )


def test_first_contact_is_the_first_step_at_the_predicted_walker() -> None:
    """The likely failure: the footprint within d_min of the walker's predicted mean,
    whatever its covariance (the risk region at κ = 0)."""
    env, planner = _lane_planner()
    m = planner.M
    steps = np.arange(1, m + 1)[:, None]
    x0, obstacles = _oncoming_walker(planner)
    # its mean is within d_min (0.35 m) of the front once 14 - 0.1 k < 11.85, from step 22 on
    standing = np.tile(x0, (30, 1))
    assert planner.safety.first_contact(standing, obstacles) == 22
    assert planner.safety.first_contact(standing[:21], obstacles) is None
    assert planner.safety.check(standing, obstacles).first_violation == 1
    away = np.array([14.0, 0.0]) + steps * planner.dt * np.array([1.0, 0.0])
    covs = obstacles.long[0][1].covs
    assert planner.safety.first_contact(standing, _one_walker(planner, away, covs)) is None
    assert planner.safety.first_contact(standing, None) is None
    env.close()


def test_when_nothing_verifies_the_ego_steps_out_of_the_walkers_path() -> None:
    """A walker walks towards the ego along its line under a prediction too wide for any
    continuation to verify: of the options the failed solve leaves, braking in place (the
    predicted walker reaches it) ranks below backing off or turning away (it does not), and
    one of those runs."""
    env, planner = _lane_planner()
    n = planner.N
    x0, obstacles = _oncoming_walker(planner)
    nothing = np.zeros((0, 2))
    heads = [("brake", nothing), *planner._retreat(), *planner._escapes()]
    assert planner._verified(x0, heads, obstacles, start_is_step=False)[0] is None
    kinds = [kind for kind, _ in planner._escapes()]
    assert kinds == ["escape"] * 23  # 4 speeds × 3 yaw rates × 2 lengths, less the retreat
    brake_states, _ = braking(planner.model, x0, n, planner.dt)
    brake_score = planner._score(brake_states, obstacles)
    assert brake_score[0] < np.inf  # braking: the predicted walker reaches the ego
    failed = _failed_solve(n)
    planner._stored = None
    _, u, states, _, decision = planner._decide(x0, failed, obstacles)
    assert decision == "continuation"
    assert planner._stored is not None and planner._stored.kind in ("retreat", "escape")
    assert planner.safety.first_contact(states[1:], obstacles) is None
    assert planner._score(states[1:], obstacles) > brake_score
    assert u[0] < 0.0  # it backs away from the walker
    env.close()


def test_a_walker_faster_than_half_the_reverse_bound_is_escaped_at_full_reverse() -> None:
    """A walker walks at the ego at 1.8 m/s along its line: within the horizon braking,
    backing off at half the reverse bound (1 m/s), full reverse for M/4 steps and the
    forward or turning escapes all meet its predicted mean (or leave the 3 m lane); backing
    off at full reverse (2 m/s, faster than the walker) for M/2 steps does not, and it runs."""
    env, planner = _lane_planner()
    n, m = planner.N, planner.M
    x0, obstacles = _oncoming_walker(planner, speed=1.8)
    v_min = planner.model.v_min
    full = [
        head
        for _, head in planner._escapes()
        if len(head) == m // 2 and np.allclose(head, [v_min, 0.0])
    ]
    assert len(full) == 1  # the full-reverse straight escape exists once
    options = [("brake", np.zeros((0, 2))), *planner._retreat(), *planner._escapes()]
    clear = []
    for kind, head in options:
        states, _ = continuation(planner.model, x0, head, n, planner.dt)
        if planner._score(states, obstacles)[0] == np.inf:
            clear.append((kind, head[0].tolist(), len(head)))
    assert clear == [("escape", [v_min, 0.0], m // 2)]
    failed = _failed_solve(n)
    planner._stored = None
    _, u, states, _, decision = planner._decide(x0, failed, obstacles)
    assert decision == "continuation"
    assert u[0] == pytest.approx(v_min) and u[1] == pytest.approx(0.0)
    assert planner.safety.first_contact(states[1:], obstacles) is None
    env.close()


#: the counts a failed solve adds: failures, fallbacks, reseeds, reseed_waits, waits
_RESEED_KEYS = ("failures", "fallbacks", "reseeds", "reseed_waits", "waits")


@pytest.mark.parametrize(
    ("reseed", "declined", "counts"),
    [
        (True, False, (1, 0, 1, 0, 0)),
        (True, True, (1, 0, 1, 1, 1)),
        (False, False, (1, 1, 0, 0, 0)),
    ],
)
def test_a_failed_solve_is_solved_again_from_the_verified_contingency(
    reseed: bool, declined: bool, counts: tuple[int, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Paper lane, 1 s in: the solver's answer is replaced by a failed one, while braking
    from the current state verifies. With ``reseed`` the NLP is solved again, cold, from the
    braking contingency, and its plan (no slack, the exact check passes) runs as a plan, not
    a fallback; without it the braking contingency runs (a fallback). ``declined``: no
    contingency after the re-solved plan verifies (forced), so the plan is declined as a wait
    — the contingency runs, counted as a reseed, a wait and a reseed wait, not a fallback."""
    from planners import RaltperConfig
    from planners.raltper.reference import local_target

    env = gym.make("RaltperLane-v0")
    policy = RaltperPolicy.from_env(env, RaltperConfig(reseed=reseed))
    obs, _ = env.reset(seed=0)
    for _ in range(10):
        obs, *_ = env.step(policy.predict(obs)[0])
    planner = policy.planners[0]
    assert planner is not None
    cfg = planner.config
    x0, goal = planner._state_of(obs)
    target = local_target(x0, goal, cfg.local_target_distance, cfg.local_target_past_goal)
    obstacles = planner.obstacles.update(obs, planner.N, planner.M)
    planner._solve(x0, target, obstacles)  # this cycle's NLP (its inputs are kept)
    before = dict(planner.stats)
    if declined:
        monkeypatch.setattr(planner, "_after", lambda res, obstacles: (None, None))
    res, u, states, _, decision = planner._decide(x0, _failed_solve(planner.N), obstacles)
    counted = tuple(planner.stats[k] - before[k] for k in _RESEED_KEYS)
    assert counted == counts, dict(zip(_RESEED_KEYS, counted, strict=True))
    if declined:
        assert decision == "contingency"
        assert planner._prev is res and res.feasible  # the next solve starts from the plan
        assert planner._stored is not None and planner._stored.verified
        np.testing.assert_allclose(states[1:2], planner.model.step(x0, u, planner.dt)[None])
    elif reseed:
        assert decision == "plan"
        assert res.feasible and res.slack <= 1e-4
        assert planner.safety.check(res.states[1:], obstacles).ok
        np.testing.assert_allclose(states, res.states)
        np.testing.assert_allclose(u, planner.model.clip_control(res.controls[0]))
        assert planner._prev is res  # the next solve is warm-started from it
    else:
        assert decision == "contingency"
        assert planner._stored is not None and planner._stored.verified
        np.testing.assert_allclose(states[1:2], planner.model.step(x0, u, planner.dt)[None])
    env.close()


#: the count of each fallback decision (``last_info["decision"]`` of a fallback step)
_FALLBACK_KINDS = {
    "contingency": "contingencies",
    "soft": "soft_plans",
    "brake": "brakes",
    "continuation": "continuations",
}


@pytest.mark.slow
def test_the_fallbacks_are_counted_by_what_ran() -> None:
    """A stop-and-go walker who turns back beside the ego (LaneErratic, seed 19, β = 0.05,
    the first 45 steps): a step that adds a fallback adds one to the count of the decision
    that ran — a verified contingency, the soft plan, braking or an unverified continuation
    — and to no other; a step without one (a plan, or a wait: a declined plan whose verified
    contingency runs) adds to none, so the four counts sum to ``fallbacks``; this stretch
    has fallbacks of at least two kinds. ``last_info["wait"]`` is set exactly on the steps
    that add a wait, ``last_info["fallback"]`` exactly on those that add a fallback or a
    wait."""
    from planners import RaltperConfig

    env = gym.make("RaltperLaneErratic-v0")
    policy = RaltperPolicy.from_env(env, RaltperConfig(risk_budget=0.05))
    obs, _ = env.reset(seed=19)
    keys = list(_FALLBACK_KINDS.values())
    before = policy.stats()[0]
    for _ in range(45):
        action, _ = policy.predict(obs)
        info, stats = policy.last_info[0], policy.stats()[0]
        added = {key: stats[key] - before.get(key, 0) for key in ("fallbacks", "waits", *keys)}
        assert info["wait"] == bool(added["waits"]), (info["decision"], added)
        assert info["fallback"] == bool(added["fallbacks"] or added["waits"])
        expected = dict.fromkeys(keys, 0)
        if added["fallbacks"]:
            assert added["fallbacks"] == 1 and info["fallback"]
            expected[_FALLBACK_KINDS[info["decision"]]] = 1
        assert {key: added[key] for key in keys} == expected, (info["decision"], added)
        before = stats
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    stats = policy.stats()[0]
    assert sum(stats[key] for key in keys) == stats["fallbacks"]
    assert sum(stats[key] > 0 for key in keys) >= 2, stats
    assert stats["waits"] > 0, stats  # the stretch has a wait too
    env.close()
