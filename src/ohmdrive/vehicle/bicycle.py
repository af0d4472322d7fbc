"""The physical linear bicycle: the paper's tyre forces with the global pose integrated.

State ``[X, Y, vy, psi, r]``. ``X' = Vx cos psi - vy sin psi`` and
``Y' = Vx sin psi + vy cos psi``; ``vy`` and ``r`` obey eqs. (1)-(2). The tracked output is
the global lateral position ``Y`` (relative degree 2, input gain ``g1 cos psi``).
"""

from __future__ import annotations

import math

import control
import numpy as np

from ohmdrive.errors import ScenarioError
from ohmdrive.vehicle.base import FloatArray, Measurement, VehicleModel, lateral_coefficients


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


class BicycleModel(VehicleModel):
    """Linear-tyre single-track model with global pose: ``x = [X, Y, vy, psi, r]``.

    Parameters
    ----------
    params
        Vehicle parameters.
    """

    name = "bicycle"
    state_names = ("X", "Y", "vy", "psi", "r")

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
        c = lateral_coefficients(self.params, vx)
        return np.array(bicycle_rhs(float(x[2]), float(x[3]), float(x[4]), delta, vx, c.a22,
                                    c.a24, c.a42, c.a44, c.g1, c.g2))

    def measure(self, x: FloatArray, vx: float, ax: float, station: float) -> Measurement:
        """The measurement a controller sees at speed ``vx`` and acceleration ``ax``.

        Parameters
        ----------
        x
            State vector.
        vx
            Longitudinal speed [m/s].
        ax
            Longitudinal acceleration [m/s^2].
        station
            Distance travelled [m].
        """
        big_x, big_y, vy, psi, r = x.tolist()
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        return Measurement(pos=big_y, vel=vx * sin_psi + vy * cos_psi, yaw=psi, yaw_rate=r,
                           vy=vy, station=big_x, station_rate=vx * cos_psi - vy * sin_psi,
                           vx=vx, ax=ax)

    def nominal_drift(self, m: Measurement) -> tuple[float, float]:
        """Nominal ``(f1, g1)`` with ``x2' = f1 + g1 delta`` (eqs. 4 and 11) at measurement ``m``.

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """
        c = lateral_coefficients(self.params, m.vx)
        return bicycle_drift(m.vy, m.yaw, m.yaw_rate, m.vx, m.ax, c.a22, c.a24, c.g1)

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
