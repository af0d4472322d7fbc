"""The adaptive law's residual (rbf-ftc's ``h^ / theta^``): its test by hand, the compiled
leaf against the NumPy oracle, a fault-free run, a steering bias it detects and isolates,
and its absence for a controller without the estimates."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ohmdrive.compiled import compiled
from ohmdrive.diagnosis import DiagnosisConfig
from ohmdrive.diagnosis.calibration import ADAPTIVE, adaptive_threshold, threshold
from ohmdrive.diagnosis.isolation import classify
from ohmdrive.diagnosis.leaves import adaptive_test
from ohmdrive.diagnosis.monitor import (
    adaptive_alarms,
    adaptive_window_blocks,
    n_channels,
)
from ohmdrive.diagnosis.packing import (
    B_ADAPT,
    C_HA,
    H_ADAPT,
    H_OCFG,
    H_SADAPT,
    initial_state,
    pack_monitor,
    residual_names,
)
from ohmdrive.diagnosis.run import plant_of
from ohmdrive.report import Run, run_scenario
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario, read_toml
from ohmdrive.sim.batch import simulate_batch

BASE = Path(__file__).resolve().parents[2] / "scenarios" / "diagnosis-realistic.toml"


def _scenario(over: dict[str, Any]) -> Scenario:
    return parse_scenario(apply_overrides(read_toml(BASE), over), source=str(BASE))


def test_the_window_test_by_hand() -> None:
    """An offset ramping by ``a = 0.3 scale`` per block from the end of the warm-up: the
    normalised change after ``n`` blocks since the restart is ``0.3 n`` (``n`` at most the
    window, 50 blocks), so at level 1 the test alarms at the 4th block after a restart
    (1.2 > 1; 0.9 is not), then restarts: blocks 3, 7, 11, ... after the first tested one.
    A constant offset never alarms; a step of 2 scales alarms once, at the step, at level 1
    (the window then holds the new value on both ends)."""
    n, first = 40, 5  # blocks; the first tested block (times >= warm-up)
    times = np.arange(n) * 0.01 + 0.01
    warmup = float(times[first])
    scale = 1e-3
    ramp = np.where(np.arange(n) >= first, (np.arange(n) - first) * 0.3 * scale, 0.0)
    flags = adaptive_alarms(ramp, times, 1.0, 50, warmup, scale)
    assert np.flatnonzero(flags).tolist() == list(range(first + 4, n, 4))
    assert not adaptive_alarms(np.full(n, 0.7), times, 1.0, 50, warmup, scale).any()
    step = np.where(np.arange(n) >= 20, 2.0 * scale, 0.0)
    assert np.flatnonzero(adaptive_alarms(step, times, 1.0, 50, warmup, scale)).tolist() == [20]
    # the window bounds the reference: a slow ramp never exceeds 0.03 * 10 = 0.3 in 10 blocks
    slow = np.arange(n) * 0.03 * scale
    assert not adaptive_alarms(slow, times, 0.5, 10, warmup, scale).any()
    assert adaptive_alarms(slow, times, 0.5, 50, warmup, scale).any()


def test_compiled_leaf_equals_the_oracle() -> None:
    """:func:`~ohmdrive.diagnosis.leaves.adaptive_test` on a random walk, for two
    configurations (thresholds), gives the alarms of
    :func:`~ohmdrive.diagnosis.monitor.adaptive_alarms`."""
    s = _scenario({})
    plant = plant_of(s)
    assert plant.adaptive
    config = DiagnosisConfig()
    p = pack_monitor(plant, config, (10.0, 10.0), detectors=[("glr", 30.0)])
    st = initial_state(p)
    rng = np.random.default_rng(3)
    offset = np.cumsum(rng.normal(0.0, 3e-4, 600))
    times = (np.arange(1, 601) * 10 + 14) * 1e-3  # the blocks' availability times
    step = compiled(adaptive_test)
    bits = np.zeros((600, 2))
    for j in range(600):
        row = np.zeros(2)
        step(p, st, j + 1, float(offset[j]), bool(times[j] < config.warmup), row)
        bits[j] = row
    w = adaptive_window_blocks(config)
    assert int(st[int(p[H_SADAPT]) + w + 1]) <= w
    for c, interval in enumerate((config.false_alarm_interval, 30.0)):
        want = adaptive_alarms(offset, times, adaptive_threshold(interval, n_channels(True)),
                               w, config.warmup)
        got = (bits[:, c].astype(int) >> B_ADAPT) & 1
        np.testing.assert_array_equal(got.astype(bool), want)
    assert ((bits[:, 1].astype(int) >> B_ADAPT) & 1).sum() > 0  # the loose one fires


@cache
def realistic(vx: float, fault: tuple[tuple[str, Any], ...] | None,
              duration: float = 10.0) -> Run:
    over: dict[str, Any] = {"vehicle.vx": vx, "sensors.seed": 11,
                            "simulation.duration": duration}
    if fault is not None:
        over["faults"] = [dict(fault)]
    return run_scenario(_scenario(over))


def test_fault_free_run_raises_no_adaptive_alarm() -> None:
    """The realistic setup (lane change at 12 m/s, 10 s): the offset moves while the car
    steers (the law adapts to the tyres' mismatch: measured 8.4 scales over the run, 3.5
    within 0.5 s) but never by 8.09 scales within 0.5 s, the default threshold, so the
    test is silent; the trace's ``res_adaptive`` is ``h_hat / theta_hat`` at the blocks."""
    r = realistic(12.0, None)
    res = r.result
    assert r.metrics["diagnosis"]["false_alarms"] == 0  # type: ignore[index]
    assert "alarm_adaptive" in res and not res["alarm_adaptive"].any()
    level = adaptive_threshold(3600.0, n_channels(True))
    assert level == pytest.approx(8.09, abs=0.01)
    due = np.flatnonzero(np.isfinite(res["res_adaptive"]))[0]
    k = np.arange(due, len(res.t), 10)  # one sample per block
    offset = res["res_adaptive"][k]
    np.testing.assert_allclose(offset, res["h_hat"][k] / res["theta_hat"][k], rtol=1e-12)
    w = adaptive_window_blocks(DiagnosisConfig())
    tested = offset[res.t[k] >= 0.5]
    change = np.abs(tested[w:] - tested[:-w]).max() / ADAPTIVE.scale
    assert 2.0 < change < level


