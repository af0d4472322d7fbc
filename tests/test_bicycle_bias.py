"""The paper's fault (p = 0.7, d = 1 rad at 3 s) in `bicycle` mode, limits on (issue 9, item 4).

The bias is added to the command before the rack limit (eq. 10, then the angle and rate
limits), so a command ``v = (v_bs - d) / p`` keeps the road-wheel angle where backstepping
wants it: the fault *can* be compensated. These tests measure how, and where rbf-ftc fails
to (docs/paper-errata.md section 4; numbers from ``benchmarks/bicycle_bias_fault.py``):

- compensating at the fault instant tracks to 0.0014 m with 0.109 rad of road wheel;
- the rate limit (0.4 rad/s) leaves a deadline: compensation 0.2 s late still recovers,
  0.3 s late the loop departs and never recovers, whatever is known about the fault;
- rbf-ftc's estimates miss that deadline and then wind up through the rate-limited lag
  (paper gains), or, with the auxiliary anti-windup system, the auxiliary model clips the
  needed command (1.6 rad) at the 0.6 rad rack limit and reads the compensation itself as
  saturation: the adaptation stops short of the bias and a 1.7 m error remains.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest

from ohmdrive.control.backstepping import BacksteppingController
from ohmdrive.control.base import Controller, FloatArray
from ohmdrive.metrics import compute_metrics
from ohmdrive.reference import ReferenceSample
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario
from ohmdrive.sim import SimulationResult, simulate
from ohmdrive.vehicle.base import Measurement
from sim_cache import run

BIKE = {"vehicle__model": "bicycle"}
# the tuning of lane-change-nonlinear (preview, theta^ range, slow rates, anti-windup)
ROBUST = {**BIKE, "controller__preview_time": 0.2, "controller__theta0_ratio": 0.5,
          "controller__theta_min_ratio": 0.25, "controller__theta_max_ratio": 1.0,
          "controller__r1": 0.1, "controller__r2": 0.02, "controller__r3": 0.02,
          "controller__antiwindup": "auxiliary"}


class KnownFaultCompensation(Controller):
    """Backstepping with the true fault inverted from ``t_on`` on: ``v = (v_bs - d) / p``.

    Not a controller one could build (it knows the fault): the bound of what compensation
    can achieve through this actuator.
    """

    kind = "known-fault"

    def __init__(self, inner: BacksteppingController, p: float, d: float, t_on: float
                 ) -> None:
        self.inner, self.p, self.d, self.t_on = inner, p, d, t_on

    def evaluate(self, t: float, z: FloatArray, m: Measurement, ref: ReferenceSample | None
                 ) -> tuple[float, FloatArray]:
        v, dz = self.inner.evaluate(t, z, m, ref)
        return ((v - self.d) / self.p if t >= self.t_on else v), dz


@cache
def _known_fault(delay: float) -> tuple[dict[str, float | bool | None], SimulationResult]:
    s = load_scenario(scenario_path("paper-sine-fault"),
                      {"vehicle.model": "bicycle", "controller.kind": "backstepping"})
    assert s.fault is not None and s.limits is not None
    loop = build_closed_loop(s)
    assert isinstance(loop.controller, BacksteppingController)
    ctrl = KnownFaultCompensation(loop.controller, s.fault.p, s.fault.d, s.fault.t + delay)
    res = simulate(dataclasses.replace(loop, controller=ctrl), s.duration, s.dt)
    return compute_metrics(res, s.settle_time), res


def test_the_bias_can_be_compensated_through_this_actuator() -> None:
    m, _ = _known_fault(0.0)
    # measured: 0.00144 m, 0.1088 rad of road wheel for a 1.584 rad command
    assert m["rms_error_after_fault"] == pytest.approx(0.0014, rel=0.05)
    assert m["peak_steer"] == pytest.approx(0.109, abs=1e-3)
    assert m["peak_steer_cmd"] == pytest.approx(1.58, abs=0.01)
    assert m["peak_steer_cmd"] > 0.6 > m["peak_steer"]  # a command beyond the rack limit


@pytest.mark.parametrize("delay,recovers", [(0.2, True), (0.3, False)])
def test_the_rate_limit_sets_a_deadline_for_compensation(delay: float, recovers: bool) -> None:
    # until v < -(d - steer_max)/p the target sat(p v + d) sits at +0.6 rad and the wheel
    # ramps toward it at 0.4 rad/s; measured: 0.2 s late 0.0109 m, 0.3 s late 6.9 m
    m, _ = _known_fault(delay)
    after = m["rms_error_after_fault"]
    assert after is not None
    if recovers:
        assert after == pytest.approx(0.0109, rel=0.05)
    else:
        assert after > 1.0 and m["peak_steer"] == pytest.approx(0.6)


def test_rbf_ftc_misses_the_deadline_then_winds_up() -> None:
    r = run("paper-sine-fault", **BIKE)
    res = r.result
    _, oracle = _known_fault(0.0)
    k = round(3.2 / r.scenario.dt)  # 0.2 s after the fault: the deadline above
    # the adaptive command has moved a third of the way to the compensating one
    assert res["delta_cmd"][k] == pytest.approx(-0.58, abs=0.02)
    assert oracle["delta_cmd"][k] == pytest.approx(-1.45, abs=0.05)
    # then the estimates integrate the error the rate-limited wheel cannot remove yet
    # and run away: measured RMS 6.01 m after the fault, |h^| ~ 1.8e5, |v| ~ 3.4e4 rad
    assert r.metrics["rms_error_after_fault"] == pytest.approx(6.0, rel=0.05)
    assert np.nanmax(np.abs(res["h_hat"])) > 1e5
    assert r.metrics["peak_steer_cmd"] > 1e4


def test_the_auxiliary_model_reads_the_compensation_as_saturation() -> None:
    r = run("paper-sine-fault", **ROBUST)
    res, lim = r.result, r.scenario.limits
    assert lim is not None
    late = res.t >= 15.0
    v, d_model, xi = res["delta_cmd"][late], res.state("delta_model")[late], res.state("xi")[late]
    # the command sits beyond the rack limit, where the auxiliary model clips it ...
    assert np.all(np.abs(v) > lim.steer_max)
    assert np.allclose(np.abs(d_model), lim.steer_max, atol=0.02)
    # ... so xi stays large and the adaptation (on e2 - xi) stops short of the bias:
    # measured RMS 1.78 m after the fault, bounded (no wind-up), peak command 1.98 rad
    assert np.mean(np.abs(xi)) > 1.0
    assert r.metrics["rms_error_after_fault"] == pytest.approx(1.78, rel=0.05)
    assert r.metrics["peak_steer_cmd"] < 2.5
