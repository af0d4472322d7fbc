"""Every fault kind in the closed loop, and the false-alarm target on held-out seeds.

The fault kinds run through ``[[faults]]`` on the realistic lane change (nonlinear tyres,
50 ms servo lag, noisy delayed sensors, rbf-ftc) with the compiled monitor in the batch
runner, so the controller reacts to the faulty sensor or actuator as it would on the car.
The held-out check runs fault-free runs of the ``eval`` seed set of
``benchmarks/bench_diagnosis_hours.py`` (seeds 200000 + i, disjoint from the calibration's
100000 + i) at a short target interval, so that the expected count is large enough to test.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.stats import poisson

from ohmdrive.diagnosis import DiagnosisConfig
from ohmdrive.diagnosis.run import tested_seconds as monitored_seconds  # not a test
from ohmdrive.report import scenario_path
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario, read_toml
from ohmdrive.sim.batch import BatchResult, simulate_batch

#: (fault, expected label, delay bounds [s]); onsets: actuator kinds mid-lane-change (1.6 s,
#: where the steering is excited), sensor kinds at 2.5 s
CASES: dict[str, tuple[dict[str, Any], str, tuple[float, float]]] = {
    # the wheels lock at the onset angle: the steering error grows with the command's
    # change over the lane change (~0.1 rad/s), seen within a few blocks
    "actuator-stuck": ({"kind": "actuator-stuck", "t": 1.6}, "actuator", (0.02, 0.3)),
    # a bias growing at 0.02 rad/s: the 0.01 rad steering bias of the targets (median
    # delay 0.13 s) is reached after 0.5 s, a detectable fraction of it earlier
    "actuator-drift": ({"kind": "actuator-drift", "t": 1.6, "rate": 0.02}, "actuator",
                       (0.1, 0.5)),
    # p = 0.5, d = 0.02 rad in the first half of each 0.4 s period: the bias at the onset
    "actuator-intermittent": ({"kind": "actuator-intermittent", "t": 1.6, "period": 0.4,
                               "duty": 0.5, "p": 0.5, "d": 0.02}, "actuator", (0.02, 0.3)),
    # 0.01 rad on psi: the campaign's median delay 0.03 s
    "sensor-bias:psi": ({"kind": "sensor-bias", "t": 2.5, "signal": "psi", "value": 0.01},
                        "sensor-bias:psi", (0.0, 0.1)),
    # a drift is a growing bias, isolated as one: 0.01 rad/s^2 reaches the 0.005 rad/s of
    # the targets (median delay 0.47 s) after 0.5 s
    "sensor-drift:r": ({"kind": "sensor-drift", "t": 2.5, "signal": "r", "rate": 0.01},
                       "sensor-bias:r", (0.5, 1.0)),
    # 0.2 m/s on y: 0.05 m after 0.25 s, a quarter of the 0.2 m target bias
    "sensor-drift:y": ({"kind": "sensor-drift", "t": 2.5, "signal": "y", "rate": 0.2},
                       "sensor-bias:y", (0.05, 0.5)),
    # a stuck reading: the block's sample variance collapses in the first whole block
    # after the onset plus the 10 ms delay
    "sensor-stuck:r": ({"kind": "sensor-stuck", "t": 2.5, "signal": "r"},
                       "sensor-stuck:r", (0.0, 0.05)),
    # a dropout holds the last valid reading: to the monitor, a stuck sensor
    "sensor-dropout:y": ({"kind": "sensor-dropout", "t": 2.5, "signal": "y"},
                         "sensor-stuck:y", (0.0, 0.05)),
}


def _faulted(fault: dict[str, Any]) -> Scenario:
    data = read_toml(scenario_path("lane-change-nonlinear"))
    data["simulation"]["duration"] = 5.0
    data.pop("fault")
    data["faults"] = [fault]
    data["diagnosis"] = {"method": "cusum"}
    return parse_scenario(data)


@cache
def _kinds() -> tuple[BatchResult, list[str | None]]:
    res = simulate_batch([_faulted(f) for f, _, _ in CASES.values()], threads=2)
    return res, res.isolated()


@pytest.mark.parametrize("case", list(CASES))
def test_each_fault_kind_is_detected_and_isolated_in_the_closed_loop(case: str) -> None:
    res, labels = _kinds()
    i = list(CASES).index(case)
    _, expected, (low, high) = CASES[case]
    assert res.metrics["false_alarms"][i] == 0
    assert labels[i] == expected
    assert low <= res.metrics["detection_delay"][i] <= high
    # the alarm comes before any failure (the stuck wheels and the held y, not
    # reconfigured here, do take the car out of its lane later)
    fail = res.fail_time[i]
    assert np.isnan(fail) or res.metrics["detected_at"][i] < fail


HELD_OUT = 200_000  # the eval seed set's first seed
INTERVAL = 60.0  # s: a short target interval, so that the expected count can be tested
CURVES = {"kind": "sine", "amplitude": 3.5, "omega": 0.756}


def _held_out(i: int) -> Scenario:
    """Fault-free run ``i`` of the eval seed set (as ``bench_diagnosis_hours.py``)."""
    base = Path(__file__).resolve().parents[2] / "scenarios" / "diagnosis-realistic.toml"
    seed = HELD_OUT + i
    over: dict[str, Any] = {"vehicle.vx": float(np.random.default_rng(seed).uniform(10, 25)),
                            "sensors.seed": seed,
                            "diagnosis": {"method": "cusum", "false_alarm_interval": INTERVAL}}
    if i % 2:
        over["reference"] = dict(CURVES)
    return parse_scenario(apply_overrides(read_toml(base), over), source=str(base))


@pytest.mark.parametrize("method", ["cusum", "glr"])
def test_thresholds_meet_the_false_alarm_target_on_held_out_seeds(method: str) -> None:
    """At most one alarm per ``INTERVAL`` of tested driving: the count of 100 held-out
    fault-free runs is below the 0.999 quantile of a Poisson count at that rate."""
    runs = [_held_out(i) for i in range(100)]
    res = simulate_batch(runs, threads=2, detectors=[("glr", INTERVAL)])
    assert res.outcomes is not None
    counts = res.metrics["false_alarms"] if method == "cusum" else res.outcomes[:, 0, 2]
    assert np.isfinite(counts).all() and not res.failed.any()
    seconds = sum(monitored_seconds(s, DiagnosisConfig()) for s in runs)
    assert seconds > 900.0
    assert counts.sum() <= poisson.ppf(0.999, seconds / INTERVAL)
