"""The stress suite (RaltperLaneCrowd-v0, RaltperCrossing-v0, RaltperLaneErratic-v0,
RaltperOpenAreaDynamic-v0) and late detection (``detection_range``) on every env with
dynamic obstacles: API conformance, determinism, identical worlds, the documented
distributions and guarantees, masking, high noise, the range sensor.

The generic per-id tests (``test_envs.py``: check_env, SB3's check_env, FlattenObservation;
``test_ranges.py``: the same with the range sensor) run over every registered id, these
four included; here they run once more with late detection and the sensor on together.
"""

from __future__ import annotations

import itertools
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raltper_gym
from raltper_gym.envs.observation import RANGES
from raltper_gym.geometry import Disk, distance

STRESS = [
    "RaltperLaneCrowd-v0",
    "RaltperCrossing-v0",
    "RaltperLaneErratic-v0",
    "RaltperOpenAreaDynamic-v0",
]
#: the walker envs with dynamic obstacles (all take detection_range and the noise keys)
DYNAMIC = ["RaltperLane-v0", *STRESS]
SEEDS = range(50)


def _rollout(env_id: str, seed: int, actions: np.ndarray, **config: object) -> list[tuple]:
    env = gym.make(env_id, config=config or None)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            break
    env.close()
    return out


def _actions(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.0, 2.0, n), rng.uniform(-0.3, 0.3, n)]).astype(np.float32)


def _world(env_id: str, seed: int, steps: int = 300, **config: object) -> tuple:
    env = gym.make(env_id, config=config or None)
    env.reset(seed=seed)
    base = env.unwrapped
    true = np.array([base._world.true(k) for k in range(steps + 1)])  # (steps + 1, n, 2)
    return base.scenario, true


# ------------------------------------------------------------------------------- registration
@pytest.mark.parametrize("env_id", STRESS)
def test_registered_with_a_time_limit_and_one_module_each(env_id: str) -> None:
    spec = gym.spec(env_id)
    assert spec.max_episode_steps == 300 and env_id in raltper_gym.ENV_IDS
    module = str(spec.entry_point).split(":")[0]
    assert module.startswith("raltper_gym.envs.")
    others = [gym.spec(i).entry_point for i in STRESS if i != env_id]
    assert all(str(o).split(":")[0] != module for o in others)
    doc = gym.make(env_id).unwrapped.__doc__ or ""
    for section in (
        "Description",
        "Action Space",
        "Observation Space",
        "Rewards",
        "Starting State",
        "Episode End",
        "Uncertainty",
        "Info",
        "Arguments",
        "Version History",
    ):
        assert f"## {section}" in doc, section


@pytest.mark.parametrize("env_id", STRESS)
def test_check_env_with_detection_and_ranges(env_id: str) -> None:
    config = {"detection_range": 5.0, "observation": {"ranges": 8, "dynamic": True}}
    env = gym.make(env_id, config=config)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_env_checker.check_env(env.unwrapped, warn=True)
    flat = gym.wrappers.FlattenObservation(env)
    obs, _ = flat.reset(seed=0)
    assert flat.observation_space.contains(obs)


# ------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", STRESS)
def test_same_seed_same_rollout(env_id: str) -> None:
    actions = _actions(60, 3)
    a, b = _rollout(env_id, 7, actions), _rollout(env_id, 7, actions)
    assert len(a) == len(b) > 1
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b, strict=True):
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key])
        assert ra == rb
        np.testing.assert_array_equal(ia["true_obstacles"], ib["true_obstacles"])
        assert ia["clearance"] == ib["clearance"]


@pytest.mark.parametrize("env_id", STRESS)
def test_identical_worlds_whatever_the_actions(env_id: str) -> None:
    """One seed, two action sequences: same true obstacle motion, same measurement noise."""
    n = 40
    slow = np.tile(np.array([0.2, 0.0], dtype=np.float32), (n, 1))
    weave = np.column_stack([np.full(n, 1.0), 0.3 * np.sin(np.arange(n))]).astype(np.float32)
    a, b = _rollout(env_id, 11, slow), _rollout(env_id, 11, weave)
    steps = min(len(a), len(b))
    assert steps > 10
    for k in range(steps):
        ta, tb = a[k][2]["true_obstacles"], b[k][2]["true_obstacles"]
        np.testing.assert_array_equal(ta, tb)
        n_obs = ta.shape[0]
        noise_a = a[k][0]["obstacles"][:n_obs] - ta.astype(np.float32)
        noise_b = b[k][0]["obstacles"][:n_obs] - tb.astype(np.float32)
        np.testing.assert_array_equal(noise_a, noise_b)
    c = _rollout(env_id, 12, slow)
    assert not np.array_equal(a[5][2]["true_obstacles"], c[5][2]["true_obstacles"])


