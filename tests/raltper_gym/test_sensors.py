"""The range sensor (:mod:`raltper_gym.sensors`), without Gym: readings against hand-computed
distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from raltper_gym.geometry import Disk, Ellipse, Polygon
from raltper_gym.sensors import RangeSensor

LANE = Polygon.rectangle(45.0, 3.0, center=(17.5, 0.0))  # x in [-5, 40], |y| <= 1.5


def test_angles_are_evenly_spaced_in_the_sensor_frame() -> None:
    s = RangeSensor(8, 10.0, LANE)
    np.testing.assert_allclose(s.angles, np.arange(8) * math.pi / 4)
    d = s.directions(math.pi / 2)  # ray 0 along the heading, ray 2 to its left
    np.testing.assert_allclose(d[0], [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(d[2], [-1.0, 0.0], atol=1e-15)


def test_walls_of_a_lane() -> None:
    s = RangeSensor(8, 50.0, LANE)
    r = s.measure((0.0, 0.0, 0.0))
    diag = 1.5 * math.sqrt(2.0)
    np.testing.assert_allclose(r, [40.0, diag, 1.5, diag, 5.0, diag, 1.5, diag], rtol=1e-12)
    # max_range clips; a lateral offset shortens one side
    r10 = RangeSensor(4, 10.0, LANE).measure((2.0, 0.5, 0.0))
    np.testing.assert_allclose(r10, [10.0, 1.0, 7.0, 2.0], rtol=1e-12)
    # heading π: ray 0 now looks back at the start wall
    assert RangeSensor(4, 50.0, LANE).measure((2.0, 0.0, math.pi))[0] == pytest.approx(7.0)


def test_a_box_at_a_known_distance() -> None:
    box = Polygon.rectangle(2.0, 2.0, center=(6.0, 0.0))
    s = RangeSensor(4, 10.0, LANE, [box])
    np.testing.assert_allclose(s.measure((0.0, 0.0, 0.0)), [5.0, 1.5, 5.0, 1.5], rtol=1e-12)
    # at heading -π/2 ray 1 (+π/2 in the sensor frame) looks along +x, ray 3 along -x
    r = s.measure((0.0, 0.0, -math.pi / 2))
    np.testing.assert_allclose(r, [1.5, 5.0, 1.5, 5.0], rtol=1e-12)
    r = s.measure((0.0, 0.5, -math.pi / 2))
    np.testing.assert_allclose(r, [2.0, 5.0, 1.0, 5.0], rtol=1e-12)


def test_an_ellipse_and_a_disk() -> None:
    area = Polygon.rectangle(12.0, 12.0, center=(6.0, 6.0))
    ell = Ellipse.from_axes((6.0, 2.0), (1.2, 0.7), angle=math.pi / 2)  # 0.7 m along x
    disk = Disk(np.array([2.0, 6.0]), 0.5)
    s = RangeSensor(4, 20.0, area, [ell, disk])
    r = s.measure((2.0, 2.0, 0.0))
    assert r[0] == pytest.approx(6.0 - 0.7 - 2.0, rel=1e-12)  # the ellipse's x vertex
    assert r[1] == pytest.approx(6.0 - 0.5 - 2.0, rel=1e-12)  # the disk, straight up
    assert r[2] == pytest.approx(2.0) and r[3] == pytest.approx(2.0)  # the walls
    # a rotated ellipse on the diagonal: the ray meets it at its minor vertex
    diag = Ellipse.from_axes((6.0, 6.0), (1.5, 0.5), angle=-math.pi / 4)
    r = RangeSensor(1, 20.0, area, [diag]).measure((2.0, 2.0, math.pi / 4))
    assert r[0] == pytest.approx(4.0 * math.sqrt(2.0) - 0.5, rel=1e-12)


def test_dynamic_disks_and_boxes() -> None:
    s = RangeSensor(4, 10.0, LANE)
    disks = np.array([[4.0, 0.0, 0.3], [1.0, 1.2, 0.3]])
    r = s.measure((0.0, 0.0, 0.0), disks=disks)
    assert r[0] == pytest.approx(3.7) and r[1] == pytest.approx(1.5)  # (1, 1.2) is off the ray
    boxes = np.array([[0.0, 4.0, 0.0, 5.0, 2.0]])  # a car across the +y ray, 3 m away
    r = RangeSensor(4, 10.0).measure((0.0, 0.0, 0.0), boxes=boxes)
    np.testing.assert_allclose(r, [10.0, 3.0, 10.0, 10.0], rtol=1e-12)
    rotated = np.array([[5.0, 0.0, math.pi / 2, 4.0, 2.0]])  # 2 m deep along x
    assert RangeSensor(1, 10.0).measure((0.0, 0.0, 0.0), boxes=rotated)[0] == pytest.approx(4.0)


def test_inside_an_obstacle_or_outside_the_area_reads_zero() -> None:
    box = Polygon.rectangle(2.0, 2.0, center=(6.0, 0.0))
    s = RangeSensor(6, 10.0, LANE, [box, Disk(np.array([20.0, 0.0]), 1.0)])
    assert np.all(s.measure((6.5, 0.2, 1.0)) == 0.0)
    assert np.all(s.measure((20.2, 0.0, 0.0)) == 0.0)
    assert np.all(s.measure((0.0, 2.0, 0.0)) == 0.0)  # off the lane
    assert np.all(s.measure((0.0, 0.0, 0.0), boxes=np.array([[0.0, 0.0, 0.3, 1.0, 1.0]])) == 0)
    assert np.all(s.measure((0.0, 0.0, 0.0), disks=np.array([[0.1, 0.0, 0.3]])) == 0)


def test_readings_are_bounded_and_arguments_checked() -> None:
    rng = np.random.default_rng(0)
    s = RangeSensor(32, 7.5, LANE, [Polygon.regular(5, 1.0, center=(10.0, 0.5))])
    for _ in range(50):
        pose = (rng.uniform(-5, 40), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi))
        r = s.measure(pose)
        assert r.shape == (32,) and np.all((r >= 0.0) & (r <= 7.5))
    with pytest.raises(ValueError, match="n_rays"):
        RangeSensor(0, 10.0)
    with pytest.raises(ValueError, match="max_range"):
        RangeSensor(4, math.inf)
