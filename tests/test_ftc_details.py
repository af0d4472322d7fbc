"""Smaller defects of issue 9, item 5: the rbf-ftc nominal drift and the traced theta_f of
the tracked output, the sigma-modification as documented, no asserts as input checks."""

from __future__ import annotations

import ast
import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ohmdrive.control.backstepping import BacksteppingController, BacksteppingGains
from ohmdrive.control.base import preview, tracked_output, tracking_errors
from ohmdrive.control.ftc import RBFFaultTolerantController, RBFFTCGains
from ohmdrive.control.smc import SlidingModeController, SMCGains
from ohmdrive.errors import ScenarioError
from ohmdrive.params import PRESETS
from ohmdrive.reference import ReferenceSample, SineReference
from ohmdrive.report import scenario_path
from ohmdrive.scenario import _make_controller, build_closed_loop, load_scenario
from ohmdrive.sim import simulate
from ohmdrive.vehicle import BicycleModel, lateral_coefficients
from ohmdrive.vehicle.base import Measurement

SRC = Path(__file__).resolve().parents[1] / "src" / "ohmdrive"
MODEL = BicycleModel(PRESETS["dyna"])
# a measurement off the straight line: heading, yaw rate and sideslip all non-zero
M = Measurement(pos=0.4, vel=1.2, yaw=0.15, yaw_rate=0.3, vy=0.2, station=5.0,
                station_rate=9.9, vx=10.0, ax=0.0)
REF = ReferenceSample(0.1, 0.8, -0.5, 0.2)


def _ftc(**gains: object) -> tuple[RBFFaultTolerantController, np.ndarray]:
    g = RBFFTCGains(**gains)  # type: ignore[arg-type]
    ctrl = RBFFaultTolerantController(g, 99.0, None, MODEL.nominal_drift,
                                      MODEL.nominal_yaw_drift)
    z = ctrl.initial_state()
    z[1] = 3.0  # h^
    z[2:2 + ctrl.n_w] = np.linspace(-1.0, 1.0, ctrl.n_w)  # w^
    return ctrl, z


def test_nominal_drift_is_the_tracked_outputs() -> None:
    ctrl, z = _ftc(nominal_model=True, preview_time=0.2)
    v, _ = ctrl.evaluate(0.0, z, M, REF)
    # the law of backstepping's tracked output: the preview point's measurement, reference
    # and drift f = f1 + d (cos psi f2 - r^2 sin psi)
    mp, refp, f_p, _ = tracked_output(M, REF, MODEL.nominal_drift, MODEL.nominal_yaw_drift, 0.2)
    f1, _ = MODEL.nominal_drift(M)
    f2, _ = MODEL.nominal_yaw_drift(M)
    d = 0.2 * M.vx
    assert f_p == pytest.approx(f1 + d * (math.cos(M.yaw) * f2 - M.yaw_rate**2
                                          * math.sin(M.yaw)))
    err = tracking_errors(mp, refp, 5.0, 10.0)
    w_h = float(z[2:2 + ctrl.n_w] @ ctrl.features(mp))
    assert v == pytest.approx((err.nu - f_p - w_h - z[1]) / z[0])
    # the old law took f1 at the CG: a different command
    assert abs((err.nu - f1 - w_h - z[1]) / z[0] - v) > 1e-3


def test_without_preview_the_nominal_drift_is_the_cgs() -> None:
    ctrl, z = _ftc(nominal_model=True)
    v, _ = ctrl.evaluate(0.0, z, M, REF)
    err = tracking_errors(M, REF, 5.0, 10.0)
    w_h = float(z[2:2 + ctrl.n_w] @ ctrl.features(M))
    assert v == pytest.approx((err.nu - MODEL.nominal_drift(M)[0] - w_h - z[1]) / z[0])


@pytest.mark.parametrize("preview_time", [0.0, 0.2])
def test_traced_theta_f_is_the_tracked_outputs_gain_times_p(preview_time: float) -> None:
    s = load_scenario(scenario_path("paper-sine-fault"),
                      {"vehicle.model": "bicycle", "simulation.duration": 4.0,
                       "fault.d": 0.02, "controller.preview_time": preview_time})
    res = simulate(build_closed_loop(s), s.duration, s.dt)
    c = lateral_coefficients(s.params, 10.0)
    gain = (c.g1 + preview_time * 10.0 * c.g2) * np.cos(res["psi"])
    assert np.max(np.abs(res["psi"])) > 0.3  # cos psi matters on this run
    assert np.allclose(res["theta_f"], res["p"] * gain, rtol=1e-12)
    assert np.allclose(res["h_f"], res["d"] * gain, rtol=1e-12)


