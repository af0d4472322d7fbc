"""CommonRoad scenarios in, solutions out (issue 12; the vehicle-model cross-check is
tests/test_commonroad.py)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("commonroad")
pytest.importorskip("commonroad_dc")
import shapely
import shapely.affinity

from ohmdrive.cli import main
from ohmdrive.control.registry import CONTROLLERS
from ohmdrive.errors import NoPathError
from ohmdrive.interop.commonroad import generate
from ohmdrive.interop.commonroad.frame import Frame
from ohmdrive.interop.commonroad.run import simulate_scenario, xml_scenario
from ohmdrive.planning.qp import TOLERANCE_PAD

_ROOT = Path(__file__).resolve().parents[1]
# beside the project (CI's clone), or beside the folder of worktrees (a developer's)
SHARED = next((p for p in (_ROOT / "../shared/commonroad", _ROOT / "../../shared/commonroad")
               if p.is_dir()), _ROOT / "../shared/commonroad")
needs_shared = pytest.mark.skipif(not SHARED.is_dir(),
                                  reason=f"public CommonRoad scenarios not found at {SHARED}")


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("cr")
    return {p.stem: p for p in generate.write_all(folder)}


# --- the frame -------------------------------------------------------------------------

_A = np.linspace(0.0, 1.3, 140)
_FRAME = Frame.from_points(25.0 * np.sin(_A) + 0.2 * _A**2, 25.0 * (1.0 - np.cos(_A)))


@settings(max_examples=200, deadline=None)
@given(s=st.floats(0.0, _FRAME.length), d=st.floats(-8.0, 8.0))
def test_frame_round_trip_and_distance_against_shapely(s: float, d: float) -> None:
    x, y = _FRAME.to_global(s, d)
    s2, d2 = _FRAME.to_frenet(x, y)
    assert float(s2) == pytest.approx(s, abs=1e-7)
    assert float(d2) == pytest.approx(d, abs=1e-7)
    line = shapely.LineString(np.column_stack([_FRAME.x, _FRAME.y]))
    dist = shapely.distance(shapely.Point(float(x), float(y)), line)
    # |d| is the Euclidean distance up to the blended normal's length and tilt against the
    # segment: each at most the heading change dtheta across one segment
    dtheta = float(np.max(np.abs(np.diff(_FRAME.theta))))
    assert abs(abs(float(d2)) - dist) <= abs(d) * (1.0 - np.cos(dtheta) ** 2) + 1e-9
    # and s is shapely's projection of the foot point
    fx, fy = _FRAME.to_global(s2, 0.0)
    assert line.project(shapely.Point(float(fx), float(fy))) == pytest.approx(s, abs=1e-6)


# --- bad input: one line naming the file, exit 2, nothing written -----------------------

def _refused(path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], *extra: str
             ) -> str:
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err
    assert not out.exists()
    return err


def test_not_commonroad_xml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "map.xml"
    bad.write_text("<osm version='0.6'></osm>")
    assert "not a CommonRoad XML file" in _refused(bad, tmp_path, capsys)


def test_protobuf_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "scenario.pb"
    bad.write_bytes(b"\x0a\x12ZAM_Tutorial-1_1_T-1\x10\x01")
    assert "protobuf" in _refused(bad, tmp_path, capsys)


def test_unknown_planning_problem(scenarios: dict[str, Path], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    err = _refused(scenarios["straight-stopped-car"], tmp_path, capsys,
                   "--planning-problem", "7")
    assert "no planning problem 7 (the file has: 100)" in err


def _edited(src: Path, tmp_path: Path, pattern: str, repl: str) -> Path:
    text, n = re.subn(pattern, repl, src.read_text(), count=1, flags=re.S)
    assert n == 1
    out = tmp_path / src.name
    out.write_text(text)
    return out


def test_no_planning_problem(scenarios: dict[str, Path], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    bad = _edited(scenarios["straight-stopped-car"], tmp_path,
                  r"<planningProblem.*</planningProblem>", "")
    assert "no planning problem" in _refused(bad, tmp_path, capsys)


def test_lanelet_with_one_vertex(scenarios: dict[str, Path], tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    bad = _edited(scenarios["straight-stopped-car"], tmp_path,
                  r"<leftBound>\s*(<point>.*?</point>).*?</leftBound>",
                  r"<leftBound>\1</leftBound>")
    assert "lanelet 1: its leftBound has 1 vertices" in _refused(bad, tmp_path, capsys)


def test_obstacle_without_shape(scenarios: dict[str, Path], tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    bad = _edited(scenarios["straight-stopped-car"], tmp_path,
                  r"(<staticObstacle id=\"10\">.*?)<shape>.*?</shape>", r"\1")
    assert "obstacle 10: has no shape" in _refused(bad, tmp_path, capsys)


def test_dynamic_obstacle_without_shape(scenarios: dict[str, Path], tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    bad = _edited(scenarios["curve-slow-car"], tmp_path,
                  r"(<dynamicObstacle id=\"20\">.*?)<shape>.*?</shape>", r"\1")
    assert "obstacle 20: has no shape" in _refused(bad, tmp_path, capsys)


def test_unroutable_goal(scenarios: dict[str, Path], tmp_path: Path,
                         capsys: pytest.CaptureFixture[str]) -> None:
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile

    scenario, problems = CommonRoadFileReader(str(scenarios["curve-slow-car"])).open()
    pp = problems.planning_problem_dict[100]
    onc = scenario.lanelet_network.find_lanelet_by_id(3)  # the oncoming lane
    pp.goal.state_list[0].position = onc.polygon
    pp.goal.state_list[0].orientation = None
    out = tmp_path / "unroutable.xml"
    CommonRoadFileWriter(scenario, problems, "t", "t", "t", set()).write_to_file(
        str(out), OverwriteExistingFile.ALWAYS)
    err = _refused(out, tmp_path, capsys)
    assert "no route of successor and same-direction lanelets" in err and "[3]" in err


def test_a_solution_needs_a_commonroad_vehicle(scenarios: dict[str, Path], tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    err = _refused(scenarios["straight-stopped-car"], tmp_path, capsys, "--set",
                   "vehicle.preset=dyna")
    assert "vehicle.preset: a CommonRoad solution names a CommonRoad vehicle" in err


def test_solution_vehicle_type_follows_the_preset(scenarios: dict[str, Path]) -> None:
    run = simulate_scenario(xml_scenario(scenarios["straight-stopped-car"], None,
                                         {"vehicle.preset": "commonroad3"}))
    assert run.checks["vehicle_type"] == "VW_VANAGON"
    assert run.trajectory.length == 4.569 and run.refusal() is None


def test_missing_extra_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    from ohmdrive.errors import ScenarioError
    from ohmdrive.interop.commonroad import require

    def fail(name: str) -> None:
        raise ImportError(name)

    monkeypatch.setattr(importlib, "import_module", fail)
    with pytest.raises(ScenarioError, match=r"pip install 'ohmdrive\[commonroad\]'"):
        require("commonroad", "x.xml")


# --- simulate, write, read back and re-check independently ------------------------------

@pytest.mark.parametrize("missing", ["commonroad", "commonroad_dc"])
def test_cli_names_the_extra_when_a_part_is_missing(
        scenarios: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str], missing: str) -> None:
    import importlib

    real = importlib.import_module

    def without(name: str, package: str | None = None) -> object:
        if name == missing or name.startswith(missing + "."):
            raise ImportError(name)
        return real(name, package)

    monkeypatch.setattr(importlib, "import_module", without)
    out = tmp_path / "run"
    assert main(["simulate", str(scenarios["straight-stopped-car"]), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"({missing} is not installed)" in err[0]
    assert err[0].endswith("pip install 'ohmdrive[commonroad]'")
    assert not out.exists()


def test_simulate_writes_a_solution_commonroad_accepts(
        scenarios: dict[str, Path], tmp_path: Path) -> None:
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.common.solution import CommonRoadSolutionReader
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad_dc.boundary.boundary import create_road_boundary_obstacle
    from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
        create_collision_checker,
        create_collision_object,
    )
    from commonroad_dc.feasibility.feasibility_checker import trajectory_feasibility
    from commonroad_dc.feasibility.vehicle_dynamics import VehicleDynamics

    path = scenarios["straight-stopped-car"]
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"trace.csv", "solution.xml", "check.json",
                                              "run.png"}
    solution = CommonRoadSolutionReader.open(str(out / "solution.xml"))
    scenario, problems = CommonRoadFileReader(str(path)).open()
    assert str(solution.scenario_id) == str(scenario.scenario_id)
    pps = solution.planning_problem_solutions[0]
    traj = pps.trajectory
    assert traj.state_list[0].time_step == 0
    initial = problems.planning_problem_dict[100].initial_state
    assert np.allclose(traj.state_list[0].position, initial.position, atol=1e-9)
    # and at the initial speed (the speed profile starts there, never at a lower cap)
    assert traj.state_list[0].velocity == pytest.approx(initial.velocity, abs=1e-9)
    dyn = VehicleDynamics.from_model(pps.vehicle_model, pps.vehicle_type)
    ego = create_collision_object(TrajectoryPrediction(traj, dyn.shape))
    assert not create_collision_checker(scenario).collide(ego)
    _, boundary = create_road_boundary_obstacle(scenario, method="obb_rectangles")
    assert not boundary.collide(ego)
    assert problems.planning_problem_dict[100].goal_reached(traj)[0]
    assert trajectory_feasibility(traj, dyn, scenario.dt)[0]
    checks = json.loads((out / "check.json").read_text())
    assert checks["collision"] is False and checks["road_departure"] is False
    assert checks["goal_reached"] is True and checks["feasible"] is True
    # the stopped car is passed: the ego leaves its lane and keeps the margin
    assert 0.3 <= checks["min_clearance_m"] < 2.0


def test_curved_road_frenet_plan_and_tracking(scenarios: dict[str, Path]) -> None:
    run = simulate_scenario(xml_scenario(scenarios["curve-slow-car"]))
    assert run.refusal() is None
    plan = run.plan
    # the plan passes the slower car (1.8 m wide, in the ego lane at d = 0): its centre
    # keeps half both widths plus the 0.3 m margin to the side, then it returns to d = 0
    assert plan.d.max() >= 0.9 + 0.5 * 1.61 + 0.3
    # back at the lane centre to the QP's precision: OSQP stops at 1e-4 on the scaled
    # unknowns and the integrated offsets drift by ~1e-4 m, which is why the optimizer pads
    # its own corridor and end band by TOLERANCE_PAD (planning/qp.py); the end band itself
    # is +-0.95 m wide, so this still pins the end to the centre
    assert abs(plan.d[-1]) < TOLERANCE_PAD
    # the road's own curvature (R = 120 m) is in the plan's curvature and within the limit
    # (lane centre at radius 120 - 1.75 m, an offset d is d further in) where d is held
    # (away from the map's ends, where the smoothing spline bends the reference line)
    # ("held": the path's own slope and second derivative in the frame are below 1e-3 and
    # 1e-4 1/m, about 1 % of the road's 1/118 1/m; the QP's solution is never exactly flat.
    # The jerk-bounded pass and return span most of the 140 m map, so what is held in the
    # middle is the return to d = 0: some 9 m, 37 samples)
    _, d1, d2 = plan.path.evaluate(plan.path.x)
    held = (np.abs(d1) < 1e-3) & (np.abs(d2) < 1e-4) & (plan.s < plan.s[-1] - 30.0) \
        & (plan.s > 30.0)
    assert held.sum() >= 20
    expect = 1.0 / (120.0 - 1.75 - plan.d[held])
    assert float(np.median(plan.kappa[held] / expect)) == pytest.approx(1.0, abs=0.03)
    assert plan.peak_lateral_accel <= 3.0 + 0.05
    from ohmdrive.interop.commonroad.run import _cross_track

    assert np.nanmax(np.abs(_cross_track(run))) < 0.1
    assert run.checks["min_clearance_m"] >= 0.3


def test_a_moving_car_is_a_box_where_the_ego_meets_it(scenarios: dict[str, Path]) -> None:
    # the slower car: centre 35 m + 9 m/s t along the ego lane (the reference), 4.5 m long;
    # the ego: 14 m/s from s0. At station x the ego comes at t = x / 14 (time step rounded),
    # and overlaps the car iff |s0 + x - s_car(t)| <= 2.25 + 4.508 / 2 + 0.3 (margin)
    from ohmdrive.interop.commonroad.run import plan_scenario

    _, plan = plan_scenario(xml_scenario(scenarios["curve-slow-car"]))
    reach = 0.5 * 4.508 + 0.3
    x = np.arange(0.0, 140.0)
    s_car = 35.0 + 9.0 * np.rint(x / 14.0 / 0.1) * 0.1
    gap = np.abs(plan.s0 + x - s_car) - (2.25 + reach)
    boxes = [b for b in plan.obstacles if abs(b.y - 1.75) < 0.2 and b.width > 1.0]
    assert len(boxes) == 1  # one run; the car's start (s = 35 m) is no box
    b = boxes[0]
    inside = np.abs(x - b.x) <= 0.5 * b.length + reach
    assert np.all(inside[gap < -0.05]) and not np.any(inside[gap > 1.0 + 0.05])


def test_toml_points_at_a_commonroad_file(scenarios: dict[str, Path], tmp_path: Path) -> None:
    xml = scenarios["merge"]
    toml = xml.parent / "merge.toml"
    toml.write_text(f'name = "merge"\n[vehicle]\npreset = "commonroad2"\nmodel = "nonlinear"\n'
                    f'[road]\ncommonroad = "{xml.name}"\nplanning_problem = 100\n'
                    '[reference]\nkind = "lane-change"\n[controller]\nkind = "stanley"\n'
                    '[simulation]\nduration = 60.0\ndt = 0.01\n')
    out = tmp_path / "plan"
    assert main(["plan", str(toml), "--out", str(out)]) == 0
    import pandas as pd

    path = pd.read_csv(out / "path.csv")
    assert list(path.columns[:6]) == ["s", "d", "x", "y", "psi", "kappa"]
    summary = json.loads((out / "plan.json").read_text())
    assert summary["route"] == [1, 2, 3] and summary["lanes"] == 2
    # --planning-problem sets road.planning_problem of a TOML scenario
    assert main(["plan", str(toml), "--out", str(tmp_path / "x"), "--planning-problem",
                 "5"]) == 2
    assert not (tmp_path / "x").exists()
    # the ramp (y < 3.5 m) ends at x = 80 m: from there the ego's oriented footprint
    # (commonroad2: 4.508 x 1.610 m) is on the main lane (shapely, independent of the
    # planner). The lane change is not over by then (the jerk bound at 12 m/s, curvature
    # rate <= 5 / 12^3 1/m^2, makes a 3.5 m change at least (32 * 3.5 * 12^3 / 5)^(1/3)
    # = 33.8 m long), only out of the ramp; it ends at the main lane's centre (d = 0)
    beyond = shapely.box(80.0, -10.0, 400.0, 3.5)
    for x, y, psi in zip(path["x"], path["y"], path["psi"], strict=True):
        ego = shapely.affinity.rotate(shapely.box(x - 2.254, y - 0.805, x + 2.254, y + 0.805),
                                      psi, origin=(x, y), use_radians=True)
        assert ego.intersection(beyond).area < 1e-9
    assert abs(path["d"].iloc[-1]) < TOLERANCE_PAD
    # the rest of the TOML applies as usual: an actuator fault during the merge
    with toml.open("a") as f:
        f.write('[fault]\nt = 2.0\np = 0.7\nd = 0.01\n')
    run_dir = tmp_path / "run"
    assert main(["simulate", str(toml), "--out", str(run_dir)]) == 0
    trace = pd.read_csv(run_dir / "trace.csv")
    assert np.all(trace["p"][trace["t"] >= 2.0] == 0.7)
    assert np.all(trace["p"][trace["t"] < 2.0] == 1.0)
    # the fault's offset is the trace's d; the Frenet offset is d_frenet beside it
    assert np.all(trace["d"][trace["t"] >= 2.0] == 0.01)
    assert np.all(trace["d"][trace["t"] < 2.0] == 0.0)
    # the ego starts on the ramp's centre line, one 3.5 m lane right of the main lane's
    assert trace["d_frenet"].iloc[0] == pytest.approx(-3.5, abs=0.05)
    assert np.all(np.diff(trace["s_frenet"]) > 0)
    checks = json.loads((run_dir / "check.json").read_text())
    assert checks["goal_reached"] and checks["feasible"] and not checks["collision"]


@pytest.mark.parametrize("kind", sorted(k for k in CONTROLLERS if k != "open-loop"))
def test_every_controller_drives_the_stopped_car_scenario(scenarios: dict[str, Path],
                                                          kind: str) -> None:
    """Every closed-loop controller, the MPCs too (their QP is solved at ``sample``, which
    the local frame forwards), passes CommonRoad's checks around the stopped car."""
    run = simulate_scenario(xml_scenario(scenarios["straight-stopped-car"],
                                         overrides={"controller": {"kind": kind}}))
    assert run.refusal() is None, run.refusal()
    assert np.nanmax(np.abs(run.result["delta_cmd"])) > 0.01  # it steers round the car
    assert run.checks["min_clearance_m"] >= 0.3


