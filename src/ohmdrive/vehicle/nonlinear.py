"""Dynamic bicycle with global pose and magic-formula tyres (``model = "nonlinear"``).

State ``[X, Y, vy, psi, r]`` as in :mod:`~ohmdrive.vehicle.bicycle`. Slip angles
``alpha_f = delta - atan((vy + lf r) / Vx)``, ``alpha_r = -atan((vy - lr r) / Vx)``; forces
from :func:`~ohmdrive.vehicle.tyres.magic_formula` with static axle loads
``F_zf = m g lr / L``, ``F_zr = m g lf / L``::

    vy' = (F_yf cos delta + F_yr) / m - Vx r
    r'  = (lf F_yf cos delta - lr F_yr) / Iz

For small slips and steering this is exactly the linear bicycle
(``tests/test_realistic.py::test_small_slip_limit_is_the_linear_bicycle``).
A model-based controller on this plant knows only the linear model: its nominal drift is the
linear bicycle's.
"""

from __future__ import annotations

import math

import control
import numpy as np

from ohmdrive.params import GRAVITY, VehicleParams
from ohmdrive.vehicle.base import FloatArray
from ohmdrive.vehicle.bicycle import BicycleModel
from ohmdrive.vehicle.tyres import TyreParams, magic_formula


def nonlinear_rhs(vy: float, psi: float, r: float, delta: float, vx: float, m: float,
                  iz: float, cf: float, cr: float, lf: float, lr: float, fzf: float,
                  fzr: float, mu: float, shape: float, curvature: float
                  ) -> tuple[float, float, float, float, float]:
    """``(X', Y', vy', psi', r')`` with magic-formula tyres (scalar kernel).

    Parameters
    ----------
    vy
        Lateral velocity [m/s].
    psi
        Heading [rad].
    r
        Yaw rate [rad/s].
    delta
        Road-wheel angle [rad].
    vx
        Longitudinal speed [m/s].
    m
        Mass [kg].
    iz
        Yaw moment of inertia [kg m^2].
    cf
        Front cornering stiffness [N/rad].
    cr
        Rear cornering stiffness [N/rad].
    lf
        CG to front axle [m].
    lr
        CG to rear axle [m].
    fzf
        Normal load on the front axle [N].
    fzr
        Normal load on the rear axle [N].
    mu
        Tyre-road friction coefficient.
    shape
        Magic-formula shape factor C.
    curvature
        Magic-formula curvature factor E.
    """
    alpha_f = delta - math.atan2(vy + lf * r, vx)
    alpha_r = -math.atan2(vy - lr * r, vx)
    fyf = magic_formula(alpha_f, cf, mu * fzf, shape, curvature)
    fyr = magic_formula(alpha_r, cr, mu * fzr, shape, curvature)
    cos_d = math.cos(delta)
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    return (vx * cos_psi - vy * sin_psi,
            vx * sin_psi + vy * cos_psi,
            (fyf * cos_d + fyr) / m - vx * r,
            r,
            (lf * fyf * cos_d - lr * fyr) / iz)


class NonlinearModel(BicycleModel):
    """Single-track model with global pose and nonlinear (magic-formula) tyres.

    Parameters
    ----------
    params
        Vehicle parameters.
    tyres
        Magic-formula shape of both axles (None: the defaults of
        :class:`~ohmdrive.vehicle.tyres.TyreParams`).
    """

    name = "nonlinear"

    def __init__(self, params: VehicleParams, tyres: TyreParams | None = None) -> None:
        super().__init__(params)
        self.tyres = tyres or TyreParams()
        load = params.m * GRAVITY / params.wheelbase
        self.fzf, self.fzr = load * params.lr, load * params.lf

    def derivatives(self, x: FloatArray, delta: float, vx: float, station: float) -> FloatArray:
        """Time derivative of the state for road-wheel angle ``delta`` [rad] at speed ``vx``.

        Parameters
        ----------
        x
            State vector.
        delta
            Road-wheel angle [rad].
        vx
            Longitudinal speed [m/s].
        station
            Distance travelled [m] (used by models without a global X state).
        """
        p, t = self.params, self.tyres
        return np.array(nonlinear_rhs(float(x[2]), float(x[3]), float(x[4]), delta, vx, p.m,
                                      p.iz, p.cf, p.cr, p.lf, p.lr, self.fzf, self.fzr, t.mu,
                                      t.shape, t.curvature))

    def linearize(self, vx: float) -> control.StateSpace:
        """The small-slip linearization: the linear bicycle's (same tyre stiffnesses).

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
        sys = super().linearize(vx)
        sys.name = "nonlinear"
        return sys
