"""The online monitor in the closed loop: the offline monitor's numbers, and reconfiguration."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from typing import Any

import numpy as np
import pytest

from ohmdrive.diagnosis import DiagnosisConfig
from ohmdrive.diagnosis.monitor import diagnose
from ohmdrive.diagnosis.online import OnlineMonitor
from ohmdrive.diagnosis.run import plant_of
from ohmdrive.report import run_scenario, scenario_path
from ohmdrive.scenario import Scenario, build_closed_loop, parse_scenario, read_toml
from ohmdrive.sim import simulate
from ohmdrive.sim.result import SimulationResult


def scenario(vx: float = 10.0, duration: float = 5.0, faults: tuple[dict[str, Any], ...] = (),
             legacy: bool = False, diagnosis: dict[str, Any] | None = None) -> Scenario:
    data = read_toml(scenario_path("lane-change-nonlinear"))
    if not legacy:
        data.pop("fault")
    data["vehicle"]["vx"] = vx
    data["road"]["length"] = 10.0 * vx
    data["obstacles"] = [dict(data["obstacles"][0], x=5.0 * vx)]
    data["simulation"]["duration"] = duration
    if faults:
        data["faults"] = [dict(f) for f in faults]
    if diagnosis is not None:
        data["diagnosis"] = diagnosis
    return parse_scenario(data)


@cache
def monitored_run(method: str) -> tuple[SimulationResult, OnlineMonitor]:
    """The shipped fault (p = 0.5, d = 0.03 rad at 1.6 s) and a yaw-rate bias at 3.5 s."""
    s = scenario(legacy=True, faults=({"kind": "sensor-bias", "t": 3.5, "signal": "r",
                                       "value": 0.005},))
    monitor = OnlineMonitor(plant_of(s), DiagnosisConfig(method=method))  # type: ignore[arg-type]
    loop = replace(build_closed_loop(s), monitor=monitor)
    return simulate(loop, s.duration, s.dt), monitor


@pytest.mark.parametrize("method", ["cusum", "glr"])
def test_online_monitor_has_the_offline_numbers(method: str) -> None:
    """Without reconfiguration the monitor, fed one step at a time in the closed loop, gives
    the residuals, alarms and report the offline monitor computes from the trace."""
    result, monitor = monitored_run(method)
    s = scenario()
    config = DiagnosisConfig(method=method)  # type: ignore[arg-type]
    offline = diagnose(result, plant_of(s), config, onset=1.6)
    online = monitor.report(onset=1.6)
    np.testing.assert_array_equal(online.times, offline.times)
    assert online.residuals.keys() == offline.residuals.keys()
    for name, values in offline.residuals.items():
        np.testing.assert_allclose(online.residuals[name], values, rtol=1e-9, atol=1e-9,
                                   err_msg=name)
    assert online.alarms.keys() == offline.alarms.keys()
    for name, flags in offline.alarms.items():
        np.testing.assert_array_equal(online.alarms[name], flags, err_msg=name)
    assert online.metrics() == offline.metrics()
    assert online.isolated == "actuator"
    assert monitor.label == "actuator" and monitor.virtual is None
    assert online.alarm_times.size > 0


def test_monitor_without_reconfiguration_leaves_the_loop_alone() -> None:
    """With a 10 ms sensor delay the sensed value is held over a step anyway, so holding the
    monitor's output over the step changes nothing up to the sensor fault's onset: the trace
    is bitwise that of the unmonitored loop. From the onset on they differ by the fault's
    timing alone: unmonitored, the bias switches on at the last RK4 stage of the step before
    3.5 s (its stage time is 3.5 s); monitored, the controller reads that step's first-stage
    value throughout (the sample-and-hold of the sensors)."""
    s = scenario(legacy=True, faults=({"kind": "sensor-bias", "t": 3.5, "signal": "r",
                                       "value": 0.005},))
    plain = simulate(build_closed_loop(s), s.duration, s.dt)
    monitored, _ = monitored_run("cusum")
    before = plain.t < 3.5 - 1e-9
    for name in ("delta_cmd", "y", "psi", "r_meas", "theta_hat"):
        np.testing.assert_array_equal(monitored[name][before], plain[name][before],
                                      err_msg=name)
        np.testing.assert_allclose(monitored[name], plain[name], rtol=0, atol=1e-4,
                                   err_msg=name)


STUCK_R = ({"kind": "sensor-stuck", "t": 4.0, "signal": "r"},)


def test_reconfiguration_keeps_the_car_in_its_lane_with_a_stuck_yaw_rate_sensor() -> None:
    """At 25 m/s a yaw-rate sensor stuck at 4 s makes rbf-ftc leave the road (measured:
    45 m off at 10 s; the 0.5 m below is the issue's lane-keeping target). With
    ``reconfigure = true`` the stuck test fires in the first whole block after the onset,
    the window closes 1.5 s later with ``sensor-stuck:r`` and the controller reads the
    ``no-r`` filter's yaw rate from then on."""
    runs = {}
    for reconfigure in (False, True):
        s = scenario(vx=25.0, duration=10.0, faults=STUCK_R,
                     diagnosis={"reconfigure": reconfigure})
        runs[reconfigure] = run_scenario(s)
    on = runs[True].result.t >= 4.0
    assert np.nanmax(np.abs(runs[False].result["error"][on])) > 5.0
    assert np.nanmax(np.abs(runs[True].result["error"][on])) < 0.5
    for r in runs.values():
        assert r.metrics["diagnosis"]["isolated"] == "sensor-stuck:r"  # type: ignore[index]
        assert r.metrics["diagnosis"]["detection_delay"] < 0.05  # type: ignore[index]


def test_online_extended_filter_has_the_offline_numbers() -> None:
    """The compiled EKF one step at a time in the closed loop (``OnlineMonitor`` with
    ``estimator = "ekf"``) against the offline NumPy
    :class:`~ohmdrive.diagnosis.estimators.ExtendedKalman` on the trace (the independent
    oracle: vectorised covariance algebra, ``np.linalg.inv``): the normalised residuals to
    1e-6 standard deviations (plus 1e-7 relative), the same alarms and report, on the
    shipped fault (p = 0.5, d = 0.03 rad at 1.6 s) and a yaw-rate bias at 3.5 s, 5 s at
    10 m/s. Not to the last bit: the RK4 steps are bitwise equal (the compiled
    :func:`~ohmdrive.diagnosis.leaves.ekf_step` and ``ExtendedKalman.step``), but the
    covariance algebra sums in another order and inverts ``S`` by Gauss-Jordan, and the
    central-difference Jacobian (step 1e-6) amplifies the last-bit differences of the state
    this leaves by about 1e6; measured, the residuals differ by at most 1.5e-7 (in standard
    deviations, relative where larger than 1)."""
    s = scenario(legacy=True, faults=({"kind": "sensor-bias", "t": 3.5, "signal": "r",
                                       "value": 0.005},))
    config = DiagnosisConfig(estimator="ekf")
    monitor = OnlineMonitor(plant_of(s), config)
    result = simulate(replace(build_closed_loop(s), monitor=monitor), s.duration, s.dt)
    offline = diagnose(result, plant_of(s), config, onset=1.6)
    online = monitor.report(onset=1.6)
    np.testing.assert_array_equal(online.times, offline.times)
    worst = 0.0
    for name, values in offline.residuals.items():
        got = np.asarray(online.residuals[name])
        np.testing.assert_allclose(got, values, rtol=1e-7, atol=1e-6, err_msg=name)
        worst = max(worst, float(np.max(np.abs(got - values) / np.maximum(1.0, np.abs(values)))))
    print(f"largest |online - offline| / max(1, |offline|): {worst:.2e}")
    for name, flags in offline.alarms.items():
        np.testing.assert_array_equal(online.alarms[name], flags, err_msg=name)
    assert online.metrics() == offline.metrics()
    assert online.isolated == "actuator"
    kf = diagnose(result, plant_of(s), DiagnosisConfig(), onset=1.6)
    gap = max(float(np.max(np.abs(offline.residuals[k] - kf.residuals[k])))
              for k in kf.residuals if k.startswith("res_all"))
    assert gap > 1e-3  # a different filter, not the KF under another name
