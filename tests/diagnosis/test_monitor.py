"""The monitor on simulated runs of the realistic setup (lane-change-nonlinear, 10 m/s)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from ohmdrive.diagnosis import DiagnosisConfig
from ohmdrive.diagnosis.isolation import GROUPS, ISOLATION_GROUPS, SIGNATURES, isolate
from ohmdrive.diagnosis.monitor import MEASURED, diagnose
from ohmdrive.diagnosis.run import diagnose_scenario, plant_of
from ohmdrive.report import Run, run_scenario, scenario_path
from ohmdrive.scenario import Scenario, parse_scenario, read_toml
from ohmdrive.sim.result import SimulationResult

ONSET = 2.5  # s: sensor faults added to the recorded measurements from here
LOOSE = 1e7  # s: a loose target mean time between false alarms


def scenario(fault: bool, diagnosis: bool = False) -> Scenario:
    data = read_toml(scenario_path("lane-change-nonlinear"))
    data["simulation"]["duration"] = 5.0
    if not fault:
        data.pop("fault")
    if diagnosis:
        data["diagnosis"] = {"method": "cusum"}
    return parse_scenario(data)


@cache
def run(fault: bool, diagnosis: bool = False) -> Run:
    return run_scenario(scenario(fault, diagnosis))


@pytest.mark.parametrize("method", ["cusum", "glr"])
@pytest.mark.parametrize("estimator", ["kf", "ekf"])
def test_fault_free_run_raises_no_alarm_at_a_loose_threshold(method: str, estimator: str
                                                             ) -> None:
    s = scenario(fault=False)
    rep = diagnose_scenario(s, run(False).result,
                            DiagnosisConfig(method=method, false_alarm_interval=LOOSE,
                                            estimator=estimator))
    assert rep.alarm_times.size == 0
    assert rep.metrics() == {"detected_at": None, "isolated": None, "false_alarms": 0,
                             "detection_delay": None}


@pytest.mark.parametrize("method", ["cusum", "glr"])
def test_actuator_fault_is_detected_and_isolated(method: str) -> None:
    """p = 0.5, d = 0.03 rad at t = 1.6 s, mid-lane-change (the shipped scenario's fault).

    Hand check: the bias reaches the wheels through the rate limit (0.4 rad/s), so the
    steering error grows as 0.4 t and the yaw-rate error as g2 0.2 t^2 (dyna:
    g2 = lf cf / Iz = 61.8 1/s^2): 0.011 rad/s after 30 ms, 7 standard deviations of the
    block-averaged yaw-rate noise (0.005 / sqrt(10) rad/s). The GLR (threshold 23.3 with the
    13 tests of rbf-ftc) crosses in a sample or two: with the 10 ms sensor delay and up to
    one 10 ms block, 0.03-0.07 s.
    The CUSUM's statistic grows by ``x_k - 1/2`` per sample with ``x_k ~ 0.78 k^2``
    (k: samples since the error started), so it needs about 0.26 n^3 > 37.6 (its threshold
    at 3600 s since the curves' calibration), n = 5-6 samples if the whole error reached the
    innovation, more since the filter's gain absorbs part of it: 0.05-0.10 s with the delay
    and the block. The fault enters every filter through the input, so all three isolation
    residuals fire (signature 1 1 1 = actuator)."""
    s = scenario(fault=True)
    rep = diagnose_scenario(s, run(True).result, DiagnosisConfig(method=method))
    assert rep.false_alarms == 0
    assert rep.isolated == "actuator"
    assert rep.fired == (1, 1, 1)
    low, high = (0.05, 0.10) if method == "cusum" else (0.03, 0.07)
    assert rep.detection_delay is not None and low <= rep.detection_delay <= high


SENSOR_FAULTS = {  # signal, kind, size (the target sizes)
    "sensor-bias:y": ("y", "bias", 0.2), "sensor-bias:psi": ("psi", "bias", 0.01),
    "sensor-bias:r": ("r", "bias", 0.005), "sensor-stuck:y": ("y", "stuck", 0.0),
    "sensor-stuck:psi": ("psi", "stuck", 0.0), "sensor-stuck:r": ("r", "stuck", 0.0)}


def with_sensor_fault(result: SimulationResult, signal: str, kind: str, value: float
                      ) -> np.ndarray:
    z = np.column_stack([result[c] for c in MEASURED])
    on = result.t >= ONSET - 1e-12
    col = ("y", "psi", "r").index(signal)
    z[on, col] = z[on, col] + value if kind == "bias" else z[int(np.argmax(on)), col]
    return z


@pytest.mark.parametrize("method", ["cusum", "glr"])
@pytest.mark.parametrize("expected", list(SENSOR_FAULTS))
def test_sensor_fault_is_detected_and_isolated(expected: str, method: str) -> None:
    """A sensor fault added to the recorded measured signal after the onset.

    The monitor is downstream of the measurement: it sees only the command and the measured
    signals. Adding the fault to the recorded measurement is therefore exactly what the
    monitor would see of that sensor fault, and a legitimate open-loop test of the monitor
    (the controller's reaction to the faulty sensor is not simulated; the fault kinds of the
    fault interface will test that closed-loop)."""
    s = scenario(fault=False)
    res = run(False).result
    signal, kind, value = SENSOR_FAULTS[expected]
    rep = diagnose(res, plant_of(s), DiagnosisConfig(method=method), onset=ONSET,
                   measured=with_sensor_fault(res, signal, kind, value))
    assert rep.false_alarms == 0
    assert rep.isolated == expected
    assert rep.detection_delay is not None and rep.detection_delay < 0.5


def test_signatures_are_the_leave_one_out_structure() -> None:
    """The signature matrix follows from GROUPS: a sensor's residual is 0 exactly where the
    group leaves it out; the actuator enters every group; all columns differ (isolable)."""
    for s in ("y", "psi", "r"):
        expected = tuple(int(s in GROUPS[g]) for g in ISOLATION_GROUPS)
        assert SIGNATURES[f"sensor:{s}"] == expected
    assert SIGNATURES["actuator"] == (1, 1, 1)
    assert len(set(SIGNATURES.values())) == len(SIGNATURES)
    assert isolate((1, 0, 0)) is None


def test_metrics_and_trace_gain_the_diagnosis() -> None:
    r = run(True, diagnosis=True)
    assert r.metrics["diagnosis"]["isolated"] == "actuator"  # type: ignore[index]
    for g, signals in GROUPS.items():
        assert f"alarm_{g}" in r.result
        for sig in signals:
            assert len(r.result[f"res_{g}_{sig}"]) == len(r.result.t)
    flags = r.result["alarm_all"]
    assert set(np.unique(flags)) <= {0.0, 1.0}
    first = r.result.t[np.argmax(flags > 0)]
    assert first == pytest.approx(r.metrics["diagnosis"]["detected_at"], abs=2e-3)  # type: ignore[index]


@pytest.mark.parametrize("method", ["cusum", "glr"])
def test_the_compiled_replay_of_a_trace_is_the_offline_monitors_report(method: str) -> None:
    """``ohmdrive simulate``'s report (the compiled monitor reading the trace step by step)
    against the offline NumPy monitor over the same trace, the independent oracle."""
    s = scenario(fault=True)
    res = run(True).result
    cfg = DiagnosisConfig(method=method)
    compiled_rep = diagnose_scenario(s, res, cfg)
    oracle = diagnose(res, plant_of(s), cfg, onset=res.fault_onset)
    assert compiled_rep.metrics() == pytest.approx(oracle.metrics())
    assert compiled_rep.isolated == oracle.isolated == "actuator"
    got, want = compiled_rep.trace_columns(res.t), oracle.trace_columns(res.t)
    assert list(got) == list(want)
    for name in want:
        np.testing.assert_allclose(got[name], want[name], rtol=1e-9, atol=1e-9,
                                   err_msg=name)
