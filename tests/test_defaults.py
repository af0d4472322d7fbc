"""Defaults (issue 9, items 1-2): physical by default, and no key the user never wrote makes a
valid file invalid, for every command that reads a file (simulate, plan, sweep)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from ohmdrive.cli import main
from ohmdrive.planning.qp import TOLERANCE_PAD
from ohmdrive.report import REPRODUCED, scenario_path
from ohmdrive.scenario import (
    DEFAULT_SETTLE_TIME,
    SETTLE_FRACTION,
    build_closed_loop,
    load_planning,
    load_scenario,
    parse_scenario,
)
from ohmdrive.sim import simulate
from ohmdrive.vehicle import BicycleModel

SINE = """name = "sine"
[vehicle]
vx = 10.0
[reference]
kind = "sine"
amplitude = 1.0
omega = 0.5
[controller]
kind = "rbf-ftc"
[simulation]
duration = {duration}
dt = 1e-3
"""

STEP_1S = """name = "short-step"
[vehicle]
vx = 20.0
[reference]
kind = "step-steer"
steer = 0.02
t0 = 0.2
[simulation]
duration = 1.0
dt = 1e-3
"""

PLAN_ONLY = """[vehicle]
vx = 10.0
[road]
lanes = 2
lane_width = 3.5
length = 100.0
[[obstacles]]
x = 50.0
y = 1.75
length = 4.5
width = 1.8
[planner]
start_y = 1.75
target_lane = 1
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_scenario_without_model_runs_the_bicycle_model(tmp_path: Path) -> None:
    s = load_scenario(_write(tmp_path, SINE.format(duration=3.0)))
    assert s.model == "bicycle"
    assert s.limits is not None  # physical: the preset's steering limits are on
    assert s.start == "on-reference"
    loop = build_closed_loop(s)
    assert isinstance(loop.model, BicycleModel)
    res = simulate(loop, s.duration, s.dt)
    assert res.model == "bicycle" and "Y" in res.state_names and "X" in res.state_names


@pytest.mark.parametrize("name", REPRODUCED)
def test_the_paper_scenarios_name_their_model(name: str) -> None:
    # the figures reproduce the paper only if its files say model = "paper" themselves
    text = scenario_path(name).read_text()
    expected = "bicycle" if name == "lane-change-fault" else "paper"
    assert f'model = "{expected}"' in text


def test_a_1s_step_steer_without_settle_time_and_controller_simulates(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, STEP_1S)
    s = load_scenario(path)
    assert s.settle_time == 0.0 and s.controller == "open-loop"
    out = tmp_path / "o"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["peak_steer"] == pytest.approx(0.02)


@pytest.mark.parametrize("duration,settle", [(1.0, 0.2), (5.0, 1.0), (10.0, 2.0), (20.0, 2.0)])
def test_default_settle_time_adapts_to_the_run(tmp_path: Path, duration: float,
                                               settle: float) -> None:
    s = load_scenario(_write(tmp_path, SINE.format(duration=duration)))
    assert s.settle_time == pytest.approx(settle)
    assert s.settle_time == pytest.approx(min(DEFAULT_SETTLE_TIME, SETTLE_FRACTION * duration))


def test_a_written_settle_time_past_the_end_is_still_an_error(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]
                                                              ) -> None:
    path = _write(tmp_path, SINE.format(duration=1.0) + "settle_time = 2.0\n")
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "simulation.settle_time" in err
    assert "shorter than the duration" in err


def test_a_fast_sine_on_the_bicycle_starts_at_rest_by_default(tmp_path: Path) -> None:
    # amplitude * omega = 12 m/s > vx = 10 m/s: on-reference is unreachable, so the default
    # is rest; written explicitly, on-reference is refused (tests/test_cli_errors.py)
    text = SINE.format(duration=2.0).replace("amplitude = 1.0", "amplitude = 12.0") \
        .replace("omega = 0.5", "omega = 1.0")
    s = load_scenario(_write(tmp_path, text))
    assert s.start == "rest"
    build_closed_loop(s)


