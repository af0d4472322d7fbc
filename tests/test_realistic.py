"""Issue 4: the nonlinear plant, sensors, saturation-aware adaptation and baselines."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ohmdrive.cli import main
from ohmdrive.control.lqr import LQRGains, lqr_gain
from ohmdrive.errors import ScenarioError
from ohmdrive.params import PRESETS
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario, plan_scenario
from ohmdrive.sensors import Channel, Sensors, SensorSampler
from ohmdrive.sim import simulate
from ohmdrive.vehicle import BicycleModel, Measurement, NonlinearModel
from ohmdrive.vehicle.tyres import magic_formula

NL = scenario_path("lane-change-nonlinear")


@settings(max_examples=60, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1),
       st.floats(5, 40))
def test_small_slip_limit_is_the_linear_bicycle(a: float, b: float, c: float, d: float,
                                                vx: float) -> None:
    nl, lin = NonlinearModel(PRESETS["dyna"]), BicycleModel(PRESETS["dyna"])
    errors = []
    for eps in (1e-3, 1e-4):
        x = np.array([0.0, 0.0, a * eps * vx, b * eps, c * eps])
        fn = nl.derivatives(x, d * eps, vx, 0.0)
        fl = lin.derivatives(x, d * eps, vx, 0.0)
        scale = max(np.abs(fl[2:]).max(), 1e-30)
        errors.append(np.abs(fn - fl)[2:].max() / scale)
    # the relative difference is second order in the slips (atan, sin, cos delta): 10x
    # smaller slips give ~100x smaller differences
    assert errors[1] <= max(errors[0] * 2e-2, 1e-12)


def test_magic_formula_is_commonroads() -> None:
    tire_model = pytest.importorskip("vehiclemodels.utils.tire_model")
    from vehiclemodels.parameters_vehicle1 import parameters_vehicle1

    tp, fz = parameters_vehicle1().tire, 4000.0
    for alpha in (0.005, 0.03, 0.1, 0.3):
        ref = tire_model.formula_lateral(-alpha, 0, fz, tp)[0]  # CommonRoad's sign convention
        ours = magic_formula(alpha, -tp.p_ky1 * fz, tp.p_dy1 * fz, tp.p_cy1, tp.p_ey1)
        assert ours == pytest.approx(ref, rel=1e-12)


def test_nonlinear_plant_against_commonroad_drift_model_beyond_linear_range() -> None:
    """A 0.08 rad step at 15 m/s (7.5 m/s^2, front slip ~5 deg): CommonRoad's single-track
    drift model (magic-formula tyres, wheel dynamics, combined slip, load transfer) held at
    speed by an acceleration loop. Residual differences come from load transfer and combined
    slip, which ohmdrive's model leaves out."""
    pytest.importorskip("vehiclemodels")
    from vehiclemodels.parameters_vehicle1 import parameters_vehicle1
    from vehiclemodels.vehicle_dynamics_std import vehicle_dynamics_std

    p, v0, delta, t_end = parameters_vehicle1(), 15.0, 0.08, 1.0

    def std(t: float, x: np.ndarray) -> list[float]:
        return vehicle_dynamics_std(list(x), [0.0, 5.0 * (v0 - x[3])], p)

    x0 = [0, 0, delta, v0, 0, 0, 0, v0 / p.R_w, v0 / p.R_w]
    ref = solve_ivp(std, (0, t_end), x0, rtol=1e-9, atol=1e-11, method="LSODA")
    r_cr, vy_cr = ref.y[5][-1], ref.y[3][-1] * math.sin(ref.y[6][-1])
    out = {}
    for model in (NonlinearModel(PRESETS["commonroad1"]), BicycleModel(PRESETS["commonroad1"])):
        sol = solve_ivp(lambda t, x, m=model: m.derivatives(x, delta, v0, 0.0), (0, t_end),
                        model.initial_state(), rtol=1e-10, atol=1e-12)
        out[model.name] = (sol.y[4][-1], sol.y[2][-1])
    assert out["nonlinear"][0] == pytest.approx(r_cr, rel=0.035)
    # beyond the linear range: the linear model's sideslip is off by ~2x, ours by far less
    assert abs(out["nonlinear"][1] - vy_cr) < 0.5 * abs(out["bicycle"][1] - vy_cr)


def test_sensors_are_seeded_and_have_the_configured_statistics() -> None:
    sensors = Sensors(pos=Channel(std=0.1, bias=0.5), yaw=Channel(std=0.01), seed=7)
    m = Measurement(1.0, 2.0, 0.1, 0.2, 0.0, 0.0, 10.0, 10.0, 0.0)
    samples = []
    for seed in (7, 7, 8):
        sampler = SensorSampler(Sensors(**{**sensors.__dict__, "seed": seed}), 20000, 1e-3)
        seen = []
        for k in range(20001):
            sampler.begin_step(k, m)
            seen.append(sampler.sense(m).pos)
        samples.append(np.array(seen))
    assert np.array_equal(samples[0], samples[1]) and not np.array_equal(samples[0], samples[2])
    assert np.mean(samples[0]) == pytest.approx(1.5, abs=0.005)
    assert np.std(samples[0]) == pytest.approx(0.1, rel=0.03)


def test_sensor_delay_holds_the_value_measured_earlier() -> None:
    sampler = SensorSampler(Sensors(delay=0.05), 1000, 1e-3)
    for k in range(200):
        m = Measurement(float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 10.0, 10.0, 0.0)
        sampler.begin_step(k, m)
        assert sampler.sense(m).pos == max(k - 50, 0)


