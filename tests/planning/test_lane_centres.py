"""Lanes at measured centres (``Road.centres``): lane lookup and plans that end on them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road
from ohmdrive.planning.drivable import plan_path

EGO = Ego(length=4.5, width=1.8, speed=15.0, margin=0.3)


@st.composite
def roads(draw: st.DrawFn) -> Road:
    lanes = draw(st.integers(1, 5))
    width = 3.5
    # each centre within 0.6 m of its lane's middle: increasing, on the road
    shifts = [draw(st.floats(-0.6, 0.6)) for _ in range(lanes)]
    return Road(lanes=lanes, lane_width=width, length=80.0,
                centres=tuple((i + 0.5) * width + d for i, d in enumerate(shifts)))


@given(roads())
def test_each_centre_lies_in_its_own_lane_between_its_lines(road: Road) -> None:
    lines = road.lane_lines()
    assert lines.size == road.lanes - 1
    for lane in range(road.lanes):
        lo, hi = road.lane_span(lane)
        c = road.lane_center(lane)
        assert lo < c < hi
        assert int(road.lane_of(np.array(c))) == lane
        if lane > 0:  # the line is midway between the neighbouring centres
            assert lo == pytest.approx(0.5 * (road.lane_center(lane - 1) + c), abs=1e-12)
            assert int(road.lane_of(np.array(lo))) == lane
            assert int(road.lane_of(np.array(np.nextafter(lo, -np.inf)))) == lane - 1
    assert int(road.lane_of(np.array(-1.0))) == 0
    assert int(road.lane_of(np.array(road.width + 1.0))) == road.lanes - 1


@given(st.integers(1, 6), st.floats(2.5, 4.5))
def test_without_centres_the_lanes_are_one_width_each(lanes: int, width: float) -> None:
    road = Road(lanes=lanes, lane_width=width, length=50.0)
    y = np.linspace(0.01, road.width - 0.01, 97)
    y = y[np.abs(y / width - np.rint(y / width)) > 1e-9]  # off the lines: no rounding ties
    np.testing.assert_array_equal(road.lane_of(y), np.clip(np.floor(y / width), 0, lanes - 1))
    np.testing.assert_allclose([road.lane_center(i) for i in range(lanes)],
                               (np.arange(lanes) + 0.5) * width, rtol=0, atol=1e-12)


@settings(deadline=None, max_examples=10)
@given(st.floats(-0.5, 0.5))
def test_a_lane_change_ends_on_the_target_lanes_measured_centre(shift: float) -> None:
    """The stopped car forces the change; the path's end is the measured centre, not the
    lane's middle (the offset 0.5 m here is more than US101's 0.37 m)."""
    road = Road(lanes=2, lane_width=3.5, length=120.0, centres=(1.75, 5.25 + shift))
    cfg = PlannerConfig(start_y=1.75, target_lane=1, station_step=2.0, lateral_step=3.5 / 12)
    planned = plan_path(road, [Obstacle(50.0, 1.75, 4.5, 1.8)], cfg, EGO)
    assert planned.path.y[-1] == pytest.approx(5.25 + shift, abs=0.02)
    assert planned.path.y[0] == pytest.approx(1.75, abs=1e-9)
