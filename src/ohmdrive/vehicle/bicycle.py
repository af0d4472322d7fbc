"""The physical linear bicycle: the paper's tyre forces with the global pose integrated.

State ``[X, Y, vy, psi, r]``. ``X' = Vx cos psi - vy sin psi`` and
``Y' = Vx sin psi + vy cos psi``; ``vy`` and ``r`` obey eqs. (1)-(2). The tracked output is
the global lateral position ``Y`` (relative degree 2, input gain ``g1 cos psi``).
"""

from __future__ import annotations

import math

import control
import numpy as np

from ohmdrive.vehicle.base import FloatArray, Measurement, VehicleModel, lateral_coefficients


class BicycleModel(VehicleModel):
    """Linear-tyre single-track model with global pose: ``x = [X, Y, vy, psi, r]``."""

    name = "bicycle"
    state_names = ("X", "Y", "vy", "psi", "r")

    def state_on_reference(self, pos: float, vel: float, vx: float) -> FloatArray:
        """Heading such that ``Y' = vel`` with no sideslip (``|vel| < vx`` required)."""
        if abs(vel) >= vx:
            raise ValueError(f"lateral rate {vel} m/s is not reachable at vx = {vx} m/s")
        return np.array([0.0, pos, 0.0, math.asin(vel / vx), 0.0])

    def derivatives(self, x: FloatArray, delta: float, vx: float, station: float) -> FloatArray:
        c = lateral_coefficients(self.params, vx)
        _, _, vy, psi, r = x
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        return np.array([
            vx * cos_psi - vy * sin_psi,
            vx * sin_psi + vy * cos_psi,
            c.a22 * vy + c.a24 * r + c.g1 * delta,  # eq. (1)
            r,
            c.a42 * vy + c.a44 * r + c.g2 * delta,  # eq. (2)
        ])

    def measure(self, x: FloatArray, vx: float, ax: float, station: float) -> Measurement:
        big_x, big_y, vy, psi, r = (float(v) for v in x)
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        return Measurement(pos=big_y, vel=vx * sin_psi + vy * cos_psi, yaw=psi, yaw_rate=r,
                           vy=vy, station=big_x, station_rate=vx * cos_psi - vy * sin_psi,
                           vx=vx, ax=ax)

    def nominal_drift(self, m: Measurement) -> tuple[float, float]:
        # Y'' = d/dt (Vx sin psi + vy cos psi), with vy' from eq. (1)
        c = lateral_coefficients(self.params, m.vx)
        cos_psi, sin_psi = math.cos(m.yaw), math.sin(m.yaw)
        f1 = (m.ax * sin_psi + m.yaw_rate * (m.vx * cos_psi - m.vy * sin_psi)
              + cos_psi * (c.a22 * m.vy + c.a24 * m.yaw_rate))
        return f1, c.g1 * cos_psi

    def linearize(self, vx: float) -> control.StateSpace:
        """Lateral dynamics about straight driving at ``vx``: states ``[Y, vy, psi, r]``.

        ``X`` only drifts at ``Vx`` to first order and is left out.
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
