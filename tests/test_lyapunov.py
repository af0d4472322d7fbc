"""The Lyapunov identity of the corrected laws (paper-notes section 3), along a trajectory.

With V of eq. (13), the corrected control law and adaptation laws give
``dV/dt = -k1 e1^2 - k2 e2^2 + e2 eps`` with ``eps = f1 - w*^T h(x)``, for any choice of w*,
wherever the projection of theta^ is inactive and the fault does not switch.

The test runs with ``r2 != r3`` so that it tells eq. (17)'s printed ``1/r2`` from the
correct ``1/r3``: each printed form is put back into the corrected law as a mutation, and
the identity must then fail by exactly the term the mutation leaves in ``V'``
(``(r3/r2 - 1) e2 w~^T h`` for ``1/r2``, ``e1 e2`` without ``-e1``).
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ohmdrive.control.ftc as ftc
from ohmdrive.control.ftc import RBFFaultTolerantController
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario
from ohmdrive.sim import simulate
from ohmdrive.vehicle import lateral_coefficients

R2, R3 = 2e-3, 5e-3  # eq. (13)'s weights of h~ and w~, different on purpose
_LAW, _ERRORS = ftc.ftc_law, ftc.error_values  # the corrected kernels the mutants wrap


def _law_with_1_over_r2(nu: float, e2: float, w_dot_h: float, h_hat: float, theta_raw: float,
                        theta_min: float, theta_max: float, r1: float, r2: float, r3: float
                        ) -> tuple[float, float, float, float]:
    v, d_theta, d_h, _ = _LAW(nu, e2, w_dot_h, h_hat, theta_raw, theta_min, theta_max, r1,
                              r2, r3)
    return v, d_theta, d_h, e2 / r2  # eq. (17) as printed


def _errors_without_e1(pos: float, vel: float, ref_pos: float, ref_vel: float,
                       ref_acc: float, k1: float, k2: float) -> tuple[float, float, float]:
    e1, e2, nu = _ERRORS(pos, vel, ref_pos, ref_vel, ref_acc, k1, k2)
    return e1, e2, nu + e1  # eq. (18) as printed


def _mutant(name: str, fn: Callable[..., Any]) -> Any:
    """The compiled law with its callee ``name`` replaced by ``fn``."""
    law = ftc.rbf_ftc_law
    return types.FunctionType(law.__code__, {**law.__globals__, name: fn}, law.__name__)


MUTATIONS: dict[str, tuple[str, Callable[..., Any]] | None] = {
    "corrected": None,
    "1/r2 in eq. 17": ("ftc_law", _law_with_1_over_r2),
    "no -e1 in eq. 18": ("error_values", _errors_without_e1),
}
_CACHE: dict[str, Any] = {}


def _trajectory(mutation: str) -> Any:
    if mutation not in _CACHE:
        s = load_scenario(scenario_path("paper-sine-fault"),
                          {"simulation.duration": 8.0, "controller.r2": R2, "controller.r3": R3})
        loop = build_closed_loop(s)
        mp = pytest.MonkeyPatch()
        patch = MUTATIONS[mutation]
        if patch is not None:
            mp.setattr(RBFFaultTolerantController, "law", staticmethod(_mutant(*patch)))
        try:
            res = simulate(loop, s.duration, s.dt)
        finally:
            mp.undo()
        _CACHE[mutation] = (s, loop, res)
    return _CACHE[mutation]


def _derivative(x: np.ndarray, dt: float) -> np.ndarray:
    """Fourth-order central difference (ends left as NaN)."""
    d = np.full_like(x, np.nan)
    d[2:-2] = (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * dt)
    return d


def _identity(mutation: str, w_star_kind: str) -> dict[str, np.ndarray]:
    """dV/dt by differentiation, the identity's right-hand side and the mutants' terms."""
    s, loop, res = _trajectory(mutation)
    ctrl = loop.controller
    assert isinstance(ctrl, RBFFaultTolerantController)
    g = ctrl.gains
    assert (g.r2, g.r3) == (R2, R3)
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
    # V jumps at the fault (theta_f, h_f switch): leave out the samples around it
    keep = (np.abs(res.t - s.fault.t) > 5e-3) & (res.t > 5e-3) & (res.t < res.t[-1] - 5e-3)
    assert np.all(res["theta_hat"] > ctrl.theta_min)  # projection inactive throughout
    return {
        "dv": _derivative(v, s.dt)[keep],
        "rhs": (-g.k1 * e1**2 - g.k2 * e2**2 + e2 * eps)[keep],
        "1/r2 in eq. 17": ((g.r3 / g.r2 - 1) * e2 * np.sum(w_t * h, axis=1))[keep],
        "no -e1 in eq. 18": (e1 * e2)[keep],
    }


@pytest.mark.parametrize("w_star_kind", ["zero", "final"])
def test_dv_dt_equals_the_identity(w_star_kind: str) -> None:
    terms = _identity("corrected", w_star_kind)
    scale = np.abs(terms["rhs"]).max()
    residual = np.max(np.abs(terms["dv"] - terms["rhs"]))
    assert residual < 1e-4 * scale
    # what either printed form would leave in V' is far larger than the residual
    for mutation in ("1/r2 in eq. 17", "no -e1 in eq. 18"):
        assert np.max(np.abs(terms[mutation])) > 10 * residual


@pytest.mark.parametrize("mutation", ["1/r2 in eq. 17", "no -e1 in eq. 18"])
def test_the_identity_catches_each_printed_form(mutation: str) -> None:
    terms = _identity(mutation, "zero")
    scale = np.abs(terms["rhs"]).max()
    residual = np.max(np.abs(terms["dv"] - terms["rhs"]))
    assert residual > 10 * 1e-4 * scale  # the identity fails: ten times its tolerance
    # ... by exactly the term the mutation leaves in V'
    explained = np.max(np.abs(terms["dv"] - terms["rhs"] - terms[mutation]))
    assert explained < 1e-4 * scale
