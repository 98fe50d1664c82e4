"""The entering-intent hypothesis of :class:`planners.raltper.tracking.ObstacleTracks`.

A pedestrian standing just outside the drivable area (at the kerb) is predicted to step in
now, along the nearest face's inward normal at ``RaltperConfig.intent_speed``; anything else
keeps the tracker's prediction.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401  (registers the env ids)
from planners import RaltperConfig
from planners.prediction import ObstaclePrediction
from planners.raltper.tracking import ObstacleTracks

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
