"""LQR with integral action on the lateral error (kind ``lqi``).

The ``lqr`` baseline's error model ``x = [Y - y_p, vy, psi - psi_p, r - Vx kappa]``
(``BicycleModel.linearize(Vx)``) augmented with ``xi = int (Y - y_p) dt``, the controller's
state (``xi' = e_y``). The gain of ``delta = delta_ff - K [x; xi]`` comes from
python-control's ``lqr`` on the augmented model ``A_i = [[A, 0], [C_y, 0]]``,
``B_i = [B; 0]`` with the ``lqr`` Bryson weights and ``1 / max_integral^2`` on ``xi``
(Franklin, Powell and Emami-Naeini, *Feedback Control of Dynamic Systems*, sec. 7.12; the
textbook remedy for a constant disturbance such as a steering bias). Feedforward and speed
rescheduling as for ``lqr``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np

from ohmdrive.control.base import Controller, FloatArray
from ohmdrive.control.context import ControllerContext
from ohmdrive.control.lqr import LQRGains, path_errors
from ohmdrive.errors import require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import Measurement
from ohmdrive.vehicle.bicycle import BicycleModel


@dataclass(frozen=True)
class LQIGains(LQRGains):
    """The ``lqr`` excursions plus ``max_integral`` [m s] for the integral state.

    Attributes
    ----------
    max_integral
        Acceptable integral of the lateral error [m s].
    """

    max_integral: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        require_positive(self, "max_integral")


def augmented_model(params: VehicleParams, vx: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A_i, B_i)`` of ``[Y, vy, psi, r, xi]`` with ``xi' = Y``.

    Parameters
    ----------
    params
        Vehicle parameters.
    vx
        Longitudinal speed [m/s].
    """
    sys = BicycleModel(params).linearize(vx)
    a = np.zeros((5, 5))
    a[:4, :4] = sys.A
    a[4, 0] = 1.0
    b = np.zeros((5, 1))
    b[:4] = sys.B
    return a, b


def lqi_weights(gains: LQIGains) -> tuple[np.ndarray, np.ndarray]:
    """Bryson ``Q`` (5 x 5) and ``R`` (1 x 1).

    Parameters
    ----------
    gains
        The LQI gains (acceptable excursions).
    """
    x_max = np.array([gains.max_lateral, gains.max_vy, gains.max_heading, gains.max_yaw_rate,
                      gains.max_integral])
    return np.diag(x_max**-2.0), np.array([[gains.max_steer**-2.0]])


@lru_cache(maxsize=1024)
def lqi_gain(params: VehicleParams, gains: LQIGains, vx: float) -> tuple[float, ...]:
    """Gain ``K`` on ``[Y, vy, psi, r, xi]`` at speed ``vx`` (python-control ``lqr``)."""
    a, b = augmented_model(params, vx)
    q, r = lqi_weights(gains)
    k, _, _ = control.lqr(a, b, q, r)
    return tuple(float(v) for v in np.asarray(k).ravel())


class LQIController(Controller):
    """Gain-scheduled LQR with integral action and curvature feedforward on a path.

    Parameters
    ----------
    gains
        The controller's gains (:class:`LQIGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    """

    kind = "lqi"
    state_names = ("lqi_integral",)

    def __init__(self, gains: LQIGains, params: VehicleParams, path: LateralPath) -> None:
        self.gains, self.params, self.path = gains, params, path

    def evaluate(self, t: float, z: FloatArray, m: Measurement, ref: ReferenceSample | None
                 ) -> tuple[float, FloatArray]:
        """Steering command ``v`` [rad] and the time derivative of the controller state.

        Parameters
        ----------
        t
            Time [s].
        z
            Controller state.
        m
            Measurement of the vehicle.
        ref
            Reference sample (None for an open-loop manoeuvre).
        """
        err, feedforward = path_errors(self.params, self.path, m)
        k = lqi_gain(self.params, self.gains, round(m.vx, 1))
        full = (*err, float(z[0]))
        return (feedforward - sum(ki * ei for ki, ei in zip(k, full, strict=True)),
                np.array([err[0]]))


def build_lqi(ctx: ControllerContext) -> LQIController:
    """The ``lqi`` controller of a scenario.

    Parameters
    ----------
    ctx
        The scenario's controller context (vehicle, gains, path, limits).
    """
    return LQIController(ctx.gains, ctx.params, ctx.require_path("lqi"))
