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

from typing import Any

from ohmdrive.control.base import tracked_values
from ohmdrive.control.context import ControllerContext
from ohmdrive.control.smc import (
    C_ETA,
    C_LAM,
    C_PHI,
    C_PREVIEW,
    SlidingModeController,
    smc_switching,
)


def smc_integral_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any,
                     path: Any, dz: Any, work: Any) -> float:
    """Boundary-layer SMC on the integral surface (module docstring; a
    :data:`~ohmdrive.control.base.ControllerLaw`).

    Parameters
    ----------
    t
        Time [s].
    z
        Augmented state.
    ic
        Index of ``xi = int e1 dt`` in ``z``.
    m
        Measurement array.
    ref
        Reference array.
    nom
        Nominal ``(f1, g1, f2, g2)``.
    p
        ``lam, eta, phi, preview_time`` (the fields of :class:`~ohmdrive.control.smc.SMCGains`).
    path
        Packed path (unused).
    dz
        Derivative of the augmented state (``dz[ic] = e1``).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    pos, vel, rp, rv, ra, f1, g1 = tracked_values(m, ref, nom, p[C_PREVIEW])
    lam = p[C_LAM]
    e1, e1_dot = pos - rp, vel - rv
    s = e1_dot + 2.0 * lam * e1 + lam**2 * z[ic]
    dz[ic] = e1
    v: float = (ra - 2.0 * lam * e1_dot - lam**2 * e1 - f1
                 - smc_switching(s, p[C_ETA], p[C_PHI])) / g1
    return v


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
    law = staticmethod(smc_integral_law)


def build_smc_integral(ctx: ControllerContext) -> IntegralSlidingModeController:
    """The ``smc-integral`` controller of a scenario.

    Parameters
    ----------
    ctx
        The scenario's controller context (vehicle, gains, path, limits).
    """
    return IntegralSlidingModeController(ctx.gains, ctx.model.nominal_drift,
                                         ctx.model.nominal_yaw_drift)
