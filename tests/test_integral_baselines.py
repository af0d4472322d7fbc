"""The integral-action baselines ``lqi`` and ``smc-integral``: the LQI gain against an
independent Riccati solve, and both against their integral-free versions under a bias."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import scipy.linalg

from ohmdrive.control.lqi import LQIGains, augmented_model, lqi_gain, lqi_weights
from ohmdrive.params import preset
from ohmdrive.report import Run, run_scenario, scenario_path
from ohmdrive.scenario import load_scenario

PARAMS = preset("dyna")


@pytest.mark.parametrize("vx", [10.0, 25.0])
def test_the_lqi_gain_solves_the_continuous_riccati_equation(vx: float) -> None:
    """python-control's gain equals R^-1 B' P with P from scipy's CARE solver."""
    gains = LQIGains()
    a, b = augmented_model(PARAMS, vx)
    q, r = lqi_weights(gains)
    p = scipy.linalg.solve_continuous_are(a, b, q, r)
    expected = np.linalg.solve(r, b.T @ p).ravel()
    np.testing.assert_allclose(lqi_gain(PARAMS, gains, vx), expected, rtol=1e-8)
    closed = a - b @ expected[None, :]
    assert np.max(np.linalg.eigvals(closed).real) < 0  # the integral state is stabilised


@cache
def _run(kind: str) -> Run:
    overrides = {"vehicle.model": "bicycle", "sensors": {}, "simulation.duration": 6.0,
                 "controller": {"kind": kind}, "fault": {"t": 1.6, "p": 1.0, "d": 0.03}}
    return run_scenario(load_scenario(scenario_path("lane-change-nonlinear"), overrides))


def _offset(run: Run) -> float:
    t, err = run.result.t, run.result["error"]
    return float(np.mean(err[t >= 5.0]))


@pytest.mark.parametrize(("integral", "plain"), [("lqi", "lqr"), ("smc-integral", "smc")])
def test_integral_action_removes_the_offset_of_a_constant_bias(integral: str, plain: str
                                                               ) -> None:
    """A 0.03 rad bias from t = 1.6 s on the bicycle-model lane change: the plain law settles
    off the path, the integral one returns to it."""
    off_plain, off_int = _offset(_run(plain)), _offset(_run(integral))
    assert abs(off_plain) > 0.01
    assert abs(off_int) < 0.2 * abs(off_plain)


def test_the_lqi_integral_settles_where_it_cancels_the_bias() -> None:
    """On the straight after the lane change ``delta = -K_i xi`` must equal ``-d``."""
    xi = _run("lqi").result.state("lqi_integral")
    k_i = lqi_gain(PARAMS, LQIGains(), 10.0)[4]
    assert -k_i * xi[-1] == pytest.approx(-0.03, rel=0.05)
