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
    # each centre within a quarter width of its lane's middle (as a CommonRoad corridor's
    # measured centres are kept): increasing, on the road
    shifts = [draw(st.floats(-0.25 * width, 0.25 * width)) for _ in range(lanes)]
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


@settings(max_examples=200)
@given(roads(), st.floats(-1.0, 20.0))
def test_lane_of_is_the_nearest_centre(road: Road, y: float) -> None:
    """Independent oracle: with lane lines midway between centres, a position's lane is
    the one whose centre is nearest (ties at a line go to the left lane)."""
    centres = np.array([road.lane_center(i) for i in range(road.lanes)])
    dist = np.abs(centres - y)
    nearest = int(np.flatnonzero(dist <= dist.min() + 1e-12)[-1])
    assert int(road.lane_of(np.array(y))) == nearest


def _rows(obstacle: Obstacle) -> np.ndarray:
    """The station rows of the timed potential (1: pulled back to the start offset) for a
    lane change from lane 0 to lane 1 of a 3-lane road with ``obstacle``."""
    from ohmdrive.planning.network import _lateral_rows, _offsets, _stations
    from ohmdrive.planning.road import inflate

    road = Road(lanes=3, lane_width=3.5, length=120.0)
    cfg = PlannerConfig(start_y=1.75, target_lane=1, station_step=2.0, lateral_step=0.5)
    stations, _ = _stations(road.length, cfg.station_step, cfg.lateral_step)
    offsets = _offsets(road.width, EGO.width, cfg.lateral_step)
    start = int(np.abs(offsets - cfg.start_y).argmin())
    _, rows = _lateral_rows(stations, offsets, start, road, inflate([obstacle], EGO), cfg,
                            EGO)
    return rows


def test_the_timed_potential_waits_only_for_an_obstacle_in_the_target_lane() -> None:
    """A box in lane 2 whose inflated extent (its half width + the ego's + the margin)
    reaches into lane 1 does not hold the lane change back; one whose own extent overlaps
    lane 1 by 1 cm does, from a lane change's length before it."""
    grow = 0.5 * EGO.width + EGO.margin  # 1.2 m
    beside = Obstacle(60.0, 7.0 + 0.9 + 0.01, 4.5, 1.8)  # right side 1 cm left of the line
    assert beside.y - 0.9 - grow < 7.0 - 0.5 * (3.5 - EGO.width)  # inflated: in lane 1's band
    assert not _rows(beside).any()
    inside = Obstacle(60.0, 7.0 + 0.9 - 0.01, 4.5, 1.8)  # 1 cm into lane 1
    rows = _rows(inside)
    assert rows.any() and rows[-1] == 0  # held back before it, released past it
