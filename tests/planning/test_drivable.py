"""Drivable plans (issue 10): bounds, oriented footprint, lane-change timing, the QP."""

from __future__ import annotations

import numpy as np
import pytest
from drive_oracle import footprint_distances, lane_sequence, peak_accel_and_jerk
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import box

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road
from ohmdrive.planning.drivable import path_metrics, plan_path
from ohmdrive.planning.footprint import clearances
from ohmdrive.planning.qp import TOLERANCE_PAD

ROAD = Road(2, 3.5, 100.0)
EGO = Ego(4.8, 1.9, 10.0, 0.3)  # the DYNA footprint of the issue
BLOCKED = [Obstacle(25.0, 5.25, 4.5, 1.8), Obstacle(80.0, 1.75, 4.5, 1.8)]
ONCOMING = [Obstacle(90.0, 5.25, 4.5, 1.8, vx=-10.0)]
METHODS = ["current", "min-resistance"]
SMOOTHINGS = ["qp", "g2"]


def _cfg(**kw: object) -> PlannerConfig:
    return PlannerConfig(**{"start_y": 1.75, "target_lane": 1, **kw})  # type: ignore[arg-type]


def _check_drivable(planned, obstacles, cfg: PlannerConfig, ego: Ego = EGO) -> None:  # type: ignore[no-untyped-def]
    accel, jerk = peak_accel_and_jerk(planned.path, ego.speed)
    assert accel <= 1.05 * cfg.max_lateral_accel
    assert jerk <= 1.05 * cfg.max_lateral_jerk
    for d in footprint_distances(planned.path, obstacles, ego):
        assert d >= ego.margin - 1e-6


def _assert_no_undone_excursion(y: np.ndarray) -> None:
    """The path never moves back by more than 1 cm (the QP's optimum may dip by a few mm
    before it leaves, as a jerk-penalised step response does)."""
    assert float(np.max(np.maximum.accumulate(y) - y)) <= 0.01


@pytest.mark.parametrize("smoothing", SMOOTHINGS)
@pytest.mark.parametrize("method", METHODS)
def test_blocked_target_lane_gives_one_lane_change_in_the_free_window(
    method: str, smoothing: str
) -> None:
    cfg = _cfg(method=method, smoothing=smoothing)
    planned = plan_path(ROAD, BLOCKED, cfg, EGO)
    _check_drivable(planned, BLOCKED, cfg)
    assert lane_sequence(planned.path, 3.5, 2) == [0, 1]
    x, y = planned.path.x, planned.path.y
    _assert_no_undone_excursion(y)
    crossing = float(np.interp(3.5, y, x))
    assert 25.0 + 2.25 < crossing < 80.0 - 2.25  # after the first car, before the second
    assert planned.drivability.peak_lateral_accel <= 2.0 * (1 + 1e-6)


@pytest.mark.parametrize("smoothing", SMOOTHINGS)
@pytest.mark.parametrize("method", METHODS)
def test_oncoming_car_the_lane_change_follows_its_passing(method: str, smoothing: str) -> None:
    cfg = _cfg(method=method, smoothing=smoothing)
    planned = plan_path(ROAD, ONCOMING, cfg, EGO)
    _check_drivable(planned, ONCOMING, cfg)
    assert lane_sequence(planned.path, 3.5, 2) == [0, 1]
    x, y = planned.path.x, planned.path.y
    _assert_no_undone_excursion(y)
    # the cars' rears pass each other (ego at 10 m/s, oncoming at -10 m/s from 90 m) when
    # 2 x = 90 + (4.5 + 4.8) / 2: x = 47.3 m; the ego enters the target lane after that
    crossing = float(np.interp(3.5, y, x))
    assert crossing > (90.0 + 0.5 * (4.5 + 4.8)) / 2


def test_paper_potential_reproduces_the_failing_plans_of_the_issue() -> None:
    """The paper's field pulls into the occupied lane at once: over the bounds (flagged)."""
    cfg = _cfg(potential="paper", smoothing="g2", allow_over_limit=True)
    with pytest.raises(NoPathError):  # its raw path cannot be smoothed clear of the car
        plan_path(ROAD, BLOCKED, cfg, EGO)
    planned = plan_path(ROAD, ONCOMING, _cfg(potential="paper", smoothing="paper",
                                             allow_over_limit=True), EGO)
    assert planned.over_limit
    assert len(lane_sequence(planned.path, 3.5, 2)) > 2  # in, out and in again


