"""The paper's model, eqs. (1)-(6), exactly as printed.

State ``[y, vy, psi, r]``: ``y`` is the integral of the *body* lateral velocity, not the
car's lateral position (paper-notes section 1, ``docs/model.md``). Use it to reproduce the
paper; use :class:`~ohmdrive.vehicle.bicycle.BicycleModel` for anything physical.
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np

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


def paper_rhs(vy: float, r: float, delta: float, a22: float, a24: float, a42: float,
              a44: float, g1: float, g2: float) -> tuple[float, float, float, float]:
    """Eqs. (3)-(6): ``(y', vy', psi', r')`` (scalar kernel, shared with the batch runner).

    Parameters
    ----------
    vy
        Lateral velocity [m/s].
    r
        Yaw rate [rad/s].
    delta
        Road-wheel angle [rad].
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
    return (vy,  # eq. (3)
            a22 * vy + a24 * r + g1 * delta,  # eq. (4): f1 + g1 delta
            r,  # eq. (5)
            a42 * vy + a44 * r + g2 * delta)  # eq. (6): f2 + g2 delta


def paper_drift(vy: float, r: float, a22: float, a24: float) -> float:
    """Nominal ``f1 = a22 vy + a24 r`` of eq. (4).

    Parameters
    ----------
    vy
        Lateral velocity [m/s].
    r
        Yaw rate [rad/s].
    a22
        Coefficient a22 of eq. (1) [1/s].
    a24
        Coefficient a24 of eq. (1) [m/s].
    """
    return a22 * vy + a24 * r


def paper_measure(z: Any, vx: float, ax: float, station: float, p: Any, out: Any) -> None:
    """The measurement of state ``z = [y, vy, psi, r, ...]`` (scalar kernel).

    Parameters
    ----------
    z
        Augmented state (the plant's first).
    vx
        Longitudinal speed [m/s].
    ax
        Longitudinal acceleration [m/s^2].
    station
        Distance travelled [m] (the paper's ``X = Vx t``).
    p
        Packed parameters (unused).
    out
        Measurement array.
    """
    out[M_POS], out[M_VEL], out[M_YAW], out[M_R] = z[0], z[1], z[2], z[3]
    out[M_VY], out[M_STATION], out[M_STATION_RATE] = z[1], station, vx
    out[M_VX], out[M_AX] = vx, ax


def paper_derivatives(z: Any, delta: float, vx: float, station: float, p: Any, dz: Any
                      ) -> None:
    """Eqs. (3)-(6) into ``dz[0:4]`` (scalar kernel).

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
    dz[0], dz[1], dz[2], dz[3] = paper_rhs(z[1], z[3], delta, a22, a24, a42, a44, g1, g2)


def paper_nominal(m: Any, p: Any, out: Any) -> None:
    """Nominal ``(f1, g1)`` of eq. (4) and the yaw channel's (scalar kernel).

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
    out[NOM_F1] = paper_drift(m[M_VY], m[M_R], a22, a24)  # eq. (4)
    out[NOM_G1] = g1
    linear_nominal(m, p, out)


class PaperModel(VehicleModel):
    """LPV model of eqs. (3)-(6): ``x = [y, vy, psi, r]``, input ``delta``.

    Parameters
    ----------
    params
        Vehicle parameters.
    """

    name = "paper"
    state_names = ("y", "vy", "psi", "r")
    leaves = ModelLeaves(paper_measure, paper_derivatives, paper_nominal)

    def state_on_reference(self, pos: float, vel: float, vx: float) -> FloatArray:
        """A state with lateral position ``pos`` [m] and rate ``vel`` [m/s], yaw rate zero.

        Parameters
        ----------
        pos
            Lateral position [m].
        vel
            Lateral rate [m/s].
        vx
            Longitudinal speed [m/s].
        """
        return np.array([pos, vel, 0.0, 0.0])

    def linearize(self, vx: float) -> control.StateSpace:
        """The LTI model at constant ``vx``: a python-control ``StateSpace``, named signals.

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
        c = lateral_coefficients(self.params, vx)
        a = np.array([
            [0.0, 1.0, 0.0, 0.0],
            [0.0, c.a22, 0.0, c.a24],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, c.a42, 0.0, c.a44],
        ])
        b = np.array([[0.0], [c.g1], [0.0], [c.g2]])
        return control.ss(a, b, np.eye(4), np.zeros((4, 1)), states=list(self.state_names),
                          inputs=["delta"], outputs=list(self.state_names), name="paper")