# ------------------------------------------------------------------------------- guarantees
def test_crowd_is_passable_over_50_seeds() -> None:
    """At every step each centre is in its lateral band (so 2.05 m stay free beside it) and
    within 2 m of its nominal progress, and two pedestrians on opposite sides are never
    closer along x than 8 m (the ego's 3 m plus 5 m to change sides)."""
    counts = []
    min_gap = math.inf
    for seed in SEEDS:
        sc, true = _world("RaltperLaneCrowd-v0", seed)
        counts.append(len(sc.pedestrians))
        for i, p in enumerate(sc.pedestrians):
            lo, hi = p.lateral_band
            assert lo <= true[:, i, 1].min() and true[:, i, 1].max() <= hi
            free = (lo - p.radius) + 1.5 if lo > 0 else 1.5 - (hi + p.radius)
            assert free >= 2.0 + 0.05 - 1e-9
            nominal = p.start[0] + p.speed * 0.1 * np.arange(true.shape[0])
            assert np.max(np.abs(true[:, i, 0] - nominal)) <= 2.0 + 1e-9
        for i, j in itertools.combinations(range(len(sc.pedestrians)), 2):
            if np.sign(sc.pedestrians[i].start[1]) != np.sign(sc.pedestrians[j].start[1]):
                gap = float(np.min(np.abs(true[:, i, 0] - true[:, j, 0])))
                min_gap = min(min_gap, gap)
    assert min_gap >= 8.0
    assert set(counts) == {2, 3}


def test_erratic_pedestrian_switches_but_keeps_the_lane_passable() -> None:
    progress = []
    for seed in SEEDS:
        env = gym.make("RaltperLaneErratic-v0")
        env.reset(seed=seed)
        world = env.unwrapped._world
        true = np.array([world.true(k)[0] for k in range(301)])
        modes = {int(world.mode(k)[0]) for k in range(301)}
        lo, hi = env.unwrapped.scenario.pedestrians[0].lateral_band
        assert (lo, hi) == pytest.approx((0.85, 1.5))
        assert true[:, 1].min() >= lo and true[:, 1].max() <= hi
        assert len(modes) >= 2  # it stops, turns or steps aside at least once in 30 s
        progress.append((true[-1, 0] - true[0, 0]) / 30.0)
    # mean progress is the stationary 0.56 v, not the nominal v = 1 m/s a CV tracker assumes
    assert np.mean(progress) == pytest.approx(0.56, abs=0.1)
    assert min(progress) < 0.4 and max(progress) > 0.7


def test_crossing_pedestrian_crosses_and_stays_observable() -> None:
    for seed in SEEDS:
        env = gym.make("RaltperCrossing-v0")
        obs, _ = env.reset(seed=seed)
        p = env.unwrapped.scenario.pedestrians[0]
        side = math.copysign(1.0, p.start[1])
        world = env.unwrapped._world
        true = np.array([world.true(k)[0] for k in range(301)])
        wait = round(p.start_time / 0.1)
        np.testing.assert_array_equal(true[: wait + 1], np.tile(p.start, (wait + 1, 1)))
        across = (wait + (2 * 2.0) / p.speed / 0.1) + 30  # walk 4 m, plus 3 s of slack
        if across <= 300:
            assert side * true[int(across), 1] < -2.0  # out beyond the other kerb
        inside = np.flatnonzero(np.abs(true[:, 1]) <= 1.5 + p.radius)
        assert inside.size and (inside[-1] - inside[0]) * 0.1 <= (3.0 + 2 * 0.3) / p.speed + 1.0
        for _ in range(30):
            obs, *_ = env.step(np.zeros(2, dtype=np.float32))
            assert env.observation_space.contains(obs)


