"""``ohmdrive diagnose``: a campaign's statistics, and one test per documented error."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ohmdrive.cli import main
from ohmdrive.diagnosis.campaign import INTERVALS, case_name, expected_label
from ohmdrive.faults import ActuatorFault
from ohmdrive.faults.actuator_stuck import ActuatorStuck
from ohmdrive.faults.sensor_bias import SensorBias
from ohmdrive.faults.sensor_stuck import SensorStuck

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "diagnosis-realistic.toml"
PAPER = ROOT / "src" / "ohmdrive" / "scenarios" / "paper-sine-fault.toml"


def sweep(tmp_path: Path, base: Path = BASE, extra: str = "") -> Path:
    """Two 3 s runs on the lane change: fault-free (a null fault) and a stuck yaw rate."""
    path = tmp_path / "campaign.toml"
    path.write_text(f'''
[sweep]
name = "tiny"
base = "{base}"
samples = 1
seed = 1
[set]
"simulation.duration" = 3.0
{extra}
[axes]
"faults" = {{values = [[{{kind = "actuator", t = 1.5, p = 1.0}}],
                      [{{kind = "sensor-stuck", t = 1.5, signal = "r"}}]]}}
"vehicle.vx" = {{min = 10.0, max = 25.0, random = "uniform"}}
''')
    return path


def test_labels_and_case_names() -> None:
    assert expected_label(None) is None
    assert expected_label(ActuatorFault(t=1.0, p=0.7)) == "actuator"
    assert expected_label(ActuatorStuck(t=1.0)) == "actuator"
    assert expected_label(SensorBias(t=1.0, signal="y", value=0.2)) == "sensor-bias:y"
    assert expected_label(SensorStuck(t=1.0, signal="r")) == "sensor-stuck:r"
    assert case_name(None) == "fault-free"
    assert case_name(ActuatorFault(t=1.0, p=0.7)) == "actuator p=0.7"
    assert case_name(SensorBias(t=2.0, signal="psi", value=0.01)) == \
        "sensor-bias signal=psi value=0.01"


def test_a_campaign_writes_its_statistics(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    """The stuck yaw rate is caught by its stuck test in the first whole block after the
    onset plus the 10 ms delay (delay < 50 ms) and labelled; the fault-free run's 2.5 s
    after the warm-up and the faulted run's 1.0 s before its onset are the fault-free
    driving; the ROC has one point per interval and a detection probability in [0, 1]."""
    out = tmp_path / "out"
    assert main(["diagnose", str(sweep(tmp_path)), "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == {"diagnosis.json", "diagnosis.md", "roc.png",
                                               "delays.png"}
    data = json.loads((out / "diagnosis.json").read_text())
    summary, runs = data["summary"], data["runs"]
    assert summary["runs"] == 2 and len(runs) == 2
    assert [r["case"] for r in runs] == ["fault-free", "sensor-stuck signal=r"]
    assert runs[0]["vx"] == runs[1]["vx"]  # one draw, both cases
    assert runs[0]["onset"] is None and runs[1]["onset"] == 1.5
    for method in ("cusum", "glr"):
        m = summary[method]
        case = m["cases"]["sensor-stuck signal=r"]
        assert case["missed"] == 0 and 0.0 < case["delay_median"] < 0.05
        assert m["confusion"] == {"sensor-stuck:r": {"sensor-stuck:r": 1}}
        assert m["isolation_accuracy"] == 1.0
        assert m["false_alarms"]["hours"] == pytest.approx((2.5 + 1.0) / 3600.0, abs=1e-9)
        assert len(m["roc"]["interval"]) == len(INTERVALS)
        assert all(0.0 <= p <= 1.0 for p in m["roc"]["all"])
    assert "| sensor-stuck signal=r | 1 | 0 (0.0%; <= 95.0%)" in (out / "diagnosis.md").read_text()


def test_a_campaign_keeps_the_base_estimator(tmp_path: Path) -> None:
    """The campaign sets the monitor's method, interval and reconfiguration, but the
    filters are the base scenario's: ``diagnosis.estimator = "ekf"`` runs the EKF."""
    from ohmdrive.diagnosis.campaign import _scenario
    from ohmdrive.sweep.spec import load_sweep

    for extra, want in (("", "kf"), ('"diagnosis.estimator" = "ekf"', "ekf")):
        spec = load_sweep(sweep(tmp_path, extra=extra))
        draws = spec.random_values() if spec.random_axes else None
        s, _ = _scenario(spec, draws, 1, spec.controllers[0], 0, 3600.0)
        assert s.diagnosis is not None and s.diagnosis.estimator == want
        assert s.diagnosis.method == "cusum" and not s.diagnosis.reconfigure


ERRORS = {
    "unknown-method": (BASE, '"diagnosis.method" = "sprt"', "diagnosis.method",
                       "must be one of 'cusum', 'glr'"),
    "zero-interval": (BASE, '"diagnosis.false_alarm_interval" = 0.0',
                      "diagnosis.false_alarm_interval", "> 0"),
    "paper-plant": (PAPER, '"fault.t" = 1.0', "vehicle.model", "not support 'paper'"),
    # the campaign runs in the batch runner: an MPC is refused before anything is written
    "mpc": (BASE, '"controller.kind" = "mpc"', "controller.kind", "no compiled law"),
}


@pytest.mark.parametrize("case", list(ERRORS))
def test_bad_campaign_is_one_line_exit_2(tmp_path: Path, case: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    base, extra, key, message = ERRORS[case]
    path = sweep(tmp_path, base, extra)
    out = tmp_path / "out"
    assert main(["diagnose", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("ohmdrive: error: ")
    assert str(path) in err and key in err and message in err
    assert not out.exists()


def test_missed_upper_bound_is_clopper_pearsons() -> None:
    from scipy.stats import binom

    from ohmdrive.diagnosis.campaign import missed_upper_bound

    # none missed: P(0 of n) = (1 - p)^n = 0.05 at the bound (the "rule of three")
    assert missed_upper_bound(0, 300) == pytest.approx(1.0 - 0.05 ** (1.0 / 300), rel=1e-12)
    # k missed: the p at which k or fewer misses have probability 0.05
    p = missed_upper_bound(12, 30)
    assert binom.cdf(12, 30, p) == pytest.approx(0.05, rel=1e-9)
    assert missed_upper_bound(30, 30) == 1.0