def test_qp_path_is_c2_and_meets_the_bounds_on_the_paper_layout() -> None:
    obs = [Obstacle(50.0, 1.75, 4.5, 1.8)]
    cfg = _cfg()
    planned = plan_path(ROAD, obs, cfg, EGO)
    path = planned.path
    assert path.method == "qp" and path.spline is not None
    _check_drivable(planned, obs, cfg)
    # ends: start state (1.75, 0, 0), end in the target lane with zero slope and curvature
    y, dy, d2y = path.evaluate(np.array([0.0, 100.0]))
    assert y[0] == pytest.approx(1.75) and abs(y[1] - 5.25) <= 0.8
    np.testing.assert_allclose(dy, 0.0, atol=1e-5)  # integrated: the solver's tolerance
    np.testing.assert_allclose(d2y, 0.0, atol=1e-12)
    # the spline is continuous in y and y' at the knots (integrated, not the solver's rows)
    k = path.spline[1:-1, 0]
    left = path.evaluate(k - 1e-9)
    right = path.evaluate(k + 1e-9)
    np.testing.assert_allclose(left[0], right[0], atol=1e-8)
    np.testing.assert_allclose(left[1], right[1], atol=1e-8)


@pytest.mark.parametrize("obstacles", [[Obstacle(50.0, 1.75, 4.5, 1.8)], BLOCKED, ONCOMING],
                         ids=["paper", "blocked", "oncoming"])
def test_qp_lane_change_stops_at_the_target_lane_centre(obstacles: list[Obstacle]) -> None:
    """A monotone manoeuvre ends at the centre of the lane it moves to: no overshoot that the
    monotone rows would then hold to the end of the road (it reached 5.30 m for 5.25 m)."""
    path = plan_path(ROAD, obstacles, _cfg(), EGO).path
    y = path.evaluate(np.linspace(0.0, 100.0, 2001))[0]
    assert float(np.max(y)) <= 5.25 + TOLERANCE_PAD
    assert y[-1] == pytest.approx(5.25, abs=TOLERANCE_PAD)


def test_clearance_equals_shapely_distance() -> None:
    obs = [Obstacle(50.0, 1.75, 4.5, 1.8), Obstacle(30.0, 5.25, 4.5, 1.8, vx=12.0)]
    x = np.linspace(0.0, 100.0, 81)
    y = 1.75 + 3.5 / (1.0 + np.exp(-(x - 45.0) / 6.0))
    psi = np.arctan(np.gradient(y, x))
    got = clearances(x, y, psi, obs, EGO)
    for i, o in enumerate(obs):
        best = np.inf
        for xk, yk, pk in zip(x, y, psi, strict=True):
            ego = affinity.rotate(box(xk - 2.4, yk - 0.95, xk + 2.4, yk + 0.95), float(pk),
                                  origin=(float(xk), float(yk)), use_radians=True)
            cx = o.x + o.vx * xk / EGO.speed
            d = ego.distance(box(cx - 2.25, o.y - 0.9, cx + 2.25, o.y + 0.9))
            best = min(best, d)
        if best > 0:
            assert got[i][0] == pytest.approx(best, abs=1e-9)
        else:
            assert got[i][0] <= 0.0


def test_oriented_footprint_is_wider_than_the_box_at_the_issue_heading() -> None:
    from ohmdrive.planning.footprint import half_extents

    _, hy = half_extents(4.8, 1.9, np.asarray(0.20))
    assert float(hy) - 0.95 == pytest.approx(0.458, abs=1e-3)  # "0.46 m wider"


@pytest.mark.parametrize(("smoothing", "key"), [("g2", "planner.max_lateral_accel"),
                                                ("qp", "planner.max_lateral_accel")])
