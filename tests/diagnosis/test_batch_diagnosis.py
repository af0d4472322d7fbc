"""Batch = simulate with the fault monitor on, as a property.

The batch kernel composes the monitor's compiled leaves (:mod:`ohmdrive.diagnosis.leaves`)
into its stage; ``simulate`` runs the same leaves through the object
:class:`~ohmdrive.diagnosis.online.OnlineMonitor` (``reconfigure = true``) and the report is
the offline :func:`~ohmdrive.diagnosis.monitor.diagnose` of the trace. For random faults,
speeds, seeds, methods, thresholds and reconfiguration on or off, the batch runner's
diagnosis metrics equal ``metrics.json``'s ``diagnosis`` entry (times to 1e-9), its tracking
metrics equal :func:`~ohmdrive.metrics.compute_metrics` to 1e-9 relative, and the extra
detector configurations (a campaign's ROC) equal the offline monitor at those thresholds.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ohmdrive.compiled import compiled
from ohmdrive.diagnosis.detection import CusumStream, GlrStream
from ohmdrive.diagnosis.leaves import cusum_update, glr_update
from ohmdrive.diagnosis.monitor import diagnose
from ohmdrive.diagnosis.packing import label_of
from ohmdrive.diagnosis.run import plant_of
from ohmdrive.report import run_scenario, scenario_path
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario, read_toml
from ohmdrive.sim.batch import check_batchable, simulate_batch
from ohmdrive.sweep import load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]

REL = 1e-9
METRICS = ("rms_error", "max_error", "rms_error_after_fault", "peak_steer", "peak_steer_rate")
EXTRA = (("glr", 30.0), ("cusum", 10.0))  # extra detector configurations
SENSOR_KINDS = ("sensor-bias", "sensor-drift", "sensor-stuck", "sensor-dropout")
ACTUATOR_KINDS = ("actuator", "actuator-stuck", "actuator-drift")
# (base, overrides fixing the structure): the realistic setup (nonlinear tyres, lag, noisy
# delayed sensors, rbf-ftc with preview and anti-windup) and the bicycle with ideal sensors
STRUCTURES: dict[str, tuple[str, dict[str, Any]]] = {
    "nonlinear/rbf-ftc/sensors": ("lane-change-nonlinear", {}),
    "bicycle/backstepping/ideal": ("lane-change-nonlinear", {
        "vehicle.model": "bicycle", "controller": {"kind": "backstepping"}, "sensors": {},
        "actuator": {"limits": False}}),
}


@st.composite
def overrides(draw: st.DrawFn, sensing: bool) -> dict[str, Any]:
    """A fault (or none), speed, seed and the monitor's options."""
    vx = draw(st.floats(10.0, 25.0))
    ov: dict[str, Any] = {"simulation.duration": 4.0, "vehicle.vx": vx,
                          "road.length": 10.0 * vx,
                          "obstacles": [{"x": 5.0 * vx, "y": 1.75, "length": 4.5,
                                         "width": 1.8}]}
    kind = draw(st.sampled_from((None, *ACTUATOR_KINDS, *(SENSOR_KINDS if sensing else ()))))
    faults: list[dict[str, Any]] = []
    if kind is not None:
        f: dict[str, Any] = {"kind": kind, "t": round(draw(st.floats(1.0, 3.0)), 3)}
        if kind == "actuator":
            f["p"] = draw(st.floats(0.5, 1.0))
            f["d"] = draw(st.floats(-0.02, 0.02))
        if kind == "actuator-drift":
            f["rate"] = draw(st.floats(-0.02, 0.02))
        if kind.startswith("sensor-"):
            f["signal"] = draw(st.sampled_from(("y", "psi", "r")))
            if kind == "sensor-bias":
                f["value"] = draw(st.floats(-0.05, 0.05))
            if kind == "sensor-drift":
                f["rate"] = draw(st.floats(-0.05, 0.05))
        faults.append(f)
    ov["faults"] = faults
    if sensing:
        ov["sensors.seed"] = draw(st.integers(0, 2**31))
    ov["diagnosis"] = {"method": draw(st.sampled_from(("cusum", "glr"))),
                       "false_alarm_interval": draw(st.sampled_from((3.0, 100.0, 3600.0))),
                       "reconfigure": draw(st.booleans())}
    return ov


def _scenario(base: str, fixed: dict[str, Any], ov: dict[str, Any]) -> Scenario:
    path = scenario_path(base)
    table = apply_overrides(read_toml(path), {**fixed, **ov})
    table.pop("fault", None)
    return parse_scenario(table, source=str(path))


def _same(got: float, want: float | int | str | None) -> bool:
    if want is None:
        return math.isnan(got)
    return got == pytest.approx(want, rel=REL, abs=1e-9)


