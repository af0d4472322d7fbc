"""The Lyapunov identity of the corrected laws (paper-notes section 3), along a trajectory.

With V of eq. (13), the corrected control law and adaptation laws give
``dV/dt = -k1 e1^2 - k2 e2^2 + e2 eps`` with ``eps = f1 - w*^T h(x)``, for any choice of w*,
wherever the projection of theta^ is inactive and the fault does not switch.
"""

from __future__ import annotations

import numpy as np
import pytest

from ohmdrive.control.ftc import RBFFaultTolerantController
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario
from ohmdrive.sim import simulate
from ohmdrive.vehicle import lateral_coefficients


@pytest.fixture(scope="module")
def trajectory():
    s = load_scenario(scenario_path("paper-sine-fault"), {"simulation.duration": 8.0})
    loop = build_closed_loop(s)
    res = simulate(loop, s.duration, s.dt)
    return s, loop, res


def _derivative(x: np.ndarray, dt: float) -> np.ndarray:
    """Fourth-order central difference (ends left as NaN)."""
    d = np.full_like(x, np.nan)
    d[2:-2] = (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * dt)
    return d


@pytest.mark.parametrize("w_star_kind", ["zero", "final"])
def test_dv_dt_equals_the_identity(trajectory, w_star_kind: str) -> None:
    s, loop, res = trajectory
    ctrl = loop.controller
    assert isinstance(ctrl, RBFFaultTolerantController)
    g = ctrl.gains
    w_names = [n for n in res.state_names if n.startswith("w")]
    w_hat = np.stack([res.state(n) for n in w_names], axis=1)
    w_star = np.zeros(len(w_names)) if w_star_kind == "zero" else w_hat[-1]
    e1 = res["y"] - res["y_ref"]
    e2 = res["y_dot"] - (-g.k1 * e1 + res["y_ref_dot"])
    theta_t = res["theta_hat"] - res["theta_f"]
    h_t = res["h_hat"] - res["h_f"]
    w_t = w_hat - w_star
    v = 0.5 * (e1**2 + e2**2 + g.r1 * theta_t**2 + g.r2 * h_t**2
               + g.r3 * np.sum(w_t**2, axis=1))  # eq. (13)
    c = lateral_coefficients(s.params, 10.0)
    f1 = c.a22 * res["vy"] + c.a24 * res["r"]  # eq. (4)
    h = ctrl.net.activations(np.stack([res["y_dot"], res["r"]], axis=1))
    eps = f1 - h @ w_star
    rhs = -g.k1 * e1**2 - g.k2 * e2**2 + e2 * eps
    dv = _derivative(v, s.dt)
    # V jumps at the fault (theta_f, h_f switch): leave out the samples around it
    t_fault = s.fault.t
    keep = (np.abs(res.t - t_fault) > 5e-3) & (res.t > 5e-3) & (res.t < res.t[-1] - 5e-3)
    assert np.all(res["theta_hat"] > ctrl.theta_min)  # projection inactive throughout
    scale = np.abs(rhs[keep]).max()
    residual = np.max(np.abs(dv[keep] - rhs[keep]))
    assert residual < 1e-4 * scale
    # the cross term e1 e2 that the printed law (without -e1) would leave is far larger
    assert np.max(np.abs(e1 * e2)[keep]) > 10 * residual
