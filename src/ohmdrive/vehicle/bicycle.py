"""The physical linear bicycle: the paper's tyre forces with the global pose integrated.

State ``[X, Y, vy, psi, r]``. ``X' = Vx cos psi - vy sin psi`` and
``Y' = Vx sin psi + vy cos psi``; ``vy`` and ``r`` obey eqs. (1)-(2). The tracked output is
the global lateral position ``Y`` (relative degree 2, input gain ``g1 cos psi``).
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np

from ohmdrive.errors import ScenarioError
from ohmdrive.vehicle.base import (
    M_AX,
    M_POS,
    M_R,
    M_STATION,
    M_STATION_RATE,
    M_VEL,
    M_VX,
    M_VY,
    M_YAW,
    NOM_F1,
    NOM_G1,
    FloatArray,
    ModelLeaves,
    VehicleModel,
    coefficient_values,
    lateral_coefficients,
    linear_nominal,
)


def bicycle_rhs(vy: float, psi: float, r: float, delta: float, vx: float, a22: float,
                a24: float, a42: float, a44: float, g1: float, g2: float
                ) -> tuple[float, float, float, float, float]:
    """``(X', Y', vy', psi', r')`` (scalar kernel, shared with the batch runner).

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
    a22
        Coefficient a22 of eq. (1) [1/s].
    a24
        Coefficient a24 of eq. (1) [m/s].
    a42
        Coefficient a42 of eq. (2) [1/(m s)].
    a44
        Coefficient a44 of eq. (2) [1/s].
    g1
        Input gain g1 of eq. (1) [m/(s^2 rad)].
    g2
        Input gain g2 of eq. (2) [1/(s^2 rad)].
    """
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    return (vx * cos_psi - vy * sin_psi,
            vx * sin_psi + vy * cos_psi,
            a22 * vy + a24 * r + g1 * delta,  # eq. (1)
            r,
            a42 * vy + a44 * r + g2 * delta)  # eq. (2)


def bicycle_drift(vy: float, psi: float, r: float, vx: float, ax: float, a22: float,
                  a24: float, g1: float) -> tuple[float, float]:
    """Nominal ``(f1, g)`` of ``Y'' = f1 + g delta``: d/dt (Vx sin psi + vy cos psi).

    Parameters
    ----------
    vy
        Lateral velocity [m/s].
    psi
        Heading [rad].
    r
        Yaw rate [rad/s].
    vx
        Longitudinal speed [m/s].
    ax
        Longitudinal acceleration [m/s^2].
    a22
        Coefficient a22 of eq. (1) [1/s].
    a24
        Coefficient a24 of eq. (1) [m/s].
    g1
        Input gain g1 of eq. (1) [m/(s^2 rad)].
    """
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    f1 = ax * sin_psi + r * (vx * cos_psi - vy * sin_psi) + cos_psi * (a22 * vy + a24 * r)
    return f1, g1 * cos_psi


def bicycle_measure(z: Any, vx: float, ax: float, station: float, p: Any, out: Any) -> None:
    """The measurement of state ``z = [X, Y, vy, psi, r, ...]`` (scalar kernel).

    Parameters
    ----------
    z
        Augmented state (the plant's first).
    vx
        Longitudinal speed [m/s].
    ax
        Longitudinal acceleration [m/s^2].
    station
        Distance travelled [m] (unused: the station is ``X``).
    p
        Packed parameters (unused).
    out
        Measurement array.
    """
    vy, psi = z[2], z[3]
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    out[M_POS], out[M_VEL], out[M_YAW], out[M_R] = z[1], vx * sin_psi + vy * cos_psi, psi, z[4]
    out[M_VY], out[M_STATION], out[M_STATION_RATE] = vy, z[0], vx * cos_psi - vy * sin_psi
    out[M_VX], out[M_AX] = vx, ax


def bicycle_derivatives(z: Any, delta: float, vx: float, station: float, p: Any, dz: Any
                        ) -> None:
    """The linear bicycle's ``(X', Y', vy', psi', r')`` into ``dz[0:5]`` (scalar kernel).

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
        Packed parameters ``m, iz, cf, cr, lf, lr``.
    dz
        Derivative of the augmented state.
    """
    a22, a24, a42, a44, g1, g2 = coefficient_values(p[0], p[1], p[2], p[3], p[4], p[5], vx)
    dz[0], dz[1], dz[2], dz[3], dz[4] = bicycle_rhs(z[2], z[3], z[4], delta, vx, a22, a24,
                                                    a42, a44, g1, g2)


def bicycle_nominal(m: Any, p: Any, out: Any) -> None:
    """Nominal ``(f1, g1 cos psi)`` of ``Y''`` and the yaw channel's (scalar kernel).

    Parameters
    ----------
    m
        Measurement array.
    p
        Packed parameters ``m, iz, cf, cr, lf, lr``.
    out
        Nominal array.
    """
    a22, a24, _a42, _a44, g1, _g2 = coefficient_values(p[0], p[1], p[2], p[3], p[4], p[5],
                                                       m[M_VX])
    out[NOM_F1], out[NOM_G1] = bicycle_drift(m[M_VY], m[M_YAW], m[M_R], m[M_VX], m[M_AX], a22,
                                             a24, g1)
    linear_nominal(m, p, out)


class BicycleModel(VehicleModel):
    """Linear-tyre single-track model with global pose: ``x = [X, Y, vy, psi, r]``.

    Parameters
    ----------
    params
        Vehicle parameters.
    """

    name = "bicycle"
    state_names = ("X", "Y", "vy", "psi", "r")
    leaves = ModelLeaves(bicycle_measure, bicycle_derivatives, bicycle_nominal)

    def state_on_reference(self, pos: float, vel: float, vx: float) -> FloatArray:
        """Heading such that ``Y' = vel`` with no sideslip (``|vel| < vx`` required).

        Parameters
        ----------
        pos
            Lateral position [m].
        vel
            Lateral rate [m/s].
        vx
            Longitudinal speed [m/s].
        """
        if abs(vel) >= vx:
            raise ScenarioError(f"the reference starts with a lateral rate of {vel:g} m/s, "
                                f"more than the speed vx = {vx:g} m/s allows: use "
                                "start = 'rest'", key="simulation.start")
        return np.array([0.0, pos, 0.0, math.asin(vel / vx), 0.0])

    def linearize(self, vx: float) -> control.StateSpace:
        """Lateral dynamics about straight driving at ``vx``: states ``[Y, vy, psi, r]``.

        ``X`` only drifts at ``Vx`` to first order and is left out.

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
        c = lateral_coefficients(self.params, vx)
        names = ["Y", "vy", "psi", "r"]
        a = np.array([
            [0.0, 1.0, vx, 0.0],
            [0.0, c.a22, 0.0, c.a24],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, c.a42, 0.0, c.a44],
        ])
        b = np.array([[0.0], [c.g1], [0.0], [c.g2]])
        return control.ss(a, b, np.eye(4), np.zeros((4, 1)), states=names, inputs=["delta"],
                          outputs=names, name="bicycle")