def _check(s: Scenario) -> None:
    run = run_scenario(s)  # simulate (with the object monitor if it reconfigures)
    res = simulate_batch([s], threads=1, detectors=EXTRA)
    want = run.metrics["diagnosis"]
    assert res.isolated()[0] == want["isolated"]
    for key in ("detected_at", "false_alarms", "detection_delay"):
        assert _same(float(res.metrics[key][0]), want[key]), key
    for name in METRICS:
        assert _same(float(res.metrics[name][0]), run.metrics[name]), name
    assert s.diagnosis is not None and res.outcomes is not None
    for c, (method, interval) in enumerate(EXTRA):
        cfg = replace(s.diagnosis, method=method, false_alarm_interval=interval)
        other = diagnose(run.result, plant_of(s), cfg, onset=run.result.fault_onset)
        got = res.outcomes[0, c]
        assert _same(float(got[0]), other.detected_at), (method, interval)
        assert label_of(float(got[1])) == other.isolated, (method, interval)
        assert _same(float(got[2]), other.false_alarms), (method, interval)
        assert _same(float(got[3]), other.detection_delay), (method, interval)


@pytest.mark.parametrize("structure", sorted(STRUCTURES))
def test_batch_diagnosis_equals_simulate_on_random_scenarios(structure: str) -> None:
    base, fixed = STRUCTURES[structure]
    sensing = "sensors" in structure

    @settings(max_examples=4, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(ov=overrides(sensing))
    def prop(ov: dict[str, Any]) -> None:
        _check(_scenario(base, fixed, ov))

    prop()


@pytest.mark.parametrize("structure", sorted(STRUCTURES))
def test_batch_extended_filter_equals_simulate(structure: str) -> None:
    """The compiled EKF (``[diagnosis] estimator = "ekf"``): the batch runner's report
    equals ``metrics.json``'s (the offline NumPy EKF on the trace, the independent oracle),
    for a steering fault on the realistic structure (magic-formula tyres) and on the
    bicycle (linear tyres), with the extra configurations."""
    base, fixed = STRUCTURES[structure]
    ov = {"simulation.duration": 4.0, "faults": [{"kind": "actuator", "t": 2.0, "d": 0.01}],
          "diagnosis": {"method": "cusum", "estimator": "ekf"}}
    s = _scenario(base, fixed, ov)
    assert s.diagnosis is not None and s.diagnosis.estimator == "ekf"
    check_batchable(s)
    _check(s)


def test_sweep_tables_gain_the_diagnosis_columns(tmp_path: Path) -> None:
    """A sweep of a ``[diagnosis]`` scenario: the table has the monitor's report per run,
    the isolation as its label, equal to ``metrics.json``'s entry of the single run. One
    run per chunk: a chunk that isolates nothing merges with one that does."""
    path = tmp_path / "sweep.toml"
    path.write_text(f'''
[sweep]
name = "diag"
base = "{ROOT / "scenarios" / "diagnosis-realistic.toml"}"
chunk_size = 1
[set]
"simulation.duration" = 3.0
"vehicle.vx" = 15.0
[axes]
"faults" = {{values = [[{{kind = "actuator", t = 1.5, p = 1.0}}],
                      [{{kind = "sensor-stuck", t = 1.5, signal = "r"}}]]}}
''')
    spec = load_sweep(path)
    table = pq.read_table(run_sweep(spec, tmp_path / "out", threads=1)).to_pandas()
    assert len(table) == 2
    for k in range(2):
        want = run_scenario(spec.build(spec.axis_values(k), spec.controllers[0])
                            ).metrics["diagnosis"]
        row = table.iloc[k]
        assert (row["isolated"] if isinstance(row["isolated"], str) else None) \
            == want["isolated"]
        for key in ("detected_at", "false_alarms", "detection_delay"):
            assert _same(float(row[key]), want[key]), key
    assert table.iloc[1]["isolated"] == "sensor-stuck:r"


@settings(max_examples=30, deadline=None)
@given(x=st.lists(st.floats(-4.0, 4.0), min_size=1, max_size=200),
       h=st.floats(0.5, 20.0), nu=st.floats(0.2, 2.0), window=st.integers(1, 60))
def test_compiled_detectors_equal_the_streaming_classes(x: list[float], h: float, nu: float,
                                                         window: int) -> None:
    """The compiled CUSUM and GLR updates alarm at the same samples as
    :class:`CusumStream` and :class:`GlrStream` (restarts included)."""
    cus, glr = compiled(cusum_update), compiled(glr_update)
    d_c, d_g = np.zeros(2), np.zeros(2 + window)
    ref_c, ref_g = CusumStream(nu, h), GlrStream(window, h)
    for xk in x:
        assert cus(d_c, xk, nu, h) == ref_c.update(xk)[1]
        assert glr(d_g, xk, window, h) == ref_g.update(xk)[1]
        assert max(d_c[0], d_c[1]) == pytest.approx(max(ref_c.g_pos, ref_c.g_neg),
                                                     rel=1e-12, abs=1e-12)