def test_open_area_walkers_never_touch_a_static_obstacle() -> None:
    counts = []
    for seed in range(20):
        sc, true = _world("RaltperOpenAreaDynamic-v0", seed)
        counts.append(len(sc.pedestrians))
        for i, p in enumerate(sc.pedestrians):
            for pos in true[::5, i]:
                disk = Disk(pos, p.radius)
                assert min(distance(disk, o) for o in sc.static_obstacles) > 0.0
                assert sc.drivable.contains(pos)
    assert set(counts) <= {1, 2, 3} and len(set(counts)) >= 2


@pytest.mark.parametrize("env_id", STRESS)
def test_scenario_describes_the_dynamic_obstacles(env_id: str) -> None:
    config = {"process_noise_std": 0.07, "measurement_noise_std": 0.2}
    env = gym.make(env_id, config=config)
    obs, _ = env.reset(seed=2)
    peds = env.unwrapped.scenario.pedestrians
    assert 1 <= len(peds) <= obs["obstacles"].shape[0]
    for p in peds:
        assert p.radius == 0.3 and p.process_noise_std == 0.07
        assert p.measurement_noise_std == 0.2
        assert p.speed >= 0.0 and math.isfinite(p.lateral_reference)
        assert 0.0 <= p.lateral_reversion < 1.0
        np.testing.assert_allclose(
            p.velocity, p.speed * np.array([math.cos(p.heading), math.sin(p.heading)])
        )


# ------------------------------------------------------------------------------- detection
@pytest.mark.parametrize("env_id", DYNAMIC)
def test_detection_range_masks_until_in_range(env_id: str) -> None:
    """Mask 1 exactly on the steps an obstacle's true centre is within range; its slot then
    equals the unmasked env's; info is unchanged (true positions)."""
    reach = 3.0  # every env's obstacles start further away than this
    actions = _actions(120, 5)
    plain = _rollout(env_id, 4, actions)
    late = _rollout(env_id, 4, actions, detection_range=reach)
    assert len(plain) == len(late)
    hidden_any = False
    for (po, _, pi), (lo, _, li) in zip(plain, late, strict=True):
        true = li["true_obstacles"]
        np.testing.assert_array_equal(true, pi["true_obstacles"])
        assert li["clearance"] == pi["clearance"] and li["collision"] == pi["collision"]
        ego = lo["ego"].astype(float)
        n = true.shape[0]
        within = np.hypot(true[:, 0] - ego[0], true[:, 1] - ego[1]) <= reach
        np.testing.assert_array_equal(lo["obstacles_mask"][:n], within.astype(np.int8))
        np.testing.assert_array_equal(lo["obstacles"][:n][within], po["obstacles"][:n][within])
        assert np.all(lo["obstacles"][:n][~within] == 0.0)
        hidden_any |= bool((~within).any())
    assert hidden_any and not late[0][0]["obstacles_mask"].any()


def test_detection_in_and_out_of_range_on_the_lane() -> None:
    """The lane pedestrian starts 6 m ahead: with a 4 m range it is masked, detected as the
    ego closes in, and (range 7 m, ego reversing) lost again when it walks away."""
    env = gym.make("RaltperLane-v0", config={"detection_range": 4.0})
    obs, _ = env.reset(seed=0)
    masks = [int(obs["obstacles_mask"][0])]
    for _ in range(30):
        obs, _, term, _, _ = env.step(np.array([2.0, 0.0], dtype=np.float32))
        masks.append(int(obs["obstacles_mask"][0]))
        if term:
            break
    assert masks[0] == 0 and 1 in masks and masks.index(1) > 0
    env = gym.make("RaltperLane-v0", config={"detection_range": 7.0})
    obs, _ = env.reset(seed=0)
    masks = [int(obs["obstacles_mask"][0])]
    for _ in range(40):
        obs, *_ = env.step(np.array([-0.5, 0.0], dtype=np.float32))
        masks.append(int(obs["obstacles_mask"][0]))
    assert masks[0] == 1 and masks[-1] == 0
    assert np.all(np.diff(masks) <= 0)  # once out of range it stays out (walking away)