def test_bounds_that_forbid_every_lane_change_name_the_bound(smoothing: str, key: str) -> None:
    cfg = _cfg(smoothing=smoothing, max_lateral_accel=0.05)
    with pytest.raises(NoPathError) as err:
        plan_path(ROAD, [], cfg, EGO)
    assert err.value.key == key
    assert "\n" not in str(err.value)


def test_jerk_bound_that_forbids_the_lane_change_names_it() -> None:
    with pytest.raises(NoPathError) as err:
        plan_path(ROAD, [], _cfg(smoothing="g2", max_lateral_jerk=0.05), EGO)
    assert err.value.key == "planner.max_lateral_jerk"
    with pytest.raises(NoPathError) as err:
        plan_path(ROAD, [], _cfg(smoothing="qp", max_lateral_jerk=0.05), EGO)
    assert err.value.key == "planner.max_lateral_jerk"


def test_turning_radius_bounds_the_curvature_at_low_speed() -> None:
    slow = Ego(4.8, 1.9, 2.0, 0.3, min_turning_radius=60.0)  # 2 m/s: a/v^2 = 0.5 1/m
    cfg = _cfg(max_lateral_jerk=5.0)
    planned = plan_path(ROAD, [], cfg, slow)
    _, _, d2y = planned.path.evaluate(planned.path.check_points())
    assert np.abs(d2y).max() <= 1.0 / 60.0 * (1 + 1e-6)
    tight = Ego(4.8, 1.9, 2.0, 0.3, min_turning_radius=5000.0)
    with pytest.raises(NoPathError) as err:
        plan_path(ROAD, [], _cfg(smoothing="g2"), tight)
    assert err.value.key == "vehicle.min_turning_radius"


def test_allow_over_limit_returns_the_flagged_path() -> None:
    cfg = _cfg(smoothing="g2", max_lateral_accel=0.05, allow_over_limit=True)
    planned = plan_path(ROAD, [], cfg, EGO)
    assert planned.over_limit
    assert planned.drivability.violation is not None
    assert planned.drivability.violation[0] == "planner.max_lateral_accel"
    m = path_metrics(planned, ROAD, [], EGO)
    assert m["over_limit"] is True and m["violation"]["key"] == "planner.max_lateral_accel"


