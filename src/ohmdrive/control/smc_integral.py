"""Sliding-mode control with an integral sliding surface (kind ``smc-integral``).

Slotine and Li, *Applied Nonlinear Control* (1991), sec. 7.1: for a second-order error
``e1`` the surface ``s = (d/dt + lam)^2 int e1 = e1' + 2 lam e1 + lam^2 xi`` with
``xi = int e1 dt`` (the controller's state). ``s' = -eta sat(s / phi)`` on the nominal model
``x2' = f1 + g1 delta`` gives
``delta = (x_d'' - 2 lam e1' - lam^2 e1 - f1 - eta sat(s / phi)) / g1``. In the boundary
layer a constant disturbance leaves ``s`` at a constant, which the integral term turns into
zero steady error (the plain ``smc``'s ``s = e1' + lam e1`` keeps an offset ``e1 = s / lam``).
Same nominal model, tuning defaults and preview point as ``smc``.
"""

from __future__ import annotations

import numpy as np

from ohmdrive.control.base import FloatArray
from ohmdrive.control.context import ControllerContext
from ohmdrive.control.smc import SlidingModeController
from ohmdrive.reference import ReferenceSample
from ohmdrive.vehicle.base import Measurement


class IntegralSlidingModeController(SlidingModeController):
    """Boundary-layer SMC on ``s = e1' + 2 lam e1 + lam^2 int e1``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`SMCGains`).
    nominal
        Nominal model ``m -> (f1, g1)`` of the lateral channel ``Y'' = f1 + g1 delta``.
    yaw_nominal
        Nominal model ``m -> (f2, g2)`` of the yaw channel ``r' = f2 + g2 delta`` (a preview point).
    """

    kind = "smc-integral"
    state_names = ("smc_integral",)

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
        ref, e1, e1_dot, f1, g1 = self._tracking_errors(m, ref)
        g = self.gains
        s = e1_dot + 2.0 * g.lam * e1 + g.lam**2 * float(z[0])
        v = (ref.acc - 2.0 * g.lam * e1_dot - g.lam**2 * e1 - f1 - self._switching(s)) / g1
        return v, np.array([e1])


def build_smc_integral(ctx: ControllerContext) -> IntegralSlidingModeController:
    """The ``smc-integral`` controller of a scenario.

    Parameters
    ----------
    ctx
        The scenario's controller context (vehicle, gains, path, limits).
    """
    return IntegralSlidingModeController(ctx.gains, ctx.model.nominal_drift,
                                         ctx.model.nominal_yaw_drift)