# --- the public scenarios -------------------------------------------------------------

@needs_shared
@pytest.mark.parametrize("name", ["ZAM_Tutorial-1_2_T-1", "FRA_Anglet-1_1_T-1"])
def test_public_scenarios_solved(name: str) -> None:
    run = simulate_scenario(xml_scenario(SHARED / f"{name}.xml"))
    assert run.refusal() is None
    assert run.checks["goal_reached"] and run.checks["feasible"]
    assert not run.checks["collision"] and not run.checks["road_departure"]


@needs_shared
def test_b471_refused_with_the_missing_capability(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    # the ego starts at 17 m/s with a stopped 6 x 3 m obstacle 20.5 m ahead (its rear less
    # the ego's half length and margin) and a car overtaking it in the oncoming lane at
    # ~26 m/s that is beside the obstacle when the ego gets there. Braking at the profile's
    # 3 m/s^2 the ego cannot stop before the obstacle (17^2 / 6 = 48 m) and it reaches it
    # before the car has passed, so there is no overtake after it within the lateral
    # bounds; a plan would need speed planning around traffic (harder braking, waiting)
    from ohmdrive.interop.commonroad.planner import DECEL

    path = (SHARED / "C-DEU_B471-1_3_T-1.xml").resolve()
    assert 17.0**2 / (2.0 * DECEL) > 20.5
    err = _refused(path, tmp_path, capsys)
    assert "ohmdrive tries its profiles in turn: cruise caps, gap following, a yield; " \
           "braking at 3 m/s^2" in err
    assert "nor yielding (those caps held over the first 20 m, 40 m, ... to the goal" in err
    assert "obstacle 0 blocks the road between x=20.5 m and x=31.5 m" in err
    assert "braking at 3 m/s^2: 48 m to stop" in err
    # 17^2 / (2 x 20.5) = 7.05 m/s^2: more than the minimum-time profile's 6 m/s^2 too
    assert "stopping within the 20.5 m before the blocked stretch takes 7.0 m/s^2" in err
    assert "keeping the lane, the ego's gap closes" in err
    assert err.rstrip().endswith("missing capability: a speed plan that brakes harder than "
                                 "6 m/s^2 (the firmest ohmdrive plans) to wait for the "
                                 "traffic, then passes the obstacle")


@needs_shared
def test_b471_needs_braking_beyond_the_planners_profiles() -> None:
    # benchmarks/b471_feasibility.py: for a given speed profile the lateral path is a
    # linear program (small-angle model, the ego box kept 0.3 m off the stopped obstacle
    # and the overtaking car at their predicted extents, ohmdrive's lateral limits). With
    # braking at 6 m/s^2 (the minimum-time profile's) no profile of the family has a path
    # at all; at the KS model's 11.5 m/s^2 one does, within 3 m/s^2, reaching the goal
    # station just before the window closes at 5 s (the benchmark's first row)
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(
        "b471_feasibility", _ROOT / "benchmarks" / "b471_feasibility.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("b471_feasibility", bench)  # its dataclasses look it up
    spec.loader.exec_module(bench)
    from ohmdrive.interop.commonroad.reader import read_task

    g = bench.geometry(read_task(SHARED / "C-DEU_B471-1_3_T-1.xml"))
    limits = bench.SETTINGS[0]
    assert (limits.margin, limits.rate, limits.jerk, limits.a_lat) == (0.3, 0.2, 5.0, 3.0)
    assert bench.best_at(g, 6.0, limits) is None
    v, t = bench.profile(g.s, 17.0, 11.5, 6.0, 0.0, 24.0, limits.a_acc)
    need = bench.min_lateral_accel(g, v, t, limits)
    assert need is not None and need <= 3.0
    # the same profile braking at 8 m/s^2 is infeasible or over the lateral limit
    v8, t8 = bench.profile(g.s, 17.0, 8.0, 6.0, 0.0, 24.0, limits.a_acc)
    slower = bench.min_lateral_accel(g, v8, t8, limits)
    assert slower is None or slower > 3.0
    # independent oracle: the program's path at 11.5 m/s^2, written as a KS trajectory,
    # passes CommonRoad's own checks (the drivability checker): a solution exists within
    # the KS bounds, only with braking beyond the planner's profiles
    from ohmdrive.interop.commonroad.check import check

    found = bench.lateral_path(g, v, t, limits)
    assert found is not None
    verdict = check(g.task, bench.trajectory(g, v, t, found[1]))
    assert not verdict["collision"] and not verdict["road_departure"]
    assert verdict["goal_reached"] and verdict["feasible"]
    assert verdict["min_clearance_m"] >= 0.3  # the program's margin (its model: conservative)


def test_speed_profile_starts_at_the_initial_speed() -> None:
    # a cruise cap below the initial speed is reached by braking at DECEL, never by a jump
    # (the profile used to start at the cap: B471's 17 m/s became 8.5 m/s at t = 0)
    from ohmdrive.interop.commonroad.planner import ACCEL, DECEL, _profile

    sigma = np.arange(0.0, 200.0, 1.0)
    cap = np.where(sigma < 120.0, 8.5, 14.0)
    prof = _profile(sigma, sigma, 17.0, cap)
    assert prof.v[0] == 17.0
    dv2 = np.diff(prof.v**2) / np.diff(sigma)
    assert dv2.min() >= -2.0 * DECEL - 1e-9 and dv2.max() <= 2.0 * ACCEL + 1e-9
    # braking from 17 to 8.5 m/s at 3 m/s^2 takes (17^2 - 8.5^2) / 6 = 36.1 m
    reached = sigma[np.flatnonzero(prof.v <= 8.5 + 1e-9)[0]]
    assert reached == pytest.approx((17.0**2 - 8.5**2) / (2.0 * DECEL), abs=1.0)
    assert np.all(prof.v[sigma >= reached] <= cap[sigma >= reached] + 1e-9)


@needs_shared
def test_us101_keeps_the_lane_in_the_gap_and_slows_into_the_goal() -> None:
    # the full closed loop (RK4 refined to ~1 ms for 0.3 m/s) runs in
    # benchmarks/commonroad_table.py: too slow for a test
    from ohmdrive.interop.commonroad.planner import _lane_intervals
    from ohmdrive.interop.commonroad.run import plan_scenario
    from ohmdrive.params import preset

    task, plan = plan_scenario(xml_scenario(SHARED / "USA_US101-4_1_T-1.xml"))
    assert plan.cruise_cap == 0.0  # the gap-following profile
    assert np.all(np.abs(plan.d) < 0.5)  # the lane is kept (d = 0: its centre)
    ego = preset("commonroad2")
    n = round(plan.goal.t_hi / task.dt)
    steps = np.arange(n + 1)
    lanes = _lane_intervals(task, plan.corridor, plan.s0, plan.d0, 0.5 * ego.width + 0.3,
                            steps)
    s_ego = np.interp(steps * task.dt, plan.t, plan.s) - plan.s0
    reach = 0.5 * ego.length + 0.3
    for k in steps:  # the ego box plus margin stays clear of every car in its lane
        for lo, hi in lanes[k]:
            assert s_ego[k] + reach <= lo or s_ego[k] - reach >= hi
    v_end = np.interp(plan.goal.t_lo, plan.t, plan.v)
    assert 0.0 <= v_end <= 3.0  # the goal's velocity interval


@needs_shared
def test_flensburg_refused_with_the_missing_capability() -> None:
    with pytest.raises(NoPathError, match=re.escape(
            "no speed profile reaches the goal region in its time window [9.9, 10] s")) as info:
        simulate_scenario(xml_scenario(SHARED / "DEU_Flensburg-15_1_T-1.xml"))
    # the missing capability: the steering reserve (the line across the oncoming lane is
    # tried too, and is later still: test_commonroad_speed.py)
    assert "missing capability, steering faster than 0.5 of the limit (the feedback's " \
           "reserve)" in str(info.value)
    assert "; nor across the oncoming lane: " in str(info.value)


@settings(max_examples=50, deadline=None)
@given(length=st.floats(0.3, 20.0), width=st.floats(0.3, 3.0), angle=st.floats(-3.2, 3.2))
def test_densified_outline_is_the_same_polygon_sampled_finely(length: float, width: float,
                                                              angle: float) -> None:
    from ohmdrive.interop.commonroad.planner import EDGE_STEP, densified

    rect = shapely.affinity.rotate(shapely.box(-length / 2, -width / 2, length / 2, width / 2),
                                   angle, use_radians=True)
    corners = np.asarray(rect.exterior.coords)[:-1]
    dense = densified(corners)
    ring = np.vstack([dense, dense[:1]])
    assert np.max(np.hypot(*np.diff(ring, axis=0).T)) <= EDGE_STEP + 1e-12
    assert all(rect.exterior.distance(shapely.Point(p)) < 1e-9 for p in dense)
    assert shapely.Polygon(dense).symmetric_difference(rect).area < 1e-9
    assert dense.shape[0] >= 2.0 * (length + width) / EDGE_STEP


def test_the_lane_change_gets_the_turning_limit_the_road_leaves() -> None:
    from types import SimpleNamespace

    from ohmdrive.interop.commonroad.planner import PlanOptions, _turning_left

    frame = SimpleNamespace(s=np.arange(0.0, 100.0, 1.0), kappa=np.full(100, 0.1))
    corridor: Any = SimpleNamespace(frame=frame)
    task: Any = SimpleNamespace(source="x.xml")
    assert _turning_left(corridor, 0.0, 50.0, PlanOptions(), task) == 0.0  # no car limit
    # 1/5 - 0.1 = 0.1 1/m left: a 10 m radius for the lane change
    assert _turning_left(corridor, 0.0, 50.0, PlanOptions(min_turning_radius=5.0),
                         task) == pytest.approx(10.0)
    with pytest.raises(NoPathError, match=r"beyond the car.s turning limit \(radius 12.00 m\)"):
        _turning_left(corridor, 0.0, 50.0, PlanOptions(min_turning_radius=12.0), task)


def test_a_set_based_prediction_is_refused(scenarios: dict[str, Path], tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile
    from commonroad.geometry.shape import Rectangle
    from commonroad.prediction.prediction import Occupancy, SetBasedPrediction

    scenario, problems = CommonRoadFileReader(str(scenarios["curve-slow-car"])).open()
    car = scenario.obstacle_by_id(20)
    car.prediction = SetBasedPrediction(1, [Occupancy(1, Rectangle(4.5, 1.8))])
    bad = tmp_path / "set-based.xml"
    CommonRoadFileWriter(scenario, problems).write_to_file(str(bad),
                                                           OverwriteExistingFile.ALWAYS)
    err = _refused(bad, tmp_path, capsys)
    assert err.endswith("obstacle 20: has a set-based prediction (occupancy sets); ohmdrive "
                        "reads trajectory predictions only")


def test_a_shape_group_is_its_convex_hull() -> None:
    from commonroad.geometry.shape import Rectangle, ShapeGroup

    from ohmdrive.interop.commonroad.reader import _outline

    group = ShapeGroup([Rectangle(2.0, 1.0, np.array([0.0, 0.0])),
                        Rectangle(1.0, 3.0, np.array([3.0, 0.5]))])
    outline = _outline(group)
    hull = shapely.union(*[s.shapely_object for s in group.shapes]).convex_hull
    poly = shapely.Polygon(outline)
    assert poly.is_valid and poly.symmetric_difference(hull).area < 1e-9


def _wide_lane_with_road_works(path: Path) -> Path:
    """Two lanes, the ego's 3.5 m and a 4.5 m one to its left; 80 m of road works (a
    static 80 x 2 m box) in the ego lane; the goal beyond them in the ego lane."""
    from commonroad.geometry.shape import Rectangle
    from commonroad.scenario.obstacle import ObstacleType, StaticObstacle

    b = [generate._line(0, 300, y) for y in (0.0, 3.5, 8.0)]
    lanes = [generate._lanelet(1, b[0], b[1], adjacent_left=2,
                               adjacent_left_same_direction=True),
             generate._lanelet(2, b[1], b[2], adjacent_right=1,
                               adjacent_right_same_direction=True)]
    works = StaticObstacle(10, ObstacleType.ROAD_BOUNDARY, Rectangle(80.0, 2.0),
                           generate._state(110.0, 1.75, 0.0, 0.0, 0))
    pp = generate._problem(100, (10.0, 1.75, 0.0, 15.0), (250.0, 1.75), (40.0, 3.5), 0.0,
                           (120, 200))
    return generate._write(path, "ohmdrive-wide-lane", lanes, [works], pp)


def test_the_pass_holds_the_measured_centre_of_a_wider_lane(tmp_path: Path) -> None:
    """Lane centres come from the lanelets, not from multiples of one width: the left lane's
    centre is 1.75 + 2.25 = 4.0 m from the ego lane's (one width, the route's 3.5 m, would
    put it at 3.5 m), and the pass beside the 80 m road works holds it."""
    run = simulate_scenario(xml_scenario(_wide_lane_with_road_works(tmp_path / "w.xml")))
    assert run.refusal() is None
    corridor, plan = run.plan.corridor, run.plan
    assert corridor.lane_width == pytest.approx(3.5)
    assert corridor.lane_offsets[1] == pytest.approx(4.0, abs=1e-9)
    beside = (plan.s > 95.0) & (plan.s < 125.0)  # the middle of the works (70-150 m)
    assert float(np.median(plan.d[beside])) == pytest.approx(4.0, abs=0.05)
    # the works are one obstacle 80 m long: mapped, passed with the margin, not dropped
    assert not run.checks["collision"] and run.checks["goal_reached"]
    assert run.checks["min_clearance_m"] >= 0.3


def _merge_gaps(run: Any) -> tuple[float, float]:
    """The ego's front-to-rear gap behind the main-lane car (centre 10 + 12 t, 4.5 m long)
    when the ego's box first reaches the main lane (y > 3.5 m), and the smallest gap
    after that, from the simulated trajectory (shapely-free: both boxes are on a straight
    road, the ego's heading below 0.2 rad, its box's y extent taken with the heading)."""
    t = np.asarray(run.result.t)
    x, y, psi = (np.asarray(run.result[n]) for n in ("X", "Y", "psi"))
    half_l, half_w = 0.5 * 4.508, 0.5 * 1.610
    top = y + half_w * np.cos(psi) + half_l * np.abs(np.sin(psi))
    front = x + half_l * np.cos(psi) + half_w * np.abs(np.sin(psi))
    gap = (10.0 + 12.0 * t - 2.25) - front
    k = int(np.flatnonzero(top > 3.5)[0])
    return float(gap[k]), float(gap[k:].min())


def test_the_merge_slows_down_and_merges_behind_the_car(scenarios: dict[str, Path]) -> None:
    """The shipped merge: the car 5 m ahead on the main lane at the ego's speed blocks a
    merge at constant speed; the plan caps the cruise speed, one lane change, behind it."""
    from ohmdrive.interop.commonroad.run import speed_kind
    from ohmdrive.planning import Road
    from ohmdrive.planning.drivable import count_lane_changes

    run = simulate_scenario(xml_scenario(scenarios["merge"]))
    assert run.refusal() is None
    assert speed_kind(run.plan).startswith("cruise capped at")
    road = Road(lanes=2, lane_width=3.5, length=float(run.plan.path.x[-1]) + 1.0)
    assert count_lane_changes(run.plan.path, road) == 1
    entering, smallest = _merge_gaps(run)
    assert entering > 0.3 and smallest >= entering - 1e-6  # behind it, falling back
    assert run.checks["goal_reached"] and not run.checks["collision"]


def test_a_yield_when_a_capped_cruise_misses_the_goal_window(tmp_path: Path) -> None:
    """The same merge with the goal 30 m further and its window ending at 13 s: capped all
    the way the ego arrives too late, so it slows to the cap for a stretch, merges behind
    the car and accelerates again (a yield), keeping behind it to the goal."""
    from ohmdrive.interop.commonroad.run import speed_kind

    xml = generate.merge(tmp_path / "tight.xml", goal_x=150.0, steps=(80, 130))
    run = simulate_scenario(xml_scenario(xml))
    assert run.refusal() is None
    assert speed_kind(run.plan).startswith("yield: cruise capped at 9 m/s for ")
    v = np.asarray(run.plan.v)
    assert v.min() == pytest.approx(9.0, abs=1e-6) and v[-1] > 12.0  # slowed, then resumed
    entering, smallest = _merge_gaps(run)
    assert entering > 0.3 and smallest > 0.3
    assert run.checks["goal_reached"] and not run.checks["collision"]


def test_lanes_much_wider_than_the_planners_keep_their_centres_on_its_road(
        tmp_path: Path) -> None:
    """A 2.75 m ego lane beside two 3.75 m lanes: the planner's road is 3 x 2.75 m wide, so
    the leftmost lane's measured centre (8.375 m from the right edge) lies beyond it; the
    centre is kept within a quarter width of the lane's middle there, and the task plans."""
    b = [generate._line(0, 300, y) for y in (0.0, 2.75, 6.5, 10.25)]
    lanes = [generate._lanelet(1, b[0], b[1], adjacent_left=2,
                               adjacent_left_same_direction=True),
             generate._lanelet(2, b[1], b[2], adjacent_right=1,
                               adjacent_right_same_direction=True, adjacent_left=3,
                               adjacent_left_same_direction=True),
             generate._lanelet(3, b[2], b[3], adjacent_right=2,
                               adjacent_right_same_direction=True)]
    pp = generate._problem(100, (10.0, 1.375, 0.0, 15.0), (200.0, 1.375), (40.0, 2.75), 0.0,
                           (80, 200))
    xml = generate._write(tmp_path / "narrow.xml", "narrow-ego-lane", lanes, [], pp)
    from ohmdrive.interop.commonroad.run import plan_scenario

    _, plan = plan_scenario(xml_scenario(xml))
    corridor = plan.corridor
    assert corridor.lane_width == pytest.approx(2.75)
    assert corridor.lane_offsets == pytest.approx((0.0, 3.25, 7.0), abs=1e-9)
    w = 2.75
    # lane 1 at its measured 2.75 + 1.875 m (0.5 m from its middle), lane 2 clamped
    assert corridor.lane_centres() == pytest.approx((0.5 * w, 4.625, 2.5 * w + 0.25 * w),
                                                    abs=1e-9)
    assert main(["plan", str(xml), "--out", str(tmp_path / "out")]) == 0
