"""Batch = simulate, as a property: random scenarios over the kernel's structures.

A structure (plant leaves, controller law, reference leaf, state sizes, sensing on/off)
sets what is compiled; everything else is data. Each structure below is compiled once and
hypothesis draws the data: speed or speed profile, vehicle mass, gains, the actuator and
sensor faults of every kind (several at once, with onsets and ends), the sensors' noise
seed, bias and delay. For every draw the batch runner's metrics equal
:func:`ohmdrive.metrics.compute_metrics` of :func:`ohmdrive.sim.simulate` to 1e-9
relative, its decimated trace equals the single run's samples, and the
:class:`~ohmdrive.sim.SimulationResult` it builds from a trace of every step
(:func:`~ohmdrive.sim.batch.simulate_results`, what ``reproduce`` runs) equals the single
run's, signal by signal.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ohmdrive.control.registry import CONTROLLERS
from ohmdrive.metrics import compute_metrics
from ohmdrive.report import scenario_path
from ohmdrive.scenario import (
    Scenario,
    apply_overrides,
    build_closed_loop,
    parse_scenario,
    read_toml,
)
from ohmdrive.sim import SimulationResult, simulate
from ohmdrive.sim.batch import simulate_batch, simulate_results

REL = 1e-9
METRICS = ("rms_error", "max_error", "rms_error_after_fault", "peak_steer",
           "peak_steer_cmd", "peak_steer_rate")
SENSOR_KINDS = ("sensor-bias", "sensor-drift", "sensor-stuck", "sensor-dropout")
ACTUATOR_KINDS = ("actuator", "actuator-stuck", "actuator-drift", "actuator-intermittent",
                  "actuator-hardover")

# (base scenario, overrides that fix the structure). Together they cover every plant, the
# sine and the lane-change references, limits on and off, ideal and noisy delayed sensors,
# the preview point, the nominal model, sigma-modification and the auxiliary system.
STRUCTURES: dict[str, tuple[str, dict[str, Any]]] = {
    "paper/rbf-ftc/sine": ("paper-sine-fault", {}),
    "paper/backstepping/sine": ("paper-sine-fault", {"controller": {"kind": "backstepping"}}),
    "bicycle/rbf-ftc-sigma/sine/limits": ("paper-sine-fault", {
        "vehicle.model": "bicycle", "actuator": {"limits": True},
        "controller.antiwindup": "sigma", "reference.amplitude": 1.0}),
    "nonlinear/rbf-ftc-both/lane-change/sensors": ("lane-change-nonlinear", {}),
    "bicycle/rbf-ftc-nominal/lane-change": ("lane-change-nonlinear", {
        "vehicle.model": "bicycle", "controller.antiwindup": "none",
        "controller.nominal_model": True, "sensors": {}, "actuator": {"limits": False}}),
    "nonlinear/backstepping/lane-change/sensors": ("lane-change-nonlinear", {
        "controller": {"kind": "backstepping", "preview_time": 0.2}}),
}
# every other controller kind on the realistic lane change (all but the MPC baselines,
# whose QP stays single-run, and open loop, which the step steer below covers)
STRUCTURES.update({
    f"nonlinear/{kind}/lane-change/sensors": ("lane-change-nonlinear",
                                               {"controller": {"kind": kind}})
    for kind in CONTROLLERS
    if kind not in ("rbf-ftc", "backstepping", "open-loop") and not kind.startswith("mpc")
})


@st.composite
def faults(draw: st.DrawFn, sensing: bool) -> list[dict[str, Any]]:
    """Zero to three faults of any kind (sensor kinds only where the sensors act)."""
    kinds = ACTUATOR_KINDS + (SENSOR_KINDS if sensing else ())
    out = []
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(kinds))
        t = draw(st.floats(0.0, 1.0))
        f: dict[str, Any] = {"kind": kind, "t": round(t, 3)}
        if draw(st.booleans()):
            f["t_end"] = round(t + draw(st.floats(0.05, 1.0)), 3)
        if kind in ("actuator", "actuator-intermittent"):
            f["p"] = draw(st.floats(0.4, 1.0))
            f["d"] = draw(st.floats(-0.03, 0.03))
        if kind == "actuator-intermittent":
            f["period"] = draw(st.floats(0.1, 0.5))
            f["duty"] = draw(st.floats(0.1, 0.9))
        if kind == "actuator-drift":
            f["rate"] = draw(st.floats(-0.02, 0.02))
        if kind == "actuator-hardover":
            f["angle"] = draw(st.floats(-0.05, 0.05))
        if kind.startswith("sensor-"):
            f["signal"] = draw(st.sampled_from(("y", "psi", "r")))
            if kind == "sensor-bias":
                f["value"] = draw(st.floats(-0.05, 0.05))
            if kind == "sensor-drift":
                f["rate"] = draw(st.floats(-0.05, 0.05))
        out.append(f)
    return out


@st.composite
def data(draw: st.DrawFn, base: str, sensing: bool) -> dict[str, Any]:
    """Numeric overrides that keep the structure."""
    ov: dict[str, Any] = {"simulation.duration": 1.5, "simulation.settle_time": 0.3,
                          "faults": draw(faults(sensing))}
    vx = draw(st.floats(8.0, 25.0))
    if draw(st.booleans()):
        ov["vehicle.vx_profile"] = {"t": [0.0, 0.7], "vx": [vx, draw(st.floats(8.0, 25.0))]}
    else:
        ov["vehicle.vx"] = vx
    ov["vehicle.m"] = draw(st.floats(1200.0, 2200.0))
    if sensing:
        ov["sensors.seed"] = draw(st.integers(0, 2**31))
        ov["sensors.delay"] = draw(st.sampled_from((0.0, 0.005, 0.02)))
        ov["sensors.yaw_rate"] = {"std": draw(st.floats(0.0, 0.01)),
                                  "bias": draw(st.floats(-0.002, 0.002))}
    if base == "lane-change-nonlinear":  # road and obstacle scaled with the speed, as compare
        ov["road.length"] = 10.0 * vx
        ov["obstacles"] = [{"x": 5.0 * vx, "y": 1.75, "length": 4.5, "width": 1.8}]
    return ov


def _scenario(base: str, fixed: dict[str, Any], ov: dict[str, Any]) -> Scenario:
    path = scenario_path(base)
    table = apply_overrides(read_toml(path), {**fixed, **ov})
    table.pop("fault", None)  # the drawn [[faults]] replace the file's [fault]
    if "vehicle.vx_profile" in ov:
        table["vehicle"].pop("vx", None)
    return parse_scenario(table, source=str(path))


def _same_result(single: SimulationResult, batch: SimulationResult) -> None:
    """Every signal and state of the two results equal to 1e-9 (NaN where NaN)."""
    assert list(batch.signals) == list(single.signals)
    assert batch.state_names == single.state_names
    assert batch.diverged_at == single.diverged_at
    assert batch.faults == single.faults
    for name in single:
        np.testing.assert_allclose(batch[name], single[name], rtol=REL, atol=1e-12,
                                   err_msg=name)
    np.testing.assert_allclose(batch.states, single.states, rtol=REL, atol=1e-12)


def _check(s: Scenario) -> None:
    single = simulate(build_closed_loop(s), s.duration, s.dt)
    _same_result(single, simulate_results([s], threads=1)[0])
    expected = compute_metrics(single, s.settle_time)
    res = simulate_batch([s], traces=[0], trace_every=50, threads=1)
    if single.diverged_at is not None:
        assert res.status[0] & 1
        assert res.fail_time[0] == pytest.approx(single.diverged_at, abs=1e-12)
        return
    for name in METRICS:
        want = expected[name]
        got = float(res.metrics[name][0])
        if want is None:
            assert math.isnan(got), name
        else:
            assert got == pytest.approx(want, rel=REL, abs=1e-12), name
    tr = res.traces[0]
    np.testing.assert_allclose(tr["y"], single["y"][::50], rtol=REL, atol=1e-12)
    np.testing.assert_allclose(tr["delta"], single["delta"][::50], rtol=REL, atol=1e-12)


@pytest.mark.parametrize("structure", sorted(STRUCTURES))
def test_batch_equals_simulate_on_random_scenarios(structure: str) -> None:
    base, fixed = STRUCTURES[structure]
    sensing = "sensors" in structure

    @settings(max_examples=3, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(ov=data(base, sensing))
    def prop(ov: dict[str, Any]) -> None:
        _check(_scenario(base, fixed, ov))

    prop()