@pytest.mark.parametrize("key", ["max_lateral_accel", "max_lateral_jerk"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_bounds_must_be_positive_and_finite(key: str, value: float) -> None:
    with pytest.raises(ScenarioError) as err:
        _cfg(**{key: value})
    assert err.value.key == key


def test_unknown_potential_and_smoothing_are_errors() -> None:
    with pytest.raises(ScenarioError) as err:
        _cfg(potential="flat")
    assert err.value.key == "potential"
    with pytest.raises(ScenarioError) as err:
        _cfg(smoothing="spline")
    assert err.value.key == "smoothing"


def test_metrics_report_the_path() -> None:
    obs = [Obstacle(50.0, 1.75, 4.5, 1.8)]
    planned = plan_path(ROAD, obs, _cfg(), EGO)
    m = path_metrics(planned, ROAD, obs, EGO)
    accel, jerk = peak_accel_and_jerk(planned.path, EGO.speed)
    assert m["peak_lateral_accel"] == pytest.approx(accel, rel=0.02)
    assert m["peak_lateral_jerk"] == pytest.approx(jerk, rel=0.05)
    assert m["lane_changes"] == 1
    assert 100.0 < m["length"] < 101.0
    assert m["margin"] == 0.3
    assert m["clearance"][0]["distance"] >= 0.3
    assert m["clearance"][0]["distance"] == pytest.approx(
        footprint_distances(planned.path, obs, EGO, step=0.25)[0], abs=1e-6)


OFFSET = 0.0123  # keeps obstacle edges off lattice lines


@st.composite
def layouts(draw: st.DrawFn) -> tuple[list[Obstacle], PlannerConfig]:
    obstacles = [
        Obstacle(x=draw(st.integers(150, 900)) / 10 + OFFSET,
                 y=draw(st.sampled_from([1.75, 5.25])) + OFFSET,
                 length=draw(st.integers(30, 50)) / 10, width=1.8,
                 vx=draw(st.sampled_from([0.0, 0.0, 4.0, -8.0])))
        for _ in range(draw(st.integers(0, 2)))
    ]
    cfg = _cfg(method=draw(st.sampled_from(METHODS)), smoothing=draw(st.sampled_from(SMOOTHINGS)),
               station_step=1.0, lateral_step=0.25)
    return obstacles, cfg


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts())
def test_every_returned_path_is_drivable_clear_and_ends_in_the_target_lane(layout) -> None:  # type: ignore[no-untyped-def]
    obstacles, cfg = layout
    try:
        planned = plan_path(ROAD, obstacles, cfg, EGO)
    except ScenarioError:
        assume(False)  # start inside an obstacle
        return
    except NoPathError:
        return
    _check_drivable(planned, obstacles, cfg)
    end = float(planned.path.evaluate(np.array([ROAD.length]))[0][0])
    assert abs(end - ROAD.lane_center(1)) <= 0.5 * (ROAD.lane_width - EGO.width) + 1e-6


def test_shipped_avoidance_scenario_leaves_the_lane_before_the_car_not_at_the_start() -> None:
    from ohmdrive.scenario import load_scenario, plan_scenario_checked

    here = __import__("pathlib").Path(__file__).resolve().parents[2]
    s = load_scenario(here / "scenarios" / "avoid-stopped-car.toml")
    planned = plan_scenario_checked(s)
    pb = s.planning
    assert pb is not None
    _check_drivable(planned, list(pb.obstacles), pb.config, pb.ego)
    x, y = planned.path.x, planned.path.y
    leaves = float(x[np.argmax(np.abs(y - 1.75) > 0.05)])
    assert 20.0 <= 80.0 - leaves <= 45.0  # 20-45 m before the car, not at the start
    assert abs(y[-1] - 1.75) <= 0.8 and lane_sequence(planned.path, 3.5, 2) == [0, 1, 0]


def test_cli_plan_writes_plan_json_and_bad_bounds_exit_2(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json
    from pathlib import Path

    from ohmdrive.cli import main

    scen = Path(__file__).resolve().parents[2] / "scenarios" / "avoid-stopped-car.toml"
    out = tmp_path / "ok"
    assert main(["plan", str(scen), "--out", str(out)]) == 0
    data = json.loads((out / "plan.json").read_text())
    assert data["lane_changes"] == 2 and data["margin"] == 0.3
    assert data["peak_lateral_accel"] <= 2.0 * (1 + 1e-6)
    assert data["clearance"][0]["distance"] >= 0.3
    assert "peak lateral jerk" in capsys.readouterr().out
    bad = tmp_path / "bad"
    assert main(["plan", str(scen), "--out", str(bad), "--set",
                 "planner.max_lateral_accel=0.02"]) == 2
    line = capsys.readouterr().err.strip()
    assert "planner.max_lateral_accel" in line and "\n" not in line
    assert not bad.exists() or not any(bad.iterdir())  # nothing partial written


def test_kilometre_road_on_coarser_knots_is_drivable_clear_and_ends_in_the_target_lane() -> None:
    """1 km, 10 cars (the speed benchmark's case): the QP's knots are 1000/256 m apart (not
    the network's 1 m stations); the independent checks still hold everywhere."""
    from ohmdrive.planning.qp import knots

    road = Road(2, 3.5, 1000.0)
    obs = [Obstacle(float(x), 1.75 if i % 2 else 5.25, 4.5, 1.8,
                    vx=float((-4.0, 0.0, 3.0)[i % 3]))
           for i, x in enumerate(np.linspace(60.0, 940.0, 10))]
    cfg = _cfg()
    assert knots(road.length, cfg.station_step).size == 257
    planned = plan_path(road, obs, cfg, EGO)
    accel, jerk = peak_accel_and_jerk(planned.path, EGO.speed)
    assert accel <= 1.05 * cfg.max_lateral_accel and jerk <= 1.05 * cfg.max_lateral_jerk
    for d in footprint_distances(planned.path, obs, EGO, step=0.25):
        assert d >= EGO.margin - 1e-6
    assert abs(planned.path.y[-1] - 5.25) <= 0.5 * (3.5 - EGO.width) + 1e-6


def test_qp_path_scalar_evaluation_equals_the_vectorized_one() -> None:
    planned = plan_path(ROAD, [Obstacle(50.0, 1.75, 4.5, 1.8)], _cfg(), EGO)
    xs = np.r_[-1.0, np.linspace(0.0, 100.0, 397), 100.0, 101.0]
    y, dy, d2y = planned.path.evaluate(xs)
    scalar = np.array([planned.path.evaluate_at(float(v)) for v in xs])
    np.testing.assert_allclose(scalar[:, 0], y, atol=1e-12)
    np.testing.assert_allclose(scalar[:, 1], dy, atol=1e-12)
    np.testing.assert_allclose(scalar[:, 2], d2y, atol=1e-12)


def test_qp_that_does_not_converge_is_an_error_naming_it(monkeypatch: pytest.MonkeyPatch) -> None:
    import ohmdrive.planning.qp as qp

    def stuck(self, q, lo, hi, accurate=False):  # type: ignore[no-untyped-def]
        return "maximum iterations reached", np.zeros(3 * self.n)

    monkeypatch.setattr(qp.PiecewiseJerkQP, "solve", stuck)
    with pytest.raises(NoPathError) as err:
        plan_path(ROAD, [Obstacle(50.0, 1.75, 4.5, 1.8)], _cfg(), EGO)
    assert err.value.key == "planner.smoothing"
    assert "did not converge" in str(err.value) and "maximum iterations" in str(err.value)


def test_invalid_bounds_never_reach_the_solver() -> None:
    from ohmdrive.planning.qp import QPWeights, qp_solver

    solver = qp_solver(11, 1.0, QPWeights())
    lo = np.zeros(solver.rows)
    hi = np.zeros(solver.rows)
    lo[3] = 1.0  # above its upper bound
    with pytest.raises(ValueError, match="lower bounds above upper bounds"):
        solver.solve(np.zeros(33), lo, hi)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts())
def test_no_path_error_exactly_when_the_exhaustive_homotopy_search_finds_none(layout) -> None:  # type: ignore[no-untyped-def]
    """The exhaustive search over homotopies (HiGHS LP per side assignment, under the QP's
    bounds and oriented-footprint rows, corridor and enumeration built in the oracle) finds a
    drivable path exactly when the planner returns one (``qp``; a ``g2`` blend is not the
    lattice's piecewise-jerk path, so for it only: a returned path implies one exists)."""
    from drive_oracle import drivable_path_exists

    from ohmdrive.planning.network import drive_bounds

    obstacles, cfg = layout
    try:
        plan_path(ROAD, obstacles, cfg, EGO)
        found = True
    except ScenarioError:
        assume(False)
        return
    except NoPathError:
        found = False
    exists = drivable_path_exists(ROAD, obstacles, 1, 1.75, EGO, drive_bounds(cfg, EGO))
    if cfg.smoothing == "qp":
        assert found == exists
    elif found:
        assert exists


def test_the_oracle_finds_no_path_where_only_the_heading_0_footprint_passes() -> None:
    """An oncoming car in the ego lane (met at x = 25 m): a drivable lane change ends next to
    it still turning. The heading-0 footprint would squeeze by, the oriented one (reach
    ``W/2 + (L/2)|l'|``) cannot: the oracle, like the planner, finds nothing; 0.5 m later
    both find a path."""
    from drive_oracle import drivable_path_exists

    from ohmdrive.planning.network import drive_bounds

    cfg = _cfg()
    b = drive_bounds(cfg, EGO)
    tight = [Obstacle(40.0, 1.75, 3.9, 1.8, vx=-6.0)]
    assert drivable_path_exists(ROAD, tight, 1, 1.75, EGO, b, oriented=False)
    assert not drivable_path_exists(ROAD, tight, 1, 1.75, EGO, b)
    with pytest.raises(NoPathError):
        plan_path(ROAD, tight, cfg, EGO)
    later = [Obstacle(40.5, 1.75, 3.9, 1.8, vx=-6.0)]
    assert drivable_path_exists(ROAD, later, 1, 1.75, EGO, b)
    planned = plan_path(ROAD, later, cfg, EGO)
    _check_drivable(planned, later, cfg)
