"""World ids: seeds share one exactly when they draw the same world."""

from __future__ import annotations

from raltper_eval.rollout import run_episode

LANE, OPEN = "RaltperLane-v0", "RaltperOpenArea-v0"


def test_worlds_tell_seeds_apart_only_when_they_differ() -> None:
    env = {"max_steps": 3}
    lane = {run_episode(LANE, "random", s, env, keep_trajectory=False)["world"] for s in range(3)}
    assert len(lane) == 3  # the pedestrian's noise differs per seed
    paper = {run_episode(OPEN, "random", s, env, keep_trajectory=False)["world"] for s in range(3)}
    assert len(paper) == 1  # the paper's static open area is one world whatever the seed
    a = run_episode(LANE, "random", 7, env, keep_trajectory=False)["world"]
    b = run_episode(LANE, "astar", 7, env, keep_trajectory=False)["world"]
    assert a == b  # the world does not depend on the policy
