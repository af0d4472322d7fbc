"""The vehicle models against python-control, analytic results and each other."""

from __future__ import annotations

import control
import numpy as np
import pytest

from ohmdrive.control.open_loop import OpenLoopController
from ohmdrive.faults import Actuator
from ohmdrive.params import PRESETS
from ohmdrive.reference import StepSteer
from ohmdrive.sim import ClosedLoop, simulate
from ohmdrive.vehicle import BicycleModel, PaperModel, SpeedProfile, lateral_coefficients

DYNA = PRESETS["dyna"]
# paper-notes section 1: python-control forced_response, 0.01 rad step from rest, Vx = 10
REFERENCE = {0.1: (3.577599e-2, 2.995726e-2), 1.0: (3.538226e-2, 3.675352e-2)}


def test_table1_coefficients_at_10_mps() -> None:
    c = lateral_coefficients(DYNA, 10.0)
    assert (c.a22, c.a24, c.g1, c.a42, c.a44, c.g2) == pytest.approx(
        (-17.940, -9.724, 99.215, 0.144, -16.942, 61.760), abs=6e-4)


def test_poles_of_the_paper_model() -> None:
    poles = np.sort_complex(control.poles(PaperModel(DYNA).linearize(10.0)))
    lateral = [p for p in poles if abs(p) > 1e-9]
    assert np.allclose(sorted(lateral, key=lambda p: p.imag),
                       [-17.441337 - 1.072776j, -17.441337 + 1.072776j], atol=1e-5)


def _step_response(model_cls: type[PaperModel] | type[BicycleModel], duration: float = 1.0):
    model = model_cls(DYNA)
    loop = ClosedLoop(model, Actuator(), OpenLoopController(StepSteer(0.01, 0.0)), None,
                      SpeedProfile.constant(10.0))
    return simulate(loop, duration, 1e-3)


@pytest.mark.parametrize("t", sorted(REFERENCE))
def test_paper_plant_matches_python_control_reference_values(t: float) -> None:
    res = _step_response(PaperModel)
    k = round(t / 1e-3)
    vy_ref, r_ref = REFERENCE[t]
    assert res["vy"][k] == pytest.approx(vy_ref, rel=1e-6)
    assert res["r"][k] == pytest.approx(r_ref, rel=1e-6)


def test_paper_plant_matches_forced_response_everywhere() -> None:
    res = _step_response(PaperModel)
    sys = PaperModel(DYNA).linearize(10.0)
    fr = control.forced_response(sys, res.t, 0.01 * np.ones_like(res.t))
    for name in ("y", "vy", "psi", "r"):
        ref = fr.outputs[list(sys.output_labels).index(name)]
        assert np.allclose(res[name], ref, rtol=1e-6, atol=1e-12 + 1e-6 * np.abs(ref).max())


def test_bicycle_lateral_dynamics_equal_the_paper_model_for_small_angles() -> None:
    paper, bike = _step_response(PaperModel), _step_response(BicycleModel)
    assert np.allclose(bike["vy"], paper["vy"], rtol=1e-12)
    assert np.allclose(bike["r"], paper["r"], rtol=1e-12)
    # the global position is not the integral of vy: Y' = Vx sin psi + vy cos psi
    y_lin = control.forced_response(BicycleModel(DYNA).linearize(10.0), bike.t,
                                    0.01 * np.ones_like(bike.t)).outputs[0]
    # agreement to second order in psi (psi(1 s) ~ 0.03 rad)
    assert np.allclose(bike["Y"], y_lin, rtol=1e-3, atol=1e-8)
    assert bike["Y"][-1] > 5 * abs(paper["y"][-1])


def test_bicycle_output_zeros_are_minimum_phase() -> None:
    sys_y = BicycleModel(DYNA).linearize(10.0)[0, 0]
    zeros = np.sort_complex(control.zeros(sys_y))
    assert np.allclose(zeros, [-8.55719679 - 6.31585346j, -8.55719679 + 6.31585346j], atol=1e-6)


@pytest.mark.parametrize("model_cls", [PaperModel, BicycleModel])
def test_linearization_is_the_jacobian_of_the_derivatives(model_cls: type) -> None:
    model = model_cls(DYNA)
    sys = model.linearize(12.0)
    names = list(sys.state_labels)
    x0 = model.initial_state()
    idx = [model.index(n) for n in names]
    eps = 1e-7
    jac = np.zeros((len(names), len(names)))
    for j, i in enumerate(idx):
        xp, xm = x0.copy(), x0.copy()
        xp[i] += eps
        xm[i] -= eps
        diff = (model.derivatives(xp, 0.0, 12.0, 0.0) - model.derivatives(xm, 0.0, 12.0, 0.0))
        jac[:, j] = diff[idx] / (2 * eps)
    assert np.allclose(jac, sys.A, rtol=1e-6, atol=1e-6)


def test_steady_state_yaw_rate_gain_is_analytic() -> None:
    # r_ss / delta = Vx / (L + K Vx^2), K the understeer gradient (single-track theory)
    res = _step_response(PaperModel, duration=3.0)
    expected = 10.0 / (DYNA.wheelbase + DYNA.understeer_gradient * 10.0**2) * 0.01
    assert res["r"][-1] == pytest.approx(expected, rel=1e-6)


def test_speed_profile_schedules_the_lpv_coefficients() -> None:
    prof = SpeedProfile((0.0, 1.0), (10.0, 20.0))
    assert prof.at(0.5) == pytest.approx((15.0, 10.0))
    assert prof.at(2.0) == (20.0, 0.0)
    assert prof.distance(1.0) == pytest.approx(15.0)
    assert prof.distance(2.0) == pytest.approx(35.0)


def test_the_model_choices_are_the_registrys() -> None:
    from typing import get_args

    from ohmdrive.scenario import MODEL_KINDS, ModelKind
    from ohmdrive.vehicle.registry import MODELS, build_model

    assert MODEL_KINDS == tuple(MODELS) == get_args(ModelKind)
    for kind in MODELS:
        assert build_model(kind, PRESETS["dyna"]).name == kind
