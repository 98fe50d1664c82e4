"""RaltperOpenArea-v0 (:mod:`raltper_gym.envs.open_area`): the paper layout is one world on
every seed; ``start_jitter`` draws distinct ones."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from raltper_gym.geometry import distance


def test_default_paper_layout_is_the_same_episode_on_every_seed() -> None:
    env = gym.make("RaltperOpenArea-v0")
    a, _ = env.reset(seed=0)
    sa = env.unwrapped.scenario
    b, _ = env.reset(seed=1)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    np.testing.assert_array_equal(sa.start, [2.0, 2.0, np.pi / 4])
    assert "same episode" in (type(env.unwrapped).__doc__ or "")


@pytest.mark.parametrize("env_id", ["RaltperOpenArea-v0", "RaltperOpenAreaDynamic-v0"])
@pytest.mark.parametrize("layout", ["paper", "random"])
def test_start_jitter_draws_distinct_free_starts(env_id: str, layout: str) -> None:
    env = gym.make(env_id, config={"layout": layout, "start_jitter": [0.5, 0.3]})
    starts = []
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        sc = env.unwrapped.scenario
        starts.append(tuple(sc.start))
        np.testing.assert_allclose(obs["ego"], sc.start, rtol=1e-6)
        fp = sc.footprint.transformed(sc.start)
        assert all(sc.drivable.contains(p) for p in fp.vertices)
        assert min(distance(fp, o) for o in sc.static_obstacles) >= 0.1 - 1e-12
        assert not info["collision"]
    assert len(set(starts)) == 20
    env.reset(seed=3)
    np.testing.assert_array_equal(env.unwrapped.scenario.start, starts[3])


@pytest.mark.parametrize("jitter", [[-0.1, 0.0], [2.0, 0.0], [0.0, 4.0], [0.1]])
def test_bad_start_jitter(jitter: list[float]) -> None:
    with pytest.raises(ValueError, match="start_jitter"):
        gym.make("RaltperOpenArea-v0", config={"start_jitter": jitter})
