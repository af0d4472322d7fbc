"""The lane change tracked through a fault (issue: planner), and `ohmdrive plan`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ohmdrive.cli import main
from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario, plan_scenario
from sim_cache import run

LC = scenario_path("paper-lane-change-fault")
BLOCKED = ('[{x = 50.0, y = 1.75, length = 4.5, width = 1.8}, '
           '{x = 50.0, y = 5.25, length = 4.5, width = 1.8}]')


def test_paper_lane_change_fault_fig10() -> None:
    ftc = run("paper-lane-change-fault", controller__kind="rbf-ftc").metrics
    bs = run("paper-lane-change-fault", controller__kind="backstepping").metrics
    assert ftc["rms_error_after_fault"] <= 0.02
    assert bs["rms_error_after_fault"] >= 10 * ftc["rms_error_after_fault"]


def test_bicycle_lane_change_through_a_realistic_fault() -> None:
    r = run("lane-change-fault", controller__kind="rbf-ftc")
    res, lim = r.result, r.scenario.limits
    assert lim is not None
    after = res.t >= r.scenario.fault.t
    assert np.max(np.abs(res["error"][after])) < 0.1
    assert r.metrics["peak_steer"] <= lim.steer_max
    # the car ends in the target lane's centre
    pb = r.scenario.planning
    assert res["Y"][-1] == pytest.approx(pb.road.lane_center(pb.config.target_lane), abs=0.05)


def test_reference_follows_the_path_by_the_chain_rule() -> None:
    res = run("lane-change-fault", controller__kind="rbf-ftc").result
    d_ref = np.gradient(res["y_ref"], res.t)
    inner = slice(5, -5)
    assert np.allclose(d_ref[inner], res["y_ref_dot"][inner], atol=2e-3)


def test_plan_command_writes_paths_and_figure(tmp_path: Path) -> None:
    out = tmp_path / "plan"
    assert main(["plan", str(LC), "--out", str(out)]) == 0
    path = pd.read_csv(out / "path.csv")
    raw = pd.read_csv(out / "raw_path.csv")
    assert list(path.columns) == ["x", "y", "psi", "kappa"]
    assert list(raw.columns) == ["x", "y"]
    assert (out / "plan.png").stat().st_size > 10_000
    s = load_scenario(LC)
    assert path["y"].iloc[0] == pytest.approx(s.planning.config.start_y)
    assert path["y"].iloc[-1] == pytest.approx(s.planning.road.lane_center(1))


def test_blocked_road_is_a_no_path_error(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    s = load_scenario(LC, {"obstacles": _obstacles(BLOCKED)})
    with pytest.raises(NoPathError):
        plan_scenario(s)
    for cmd in ("plan", "simulate"):
        out = tmp_path / cmd
        assert main([cmd, str(LC), "--out", str(out), "--set", f"obstacles={BLOCKED}"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "no collision-free path" in err and "obstacles" in err
        assert not out.exists()


def _obstacles(text: str) -> list[dict[str, float]]:
    import tomllib

    value: list[dict[str, float]] = tomllib.loads(f"v = {text}")["v"]
    return value


PLANNER_ERRORS = {
    "obstacle-off-road": ({"obstacles": [{"x": 50.0, "y": 9.0, "length": 4.5, "width": 1.8}]},
                          "obstacles[0].y"),
    "negative-size": ({"obstacles": [{"x": 50.0, "y": 1.75, "length": -4.5, "width": 1.8}]},
                      "obstacles[0].length"),
    "no-such-lane": ({"planner.target_lane": 3}, "planner.target_lane"),
    "station-step": ({"planner.station_step": 500.0}, "planner.station_step"),
    "start-in-obstacle": ({"obstacles": [{"x": 1.0, "y": 1.75, "length": 4.5, "width": 1.8}]},
                          "planner.start_y"),
    "unknown-planner-key": ({"planner.metod": "current"}, "planner.metod"),
    "bad-method": ({"planner.method": "shortest"}, "planner.method"),
    "lane-change-without-road": ({"road": None}, "road"),
    "obstacle-beyond-road-end": ({"obstacles": [{"x": 500.0, "y": 1.75, "length": 4.5,
                                                 "width": 1.8}]}, "obstacles[0].x"),
    "off-the-end-of-the-road": ({"vehicle.vx": 60.0}, "simulation.duration"),
    "lattice-too-fine": ({"planner.station_step": 0.05, "planner.lateral_step": 0.01,
                          "road.length": 1000.0}, "planner.station_step"),
}


@pytest.mark.parametrize("case", sorted(PLANNER_ERRORS))
def test_planner_input_errors(case: str) -> None:
    overrides, key = PLANNER_ERRORS[case]
    if overrides == {"road": None}:
        from ohmdrive.scenario import parse_scenario, read_toml

        data = read_toml(LC)
        del data["road"]
        with pytest.raises(ScenarioError) as info:
            parse_scenario(data)
    else:
        with pytest.raises(ScenarioError) as info:
            build_closed_loop(load_scenario(LC, overrides))
    assert info.value.key == key
