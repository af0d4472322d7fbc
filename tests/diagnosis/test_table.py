"""The [diagnosis] table: defaults and one test per documented error (one line, exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ohmdrive.cli import main
from ohmdrive.diagnosis import DiagnosisConfig
from ohmdrive.report import scenario_path
from ohmdrive.scenario import load_scenario

BASE = scenario_path("lane-change-nonlinear").read_text()
PAPER = scenario_path("paper-sine-fault").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_defaults(tmp_path: Path) -> None:
    s = load_scenario(_write(tmp_path, BASE + "\n[diagnosis]\n"))
    assert s.diagnosis == DiagnosisConfig(method="cusum", false_alarm_interval=3600.0)
    off = load_scenario(_write(tmp_path, BASE + "\n[diagnosis]\nenabled = false\n"))
    assert off.diagnosis is None
    assert load_scenario(_write(tmp_path, BASE)).diagnosis is None
    on = load_scenario(_write(tmp_path, BASE + "\n[diagnosis]\nreconfigure = true\n"))
    assert on.diagnosis == DiagnosisConfig(reconfigure=True)
    ekf = load_scenario(_write(tmp_path, BASE + '\n[diagnosis]\nestimator = "ekf"\n'))
    assert ekf.diagnosis == DiagnosisConfig(estimator="ekf")


ERRORS = {
    "unknown-method": (BASE + '\n[diagnosis]\nmethod = "sprt"\n', "diagnosis.method",
                       "must be one of 'cusum', 'glr'"),
    "zero-interval": (BASE + "\n[diagnosis]\nfalse_alarm_interval = 0.0\n",
                      "diagnosis.false_alarm_interval", "> 0"),
    "negative-interval": (BASE + "\n[diagnosis]\nfalse_alarm_interval = -5.0\n",
                          "diagnosis.false_alarm_interval", "> 0"),
    "paper-plant": (PAPER + "\n[diagnosis]\n", "vehicle.model", "not support 'paper'"),
    "unknown-estimator": (BASE + '\n[diagnosis]\nestimator = "ukf"\n', "diagnosis.estimator",
                          "must be one of 'kf', 'ekf'"),
    "unknown-key": (BASE + "\n[diagnosis]\nthreshold = 3.0\n", "diagnosis.threshold",
                    "unknown key"),
}


@pytest.mark.parametrize("case", list(ERRORS))
def test_bad_diagnosis_table_is_one_line_exit_2(tmp_path: Path, case: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    text, key, message = ERRORS[case]
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("ohmdrive: error: ")
    assert f"{path}: {key}: " in err
    assert message in err
    assert not out.exists()