def test_a_plan_only_file_plans(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, PLAN_ONLY, "road.toml")
    name, problem = load_planning(path)
    assert name == "road" and len(problem.obstacles) == 1
    out = tmp_path / "o"
    assert main(["plan", str(path), "--out", str(out)]) == 0
    df = pd.read_csv(out / "path.csv")
    assert df["y"].iloc[0] == pytest.approx(1.75)
    # the qp path ends at the target lane's centre to the optimizer's tolerance (qp.TOLERANCE_PAD)
    assert df["y"].iloc[-1] == pytest.approx(problem.road.lane_center(1), abs=TOLERANCE_PAD)
    assert capsys.readouterr().out.startswith("road: current path")


def test_plan_reads_a_full_scenario_too(tmp_path: Path) -> None:
    name, problem = load_planning(scenario_path("paper-lane-change-fault"))
    assert name == "paper-lane-change-fault"
    assert problem == load_scenario(scenario_path("paper-lane-change-fault")).planning


@pytest.mark.parametrize("edit,key,words", [
    ("[planner]\n", "road", "is required"),  # no [road]: replaced below
    ("target_lane = 1", "planner.target_lane", "must be an integer"),
    ("[vehicle]\n", "colour", "unknown key"),
])
def test_plan_only_input_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                edit: str, key: str, words: str) -> None:
    if key == "road":
        text = PLAN_ONLY.replace("[road]\nlanes = 2\nlane_width = 3.5\nlength = 100.0\n", "")
    elif key == "colour":
        text = 'colour = "red"\n' + PLAN_ONLY
    else:
        text = PLAN_ONLY.replace(edit, 'target_lane = "left"')
    path = _write(tmp_path, text)
    out = tmp_path / "o"
    assert main(["plan", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{path}: {key}: " in err and words in err
    assert not out.exists()


def test_a_plan_only_file_is_not_a_simulation(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    # simulate still needs what it simulates, and says which table is missing
    path = _write(tmp_path, 'name = "road"\n' + PLAN_ONLY)
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "reference: is required" in capsys.readouterr().err


def test_a_sweep_of_short_runs_without_settle_time(tmp_path: Path) -> None:
    # the base sets no settle_time and the duration axis reaches 1 s: every run is valid
    from ohmdrive.sweep.spec import load_sweep

    text = ('[sweep]\nname = "short"\ncontrollers = ["rbf-ftc"]\n'
            + "\n".join(line.replace("[", "[base.", 1) if line.startswith("[") else line
                        for line in SINE.format(duration=3.0).splitlines()[1:])
            + '\n[axes]\n"simulation.duration" = {values = [1.0, 3.0]}\n')
    text = text.replace("[sweep]", '[base]\nname = "sine"\n[sweep]', 1)
    spec = load_sweep(_write(tmp_path, text, "sweep.toml"))
    assert spec.n_scenarios == 2


def test_inline_scenarios_get_the_same_defaults() -> None:
    s = parse_scenario({"name": "x", "vehicle": {}, "reference": {"kind": "step-steer",
                                                                  "steer": 0.01},
                        "simulation": {"duration": 0.5, "dt": 1e-3}})
    assert (s.model, s.controller, s.settle_time, s.start) == ("bicycle", "open-loop", 0.0,
                                                               "on-reference")


def test_overrides_never_edit_the_values_they_are_given() -> None:
    from ohmdrive.scenario import apply_overrides

    faults = [{"kind": "actuator", "t": 1.0, "p": 0.5}]
    out = apply_overrides({}, {"faults": faults, "faults[0].t": 2.0})
    assert out["faults"][0]["t"] == 2.0
    assert faults == [{"kind": "actuator", "t": 1.0, "p": 0.5}]
