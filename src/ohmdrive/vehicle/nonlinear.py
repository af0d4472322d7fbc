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
from typing import Any

import control
import numpy as np

from ohmdrive.params import GRAVITY, VehicleParams
from ohmdrive.vehicle.base import FloatArray, ModelLeaves
from ohmdrive.vehicle.bicycle import BicycleModel, bicycle_measure, bicycle_nominal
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


def nonlinear_derivatives(z: Any, delta: float, vx: float, station: float, p: Any, dz: Any
                          ) -> None:
    """:func:`nonlinear_rhs` into ``dz[0:5]`` (scalar kernel).

    Parameters
    ----------
    z
        Augmented state (the plant's first).
    delta
        Road-wheel angle [rad].
    vx
        Longitudinal speed [m/s].
    station
        Distance travelled [m] (unused).
    p
        Packed parameters (:meth:`NonlinearModel.packed`).
    dz
        Derivative of the augmented state.
    """
    dz[0], dz[1], dz[2], dz[3], dz[4] = nonlinear_rhs(
        z[2], z[3], z[4], delta, vx, p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8],
        p[9], p[10])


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
    leaves = ModelLeaves(bicycle_measure, nonlinear_derivatives, bicycle_nominal)

    def __init__(self, params: VehicleParams, tyres: TyreParams | None = None) -> None:
        super().__init__(params)
        self.tyres = tyres or TyreParams()
        load = params.m * GRAVITY / params.wheelbase
        self.fzf, self.fzr = load * params.lr, load * params.lf

    def packed(self) -> FloatArray:
        """``m, iz, cf, cr, lf, lr``, the axle loads ``F_zf, F_zr`` [N] and the tyres'
        ``mu, shape, curvature``."""
        t = self.tyres
        return np.concatenate([super().packed(),
                               [self.fzf, self.fzr, t.mu, t.shape, t.curvature]])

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
