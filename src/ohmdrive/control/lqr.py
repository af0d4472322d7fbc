"""LQR path tracking with gains from python-control's ``lqr``, rescheduled with Vx.

State error ``x = [Y - y_p, vy, psi - psi_p, r - Vx kappa]`` on the linear bicycle's lateral
states (``BicycleModel.linearize(Vx)``: about a straight path this *is* the lateral error
model of Rajamani, *Vehicle Dynamics and Control*, 2nd ed., sec. 2.5), with ``y_p``,
``psi_p = atan(y'(X))`` and ``kappa`` the path's position, heading and curvature at the
car's station. ``delta = delta_ff - K x`` with the steady-cornering feedforward
``delta_ff = (L + K_us Vx^2) kappa`` (Rajamani sec. 3.3). Weights by Bryson's rule from
acceptable excursions of 0.1 m, 0.5 m/s, 0.05 rad, 0.1 rad/s and 0.05 rad of steering.
The gain is recomputed for every 0.1 m/s of speed (cached).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np

from ohmdrive.control.base import Controller, FloatArray, no_state
from ohmdrive.errors import require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import Measurement
from ohmdrive.vehicle.bicycle import BicycleModel


@dataclass(frozen=True)
class LQRGains:
    """Acceptable excursions for Bryson's rule (Q = diag(1/x_max^2), R = 1/delta_max^2).

    Attributes
    ----------
    max_lateral
        Acceptable lateral error [m].
    max_vy
        Acceptable lateral velocity [m/s].
    max_heading
        Acceptable heading error [rad].
    max_yaw_rate
        Acceptable yaw-rate error [rad/s].
    max_steer
        Acceptable steering angle [rad].
    """

    max_lateral: float = 0.1
    max_vy: float = 0.5
    max_heading: float = 0.05
    max_yaw_rate: float = 0.1
    max_steer: float = 0.05

    def __post_init__(self) -> None:
        require_positive(self, "max_lateral", "max_vy", "max_heading", "max_yaw_rate", "max_steer")


@lru_cache(maxsize=1024)
def lqr_gain(params: VehicleParams, gains: LQRGains, vx: float) -> tuple[float, ...]:
    """State-feedback gain ``K`` on ``[Y, vy, psi, r]`` at speed ``vx`` (python-control)."""
    sys = BicycleModel(params).linearize(vx)
    q = np.diag(np.array([gains.max_lateral, gains.max_vy, gains.max_heading,
                          gains.max_yaw_rate]) ** -2.0)
    k, _, _ = control.lqr(sys.A, sys.B, q, np.array([[gains.max_steer**-2.0]]))
    return tuple(float(v) for v in np.asarray(k).ravel())


def path_errors(p: VehicleParams, path: LateralPath, m: Measurement
                ) -> tuple[tuple[float, float, float, float], float]:
    """Error state ``[Y - y_p, vy, psi - psi_p, r - Vx kappa]`` and the curvature
    feedforward ``(L + K_us Vx^2) kappa`` at the car's station (shared with ``lqi``).

    Parameters
    ----------
    p
        Vehicle parameters.
    path
        The planned path.
    m
        Measurement of the vehicle.
    """
    y_p, slope, curv = path.evaluate_at(m.station)
    kappa = curv / (1.0 + slope * slope) ** 1.5
    err = (m.pos - y_p, m.vy, m.yaw - math.atan(slope), m.yaw_rate - m.vx * kappa)
    return err, (p.wheelbase + p.understeer_gradient * m.vx**2) * kappa


class LQRController(Controller):
    """Gain-scheduled LQR with curvature feedforward on a planned path ``y(X)``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`LQRGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    """

    kind = "lqr"

    def __init__(self, gains: LQRGains, params: VehicleParams, path: LateralPath) -> None:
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
        k = lqr_gain(self.params, self.gains, round(m.vx, 1))
        return feedforward - sum(ki * ei for ki, ei in zip(k, err, strict=True)), no_state()
