"""Sliding-mode control with a boundary layer (Slotine and Li, *Applied Nonlinear
Control*, 1991, ch. 7), on the same nominal model as classic backstepping.

Sliding variable ``s = e1' + lam e1`` (``e1`` the lateral error of the tracked output);
``delta = (x_d'' - lam e1' - f1 - eta sat(s / phi)) / g1``: the nominal equivalent control
plus a switching term of gain ``eta`` smoothed in a boundary layer of width ``phi`` to avoid
chattering. ``eta`` bounds the disturbance it rejects: 10 m/s^2 covers a 0.05 rad bias at
half effectiveness (g1 d ~ 5 m/s^2) with margin. Optional preview point as for
backstepping.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ohmdrive.compiled import field_columns, field_values
from ohmdrive.control.base import (
    Controller,
    FloatArray,
    NominalDrift,
    check_preview_time,
    evaluate_law,
    require_reference,
    tracked_values,
)
from ohmdrive.errors import require_positive
from ohmdrive.reference import ReferenceSample
from ohmdrive.vehicle.base import Measurement


@dataclass(frozen=True)
class SMCGains:
    """SMC tuning: ``lam`` [1/s], ``eta`` [m/s^2], ``phi`` [m/s], ``preview_time`` [s].

    Attributes
    ----------
    lam
        Slope of the sliding surface [1/s].
    eta
        Reaching gain [m/s^2].
    phi
        Boundary-layer width [m/s].
    preview_time
        Preview time of the tracked point [s].
    """

    lam: float = 5.0
    eta: float = 10.0
    phi: float = 0.5
    preview_time: float = 0.0

    def __post_init__(self) -> None:
        require_positive(self, "lam", "eta", "phi")
        check_preview_time(self.preview_time)


_G = field_columns(SMCGains)
C_LAM, C_ETA, C_PHI, C_PREVIEW = (_G[f.name] for f in fields(SMCGains))


def smc_switching(s: float, eta: float, phi: float) -> float:
    """The switching term ``eta sat(s / phi)`` (boundary layer of width ``phi``; scalar
    kernel, shared with ``smc-integral``).

    Parameters
    ----------
    s
        Sliding variable [m/s].
    eta
        Reaching gain [m/s^2].
    phi
        Boundary-layer width [m/s].
    """
    return eta * max(-1.0, min(1.0, s / phi))


def smc_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any, path: Any,
            dz: Any, work: Any) -> float:
    """Boundary-layer SMC on the nominal model (module docstring; a
    :data:`~ohmdrive.control.base.ControllerLaw`).

    Parameters
    ----------
    t
        Time [s].
    z
        Augmented state.
    ic
        Index of the controller's first state (it has none).
    m
        Measurement array.
    ref
        Reference array.
    nom
        Nominal ``(f1, g1, f2, g2)``.
    p
        ``lam, eta, phi, preview_time`` (the fields of :class:`SMCGains`).
    path
        Packed path (unused).
    dz
        Derivative of the augmented state (untouched).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    pos, vel, rp, rv, ra, f1, g1 = tracked_values(m, ref, nom, p[C_PREVIEW])
    lam = p[C_LAM]
    e1, e1_dot = pos - rp, vel - rv
    s = e1_dot + lam * e1
    v: float = (ra - lam * e1_dot - f1 - smc_switching(s, p[C_ETA], p[C_PHI])) / g1
    return v


class SlidingModeController(Controller):
    """Boundary-layer sliding-mode control on the nominal model ``x2' = f1 + g1 delta``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`SMCGains`).
    nominal
        Nominal model ``m -> (f1, g1)`` of the lateral channel ``Y'' = f1 + g1 delta``.
    yaw_nominal
        Nominal model ``m -> (f2, g2)`` of the yaw channel ``r' = f2 + g2 delta`` (a preview point).
    """

    kind = "smc"
    law = staticmethod(smc_law)

    def __init__(self, gains: SMCGains, nominal: NominalDrift, yaw_nominal: NominalDrift
                 ) -> None:
        self.gains, self.nominal, self.yaw_nominal = gains, nominal, yaw_nominal
        self.preview_time = gains.preview_time  # the traced theta_f uses the tracked point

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
        return evaluate_law(self, t, z, m, require_reference(ref, self.kind), self.nominal,
                            self.yaw_nominal)

    def packed(self) -> FloatArray:
        """``lam, eta, phi, preview_time`` (the fields of :class:`SMCGains`)."""
        return np.array(field_values(self.gains), dtype=np.float64)
