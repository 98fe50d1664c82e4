"""The hypotheses of :class:`planners.raltper.tracking.ObstacleTracks`.

Entering intent: a pedestrian standing just outside the drivable area (at the kerb) is
predicted to step in now, along the nearest face's inward normal at
``RaltperConfig.intent_speed``; anything else keeps the tracker's prediction.

The stop hypothesis: each observed pedestrian also as if it stopped walking now (its
progress along its direction of travel removed, its drift across kept, the current
covariance held), which the contingency is checked against besides the prediction.

The reachable budget split: with a risk budget β, a (step, obstacle) pair the ego cannot
reach by then gets a thousandth of the uniform share, the reachable pairs share the rest.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from scipy.stats import norm

import raltper_gym  # noqa: F401  (registers the env ids)
from planners import RaltperConfig
from planners.prediction import ObstaclePrediction
from planners.raltper.tracking import ObstacleTracks, stop_hypothesis
from planners.risk import kappa

DT = 0.1


def _tracks(
    config: RaltperConfig,
    env_id: str = "RaltperCrossing-v0",
    slots: int = 1,
    seed: int = 0,
    step_alpha: Callable[[int], float] = lambda n: 0.01,
    **kwargs: Any,
) -> ObstacleTracks:
    """The planner's tracks for the scenario of ``env_id`` reset with ``seed``."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
    env.close()
    return ObstacleTracks(config, scenario, DT, slots, "disk", 0.1, step_alpha, **kwargs)


def _standing(at: tuple[float, float], n: int = 30, speed: float = 0.0) -> ObstaclePrediction:
    """A constant-velocity prediction from ``at`` along +x (``speed`` m/s)."""
    steps = np.arange(1, n + 1)[:, None]
    means = np.asarray(at) + steps * DT * np.array([speed, 0.0])
    covs = np.repeat((0.05**2 * np.eye(2))[None], n, axis=0) * steps[:, :, None]
    return ObstaclePrediction(means, covs)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_pedestrian_waiting_at_the_kerb_is_predicted_to_walk_in(side: float) -> None:
    tracks = _tracks(RaltperConfig())  # the lane is |y| <= 1.5 m; intent 1.4 m/s by default
    pred = _standing((12.0, side * 2.0))
    out = tracks.with_intent(pred)
    step = np.diff(out.means, axis=0)
    np.testing.assert_allclose(step, np.tile([0.0, -side * 1.4 * DT], (29, 1)), atol=1e-12)
    np.testing.assert_allclose(out.means[0], [12.0, side * (2.0 - 0.14)], atol=1e-12)
    np.testing.assert_array_equal(out.covs, pred.covs)
    # 3 s at 1.4 m/s: it is predicted across the whole 3 m lane within the horizon
    assert side * out.means[-1, 1] < -1.5


def test_no_intent_for_walkers_inside_far_away_moving_or_when_off() -> None:
    tracks = _tracks(RaltperConfig())
    inside = _standing((12.0, 1.0))
    far = _standing((12.0, 3.0))  # 1.5 m beyond the kerb: more than intent_range (1 m)
    walking = _standing((12.0, 2.0), speed=1.0)  # along the kerb, faster than 1.4 / 4
    for pred in (inside, far, walking):
        assert tracks.with_intent(pred) is pred
    off = _tracks(RaltperConfig(intent_speed=None))
    kerb = _standing((12.0, 2.0))
    assert off.with_intent(kerb) is kerb


def test_intent_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="intent_speed"):
        RaltperConfig(intent_speed=0.0)
    with pytest.raises(ValueError, match="intent_range"):
        RaltperConfig(intent_range=-1.0)


def test_the_stop_hypothesis_holds_the_walker_where_it_is_and_keeps_its_drift() -> None:
    n = 30
    steps = np.arange(1, n + 1)[:, None]
    # walking along +x at 1 m/s from (5, 1.0), drifting back to its line y = 1.15
    means = np.column_stack([5.0 + steps[:, 0] * DT, 1.15 - 0.15 * 0.7 ** steps[:, 0]])
    covs = np.repeat((0.05**2 * np.eye(2))[None], n, axis=0) * steps[:, :, None]
    slot = stop_hypothesis(means, covs, 2.0, 0.35)
    here = means[0] - (means[1] - means[0])
    # it no longer advances along its travel
    np.testing.assert_allclose(slot.means[:, 0], here[0], atol=1e-5)
    np.testing.assert_allclose(slot.means[:, 1], means[:, 1], atol=1e-4)  # the drift stays
    np.testing.assert_array_equal(slot.covs, np.repeat(covs[:1], n, axis=0))
    assert (slot.kappa, slot.d_min) == (2.0, 0.35)
    # a walker standing still: the hypothesis is its prediction
    still = _standing((12.0, 1.0))
    np.testing.assert_allclose(
        stop_hypothesis(still.means, still.covs, 2.0, 0.35).means, still.means
    )


