"""The damping figures of docs/control.md ("Tracking a preview point"), from python-control.

Output-Y backstepping on the linearised bicycle about straight driving: the closed loop is
``A + B K`` with the law's state feedback ``K`` (``v = (nu - f) / g``, reference at rest),
and with a first-order steering lag ``tau`` the lag's state is added. ``control.damp``
gives natural frequencies and damping. The feedback ``K`` is derived by hand below and
checked against ohmdrive's :class:`BacksteppingController` by finite differences, so the
figures are those of the shipped controller.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from ohmdrive.control.backstepping import BacksteppingController, BacksteppingGains
from ohmdrive.params import PRESETS
from ohmdrive.reference import ReferenceSample
from ohmdrive.vehicle import BicycleModel, lateral_coefficients

PARAMS = PRESETS["dyna"]
K1, K2 = 5.0, 10.0  # the paper's gains


def _feedback(vx: float, preview_time: float) -> np.ndarray:
    """``K`` of ``v = K [Y, vy, psi, r]`` for the output ``P = Y + d psi``, ``d = t_p Vx``.

    ``P' = vy + Vx psi + d r``, ``P'' = f + g delta`` with ``f = a22 vy + (Vx + a24) r +
    d (a42 vy + a44 r)``, ``g = g1 + d g2``; ``nu = -(k1 k2 + 1) P - (k1 + k2) P'``.
    """
    c = lateral_coefficients(PARAMS, vx)
    d = preview_time * vx
    kp, kd = K1 * K2 + 1.0, K1 + K2
    return np.array([-kp, -kd - c.a22 - d * c.a42, -kp * d - kd * vx,
                     -kd * d - vx - c.a24 - d * c.a44]) / (c.g1 + d * c.g2)


def _closed_loop(vx: float, preview_time: float, tau: float | None) -> control.StateSpace:
    plant = BicycleModel(PARAMS).linearize(vx)  # states Y, vy, psi, r
    k = _feedback(vx, preview_time)[None, :]
    if tau is None:
        a = plant.A + plant.B @ k
    else:  # delta' = (v - delta) / tau
        a = np.block([[plant.A, plant.B], [k / tau, -np.ones((1, 1)) / tau]])
    n = a.shape[0]
    return control.ss(a, np.zeros((n, 1)), np.eye(n), np.zeros((n, 1)))


def _least_damped(vx: float, preview_time: float, tau: float | None) -> tuple[float, float]:
    wn, zeta, _ = control.damp(_closed_loop(vx, preview_time, tau), doprint=False)
    i = int(np.argmin(zeta))
    return float(zeta[i]), float(wn[i])


@pytest.mark.parametrize("vx,preview_time", [(10.0, 0.0), (25.0, 0.0), (25.0, 0.2)])
def test_the_feedback_is_ohmdrives_backstepping(vx: float, preview_time: float) -> None:
    model = BicycleModel(PARAMS)
    ctrl = BacksteppingController(BacksteppingGains(K1, K2, preview_time), model.nominal_drift,
                                  model.nominal_yaw_drift)
    rest = ReferenceSample(0.0, 0.0, 0.0, 0.0)

    def v(x: np.ndarray) -> float:  # x = [Y, vy, psi, r]; X does not enter
        m = model.measure(np.array([0.0, *x]), vx, 0.0, 0.0)
        return ctrl.evaluate(0.0, ctrl.initial_state(), m, rest)[0]

    h = 1e-6
    k_code = np.array([(v(h * e) - v(-h * e)) / (2 * h) for e in np.eye(4)])
    assert np.allclose(k_code, _feedback(vx, preview_time), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("vx", [10.0, 25.0])
def test_ideal_output_y_backstepping_leaves_the_zeros_as_poles(vx: float) -> None:
    # feedback linearisation: the poles are the error dynamics' and the zeros of Y/delta
    poles = np.sort_complex(control.poles(_closed_loop(vx, 0.0, None)))
    zeros = control.zeros(BicycleModel(PARAMS).linearize(vx)[0, 0])
    error = np.roots([1.0, K1 + K2, K1 * K2 + 1.0])
    assert np.allclose(poles, np.sort_complex(np.concatenate([zeros, error])), atol=1e-8)


@pytest.mark.parametrize("vx,preview_time,tau,zeta,wn", [
    (25.0, 0.0, None, 0.322, 10.64),   # ideal actuator
    (25.0, 0.0, 0.05, 0.054, 11.05),   # 50 ms steering lag: nearly undamped
    (10.0, 0.0, None, 0.805, 10.64),
    (10.0, 0.0, 0.05, 0.327, 8.34),
    (25.0, 0.2, None, 0.683, 5.24),    # preview point 0.2 s ahead
    (25.0, 0.2, 0.05, 0.634, 6.48),
    (10.0, 0.2, 0.05, 0.543, 6.53),
])
def test_least_damped_mode(vx: float, preview_time: float, tau: float | None, zeta: float,
                           wn: float) -> None:
    z, w = _least_damped(vx, preview_time, tau)
    assert z == pytest.approx(zeta, abs=1e-3)
    assert w == pytest.approx(wn, abs=0.01)


def test_a_preview_at_10_mps_leaves_no_oscillatory_mode() -> None:
    poles = control.poles(_closed_loop(10.0, 0.2, None))
    assert np.all(np.abs(poles.imag) < 1e-9) and np.all(poles.real < 0)
