"""The paper's model, eqs. (1)-(6), exactly as printed.

State ``[y, vy, psi, r]``: ``y`` is the integral of the *body* lateral velocity, not the
car's lateral position (paper-notes section 1, ``docs/model.md``). Use it to reproduce the
paper; use :class:`~ohmdrive.vehicle.bicycle.BicycleModel` for anything physical.
"""

from __future__ import annotations

import control
import numpy as np

from ohmdrive.vehicle.base import FloatArray, Measurement, VehicleModel, lateral_coefficients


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


class PaperModel(VehicleModel):
    """LPV model of eqs. (3)-(6): ``x = [y, vy, psi, r]``, input ``delta``.

    Parameters
    ----------
    params
        Vehicle parameters.
    """

    name = "paper"
    state_names = ("y", "vy", "psi", "r")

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
        return np.array(paper_rhs(float(x[1]), float(x[3]), delta, c.a22, c.a24, c.a42, c.a44,
                                  c.g1, c.g2))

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
        y, vy, psi, r = x.tolist()
        return Measurement(pos=y, vel=vy, yaw=psi, yaw_rate=r, vy=vy, station=station,
                           station_rate=vx, vx=vx, ax=ax)

    def nominal_drift(self, m: Measurement) -> tuple[float, float]:
        """Nominal ``(f1, g1)`` with ``x2' = f1 + g1 delta`` (eqs. 4 and 11) at measurement ``m``.

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """
        c = lateral_coefficients(self.params, m.vx)
        return paper_drift(m.vy, m.yaw_rate, c.a22, c.a24), c.g1  # eq. (4)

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
