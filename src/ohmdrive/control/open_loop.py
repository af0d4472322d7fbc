"""Open-loop steering for manoeuvres such as the step steer."""

from __future__ import annotations

from typing import Any

import numpy as np

from ohmdrive.compiled import field_values
from ohmdrive.control.base import Controller, FloatArray, evaluate_law
from ohmdrive.reference import ReferenceSample, StepSteer
from ohmdrive.vehicle.base import Measurement


def step_steer_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any, path: Any,
                   dz: Any, work: Any) -> float:
    """The step steer's road-wheel angle: ``steer`` from ``t0`` on, else 0 (a
    :data:`~ohmdrive.control.base.ControllerLaw`; :meth:`ohmdrive.reference.StepSteer.steer_at`).

    Parameters
    ----------
    t
        Time [s].
    z
        Augmented state.
    ic
        Index of the controller's first state (it has none).
    m
        Measurement array (unused).
    ref
        Reference array (NaN: an open-loop manoeuvre has none).
    nom
        Nominal model (unused).
    p
        ``steer`` [rad], ``t0`` [s] (the fields of :class:`~ohmdrive.reference.StepSteer`).
    path
        Packed path (unused).
    dz
        Derivative of the augmented state (untouched).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    return p[0] if t >= p[1] else 0.0


class OpenLoopController(Controller):
    """Commands the manoeuvre's steering profile, ignoring the measurements.

    Parameters
    ----------
    manoeuvre
        The open-loop steering manoeuvre.
    """

    kind = "open-loop"
    law = staticmethod(step_steer_law)

    def __init__(self, manoeuvre: StepSteer) -> None:
        self.manoeuvre = manoeuvre

    def packed(self) -> FloatArray:
        """``steer, t0`` (the fields of :class:`~ohmdrive.reference.StepSteer`)."""
        return np.array(field_values(self.manoeuvre), dtype=np.float64)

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
        return evaluate_law(self, t, z, m, ref)
