"""Hypothesis strategies for the shapes of :mod:`raltper_gym.geometry`, shared by its tests.

Import as ``from tests.raltper_gym.geometry.strategies import ...`` (pytest's importlib mode
makes ``tests`` a namespace package for the test modules).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from raltper_gym.geometry import Disk, Ellipse, Polygon, Shape, rotation

__all__ = [
    "PAIRS",
    "SETTINGS",
    "STRATEGY",
    "angle",
    "centers",
    "coord",
    "disks",
    "ellipses",
    "polygons",
    "poses",
]

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

# ---------------------------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------------------------

coord = st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)
centers = st.tuples(coord, coord)


@st.composite
def polygons(draw: st.DrawFn) -> Polygon:
    kind = draw(st.sampled_from(["hull", "ellipse_points", "regular", "rectangle"]))
    c = draw(centers)
    if kind == "hull":
        pts = np.array(
            draw(
                st.lists(
                    st.tuples(st.floats(-2.5, 2.5), st.floats(-2.5, 2.5)), min_size=3, max_size=10
                )
            )
        )
        try:
            hull = ConvexHull(pts)
        except Exception:  # qhull rejects (near-)degenerate input
            assume(False)
            raise
        assume(hull.volume > 0.05)
        return Polygon.from_vertices(pts[hull.vertices] + np.asarray(c))
    if kind == "ellipse_points":
        n = draw(st.integers(3, 9))
        t = np.sort(draw(st.lists(angle, min_size=n, max_size=n, unique=True)))
        gaps = np.diff(np.concatenate([t, t[:1] + 2 * np.pi]))
        assume(gaps.min() > 0.05 and gaps.max() < math.pi - 0.05)
        a = draw(st.floats(0.3, 3.0))
        b = draw(st.floats(0.3, 3.0))
        pts = np.stack([a * np.cos(t), b * np.sin(t)], axis=1) @ rotation(draw(angle)).T
        return Polygon.from_vertices(pts + np.asarray(c))
    if kind == "regular":
        return Polygon.regular(draw(st.integers(3, 12)), draw(st.floats(0.2, 3.0)), c, draw(angle))
    return Polygon.rectangle(draw(st.floats(0.2, 5.0)), draw(st.floats(0.2, 5.0)), c, draw(angle))


@st.composite
def disks(draw: st.DrawFn) -> Disk:
    return Disk(np.array(draw(centers)), draw(st.floats(0.05, 3.0)))


@st.composite
def ellipses(draw: st.DrawFn) -> Ellipse:
    a = draw(st.floats(0.05, 4.0))
    ratio = draw(st.floats(1.0, 30.0))
    return Ellipse.from_axes(draw(centers), (a, a / ratio), draw(angle))


STRATEGY: dict[str, st.SearchStrategy[Shape]] = {
    "polygon": polygons(),
    "disk": disks(),
    "ellipse": ellipses(),
}
PAIRS = [
    ("polygon", "polygon"),
    ("polygon", "disk"),
    ("polygon", "ellipse"),
    ("disk", "disk"),
    ("disk", "ellipse"),
    ("ellipse", "ellipse"),
]
poses = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-7, 7))
