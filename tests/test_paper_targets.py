"""The tracking figures of issue 2, measured on the shipped scenarios."""

from __future__ import annotations

import pytest

from sim_cache import run


def test_rbf_ftc_recovers_from_the_paper_fault() -> None:
    ftc = run("paper-sine-fault", controller__kind="rbf-ftc").metrics
    bs = run("paper-sine-fault", controller__kind="backstepping").metrics
    assert ftc["rms_error_after_fault"] <= 0.02
    assert bs["rms_error_after_fault"] >= 10 * ftc["rms_error_after_fault"]
    # reference numbers of paper-notes section 4 (same gains): ~2.7 m and ~0.010 m
    assert bs["rms_error_after_fault"] == pytest.approx(2.7, rel=0.05)
    assert ftc["rms_error_after_fault"] == pytest.approx(0.010, rel=0.1)


@pytest.mark.parametrize("controller", ["backstepping", "rbf-ftc"])
def test_both_track_the_sine_without_fault(controller: str) -> None:
    m = run("paper-sine", controller__kind=controller).metrics
    assert m["rms_error"] <= 0.02
    assert m["max_error"] <= 0.05


def test_paper_model_needs_implausible_steering() -> None:
    # paper-notes section 1: |delta| ~ 1.13 rad to track y = 4 sin t with the paper's x1
    m = run("paper-sine", controller__kind="backstepping").metrics
    assert m["peak_steer"] == pytest.approx(1.13, abs=0.01)


def test_bicycle_rbf_ftc_tracks_the_sine_inside_the_limits() -> None:
    r = run("paper-sine", controller__kind="rbf-ftc", vehicle__model="bicycle")
    lim = r.scenario.limits
    assert lim is not None
    assert r.metrics["rms_error"] <= 0.05
    assert r.metrics["peak_steer_cmd"] < lim.steer_max
    assert r.metrics["peak_steer_rate"] <= lim.rate_max + 1e-9
    # physical output: ~0.11 rad of steering instead of the paper model's 1.13 rad
    assert r.metrics["peak_steer"] == pytest.approx(0.11, abs=0.01)


@pytest.mark.parametrize("model", ["paper", "bicycle"])
@pytest.mark.parametrize("name,controller", [("paper-sine", "backstepping"),
                                             ("paper-sine-fault", "rbf-ftc"),
                                             ("step-steer", "open-loop")])
def test_every_scenario_runs_in_both_modes(model: str, name: str, controller: str) -> None:
    r = run(name, controller__kind=controller, vehicle__model=model)
    assert r.result.t[-1] == pytest.approx(r.scenario.duration)
    assert r.metrics["peak_steer"] is not None


def test_step_steer_yaw_rate_settles_to_the_analytic_gain() -> None:
    r = run("step-steer")
    p, vx = r.scenario.params, 20.0
    expected = vx / (p.wheelbase + p.understeer_gradient * vx**2) * 0.02
    assert r.result["r"][-1] == pytest.approx(expected, rel=1e-4)
    assert r.metrics["rms_error"] is None
