"""What report.html and report.md say, and that the page needs nothing from outside.

The prose is written from the runs: changing a scenario's fault changes every sentence and
title that states it. The page is self-contained: no element loads anything but a
``data:`` URI. A 10,000-scenario sweep report stays under 20 MB (aggregated and decimated,
and the page says so); its heat-map cells are the medians pandas computes independently.
"""

from __future__ import annotations

import json
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ohmdrive.describe import fault_text, scenario_text
from ohmdrive.faults import ActuatorFault
from ohmdrive.report import REPRODUCED, Run, _figures, _report, run_scenario, scenario_path
from ohmdrive.scenario import load_scenario
from ohmdrive.webreport.page import esc
from ohmdrive.webreport.reports import MAX_RUN_POINTS, sweep_cells, sweep_report


class _Loads(HTMLParser):
    """Every URL an element of the page would load or link to."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str, str]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if name in ("src", "href", "srcset", "poster", "data") and value:
                self.urls.append((tag, name, value))


@pytest.mark.parametrize("name", ["reproduce", "compare", "sweep", "simulate"])
def test_report_is_self_contained(name: str, reports: dict[str, Path]) -> None:
    text = (reports[name] / "report.html").read_text()
    parser = _Loads()
    parser.feed(text)
    outside = [u for u in parser.urls if not u[2].startswith("data:")]
    assert outside == []
    assert "<script src" not in text and "cdn.bokeh.org" not in text.split("<body>")[1]
    assert text.count("/* BEGIN bokeh.min.js */") == 1  # BokehJS is inline


def test_simulate_report_states_the_run(reports: dict[str, Path]) -> None:
    folder = reports["simulate"]  # lane-change-fault with --set fault.p=0.5
    text = (folder / "report.html").read_text()
    s = load_scenario(folder / "scenario.toml", {"fault.p": 0.5})
    assert s.fault is not None
    assert fault_text(s.fault).startswith("fault p = 0.5, d = ")
    assert esc(fault_text(s.fault)) in text
    assert esc(scenario_text(s)) in text
    assert "fault.p = 0.5" in text  # the override, listed under the scenario as written
    assert (folder / "scenario.toml").read_text().splitlines()[0] in text
    metrics = json.loads((folder / "metrics.json").read_text())
    assert f'data-key="rms_error" data-value="{metrics["rms_error"]!r}"' in text
    assert "ohmdrive simulate" in text and "--set fault.p=0.5" in text  # the command


def _short_runs(fault: ActuatorFault) -> dict[str, dict[str, Run]]:
    """The reproduced scenarios, 2 s long, each with ``fault`` injected."""
    runs: dict[str, dict[str, Run]] = {}
    for name in REPRODUCED:
        per = {}
        for ctrl in ("backstepping", "rbf-ftc"):
            s = load_scenario(scenario_path(name), {
                "controller.kind": ctrl, "simulation.duration": 2.0,
                "simulation.settle_time": 0.0,
                "fault": {"t": fault.t, "p": fault.p, "d": fault.d}})
            per[ctrl] = run_scenario(s)
        runs[name] = per
    return runs


def test_prose_and_titles_follow_the_scenarios() -> None:
    fault = ActuatorFault(t=1.25, p=0.55, d=0.125)
    runs = _short_runs(fault)
    said = "fault p = 0.55, d = 0.125 rad at t = 1.25 s"
    md = _report(runs, ["a.png"])
    assert md.count(said) == len(REPRODUCED)
    assert "0.7" not in md.split("| scenario |")[0]  # the paper's fault is nowhere in the prose
    assert "metrics over t >= 0 s" in md and "2 s" in md
    titles = {name: fig.axes[0].get_title() for name, fig in _figures(runs).items()}
    assert said in titles["fig8_tracking_fault.png"]
    assert said in titles["fig9_error_fault.png"]
    assert said in titles["fig10_lane_change_fault.png"]
    assert not any("p = 0.7" in t for t in titles.values())


def test_changed_reference_changes_the_sentence() -> None:
    s = load_scenario(scenario_path("paper-sine"), {"reference.amplitude": 2.5,
                                                    "reference.omega": 0.5})
    assert "the sine y_d = 2.5 sin(0.5 t)" in scenario_text(s)
    changed = replace(s, fault=ActuatorFault(t=4.0, p=0.9, d=0.0))
    assert "fault p = 0.9, d = 0 rad at t = 4 s" in scenario_text(changed)


def _synthetic_sweep(n: int) -> pd.DataFrame:
    """A fault-pdt-shaped table: n scenarios on a 20 x 20 x 25 grid, two controllers."""
    rng = np.random.default_rng(3)
    p = np.tile(np.linspace(0.1, 1.0, 20), n // 20 + 1)[:n]
    d = np.repeat(np.linspace(0.0, 1.0, 20), n // 20 + 1)[:n]
    t = rng.uniform(2.0, 14.0, n)
    frames = []
    for k, ctrl in enumerate(("backstepping", "rbf-ftc")):
        rms = np.exp(rng.normal(-1.0 + 2.0 * k * d, 0.5))
        rms[rng.random(n) < 0.01] = np.nan  # a few diverged runs
        frames.append(pd.DataFrame({"scenario": np.arange(n), "controller": ctrl,
                                    "fault.p": p, "fault.d": d, "fault.t": t,
                                    "rms_error": rms, "failed": (rms > 1.0) | np.isnan(rms)}))
    return pd.concat(frames, ignore_index=True)


def test_sweep_report_of_10000_runs_stays_under_20_mb() -> None:
    df = _synthetic_sweep(10_000)
    page = sweep_report(df, "big", "# sweep file", None, ("backstepping", "rbf-ftc"),
                        ["fault.p", "fault.d", "fault.t"], ("fault.p", "fault.d"),
                        ["a summary line"], "ohmdrive sweep big.toml --out x")
    assert len(page.encode()) < 20e6
    assert f"Decimated: {MAX_RUN_POINTS} runs per controller drawn at random" in page
    assert "Aggregated: each cell is the median RMS error" in page


def test_sweep_cells_are_the_medians_of_their_runs() -> None:
    df = _synthetic_sweep(2000)
    cells = sweep_cells(df, "rbf-ftc", "fault.p", "fault.d")
    sub = df[df.controller == "rbf-ftc"]
    expected = sub.groupby(["fault.p", "fault.d"]).agg(
        rms=("rms_error", "median"), failed=("failed", "mean"), runs=("rms_error", "size"))
    got = cells.set_index(["x", "y"]).sort_index()
    expected.index.names = ["x", "y"]
    expected = expected.sort_index()
    assert len(got) == len(expected) == 400
    np.testing.assert_allclose(got["rms"], expected["rms"], rtol=1e-12)
    np.testing.assert_allclose(got["failed"], expected["failed"], rtol=1e-12)
    assert (got["runs"].to_numpy() == expected["runs"].to_numpy()).all()
    assert got["width"].to_numpy() == pytest.approx(0.9 / 19)
