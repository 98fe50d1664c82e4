"""Tests of the analytic paths of the Hybrid A* search (planners/hybrid_astar/curves.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.hybrid_astar import (
    PathPiece,
    dubins_path,
    dubins_paths,
    integrate_pieces,
    pieces_length,
    reeds_shepp_path,
    reeds_shepp_paths,
    sample_pieces,
)

# --- analytic paths ---------------------------------------------------------------------------

poses = st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0), st.floats(-math.pi, math.pi))


def _angle_err(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@settings(max_examples=300, deadline=None)
@given(start=poses, goal=poses, radius=st.floats(0.5, 5.0))
def test_reeds_shepp_endpoints_and_length(
    start: tuple[float, float, float], goal: tuple[float, float, float], radius: float
) -> None:
    pieces = reeds_shepp_path(start, goal, radius)
    end = integrate_pieces(start, pieces)
    np.testing.assert_allclose(end[:2], goal[:2], atol=1e-6)
    assert _angle_err(end[2], goal[2]) < 1e-6
    length = pieces_length(pieces)
    assert length >= math.hypot(goal[0] - start[0], goal[1] - start[1]) - 1e-9
    assert all(abs(p.curvature) in (0.0, pytest.approx(1.0 / radius)) for p in pieces)
    # reversible: the way back is as long; never longer than the forward-only optimum
    back = pieces_length(reeds_shepp_path(goal, start, radius))
    assert back == pytest.approx(length, rel=1e-6, abs=1e-6)
    assert length <= pieces_length(dubins_path(start, goal, radius)) + 1e-6


@settings(max_examples=300, deadline=None)
@given(start=poses, goal=poses, radius=st.floats(0.5, 5.0))
def test_dubins_endpoints_and_forward_only(
    start: tuple[float, float, float], goal: tuple[float, float, float], radius: float
) -> None:
    paths = dubins_paths(start, goal, radius)
    assert paths
    for pieces in paths:
        end = integrate_pieces(start, pieces)
        np.testing.assert_allclose(end[:2], goal[:2], atol=1e-6)
        assert _angle_err(end[2], goal[2]) < 1e-6
        assert all(p.length >= 0.0 for p in pieces)
    lengths = [pieces_length(p) for p in paths]
    assert np.all(np.diff(lengths) >= -1e-9)
    assert lengths[0] >= math.hypot(goal[0] - start[0], goal[1] - start[1]) - 1e-9


def test_straight_line_lengths_equal_distance() -> None:
    start, goal = (1.0, 2.0, 0.3), (1.0 + 5.0 * math.cos(0.3), 2.0 + 5.0 * math.sin(0.3), 0.3)
    for solve in (reeds_shepp_path, dubins_path):
        pieces = solve(start, goal, 2.0)
        assert pieces_length(pieces) == pytest.approx(5.0, abs=1e-9)
        assert len(pieces) == 1 and pieces[0].curvature == 0.0
    back = reeds_shepp_path((0.0, 0.0, 0.0), (-3.0, 0.0, 0.0), 2.0)  # straight back
    assert len(back) == 1 and back[0].curvature == 0.0
    assert back[0].length == pytest.approx(-3.0)


def test_known_reeds_shepp_lengths() -> None:
    # a half circle to the left
    assert pieces_length(reeds_shepp_path((0, 0, 0), (0, 2, math.pi), 1.0)) == pytest.approx(
        math.pi
    )
    # the RS paths come sorted and all reach the goal
    paths = reeds_shepp_paths((0, 0, 0), (1.0, 1.0, math.pi / 2), 1.0)
    lengths = [pieces_length(p) for p in paths]
    assert np.all(np.diff(lengths) >= -1e-9) and lengths[0] == pytest.approx(math.pi / 2)


def test_sample_pieces_spacing_and_cusps() -> None:
    pieces = [PathPiece(0.5, 1.05), PathPiece(0.0, 0.5), PathPiece(-0.5, -0.75)]
    path, dirs = sample_pieces((0.0, 0.0, 0.0), pieces, 0.1)
    np.testing.assert_allclose(path[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(path[-1], integrate_pieces((0, 0, 0), pieces), atol=1e-12)
    steps = np.hypot(*np.diff(path[:, :2], axis=0).T)
    assert steps.max() <= 0.1 + 1e-12 and steps.min() > 0.05
    cusp = integrate_pieces((0, 0, 0), pieces[:2])
    i = int(np.argmin(np.hypot(*(path[:, :2] - cusp[:2]).T)))
    np.testing.assert_allclose(path[i], cusp, atol=1e-12)
    assert np.all(dirs[:i] == 1) and np.all(dirs[i:] == -1)
