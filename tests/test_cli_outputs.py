"""What `ohmdrive simulate` and `ohmdrive reproduce` write."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from ohmdrive.cli import main
from ohmdrive.metrics import METRIC_NAMES

SCEN = Path(__file__).resolve().parents[1] / "scenarios"


def test_simulate_writes_trace_and_metrics(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["simulate", str(SCEN / "paper-sine-fault.toml"), "--out", str(out),
                 "--set", "simulation.duration=5.0"]) == 0
    trace = pd.read_csv(out / "trace.csv")
    for col in ("t", "y_ref", "y", "vy", "psi", "r", "delta_cmd", "delta"):
        assert col in trace.columns
    assert len(trace) == 5001 and trace["t"].iloc[-1] == pytest.approx(5.0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {*METRIC_NAMES, "diverged", "diverged_at"}
    assert metrics["diverged"] is False and metrics["diverged_at"] is None
    assert metrics["rms_error_after_fault"] < 0.05
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "report.html", "run.json",
                                                     "scenario.toml", "trace.csv"]


def test_controller_override(tmp_path: Path) -> None:
    out = tmp_path / "bs"
    assert main(["simulate", str(SCEN / "paper-sine-fault.toml"), "--out", str(out),
                 "--controller", "backstepping", "--set", "simulation.duration=5.0"]) == 0
    assert json.loads((out / "metrics.json").read_text())["rms_error_after_fault"] > 1.0


def test_reproduce_writes_figures_metrics_and_report(reports: dict[str, Path]) -> None:
    out = reports["reproduce"]  # `ohmdrive reproduce --out DIR --quiet`, run once a session
    names = {p.name for p in out.iterdir()}
    assert {"fig6_tracking.png", "fig7_error.png", "fig8_tracking_fault.png",
            "fig9_error_fault.png", "fig_estimates.png", "metrics.json", "report.md",
            "report.html", "anim_fig10_lane_change.gif", "anim_lane_change_bicycle.gif"} <= names
    assert not [n for n in names if n.startswith(".")]  # no temporary files left
    metrics = json.loads((out / "metrics.json").read_text())["scenarios"]
    assert set(metrics["paper-sine-fault"]) == {"backstepping", "rbf-ftc"}
    assert metrics["paper-sine-fault"]["rbf-ftc"]["rms_error_after_fault"] <= 0.02
    assert "| paper-sine-fault | rbf-ftc |" in (out / "report.md").read_text()


@pytest.mark.parametrize("command", ["simulate", "reproduce"])
def test_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "--out" in capsys.readouterr().out
