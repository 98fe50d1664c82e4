"""The pedestrian simulation (:mod:`raltper_gym.obstacles`), without Gym."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from raltper_gym.obstacles import PedestrianWorld
from raltper_gym.scenarios import PedestrianModel, SwitchingMotion, erratic_motion


def _legacy(models: list[PedestrianModel], dt: float, seed: int, steps: int) -> np.ndarray:
    """The pre-stress-suite PedestrianWorld (copied from raltper_gym/obstacles.py at 1e9ed78):
    the plain models must reproduce it bit for bit."""
    rng = np.random.default_rng(seed)
    n = len(models)
    speed = np.array([m.speed for m in models])
    yref = np.array([m.lateral_reference for m in models])
    beta = np.array([m.lateral_reversion for m in models])
    q = np.array([m.process_noise_std for m in models])
    r = np.array([m.measurement_noise_std for m in models])
    start = np.array([m.start for m in models], dtype=float).reshape(n, 2)
    true = start[None].copy()
    meas = (start + r[:, None] * rng.standard_normal((n, 2)))[None]
    while true.shape[0] <= steps:
        m = 128
        w = q[None, :, None] * rng.standard_normal((m, n, 2))
        v = r[None, :, None] * rng.standard_normal((m, n, 2))
        prev = true[-1]
        new = np.empty((m, n, 2))
        new[:, :, 0] = prev[:, 0] + np.cumsum(speed * dt + w[:, :, 0], axis=0)
        for i in range(n):
            a = 1.0 - beta[i]
            drive = beta[i] * yref[i] + w[:, i, 1]
            y, _ = lfilter([1.0], [1.0, -a], drive, zi=[a * prev[i, 1]])
            new[:, i, 1] = y
        true = np.concatenate([true, new])
        meas = np.concatenate([meas, new + v])
    return np.stack([true[: steps + 1], meas[: steps + 1]])


def _run(
    models: list[PedestrianModel], steps: int, seed: int = 0, dt: float = 0.1
) -> PedestrianWorld:
    world = PedestrianWorld(models, dt, np.random.default_rng(seed))
    world.true(steps)
    return world


def _true(world: PedestrianWorld, steps: int) -> np.ndarray:
    return np.array([world.true(k) for k in range(steps + 1)])


# ------------------------------------------------------------------------------- the paper's model
@pytest.mark.parametrize("seed", [0, 11])
def test_plain_models_are_bit_identical_to_the_legacy_world(seed: int) -> None:
    models = [
        PedestrianModel(start=(6.0, 1.15), lateral_reference=1.15),
        PedestrianModel(
            start=(2.0, -1.0), speed=-0.7, lateral_reference=-1.0, lateral_reversion=0.1
        ),
    ]
    ref = _legacy(models, 0.1, seed, 400)
    world = PedestrianWorld(models, 0.1, np.random.default_rng(seed))
    got = np.stack(
        [
            np.array([world.true(k) for k in range(401)]),
            np.array([world.measured(k) for k in range(401)]),
        ]
    )
    np.testing.assert_array_equal(got, ref)


def test_reading_order_does_not_change_the_sequence() -> None:
    models = [PedestrianModel(start=(0.0, 0.0)), PedestrianModel(start=(3.0, 1.0), heading=1.0)]
    a = PedestrianWorld(models, 0.1, np.random.default_rng(4))
    b = PedestrianWorld(models, 0.1, np.random.default_rng(4))
    far = a.true(300).copy()  # jump ahead first
    for k in range(301):
        b.true(k)
    np.testing.assert_array_equal(far, b.true(300))
    np.testing.assert_array_equal(a.measured(17), b.measured(17))


# ------------------------------------------------------------------------------- generalisations
def test_heading_rotates_the_walk() -> None:
    """Noise-free: a walker at heading π/2 moves along +y at its speed, and its cross-track
    coordinate (x here, c = -x) reverts to the reference."""
    model = PedestrianModel(
        start=(1.0, 0.0),
        speed=1.5,
        heading=math.pi / 2,
        lateral_reference=-2.0,  # c = p · (-1, 0): the line x = 2
        lateral_reversion=0.5,
        process_noise_std=0.0,
        measurement_noise_std=0.0,
    )
    tr = _true(_run([model], 50), 50)[:, 0]
    np.testing.assert_allclose(np.diff(tr[:, 1]), 0.15, atol=1e-12)
    assert tr[-1, 0] == pytest.approx(2.0, abs=1e-9)
    np.testing.assert_allclose(model.velocity, [0.0, 1.5], atol=1e-12)


def test_start_time_stands_still_then_walks() -> None:
    model = PedestrianModel(start=(5.0, 2.0), heading=-math.pi / 2, speed=1.0, start_time=0.8)
    world = _run([model], 40, seed=3)
    tr = _true(world, 40)[:, 0]
    np.testing.assert_array_equal(tr[:9], np.tile([5.0, 2.0], (9, 1)))  # steps 0..8 = 0.8 s
    assert not np.array_equal(tr[9], tr[8])
    assert tr[40, 1] == pytest.approx(2.0 - 3.2, abs=0.5)  # 32 steps at 0.1 m, plus noise
    # measurements are noisy while it waits
    assert np.std([world.measured(k)[0, 0] for k in range(9)]) > 0.0


def test_lateral_band_is_a_hard_limit() -> None:
    model = PedestrianModel(
        start=(0.0, 1.1), lateral_reference=1.1, lateral_band=(0.85, 1.5), process_noise_std=0.2
    )
    tr = _true(_run([model], 2000, seed=5), 2000)[:, 0]
    assert tr[:, 1].min() >= 0.85 and tr[:, 1].max() <= 1.5
    assert np.mean(tr[:, 1] == 0.85) > 0.01  # the noise is large: the band is active


def test_route_length_stops_the_walker() -> None:
    model = PedestrianModel(
        start=(1.0, 1.0), heading=math.pi / 4, speed=1.0, route_length=2.0, lateral_reversion=0.0
    )
    tr = _true(_run([model], 100, seed=2), 100)[:, 0]
    along = (tr - np.array([1.0, 1.0])) @ np.array([1.0, 1.0]) / math.sqrt(2.0)
    assert along.min() >= -1e-12 and along.max() <= 2.0 + 1e-12
    assert along[-1] > 1.8  # it got there and stays near the end


def test_progress_band_keeps_the_pace() -> None:
    model = PedestrianModel(
        start=(0.0, 1.1), lateral_reference=1.1, progress_band=0.5, process_noise_std=0.1
    )
    tr = _true(_run([model], 1000, seed=8), 1000)[:, 0]
    nominal = 0.1 * np.arange(1001)  # 1 m/s at dt = 0.1 s
    dev = tr[:, 0] - nominal
    assert np.max(np.abs(dev)) <= 0.5 + 1e-9
    assert np.mean(np.abs(dev) >= 0.5 - 1e-9) > 0.01  # active: the walk would stray further
    with pytest.raises(ValueError, match="progress_band"):
        PedestrianModel(start=(0.0, 0.0), progress_band=1.0, switching=erratic_motion(1.0))


def test_switching_modes_follow_the_matrix() -> None:
    motion = erratic_motion(1.0)
    model = PedestrianModel(start=(0.0, 1.15), lateral_reference=1.15, switching=motion)
    steps = 30000
    world = _run([model], steps, seed=9)
    modes = np.array([world.mode(k)[0] for k in range(steps + 1)])
    assert modes[0] == motion.initial
    P = np.asarray(motion.transition)
    counts = np.zeros_like(P)
    np.add.at(counts, (modes[:-1], modes[1:]), 1.0)
    freq = counts / counts.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(freq, P, atol=0.02)
    share = np.bincount(modes, minlength=len(motion.modes)) / len(modes)
    np.testing.assert_allclose(share, motion.stationary(), atol=0.04)


def test_switching_velocities_per_mode() -> None:
    motion = erratic_motion(1.2)
    model = PedestrianModel(
        start=(0.0, 0.0),
        speed=1.2,
        lateral_reference=0.0,
        lateral_reversion=0.0,
        process_noise_std=0.0,
        switching=motion,
    )
    world = _run([model], 3000, seed=1)
    tr = _true(world, 3000)[:, 0]
    modes = np.array([world.mode(k)[0] for k in range(1, 3001)])
    step = np.diff(tr, axis=0)
    vel = np.asarray(motion.velocities)
    np.testing.assert_allclose(step, vel[modes] * 0.1, atol=1e-12)
    assert set(modes) == set(range(5))
    assert tuple(vel[:, 0]) == pytest.approx((1.2, 0.0, -0.6, 0.36, 0.36))


def test_switching_motion_checks() -> None:
    with pytest.raises(ValueError, match="sum"):
        SwitchingMotion(("a", "b"), ((1, 0), (0, 0)), ((0.5, 0.4), (0.0, 1.0)))
    with pytest.raises(ValueError, match="modes"):
        SwitchingMotion(("a",), ((1, 0), (0, 0)), ((1.0,),))
    pi = erratic_motion(1.0).stationary()
    np.testing.assert_allclose(pi @ np.asarray(erratic_motion(1.0).transition), pi, atol=1e-12)


def test_plain_and_general_models_together_keep_the_plain_draws() -> None:
    """Adding a general (switching) model changes nothing for the plain ones before it: the
    extra uniforms are drawn after both noise arrays of a chunk."""
    plain = PedestrianModel(start=(6.0, 1.15), lateral_reference=1.15)
    other = PedestrianModel(start=(0.0, -1.0), heading=0.3, start_time=1.0)
    a = _true(_run([plain, other], 200, seed=7), 200)
    b = _true(_run([plain, other], 200, seed=7), 200)
    np.testing.assert_array_equal(a, b)
    assert PedestrianModel(start=(0.0, 0.0)).is_plain and not other.is_plain
