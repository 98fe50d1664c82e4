"""Properties of the distance queries far from the origin and under swapping the arguments
(probe f): translating both shapes by up to 1e6 m keeps the distance to within the
coordinates' rounding, and ``distance`` / ``intersects`` do not depend on the order."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from raltper_gym.geometry import Disk, Ellipse, Shape, distance, intersects
from tests.raltper_gym.geometry.strategies import PAIRS, SETTINGS, STRATEGY

offsets = st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6))


def _shift(s: Shape, dx: float, dy: float) -> Shape:
    if isinstance(s, Disk):
        return Disk((s.center[0] + dx, s.center[1] + dy), s.radius)
    if isinstance(s, Ellipse):
        return Ellipse((s.center[0] + dx, s.center[1] + dy), s.shape)
    return s.transformed((dx, dy, 0.0))


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data(), offset=offsets)
def test_far_translation_keeps_the_distance(
    ka: str, kb: str, data: st.DataObject, offset: tuple[float, float]
) -> None:
    a = data.draw(STRATEGY[ka], label="a")
    b = data.draw(STRATEGY[kb], label="b")
    d = distance(a, b)
    far = distance(_shift(a, *offset), _shift(b, *offset))
    # rounding of coordinates of size |offset|: a few ulp of 1e6 (~1e-10 m) per coordinate,
    # amplified near tangency by the solvers: 1e-6 m is far below any geometric meaning
    assert far == pytest.approx(d, abs=1e-6)
    assert far >= 0.0


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
@SETTINGS
@given(data=st.data())
def test_distance_and_intersects_are_symmetric(ka: str, kb: str, data: st.DataObject) -> None:
    a = data.draw(STRATEGY[ka], label="a")
    b = data.draw(STRATEGY[kb], label="b")
    d_ab, d_ba = distance(a, b), distance(b, a)
    assert d_ab == pytest.approx(d_ba, abs=1e-9)
    assert (d_ab == 0.0) == intersects(a, b)
    assert intersects(a, b) == intersects(b, a) or min(d_ab, d_ba) < 1e-12
