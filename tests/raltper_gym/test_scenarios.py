"""The scenario builders (the static maps of the episodes)."""

from __future__ import annotations

import math

import pytest

from raltper_gym.scenarios import PAPER_GAP_M, narrowest_gap, open_area_paper


def test_paper_layout_gap() -> None:
    sc = open_area_paper()
    assert narrowest_gap(sc.static_obstacles) == pytest.approx(PAPER_GAP_M, abs=0.1)
    assert len(sc.static_obstacles) == 4
    # the ego fits the gap (width 2 m < 2.6 m), its enclosing disk does not (3.61 m)
    assert 2.0 < PAPER_GAP_M < math.sqrt(13)
