"""Property tests over random obstacle layouts (hypothesis), against independent oracles."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from planning_oracle import dijkstra_resistance, exhaustive_path_exists, polyline_clear

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan, smooth

EGO = Ego(length=4.5, width=1.8, speed=10.0, margin=0.2)
OFFSET = 0.0123  # keeps obstacle edges off lattice lines: no floating-point ties


@st.composite
def layouts(draw: st.DrawFn) -> tuple[Road, list[Obstacle], PlannerConfig]:
    lanes = draw(st.integers(2, 3))
    road = Road(lanes=lanes, lane_width=3.5, length=30.0)
    n = draw(st.integers(0, 4))
    obstacles = [
        Obstacle(
            x=draw(st.integers(40, 320)) / 10 + OFFSET,
            y=draw(st.integers(0, int(road.width * 10) - 1)) / 10 + OFFSET,
            length=draw(st.integers(10, 60)) / 10,
            width=draw(st.integers(8, 22)) / 10,
            vx=draw(st.sampled_from([0.0, 0.0, 3.0, -2.0])),
        )
        for _ in range(n)
    ]
    start_lane = draw(st.integers(0, lanes - 1))
    cfg = PlannerConfig(
        start_y=road.lane_center(start_lane),
        target_lane=draw(st.integers(0, lanes - 1)),
        station_step=1.5,
        lateral_step=0.5,
        method=draw(st.sampled_from(["current", "min-resistance"])),
    )
    return road, obstacles, cfg


def _plan_or_none(road: Road, obstacles: list[Obstacle], cfg: PlannerConfig):  # type: ignore[no-untyped-def]
    try:
        return plan(road, obstacles, cfg, EGO)
    except NoPathError:
        return None
    except ScenarioError:
        assume(False)  # start inside an obstacle: not a layout for these properties
        raise


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts())
def test_no_path_error_exactly_when_exhaustive_search_fails(layout) -> None:  # type: ignore[no-untyped-def]
    road, obstacles, cfg = layout
    result = _plan_or_none(road, obstacles, cfg)
    assert (result is not None) == exhaustive_path_exists(road, obstacles, cfg, EGO)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts())
def test_returned_paths_are_collision_free_and_end_at_the_goal(layout) -> None:  # type: ignore[no-untyped-def]
    road, obstacles, cfg = layout
    p = _plan_or_none(road, obstacles, cfg)
    assume(p is not None)
    assert p is not None
    assert polyline_clear(p.x, p.y, obstacles, EGO)
    centre = road.lane_center(cfg.target_lane)
    assert abs(p.y[-1] - centre) <= 0.5 * (road.lane_width - EGO.width) + 1e-9
    assert np.all(np.abs(np.diff(p.y)) <= cfg.lateral_step + 1e-12)
    for method in ("g2", "paper"):
        try:
            path = smooth(p, method, road, obstacles, EGO)  # type: ignore[arg-type]
        except NoPathError:
            continue  # documented: no extension clears; never a colliding path
        assert polyline_clear(path.x, path.y, obstacles, EGO)
        assert path.y[-1] == p.y[-1]


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts())
def test_min_resistance_is_dijkstra_and_never_above_max_current(layout) -> None:  # type: ignore[no-untyped-def]
    road, obstacles, cfg = layout
    q = _plan_or_none(
        road, obstacles, PlannerConfig(**{**cfg.__dict__, "method": "min-resistance"})
    )
    assume(q is not None)
    assert q is not None
    assert q.resistance == __import__("pytest").approx(dijkstra_resistance(q), rel=1e-9)
    p = plan(road, obstacles, PlannerConfig(**{**cfg.__dict__, "method": "current"}), EGO)
    assert p.resistance >= q.resistance * (1 - 1e-12)
    assert abs(p.y[-1] - road.lane_center(cfg.target_lane)) <= 0.85 + 1e-9


CAP = 0.02  # default max_curvature [1/m]


@st.composite
def long_layouts(draw: st.DrawFn) -> tuple[Road, list[Obstacle], PlannerConfig]:
    """100 m roads: long enough for lane changes within the curvature bound."""
    lanes = draw(st.integers(2, 3))
    road = Road(lanes=lanes, lane_width=3.5, length=100.0)
    obstacles = [
        Obstacle(
            x=draw(st.integers(100, 950)) / 10 + OFFSET,
            y=road.lane_center(draw(st.integers(0, lanes - 1))) + draw(st.integers(-5, 5)) / 10,
            length=draw(st.integers(30, 60)) / 10,
            width=draw(st.integers(15, 20)) / 10,
            vx=draw(st.sampled_from([0.0, 0.0, 3.0])),
        )
        for _ in range(draw(st.integers(0, 3)))
    ]
    cfg = PlannerConfig(
        start_y=road.lane_center(draw(st.integers(0, lanes - 1))),
        target_lane=draw(st.integers(0, lanes - 1)),
        station_step=draw(st.sampled_from([1.0, 2.0])),
        lateral_step=draw(st.sampled_from([0.25, 0.5])),
        method=draw(st.sampled_from(["current", "min-resistance"])),
    )
    return road, obstacles, cfg


def _near_obstacle(a: float, b: float, obstacles: list[Obstacle], reach: float) -> bool:
    from ohmdrive.planning.road import inflate

    boxes = inflate(obstacles, EGO)
    spans = [boxes.x_interval(i) for i in range(boxes.count)]
    return any(s is not None and s[0] <= b + reach and s[1] >= a - reach for s in spans)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(long_layouts())
def test_smoothed_paths_are_clear_and_within_the_curvature_bound_where_room(layout) -> None:  # type: ignore[no-untyped-def]
    """Collision-free; every transition has peak |y''| <= the cap unless the free stretch
    between its neighbours is shorter than the minimum length or an obstacle is within one
    minimum length of it (there the collision rule may have to shorten it)."""
    from ohmdrive.planning.smoothing import min_transition_length

    road, obstacles, cfg = layout
    p = _plan_or_none(road, obstacles, cfg)
    assume(p is not None)
    assert p is not None
    for method in ("g2", "paper"):
        try:
            path = smooth(p, method, road, obstacles, EGO)  # type: ignore[arg-type]
        except NoPathError:
            continue
        assert polyline_clear(path.x, path.y, obstacles, EGO)
        assert path.y[-1] == p.y[-1]
        assert np.all(np.abs(path.kappa) <= np.abs(path.evaluate(path.x)[2]) + 1e-15)
        lo = np.r_[path.x[0], path.x_end[:-1]]
        hi = np.r_[path.x_start[1:], path.x[-1]]
        for i in range(path.x_start.size):
            a, b = float(path.x_start[i]), float(path.x_end[i])
            rise = float(path.y_end[i] - path.y_start[i])
            need = min_transition_length(method, rise, CAP)  # type: ignore[arg-type]
            xs = np.linspace(a, b, 2001)[:-1]  # x = b belongs to a next transition
            peak = float(np.max(np.abs(path.evaluate(xs)[2])))
            if peak <= CAP * (1 + 1e-9):
                continue
            assert b - a < need
            assert hi[i] - lo[i] < need or _near_obstacle(a, b, obstacles, need), (i, a, b)


LOOSE = {"max_lateral_accel": 10.0, "max_lateral_jerk": 50.0}  # lane changes fit in 30 m


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts(), st.sampled_from(["qp", "g2"]))
def test_drivable_plan_fails_whenever_the_lattice_has_no_path_and_is_checked_otherwise(
    layout, smoothing: str
) -> None:  # type: ignore[no-untyped-def]
    """plan_path (issue 10) on the short random layouts, bounds loose enough for 30 m: a
    NoPathError whenever the exhaustive lattice search finds no collision-free path, and
    every returned path within the bounds (finite differences) and clear of every obstacle
    by the margin (shapely, oriented footprint)."""
    from drive_oracle import footprint_distances, peak_accel_and_jerk

    from ohmdrive.planning.drivable import plan_path

    road, obstacles, cfg = layout
    cfg = PlannerConfig(**{**cfg.__dict__, **LOOSE, "smoothing": smoothing})
    try:
        planned = plan_path(road, obstacles, cfg, EGO)
    except ScenarioError:
        assume(False)
        return
    except NoPathError:
        return
    assert exhaustive_path_exists(road, obstacles, cfg, EGO)
    accel, jerk = peak_accel_and_jerk(planned.path, EGO.speed)
    assert accel <= 1.05 * cfg.max_lateral_accel
    assert jerk <= 1.05 * cfg.max_lateral_jerk
    for d in footprint_distances(planned.path, obstacles, EGO):
        assert d >= EGO.margin - 1e-6