def test_detection_range_on_the_highway() -> None:
    pytest.importorskip("highway_env")
    a = gym.make("RaltperHighway-v0", config={"detection_range": 30.0})
    b = gym.make("RaltperHighway-v0", config={"perception_distance": 30.0})
    oa, ia = a.reset(seed=1)
    ob, _ = b.reset(seed=1)
    for _ in range(10):
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key])
        ego = a.unwrapped.ego_state()
        mask = oa["obstacles_mask"].astype(bool)
        true = ia["true_obstacles"][mask]
        assert np.all(np.hypot(*(true - ego[:2]).T) <= 30.0)
        act = np.zeros(2, dtype=np.float32)
        oa, _, _, _, ia = a.step(act)
        ob, *_ = b.step(act)
    default = gym.make("RaltperHighway-v0").unwrapped.config
    assert default["detection_range"] is None
    with pytest.raises(ValueError, match="detection_range"):
        gym.make("RaltperHighway-v0", config={"detection_range": 0.0})


@pytest.mark.parametrize("env_id", DYNAMIC)
def test_bad_detection_range(env_id: str) -> None:
    with pytest.raises(ValueError, match="detection_range"):
        gym.make(env_id, config={"detection_range": -1.0})
    with pytest.raises(TypeError, match=r"detection_range'\] must be None or a number"):
        gym.make(env_id, config={"detection_range": "near"})


# ------------------------------------------------------------------------------- noise, sensor
@pytest.mark.parametrize("env_id", STRESS)
def test_high_noise_levels_are_accepted(env_id: str) -> None:
    config = {
        "measurement_noise_std": 0.25,
        "process_noise_std": 0.1,
        "observation": {"ranges": 8, "dynamic": True},
    }
    env = gym.make(env_id, config=config)
    obs, info = env.reset(seed=0)
    errors = []
    for a in _actions(60, 1):
        assert env.observation_space.contains(obs)
        mask = obs["obstacles_mask"].astype(bool)[: info["true_obstacles"].shape[0]]
        errors.append(obs["obstacles"][: mask.size][mask] - info["true_obstacles"][mask])
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    err = np.concatenate(errors)
    assert err.size and np.std(err) == pytest.approx(0.25, rel=0.35)


@pytest.mark.parametrize("env_id", STRESS)
def test_dynamic_rays_see_the_observed_pedestrians(env_id: str) -> None:
    actions = _actions(40, 2)
    static = _rollout(env_id, 6, actions, observation={"ranges": 36})
    dynamic = _rollout(env_id, 6, actions, observation={"ranges": 36, "dynamic": True})
    closer = False
    for (so, _, _), (do, _, _) in zip(static, dynamic, strict=True):
        assert np.all(do[RANGES] <= so[RANGES] + 1e-6)
        closer |= bool(np.any(do[RANGES] < so[RANGES] - 1e-3))
    assert closer


@pytest.mark.parametrize("env_id", ["RaltperLaneCrowd-v0", "RaltperOpenAreaDynamic-v0"])
def test_vector_envs_with_different_walker_counts(env_id: str) -> None:
    """``info["true_obstacles"]`` has ``max_obstacles`` rows, inf past the episode's walkers:
    Gymnasium's vector envs merge info arrays by shape, and crashed ("could not broadcast")
    when two sub-envs drew different walker counts."""
    counts = {}
    for seed in range(12):
        _, info = gym.make(env_id).reset(seed=seed)
        true = info["true_obstacles"]
        assert true.shape == (3, 2)
        counts[seed] = int(np.all(np.isfinite(true), axis=1).sum())
        assert np.all(np.isposinf(true[counts[seed] :]))  # the walkers first, then the padding
    seeds = [*[s for s in counts if counts[s] != counts[0]][:1], 0]
    assert len(seeds) == 2, counts  # two worlds with different counts
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync")
    _, info = venv.reset(seed=seeds)
    assert info["true_obstacles"].shape == (2, 3, 2)
    for _ in range(3):
        _, _, _, _, info = venv.step(np.zeros((2, 2), dtype=np.float32))
    finite = np.all(np.isfinite(info["true_obstacles"]), axis=2).sum(axis=1)
    assert finite.tolist() == [counts[s] for s in seeds]
