"""The paper's model, eqs. (1)-(6), exactly as printed.

State ``[y, vy, psi, r]``: ``y`` is the integral of the *body* lateral velocity, not the
car's lateral position (paper-notes section 1, ``docs/model.md``). Use it to reproduce the
paper; use :class:`~ohmdrive.vehicle.bicycle.BicycleModel` for anything physical.
"""

from __future__ import annotations

import control
import numpy as np

from ohmdrive.vehicle.base import FloatArray, Measurement, VehicleModel, lateral_coefficients


class PaperModel(VehicleModel):
    """LPV model of eqs. (3)-(6): ``x = [y, vy, psi, r]``, input ``delta``."""

    name = "paper"
    state_names = ("y", "vy", "psi", "r")

    def state_on_reference(self, pos: float, vel: float, vx: float) -> FloatArray:
        return np.array([pos, vel, 0.0, 0.0])

    def derivatives(self, x: FloatArray, delta: float, vx: float, station: float) -> FloatArray:
        c = lateral_coefficients(self.params, vx)
        _, vy, _, r = x
        return np.array([
            vy,  # eq. (3)
            c.a22 * vy + c.a24 * r + c.g1 * delta,  # eq. (4), f1 + g1 delta
            r,  # eq. (5)
            c.a42 * vy + c.a44 * r + c.g2 * delta,  # eq. (6), f2 + g2 delta
        ])

    def measure(self, x: FloatArray, vx: float, ax: float, station: float) -> Measurement:
        y, vy, psi, r = (float(v) for v in x)
        return Measurement(pos=y, vel=vy, yaw=psi, yaw_rate=r, vy=vy, station=station,
                           station_rate=vx, vx=vx, ax=ax)

    def nominal_drift(self, m: Measurement) -> tuple[float, float]:
        c = lateral_coefficients(self.params, m.vx)
        return c.a22 * m.vy + c.a24 * m.yaw_rate, c.g1  # eq. (4)

    def linearize(self, vx: float) -> control.StateSpace:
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