BIAS = (("kind", "actuator"), ("t", 5.0), ("d", 0.05))
#: Long enough for the detection (about 5.1 s) and the isolation window after it.
BIAS_RUN = 7.0


def test_a_steering_bias_fires_it() -> None:
    """A steering bias of 0.05 rad at 5 s on the straight road after the lane change (22
    m/s). Hand check: once the bias is compensated the road-wheel angle is back near 0, so
    the command moves by about -0.05 rad, and eq. (18) puts ``(h^ + w^T h) / theta^`` at
    about 0.05 rad; the test fires when ``h^ / theta^`` has moved by 8.09 scales (0.0060
    rad, an eighth of the bias) within 0.5 s, which ``h^' = e2 / r2`` (eq. 16) reaches in
    under a second: until compensated the bias drives the tracked point with ``g d`` =
    18.5 m/s^2 (``g`` = 371 m/(s^2 rad), the nominal gain at 22 m/s of which ``theta^``
    starts at half, ``theta0_ratio``); measured: it fires at 5.144 s, the bank at 5.084 s.
    The bank sees the bias too (it enters every filter through the input), so the label is
    ``actuator``; the adaptive residual confirms it within the window."""
    r = realistic(22.0, BIAS, BIAS_RUN)
    res = r.result
    diag = r.metrics["diagnosis"]
    assert diag["isolated"] == "actuator"  # type: ignore[index]
    assert diag["false_alarms"] == 0  # type: ignore[index]
    hit = res.t[res["alarm_adaptive"] > 0]
    assert hit.size > 0 and 5.0 < hit[0] < 6.0
    s = _scenario({"vehicle.vx": 22.0, "sensors.seed": 11, "faults": [dict(BIAS)],
                   "simulation.duration": BIAS_RUN})
    # batch = single run
    b = simulate_batch([s], threads=1)
    assert b.isolated()[0] == "actuator"
    for key in ("detected_at", "false_alarms", "detection_delay"):
        assert float(b.metrics[key][0]) == pytest.approx(diag[key], abs=1e-9)  # type: ignore[index]


def test_isolation_with_the_adaptive_residual() -> None:
    """It labels ``actuator`` only where the bank cannot isolate: the bank's exact match
    (decoupled by construction) wins over it, and a single stuck test over both."""
    assert classify((0, 0, 0), (), True) == "actuator"
    assert classify((1, 0, 0), (), True) == "actuator"
    assert classify((1, 0, 0), (), False) is None
    assert classify((0, 1, 1), (), True) == "sensor-bias:y"
    assert classify((1, 1, 1), (), True) == "actuator"
    assert classify((0, 0, 0), ("r",), True) == "sensor-stuck:r"


def test_no_adaptive_residual_without_the_estimates() -> None:
    """A controller without adaptive estimates (backstepping): no residual, no alarm flag,
    and the false-alarm budget is shared by the 12 other tests (thresholds unchanged)."""
    s = _scenario({"controller": {"kind": "backstepping"}})
    plant = plant_of(s)
    assert not plant.adaptive
    p = pack_monitor(plant, DiagnosisConfig(), (10.0, 10.0))
    assert math.isinf(p[int(p[H_OCFG]) + C_HA]) and p[H_ADAPT] == 0.0
    names, alarms = residual_names((True, True, True), plant.adaptive)
    assert "res_adaptive" not in names and "alarm_adaptive" not in alarms
    assert n_channels(False) == 12 and n_channels(True) == 13
    assert threshold("cusum", 3600.0, n_channels(False)) == pytest.approx(37.2, abs=0.05)
    r = run_scenario(_scenario({"controller": {"kind": "backstepping"},
                                "simulation.duration": 3.0}))
    assert "res_adaptive" not in r.result and "alarm_adaptive" not in r.result
