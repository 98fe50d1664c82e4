"""The hypotheses of :class:`planners.raltper.tracking.ObstacleTracks`.

Entering intent: a pedestrian standing just outside the drivable area (at the kerb) is
predicted to step in now, along the nearest face's inward normal at
``RaltperConfig.intent_speed``; anything else keeps the tracker's prediction.

The stop hypothesis: each observed pedestrian also as if it stopped walking now (its
progress along its direction of travel removed, its drift across kept, the current
covariance held), which the contingency is checked against besides the prediction.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the env ids)
from planners import RaltperConfig
from planners.prediction import ObstaclePrediction
from planners.raltper.tracking import ObstacleTracks, stop_hypothesis

DT = 0.1


def _tracks(config: RaltperConfig) -> ObstacleTracks:
    env = gym.make("RaltperCrossing-v0")
    env.reset(seed=0)
    scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
    env.close()
    return ObstacleTracks(config, scenario, DT, 1, "disk", 0.1, lambda n: 0.01)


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
    scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
    n_obs = int(np.count_nonzero(obs["obstacles_mask"]))
    assert n_obs >= 2
    for on in (True, False):
        cfg = RaltperConfig(stop_hypothesis=on)
        tracks = ObstacleTracks(
            cfg, scenario, DT, len(obs["obstacles_mask"]), "disk", 0.1, lambda n: 0.01
        )
        cycle = tracks.update(obs, 30, 60)
        assert len(cycle.stopped) == (n_obs if on else 0)
        for stop, (long, _) in zip(cycle.stopped, cycle.long, strict=False):
            assert stop.means.shape == long.means.shape == (60, 2)
            assert stop.d_min == long.d_min
    env.close()