def test_every_observed_pedestrian_gets_a_stop_hypothesis_unless_it_is_off() -> None:
    env = gym.make("RaltperLaneCrowd-v0")
    obs, _ = env.reset(seed=3)
    env.close()
    n_obs = int(np.count_nonzero(obs["obstacles_mask"]))
    assert n_obs >= 2
    for on in (True, False):
        cfg = RaltperConfig(stop_hypothesis=on)
        tracks = _tracks(cfg, "RaltperLaneCrowd-v0", len(obs["obstacles_mask"]), seed=3)
        cycle = tracks.update(obs, 30, 60)
        assert len(cycle.stopped) == (n_obs if on else 0)
        for stop, (long, _) in zip(cycle.stopped, cycle.long, strict=False):
            assert stop.means.shape == long.means.shape == (60, 2)
            assert stop.d_min == long.d_min


def _walkers(*at: tuple[float, float]) -> dict[str, np.ndarray]:
    """An observation of the ego at the origin and walkers measured at ``at``."""
    return {
        "ego": np.zeros(3),
        "goal": np.array([30.0, 0.0, 0.0]),
        "obstacles": np.array(at, dtype=float),
        "obstacles_mask": np.ones(len(at)),
    }


def _lane_tracks(config: RaltperConfig, n: int, ego_speed: float | None) -> ObstacleTracks:
    """Tracks of ``n`` crowd slots with the planner's uniform α β / (30 n) and a 3 × 2 m ego
    (corner 1.8 m from its centre)."""
    return _tracks(
        config,
        "RaltperLaneCrowd-v0",
        n,
        step_alpha=lambda k: 0.05 / (30 * k),
        ego_speed=ego_speed,
        ego_reach=1.8,
    )


def test_the_reachable_split_gives_the_budget_to_the_pairs_the_ego_can_reach() -> None:
    beta, n = 0.05, 30
    cfg = RaltperConfig(risk_budget=beta)
    obs = _walkers((4.0, -1.1), (40.0, 1.1))  # one beside the ego's path, one far ahead
    cycle = _lane_tracks(cfg, 2, ego_speed=2.0).update(obs, n, 60)
    near, far_slot = cycle.slots
    assert near is not None and far_slot is not None
    # the near walker is out of reach for the first steps only (4 m away, the ego's corner
    # 1.8 m from its centre, 2 m/s): from step 10 (1 s) on its regions are its covariances at
    # the reachable κ; the far walker (40 m: not within 3 s) gets the small share on every
    # step, its regions larger than its covariances
    reach = near.covs[:, 0, 0] == cycle.covs[0, :, 0, 0]
    assert reach[10:].all() and not reach[0]
    assert np.all(far_slot.covs[:, 0, 0] > 1.5 * cycle.covs[1, :, 0, 0])
    # what the split gave: the pairs' allocations sum to β, the reachable α above β / 60
    kap_far = float(np.sqrt(far_slot.covs[0, 0, 0] / cycle.covs[1, 0, 0, 0])) * cycle.kappa
    alpha_far = float(norm.sf(kap_far))
    n_near = int(np.count_nonzero(reach))
    assert cycle.kappa == pytest.approx(kappa(cycle.step_alpha, "halfspace"))
    assert n_near * cycle.step_alpha + (2 * n - n_near) * alpha_far == pytest.approx(beta)
    assert cycle.step_alpha > 0.99 * beta / n_near
    # the same cycle with the uniform split (or no top speed): β / 60 for every pair
    for cfg_u, speed in (
        (RaltperConfig(risk_budget=beta, budget_split="uniform"), 2.0),
        (cfg, None),
    ):
        uni = _lane_tracks(cfg_u, 2, ego_speed=speed).update(obs, n, 60)
        assert uni.step_alpha == pytest.approx(beta / 60)
        np.testing.assert_allclose(uni.slots[1].covs, uni.covs[1])  # type: ignore[union-attr]


def test_the_half_space_bound_is_the_default_with_a_risk_budget_only() -> None:
    assert RaltperConfig().bound == "ellipse"  # the paper's per-step α
    assert RaltperConfig(risk_budget=0.05).bound == "halfspace"
    assert RaltperConfig(risk_budget=0.05, risk_bound="ellipse").bound == "ellipse"
    assert RaltperConfig(risk_bound="halfspace").bound == "halfspace"
