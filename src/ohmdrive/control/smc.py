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

from dataclasses import dataclass

from ohmdrive.control.base import (
    Controller,
    FloatArray,
    NominalDrift,
    check_preview_time,
    no_state,
    require_reference,
    tracked_output,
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
        ref, e1, e1_dot, f1, g1 = self._tracking_errors(m, ref)
        g = self.gains
        s = e1_dot + g.lam * e1
        return (ref.acc - g.lam * e1_dot - f1 - self._switching(s)) / g1, no_state()

    def _tracking_errors(self, m: Measurement, ref: ReferenceSample | None
                         ) -> tuple[ReferenceSample, float, float, float, float]:
        """The tracked output's reference, ``e1``, ``e1'`` and nominal ``f1``, ``g1``."""
        ref = require_reference(ref, self.kind)
        m, ref, f1, g1 = tracked_output(m, ref, self.nominal, self.yaw_nominal,
                                        self.gains.preview_time)
        return ref, m.pos - ref.pos, m.vel - ref.vel, f1, g1

    def _switching(self, s: float) -> float:
        """The switching term ``eta sat(s / phi)`` (boundary layer of width ``phi``)."""
        return self.gains.eta * max(-1.0, min(1.0, s / self.gains.phi))
