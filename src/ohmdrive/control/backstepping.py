"""Classic (model-based) backstepping, the paper's comparison controller.

``v = (nu - f1) / g1`` with the nominal, fault-free ``f1`` and ``g1`` of the plant model,
so that ``e2' = -k2 e2 - e1`` and ``V = e1^2/2 + e2^2/2`` decreases as
``-k1 e1^2 - k2 e2^2`` when the model is exact. It knows nothing of the fault.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ohmdrive.compiled import field_values
from ohmdrive.control.base import (
    Controller,
    FloatArray,
    NominalDrift,
    check_preview_time,
    error_values,
    evaluate_law,
    require_reference,
    tracked_values,
)
from ohmdrive.errors import require_positive
from ohmdrive.reference import ReferenceSample
from ohmdrive.vehicle.base import Measurement


@dataclass(frozen=True)
class BacksteppingGains:
    """Backstepping gains.

    Attributes
    ----------
    k1 : float
        Position-error gain [1/s], > 0.
    k2 : float
        Velocity-error gain [1/s], > 0.
    preview_time : float
        Track a point ``preview_time * Vx`` ahead of the CG [s], >= 0 (0: the CG, as the
        paper; see :func:`ohmdrive.control.base.preview`).
    """

    k1: float = 5.0
    k2: float = 10.0
    preview_time: float = 0.0

    def __post_init__(self) -> None:
        require_positive(self, "k1", "k2")
        check_preview_time(self.preview_time)


def backstepping_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any,
                     path: Any, dz: Any, work: Any) -> float:
    """Backstepping on the nominal model: ``v = (nu - f1) / g1`` (eq. 18 with ``w^T h``,
    ``h^`` and ``theta^`` replaced by the nominal model; a :data:`ControllerLaw`).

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
        ``k1, k2, preview_time``.
    path
        Packed path (unused).
    dz
        Derivative of the augmented state (untouched).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    pos, vel, rp, rv, ra, f1, g1 = tracked_values(m, ref, nom, p[2])
    nu = error_values(pos, vel, rp, rv, ra, p[0], p[1])[2]
    return (nu - f1) / g1


class BacksteppingController(Controller):
    """Classic backstepping on the nominal model ``x2' = f1 + g1 delta``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`BacksteppingGains`).
    nominal
        Nominal model ``m -> (f1, g1)`` of the lateral channel ``Y'' = f1 + g1 delta``.
    yaw_nominal
        Nominal model ``m -> (f2, g2)`` of the yaw channel ``r' = f2 + g2 delta`` (a preview point).
    """

    kind = "backstepping"
    law = staticmethod(backstepping_law)

    def __init__(self, gains: BacksteppingGains, nominal: NominalDrift,
                 yaw_nominal: NominalDrift) -> None:
        self.gains, self.nominal, self.yaw_nominal = gains, nominal, yaw_nominal
        self.preview_time = gains.preview_time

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
        """``k1, k2, preview_time`` (the fields of :class:`BacksteppingGains`)."""
        return np.array(field_values(self.gains), dtype=np.float64)
