"""The baselines: RandomPolicy's seeding, PathFollowerPolicy's settings."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import raltper_gym  # noqa: F401
from planners import make_policy
from planners.baselines import PathFollowerConfig, PathFollowerPolicy, RandomPolicy


def test_random_policies_on_one_env_keep_their_own_seeds() -> None:
    """Each RandomPolicy draws from its own copy of the action space: building another on
    the same env (with another seed) re-seeded the first's draws, and the env's own
    ``action_space.sample()`` was drawn from the policy's stream."""
    env = gym.make("RaltperLane-v0")
    obs, _ = env.reset(seed=0)
    alone = make_policy("random", env, seed=0).predict(obs)[0]
    first = make_policy("random", env, seed=0)
    make_policy("random", env, seed=1)  # another policy on the same env
    env.action_space.seed(5)
    env.action_space.sample()  # the caller's own draws
    np.testing.assert_array_equal(first.predict(obs)[0], alone)
    assert first.action_space is not env.action_space
    first.reset()
    np.testing.assert_array_equal(first.predict(obs)[0], alone)


@pytest.mark.parametrize(
    ("seed", "error"), [(1.5, TypeError), ("0", TypeError), (True, TypeError), (-1, ValueError)]
)
def test_random_policy_seed_is_checked(seed: Any, error: type[Exception]) -> None:
    env = gym.make("RaltperLane-v0")
    with pytest.raises(error, match="RandomPolicy seed must be"):
        RandomPolicy.from_env(env, seed=seed)
    assert RandomPolicy.from_env(env, seed=np.int64(3)).seed == 3
    assert RandomPolicy.from_env(env, seed=None).seed is None


@pytest.mark.parametrize(
    ("kwargs", "error", "names"),
    [
        ({"speed": -1.0}, ValueError, r"PathFollowerConfig\.speed must be > 0"),
        ({"lookahead": 0.0}, ValueError, r"PathFollowerConfig\.lookahead must be > 0"),
        ({"lookahead": math.nan}, ValueError, r"PathFollowerConfig\.lookahead must be finite"),
        ({"speed": "1"}, TypeError, r"PathFollowerConfig\.speed must be a number"),
        ({"astar": {"max_expansions": 5}}, TypeError, r"PathFollowerConfig\.astar must be a"),
    ],
)
def test_path_follower_config_is_checked(
    kwargs: dict[str, Any], error: type[Exception], names: str
) -> None:
    """A negative speed had driven the path backwards, a NaN look-ahead was accepted and a
    string speed failed inside the pursuit."""
    with pytest.raises(error, match=names):
        PathFollowerConfig(**kwargs)


def test_path_follower_takes_a_dict_of_settings() -> None:
    env = gym.make("RaltperLane-v0")
    obs, _ = env.reset(seed=0)
    policy = PathFollowerPolicy.from_env(env, {"speed": 1.0, "astar": {"max_expansions": 50}})
    assert policy.config.speed == 1.0 and policy.config.astar.max_expansions == 50
    assert policy.predict(obs)[0][0] == pytest.approx(1.0)
    with pytest.raises(TypeError, match="PathFollowerConfig, a dict of its fields or None"):
        PathFollowerPolicy.from_env(env, 3)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", [3, None, ["raltper"]])
def test_make_policy_refuses_a_name_that_is_not_a_string(name: Any) -> None:
    """(an int or None raised AttributeError "'int' object has no attribute 'startswith'",
    a list "unhashable type")"""
    env = gym.make("RaltperLane-v0")
    with pytest.raises(TypeError, match="policy name must be a string"):
        make_policy(name, env)


def test_the_path_follower_searches_with_the_env_presets_settings() -> None:
    """``astar`` sees RALTPER's resolved path search and planning model: on the parking lot
    the preset's turning radius (about 6 m; the defaults' 2 m gave paths the car cannot
    drive), reverse gear and margin, and highway-env's centre bicycle; the user's fields
    still win, key by key."""
    pytest.importorskip("highway_env")
    from planners.presets import CentreBicycle, preset

    env = gym.make("RaltperParking-v0")
    settings = preset("parking").settings["astar"]
    policy = make_policy("astar", env)
    assert isinstance(policy, PathFollowerPolicy)
    astar = policy.config.astar
    assert astar.min_turn_radius == pytest.approx(settings["min_turn_radius"])
    assert astar.allow_reverse is True and astar.collision_margin == settings["collision_margin"]
    assert isinstance(policy.model, CentreBicycle)
    mine = PathFollowerPolicy.from_env(env, {"speed": 1.0, "astar": {"collision_margin": 0.5}})
    assert mine.config.speed == 1.0 and mine.config.astar.collision_margin == 0.5
    assert mine.config.astar.min_turn_radius == pytest.approx(settings["min_turn_radius"])
    lane = make_policy("astar", gym.make("RaltperLane-v0"))  # the paper preset sets none
    assert isinstance(lane, PathFollowerPolicy) and lane.config == PathFollowerConfig()


def test_pursuit_steers_the_centre_bicycle_onto_the_arc() -> None:
    """For highway-env's centre bicycle the steering that drives an arc of curvature κ
    solves ``2 sin β / L = κ`` with ``tan δ = 2 tan β``, not the rear axle's ``tan δ = L κ``."""
    pytest.importorskip("highway_env")
    env = gym.make("RaltperParking-v0")
    policy = make_policy("astar", env)
    assert isinstance(policy, PathFollowerPolicy)
    radius, wheelbase = 8.0, policy.model.wheelbase
    # a forward arc to the left through the ego at the origin, heading +x, at 1 m/s
    s = np.linspace(0.0, 3.0, 61) / radius
    path = np.column_stack((radius * np.sin(s), radius * (1 - np.cos(s)), s, np.ones_like(s)))
    policy._paths[0], policy._index[0] = path, 0
    _, delta = policy._pursuit(0, np.array([0.0, 0.0, 0.0, 1.0]))
    beta = math.atan(math.tan(delta) / 2.0)
    chord = float(np.hypot(*path[np.argmax(np.hypot(path[:, 0], path[:, 1]) >= 1.5), :2]))
    alpha = math.asin(chord / (2 * radius))  # the look-ahead point's bearing on the arc
    assert 2 * math.sin(beta) / wheelbase == pytest.approx(2 * math.sin(alpha) / chord, rel=1e-6)