def test_traced_theta_f_on_the_paper_model_is_g1_p() -> None:
    s = load_scenario(scenario_path("paper-sine-fault"), {"simulation.duration": 4.0})
    res = simulate(build_closed_loop(s), s.duration, s.dt)
    g1 = lateral_coefficients(s.params, 10.0).g1
    assert np.allclose(res["theta_f"], res["p"] * g1, rtol=1e-12)


@pytest.mark.parametrize("theta", [60.0, 150.0])
def test_sigma_modification_is_the_documented_law(theta: float) -> None:
    sigma, r1, r2, r3 = 0.05, 1e-2, 2e-3, 5e-3
    ctrl, z = _ftc(antiwindup="sigma", sigma=sigma, r1=r1, r2=r2, r3=r3)
    z[0] = theta
    v, dz = ctrl.evaluate(0.0, z, M, REF)
    err = tracking_errors(*preview(M, REF, 0.0), 5.0, 10.0)
    h, w = ctrl.features(M), z[2:2 + ctrl.n_w]
    # theta^' = Proj(e2 v / r1) - sigma (theta^ - theta0) / r1 (projection inactive here)
    assert dz[0] == pytest.approx(err.e2 * v / r1 - sigma * (theta - ctrl.theta0) / r1)
    assert dz[1] == pytest.approx((err.e2 - sigma * z[1]) / r2)
    assert np.allclose(dz[2:2 + ctrl.n_w], (err.e2 * h - sigma * w) / r3)


def test_sigma_leak_acts_outside_the_projection() -> None:
    # theta^ at theta_min with e2 v < 0: the projection stops the gradient, the leak still
    # pulls theta^ back toward theta0 (docstring of ohmdrive.control.ftc)
    ctrl, z = _ftc(antiwindup="sigma", sigma=0.05)
    z[0] = ctrl.theta_min
    ref = ReferenceSample(M.pos - 1.0, M.vel, 0.0, 0.0)  # e1 > 0: e2 > 0, v < 0
    v, dz = ctrl.evaluate(0.0, z, M, ref)
    assert v < 0 and tracking_errors(M, ref, 5.0, 10.0).e2 > 0
    assert dz[0] == pytest.approx(-0.05 * (ctrl.theta_min - ctrl.theta0) / 1e-2)


@pytest.mark.parametrize("ctrl", [
    BacksteppingController(BacksteppingGains(), MODEL.nominal_drift, MODEL.nominal_yaw_drift),
    SlidingModeController(SMCGains(), MODEL.nominal_drift, MODEL.nominal_yaw_drift),
    RBFFaultTolerantController(RBFFTCGains(), 99.0),
], ids=lambda c: c.kind)
def test_tracking_controllers_without_a_reference_raise(ctrl: object) -> None:
    assert hasattr(ctrl, "evaluate")
    with pytest.raises(ScenarioError, match="needs a reference") as info:
        ctrl.evaluate(0.0, ctrl.initial_state(), M, None)  # type: ignore[attr-defined]
    assert info.value.key == "reference"


def test_path_controller_without_a_path_raises() -> None:
    s = load_scenario(scenario_path("lane-change-fault"), {"controller.kind": "stanley"})
    s = dataclasses.replace(s, reference=SineReference(1.0, 1.0))
    with pytest.raises(ScenarioError, match="tracks a planned path"):
        _make_controller(s, MODEL, None)


def test_nominal_model_without_the_drifts_raises() -> None:
    with pytest.raises(ScenarioError) as info:
        RBFFaultTolerantController(RBFFTCGains(nominal_model=True, preview_time=0.1), 99.0,
                                   None, MODEL.nominal_drift)
    assert info.value.key == "controller.nominal_model"


def test_no_assert_statements_in_the_library() -> None:
    # python -O strips asserts: input checks must be real errors
    found = [f"{p.relative_to(SRC)}:{node.lineno}" for p in sorted(SRC.rglob("*.py"))
             for node in ast.walk(ast.parse(p.read_text())) if isinstance(node, ast.Assert)]
    assert found == []


def test_optimised_python_still_reports_bad_input(tmp_path: Path) -> None:
    text = scenario_path("paper-sine-fault").read_text().replace("p = 0.7", "p = 1.5")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-O", "-m", "ohmdrive.cli", "simulate", str(path),
                           "--out", str(tmp_path / "o")], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 2 and "fault.p" in proc.stderr


def test_docstrings_cite_existing_tests() -> None:
    # a docstring that names a test file names one that exists (nonlinear.py cited none)
    tests = Path(__file__).resolve().parent
    cited = {part.split("::")[0] for p in SRC.rglob("*.py")
             for part in p.read_text().replace("`", " ").split() if part.startswith("tests/")}
    cited = {c.rstrip(").,") for c in cited}
    assert "tests/test_realistic.py" in cited  # nonlinear.py's small-slip citation
    missing = sorted(c for c in cited if not (tests.parent / c).exists())
    assert missing == []
