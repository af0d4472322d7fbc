"""The batched runner against the single-scenario simulator (one copy of the equations).

Specification: same trajectories to 1e-9 relative (each state scaled by its largest
magnitude), the same metrics as ``compute_metrics`` to 1e-9, failure flags at the instants
the single simulator's traces give, RBF activations equal to ``RBFNetwork.activations``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from ohmdrive.errors import ScenarioError
from ohmdrive.metrics import METRIC_NAMES, compute_metrics
from ohmdrive.rbf import RBFNetwork, rbf_axis, rbf_grid_constants
from ohmdrive.report import scenario_path
from ohmdrive.scenario import Scenario, build_closed_loop, load_scenario
from ohmdrive.sim import SimulationResult, simulate
from ohmdrive.sim.batch import BATCH_METRICS, FailureBounds, failure_reason, simulate_batch

REL = 1e-9


def _scenario(name: str, **overrides: Any) -> Scenario:
    return load_scenario(scenario_path(name),
                         {k.replace("__", "."): v for k, v in overrides.items()})


def _single(s: Scenario) -> SimulationResult:
    return simulate(build_closed_loop(s), s.duration, s.dt)


# Each case varies numeric values away from the shipped files (fault, speed, gains,
# reference, vehicle parameters) so that packing every value is exercised.
CASES = [
    ("paper-sine-fault", {"simulation__duration": 3.0, "fault__t": 1.0}),
    ("paper-sine-fault", {"simulation__duration": 3.0, "controller__kind": "backstepping",
                          "fault__t": 1.5,
                          "fault__p": 0.6, "fault__d": 0.3, "vehicle__vx": 14.0}),
    ("paper-sine", {"simulation__duration": 3.0, "vehicle__model": "bicycle",
                    "fault__t": 1.0005, "fault__p": 0.8, "fault__d": 0.02,
                    "reference__amplitude": 1.5, "reference__omega": 0.7,
                    "controller__k1": 4.0, "vehicle__m": 1800.0}),
    ("paper-sine", {"simulation__duration": 3.0, "vehicle__model": "bicycle",
                    "controller__kind": "backstepping", "fault__t": 1.0, "fault__p": 0.9,
                    "fault__d": 0.01, "vehicle__vx": 20.0, "controller__k2": 12.0}),
    # [[faults]] of every actuator kind, several at once, with ends, on both actuator
    # forms (algebraic on the paper model, the limited servo state on the bicycle)
    ("paper-sine-fault", {"simulation__duration": 3.0, "fault__t": 1.0, "faults": [
        {"kind": "actuator-drift", "t": 0.5, "t_end": 2.5, "rate": 0.05},
        {"kind": "actuator-stuck", "t": 1.5, "t_end": 2.0}]}),
    ("paper-sine", {"simulation__duration": 3.0, "vehicle__model": "bicycle", "faults": [
        {"kind": "actuator-intermittent", "t": 0.5, "period": 0.3, "duty": 0.4, "p": 0.6,
         "d": 0.02},
        {"kind": "actuator-stuck", "t": 2.0005, "t_end": 2.5}]}),
    ("paper-sine", {"simulation__duration": 3.0, "vehicle__model": "bicycle",
                    "controller__kind": "backstepping", "faults": [
                        {"kind": "actuator", "t": 0.7, "t_end": 2.2, "p": 0.7, "d": 0.01},
                        {"kind": "actuator-drift", "t": 1.0, "rate": -0.02}]}),
    # sensor faults of every kind on every signal, with actuator faults
    ("paper-sine-fault", {"simulation__duration": 3.0, "fault__t": 1.0, "faults": [
        {"kind": "sensor-bias", "t": 0.8, "signal": "y", "value": 0.05},
        {"kind": "sensor-stuck", "t": 1.5, "t_end": 2.0, "signal": "r"},
        {"kind": "sensor-drift", "t": 0.5, "signal": "r", "rate": 0.01}]}),
    ("paper-sine", {"simulation__duration": 3.0, "vehicle__model": "bicycle",
                    "controller__kind": "backstepping", "faults": [
                        {"kind": "sensor-dropout", "t": 1.0, "t_end": 1.8, "signal": "psi"},
                        {"kind": "sensor-drift", "t": 0.5, "signal": "y", "rate": 0.02},
                        {"kind": "actuator-drift", "t": 0.4, "rate": 0.01}]}),
    ("paper-sine", {"simulation__duration": 3.0, "vehicle__model": "bicycle", "faults": [
        {"kind": "sensor-bias", "t": 0.6, "signal": "r", "value": 0.01},
        {"kind": "sensor-dropout", "t": 2.0005, "signal": "y"},
        {"kind": "actuator-stuck", "t": 2.5}]}),
]


@pytest.fixture(scope="module")
def batch_vs_single() -> list[tuple[Scenario, Any, SimulationResult, int]]:
    scenarios = [_scenario(n, **o) for n, o in CASES]
    res = simulate_batch(scenarios, traces=range(len(scenarios)), threads=2)
    return [(s, res, _single(s), i) for i, s in enumerate(scenarios)]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_trajectories_equal_the_single_simulator(batch_vs_single: list[Any], case: int
                                                  ) -> None:
    _s, res, single, i = batch_vs_single[case]
    tr = res.traces[i]
    states = tr[[c for c in tr.columns if c.startswith("state.")]].to_numpy()
    assert [c[6:] for c in tr.columns if c.startswith("state.")] == list(single.state_names)
    scale = np.maximum(np.max(np.abs(single.states), axis=0), 1e-300)
    assert np.max(np.abs(states - single.states) / scale) < REL
    for sig in ("y", "y_ref", "delta", "delta_cmd", "error"):
        ref = single[sig]
        assert np.max(np.abs(tr[sig].to_numpy() - ref)) <= REL * np.max(np.abs(ref))


@pytest.mark.parametrize("case", range(len(CASES)))
def test_metrics_equal_compute_metrics(batch_vs_single: list[Any], case: int) -> None:
    s, res, single, i = batch_vs_single[case]
    expected = compute_metrics(single, s.settle_time)
    assert expected["diverged"] is False  # the batch flags divergence in its failure bits
    for name in METRIC_NAMES:
        value = expected[name]
        assert value is not None
        assert res.metrics[name][i] == pytest.approx(value, rel=REL, abs=1e-12)


def test_decimated_trace_keeps_every_nth_sample() -> None:
    s = _scenario(*CASES[0][:1], **CASES[0][1])
    res = simulate_batch([s], traces=[0], trace_every=7, threads=1)
    single = _single(s)
    tr = res.traces[0]
    assert len(tr) == 3000 // 7 + 1
    np.testing.assert_allclose(tr["t"], single.t[::7], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr["y"], single["y"][::7], rtol=REL, atol=1e-12)


@pytest.mark.parametrize("x", [-7.3, -6.0, -0.25, 0.0, 1.9, 5.5, 12.0, 40.0, 300.0])
def test_separable_rbf_equals_the_network(x: float) -> None:
    net = RBFNetwork.grid(-6.0, 6.0, 7, 2.0)
    g = np.empty(7)
    rbf_axis(x, -6.0, 6.0, 2.0, 7, *rbf_grid_constants(-6.0, 6.0, 7, 2.0)[1:], g)
    gr = np.empty(7)
    rbf_axis(0.3, -6.0, 6.0, 2.0, 7, 1.0 / 8.0, math.exp(-1.0), gr)
    h = np.outer(g, gr).ravel()
    expected = net.activations(np.array([x, 0.3]))
    np.testing.assert_allclose(h, expected, rtol=1e-12, atol=1e-300)


def test_rbf_axis_other_grids() -> None:
    for lo, hi, n, b in ((-3.0, 5.0, 4, 1.5), (0.0, 1.0, 1, 0.3), (-6.0, 6.0, 9, 2.0)):
        net = RBFNetwork.grid(lo, hi, n, b, dim=1)
        for x in (-4.0, 0.2, 2.5):
            g = np.empty(n)
            rbf_axis(x, lo, hi, *rbf_grid_constants(lo, hi, n, b)[:1], n,
                     *rbf_grid_constants(lo, hi, n, b)[1:], g)
            np.testing.assert_allclose(g, net.activations(np.array([x])), rtol=1e-12)


def _first_time(t: np.ndarray, mask: np.ndarray) -> float:
    return float(t[np.argmax(mask)]) if mask.any() else math.nan


def test_failure_flags_at_the_single_simulators_instants() -> None:
    # Backstepping under the paper's fault: |e| reaches 0.3 m; rbf-ftc: |h^| passes 20.
    bs = _scenario("paper-sine-fault", simulation__duration=3.0, fault__t=2.2,
                   controller__kind="backstepping")
    ftc = _scenario("paper-sine-fault", simulation__duration=3.0, fault__t=2.2)
    bounds = FailureBounds(error_bound=0.3, lane_bound=0.05, estimate_bound=20.0)
    res = simulate_batch([bs, ftc], bounds=bounds, threads=2)
    one, two = _single(bs), _single(ftc)
    t = one.t
    # Backstepping: diverged (stopped) at the first |e| > 0.3; lane left earlier (> 0.05 m
    # after the settle time) -> the first failure is the lane.
    e = np.abs(one["error"])
    t_lane = _first_time(t, (t >= 2.0) & (e > 0.05))
    assert res.reasons()[0] == "diverged+left-lane"
    assert res.fail_time[0] == pytest.approx(t_lane, abs=1e-12)
    assert all(math.isnan(res.metrics[m][0]) for m in BATCH_METRICS)
    # rbf-ftc: estimates out of bounds at the first sample with |h^| or a |w^_j| > 20.
    assert two.state_names[5] == "h_hat"
    est = np.max(np.abs(two.states[:, 5:]), axis=1)
    t_est = _first_time(t, est > 20.0)
    assert not math.isnan(t_est)
    assert "estimates" in res.reasons()[1]
    assert res.fail_time[1] == pytest.approx(
        np.nanmin([t_est, _first_time(t, (t >= 2.0) & (np.abs(two["error"]) > 0.05))]),
        abs=1e-12)
    assert res.metrics["rms_error"][1] == pytest.approx(
        compute_metrics(two, 2.0)["rms_error"], rel=REL)


def test_failure_reason_text() -> None:
    assert failure_reason(0) == ""
    assert failure_reason(2) == "left-lane"
    assert failure_reason(7) == "diverged+left-lane+estimates"


def test_no_fault_gives_no_after_fault_metric() -> None:
    s = _scenario("paper-sine", simulation__duration=3.0)
    res = simulate_batch([s], threads=1)
    assert compute_metrics(_single(s), s.settle_time)["rms_error_after_fault"] is None
    assert math.isnan(res.metrics["rms_error_after_fault"][0])


def test_a_scenario_with_the_fault_monitor_runs() -> None:
    """The fault monitor is compiled into the kernel (it was refused before): the shipped
    lane change (4 s, [fault] p = 0.5, d = 0.03 rad at 1.6 s) with [diagnosis] gives
    docs/diagnosis.md's metrics.json entry (detected at 1.684 s, actuator, no false alarm;
    ``ohmdrive simulate`` gives the same);
    tests/diagnosis/test_batch_diagnosis.py checks batch = simulate on random scenarios."""
    s = load_scenario(scenario_path("lane-change-nonlinear"),
                      {"diagnosis": {"enabled": True}, "simulation.duration": 4.0})
    res = simulate_batch([s], threads=1)
    assert res.isolated() == ["actuator"]
    assert res.metrics["detected_at"][0] == pytest.approx(1.684, abs=1e-9)
    assert res.metrics["detection_delay"][0] == pytest.approx(0.084, abs=1e-9)
    assert res.metrics["false_alarms"][0] == 0.0


def test_unsupported_scenarios_are_refused() -> None:
    mpc = load_scenario(scenario_path("lane-change-nonlinear"), {"controller": {"kind": "mpc"}})
    with pytest.raises(ScenarioError) as err:
        simulate_batch([mpc])
    assert err.value.key == "controller.kind"
    assert "OSQP" in str(err.value)
    bike = _scenario("paper-sine", vehicle__model="bicycle", reference__amplitude=12.0,
                     simulation__start="on-reference")
    with pytest.raises(ScenarioError, match="more than the speed") as err:
        simulate_batch([bike])
    assert err.value.key == "simulation.start"
