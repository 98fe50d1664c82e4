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


def test_world_id_does_not_depend_on_when_the_episode_ends() -> None:
    # random leaves the paper's static open area after 10 steps on seed 1, 12 on seed 3 and
    # 139 on seed 0; astar drives 83 steps: one world all the same. The id hashed only the
    # steps the episode reached, so an episode shorter than WORLD_STEPS got an id of its own
    # and the summary counted 3 worlds in the one static world (its intervals then too narrow).
    rows = [run_episode(OPEN, "random", s, None, keep_trajectory=False) for s in (0, 1, 3)]
    assert [r["steps"] for r in rows][1:] == [10, 12]
    astar = run_episode(OPEN, "astar", 0, {"max_steps": 30}, keep_trajectory=False)
    assert {r["world"] for r in rows} == {astar["world"]}
    # on the lane, random leaves the road after 17 steps on seed 15: the same world as astar's
    short = run_episode(LANE, "random", 15, None, keep_trajectory=False)
    assert short["steps"] < 20
    long = run_episode(LANE, "astar", 15, {"max_steps": 40}, keep_trajectory=False)
    assert short["world"] == long["world"]