def test_saturation_forced_estimates_bounded_and_error_recovers() -> None:
    """A steering limit of 0.04 rad: the lane change needs more for ~2 s. With the
    saturation-aware laws the estimates stay bounded and the error is under 0.1 m within 3 s
    of the reference becoming feasible; the paper's laws wind up and never recover."""
    results = {}
    for aw in ("none", "both"):
        s = load_scenario(NL, {"controller.antiwindup": aw, "actuator.steer_max": 0.04,
                               "fault": {"t": 1.0, "p": 1.0, "d": 0.0}, "sensors": {},
                               "simulation.duration": 8.0,
                               # the 32 m lane change this test was built on (the default
                               # 3 m/s^3 jerk bound stretches it to 41 m: no saturation)
                               "planner.max_lateral_jerk": 50.0})
        _, path = plan_scenario(s)
        res = simulate(build_closed_loop(s), s.duration, s.dt)
        saturated = res.t[np.abs(res["delta"]) >= 0.04 - 1e-9]
        feasible = path.x_end[-1] / 10.0  # the path is straight from here on
        results[aw] = (res, saturated, feasible)
    res, saturated, feasible = results["both"]
    assert saturated.max() - saturated.min() >= 1.5  # forced into saturation for ~2 s
    recovered = res.t >= feasible + 3.0
    assert np.max(np.abs(res["error"][recovered])) < 0.1
    assert np.max(np.abs(res["h_hat"])) < 5.0 and np.max(res["w_norm"]) < 5.0
    wound = results["none"][0]
    assert np.max(np.abs(wound["h_hat"])) > 100 * np.max(np.abs(res["h_hat"]))
    assert np.max(np.abs(wound["error"][recovered])) > 1.0


@pytest.mark.parametrize("vx", [10.0, 25.0])
def test_rbf_ftc_on_the_realistic_plant_through_the_fault(vx: float) -> None:
    s = load_scenario(NL, {"vehicle.vx": vx, "road.length": 10 * vx,
                           "obstacles": [{"x": 5 * vx, "y": 1.75, "length": 4.5,
                                          "width": 1.8}],
                           "simulation.duration": 6.0})
    res = simulate(build_closed_loop(s), s.duration, s.dt)
    after = res.t >= s.fault.t
    assert np.max(np.abs(res["error"][after])) < 0.2
    ctrl = build_closed_loop(s).controller
    assert np.all((res["theta_hat"] >= ctrl.theta_min - 1e-9)
                  & (res["theta_hat"] <= ctrl.theta_max + 1e-9))
    assert np.max(np.abs(res["h_hat"])) < 20 and np.max(res["w_norm"]) < 20


def test_lqr_gain_is_python_controls_and_stabilises() -> None:
    import control

    p, g = PRESETS["dyna"], LQRGains()
    for vx in (10.0, 25.0):
        sys = BicycleModel(p).linearize(vx)
        k = np.array(lqr_gain(p, g, vx))
        q = np.diag(np.array([0.1, 0.5, 0.05, 0.1]) ** -2.0)
        k_ref, _, _ = control.lqr(sys.A, sys.B, q, np.array([[0.05**-2.0]]))
        assert np.allclose(k, np.asarray(k_ref).ravel())
        assert np.all(np.linalg.eigvals(sys.A - sys.B @ k[None, :]).real < 0)


@pytest.mark.parametrize("controller", ["pure-pursuit", "stanley", "lqr", "smc"])
def test_baselines_track_the_lane_change_without_fault(controller: str) -> None:
    s = load_scenario(NL, {"controller": {"kind": controller}, "sensors": {},
                           "fault": {"t": 1.0, "p": 1.0, "d": 0.0},
                           "simulation.duration": 6.0})
    res = simulate(build_closed_loop(s), s.duration, s.dt)
    # pure pursuit cuts the corner of the lane change by ~0.15 m (a known trait)
    assert np.max(np.abs(res["error"])) < 0.2
    assert res["Y"][-1] == pytest.approx(5.25, abs=0.05)


BAD = {
    "friction": ({"vehicle.mu": 3.0}, "vehicle.mu"),
    "friction-zero": ({"vehicle.mu": 0.0}, "vehicle.mu"),
    "shape": ({"vehicle.tyre_shape": 2.5}, "vehicle.tyre_shape"),
    "tyres-on-linear-model": ({"vehicle.model": "bicycle", "vehicle.mu": 0.9}, "vehicle.mu"),
    "negative-delay": ({"sensors.delay": -0.01}, "sensors.delay"),
    "negative-time-constant": ({"actuator.time_constant": -0.05}, "actuator.time_constant"),
    "negative-std": ({"sensors.pos": {"std": -0.1}}, "sensors.pos.std"),
    "path-controller-on-sine": (None, "controller.kind"),
    "preview-on-paper-model": ({"vehicle.model": "paper"}, "controller.preview_time"),
    "antiwindup": ({"controller.antiwindup": "magic"}, "controller.antiwindup"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_realistic_input(case: str, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    overrides, key = BAD[case]
    scen, sets = (str(NL), [f"{k}={_toml(v)}" for k, v in overrides.items()]) if overrides \
        else (str(scenario_path("paper-sine")), ["controller.kind=stanley"])
    if overrides:
        with pytest.raises(ScenarioError) as info:
            load_scenario(NL, overrides)
        assert info.value.key == key
    args = ["simulate", scen, "--out", str(tmp_path / "o")]
    for item in sets:
        args += ["--set", item]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def _toml(value: object) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return f'"{value}"' if isinstance(value, str) else repr(value)
