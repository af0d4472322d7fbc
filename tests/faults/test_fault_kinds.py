"""Each fault kind against an analytic expectation of its effect (single-run simulate)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fault_helpers import run, scenario
from hypothesis import given, settings
from hypothesis import strategies as st

from ohmdrive.faults import FAULTS, Actuator
from ohmdrive.faults.effect import sensor_reading
from ohmdrive.faults.registry import markdown_table
from ohmdrive.metrics import compute_metrics
from ohmdrive.sensors import CHANNELS, SensorSampler
from ohmdrive.vehicle.base import Measurement

DT = 1e-3


def _k(t: float) -> int:
    return round(t / DT)


def test_legacy_fault_table_is_the_actuator_kind() -> None:
    """[fault] and [[faults]] kind = "actuator" give the same run, bit for bit."""
    new = scenario([{"kind": "actuator", "t": 0.5, "p": 0.6, "d": 0.05}])
    old = {k: v for k, v in new.items() if k != "faults"}
    old["fault"] = {"t": 0.5, "p": 0.6, "d": 0.05}
    s_new, r_new = run(new)
    s_old, r_old = run(old)
    for name in r_old:
        np.testing.assert_array_equal(r_new[name], r_old[name], err_msg=name)
    assert compute_metrics(r_new, s_new.settle_time) == compute_metrics(r_old, s_old.settle_time)


def test_actuator_fault_with_end_is_healthy_after_it() -> None:
    _, r = run(scenario([{"kind": "actuator", "t": 0.5, "t_end": 1.0, "p": 0.6, "d": 0.05}]))
    on = (r.t >= 0.5 - 1e-12) & (r.t < 1.0 - 1e-12)
    np.testing.assert_array_equal(r["p"], np.where(on, 0.6, 1.0))
    np.testing.assert_array_equal(r["d"], np.where(on, 0.05, 0.0))
    # paper model, no limits: the applied angle is p v + d exactly (eq. 10)
    np.testing.assert_allclose(r["delta"], r["p"] * r["delta_cmd"] + r["d"], rtol=0,
                               atol=1e-15)


def test_stuck_with_limits_holds_the_angle_from_onset_and_releases_it() -> None:
    _, r = run(scenario([{"kind": "actuator-stuck", "t": 0.8, "t_end": 1.5}],
                        model="bicycle"))
    held = r["delta"][_k(0.8):_k(1.5)]
    assert np.all(held == held[0])  # the rate is exactly zero while stuck
    assert np.ptp(r["delta"][_k(1.5):]) > 1e-3  # the servo follows again
    np.testing.assert_array_equal(r["stuck"], ((r.t >= 0.8) & (r.t < 1.5)).astype(float))


def test_stuck_without_limits_holds_the_last_angle_before_onset() -> None:
    _, r = run(scenario([{"kind": "actuator-stuck", "t": 0.8}]))
    k = _k(0.8)
    assert np.all(r["delta"][k:] == r["delta"][k - 1])
    assert r["delta"][k - 1] != r["delta"][k - 2]


def test_hardover_drives_the_angle_to_its_value_whatever_the_command() -> None:
    _, r = run(scenario([{"kind": "actuator-hardover", "t": 0.5, "angle": 0.02}]))
    on = r.t >= 0.5 - 1e-12
    np.testing.assert_array_equal(r["delta"][on], 0.02)  # paper model: u = 0 v + angle
    np.testing.assert_array_equal(r["p"][on], 0.0)
    assert np.ptp(r["delta_cmd"][on]) > 0.0  # the controller still commands


def test_drift_ramps_the_bias_at_its_rate() -> None:
    _, r = run(scenario([{"kind": "actuator-drift", "t": 0.5, "rate": 0.02}]))
    expected = np.where(r.t >= 0.5, 0.02 * (r.t - 0.5), 0.0)
    np.testing.assert_allclose(r["d"], expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r["delta"] - r["delta_cmd"], expected, rtol=0, atol=1e-14)


def test_intermittent_is_on_for_the_duty_fraction_of_each_period() -> None:
    _, r = run(scenario([{"kind": "actuator-intermittent", "t": 0.2, "t_end": 1.8,
                          "period": 0.4, "duty": 0.25, "p": 0.5, "d": 0.01}]))
    on = r["p"] == 0.5
    assert not on[r.t < 0.2].any() and not on[r.t >= 1.8].any()
    # 4 periods of 400 samples, 100 on in each, starting at each period's start
    assert int(on.sum()) == 4 * 100
    for j in range(4):
        k0 = _k(0.2 + 0.4 * j)
        assert on[k0:k0 + 100].all() and not on[k0 + 100:k0 + 400].any()
    np.testing.assert_array_equal(r["d"][on], 0.01)


def test_sensor_bias_is_tracked_away_by_the_controller() -> None:
    """The controller tracks the biased reading: the true error settles at -value."""
    _, r = run(scenario([{"kind": "sensor-bias", "t": 0.5, "signal": "y", "value": 0.1}],
                        duration=4.0))
    np.testing.assert_allclose(r["fault_y"], np.where(r.t >= 0.5, 0.1, 0.0), rtol=0, atol=1e-15)
    assert r["error"][-1] == pytest.approx(-0.1, abs=2e-3)
    assert np.all(r["valid_y"] == 1.0)


def _sampler(faults: list[dict[str, object]]) -> SensorSampler:
    from fault_helpers import parse_scenario

    s = parse_scenario(scenario(faults))
    return SensorSampler(None, 2000, DT, s.faults)  # type: ignore[arg-type]


def _read(sampler: SensorSampler, k: int, value: float, first: bool = True) -> Measurement:
    m = Measurement(value, value, value, value, 0.0, 0.0, 10.0, 10.0, 0.0)
    sampler.begin_step(k, m)
    return sampler.sense(m, k * DT, first)


@pytest.mark.parametrize("signal,channel", [("y", "pos"), ("psi", "yaw"), ("r", "yaw_rate")])
def test_sensor_bias_and_drift_add_to_the_true_reading(signal: str, channel: str) -> None:
    sampler = _sampler([{"kind": "sensor-bias", "t": 0.1, "signal": signal, "value": 0.3},
                        {"kind": "sensor-drift", "t": 0.2, "signal": signal, "rate": 2.0}])
    for k in range(0, 500, 7):
        t = k * DT
        got = _read(sampler, k, 1.5)
        want = 1.5 + (0.3 if t >= 0.1 else 0.0) + (2.0 * (t - 0.2) if t >= 0.2 else 0.0)
        assert getattr(got, channel) == pytest.approx(want, abs=1e-14)
        for other in set(CHANNELS) - {channel}:
            assert getattr(got, other) == 1.5  # only the faulted channel changes


@pytest.mark.parametrize("kind,valid", [("sensor-stuck", 1.0), ("sensor-dropout", 0.0)])
def test_stuck_and_dropout_hold_the_last_reading_before_onset(kind: str, valid: float) -> None:
    sampler = _sampler([{"kind": kind, "t": 0.1, "t_end": 0.3, "signal": "r"}])
    seen = [_read(sampler, k, float(k)).yaw_rate for k in range(400)]
    assert seen[:100] == [float(k) for k in range(100)]
    assert seen[100:300] == [99.0] * 200  # the last reading before t = 0.1 s
    assert seen[300:] == [float(k) for k in range(300, 400)]
    ch = CHANNELS.index("yaw_rate")
    np.testing.assert_array_equal(sampler.valid[100:300, ch], valid)
    np.testing.assert_array_equal(sampler.valid[300:400, ch], 1.0)


def test_dropout_from_the_start_holds_the_first_reading() -> None:
    sampler = _sampler([{"kind": "sensor-dropout", "t": 0.0, "signal": "psi"}])
    assert [_read(sampler, k, float(k) + 3.0).yaw for k in range(5)] == [3.0] * 5


def test_dropout_in_closed_loop_flags_the_samples() -> None:
    _, r = run(scenario([{"kind": "sensor-dropout", "t": 1.0, "t_end": 1.2, "signal": "y"}]))
    np.testing.assert_array_equal(r["valid_y"], np.where((r.t >= 1.0) & (r.t < 1.2), 0, 1))


times = st.floats(0.0, 2.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(t0=times, length=st.floats(1e-3, 2.0), p=st.floats(0.05, 1.0),
       d=st.floats(-0.5, 0.5), rate=st.floats(-1.0, 1.0), v=st.floats(-1.0, 1.0),
       probe=st.lists(st.floats(0.0, 5.0), min_size=1, max_size=20))
def test_actuator_faults_act_exactly_on_their_window(t0: float, length: float, p: float,
                                                     d: float, rate: float, v: float,
                                                     probe: list[float]) -> None:
    t1 = t0 + length
    eff = FAULTS["actuator"](t=t0, t_end=t1, p=p, d=d)
    drift = FAULTS["actuator-drift"](t=t0, t_end=t1, rate=rate)
    for t in [t0, t1, *probe]:
        inside = t0 <= t < t1
        u, hold = Actuator(faults=(eff,)).command(t, v)
        assert not hold and u == ((p * v + d) if inside else v)
        u, _ = Actuator(faults=(drift,)).command(t, v)
        assert u == pytest.approx(v + rate * (t - t0) if inside else v, abs=1e-12)
        u, hold = Actuator(faults=(FAULTS["actuator-stuck"](t=t0, t_end=t1),)).command(t, v)
        assert hold == inside and u == v


@settings(max_examples=60, deadline=None)
@given(t0=times, length=st.floats(1e-3, 2.0), value=st.floats(-1.0, 1.0),
       probe=st.lists(st.floats(0.0, 5.0), min_size=1, max_size=20))
def test_sensor_bias_acts_exactly_on_its_window(t0: float, length: float, value: float,
                                                probe: list[float]) -> None:
    f = FAULTS["sensor-bias"](t=t0, t_end=t0 + length, signal="psi", value=value)
    rows = np.array([f.effect().row()])
    for t in [t0, t0 + length, *probe]:
        got, valid = sensor_reading(t, 0.25, f.channel, rows, np.full(1, math.nan), True)
        assert valid and got == (0.25 + value if t0 <= t < t0 + length else 0.25)


def test_the_docs_table_is_the_registrys() -> None:
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "scenarios.md").read_text()
    assert markdown_table() in doc


def test_after_fault_window_starts_at_the_earliest_fault_that_changes_something() -> None:
    s, r = run(scenario([{"kind": "actuator-drift", "t": 0.3, "rate": 0.0},
                         {"kind": "sensor-bias", "t": 1.2, "signal": "r", "value": 0.01}]))
    after = compute_metrics(r, s.settle_time)["rms_error_after_fault"]
    assert after == pytest.approx(float(np.sqrt(np.mean(r["error"][r.t >= 1.2 - 1e-12] ** 2))),
                                  rel=1e-15)
    s, r = run(scenario([{"kind": "sensor-drift", "t": 0.3, "signal": "y", "rate": 0.0}]))
    assert compute_metrics(r, s.settle_time)["rms_error_after_fault"] is None
