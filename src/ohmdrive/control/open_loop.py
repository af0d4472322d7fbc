"""Open-loop steering for manoeuvres such as the step steer."""

from __future__ import annotations

from ohmdrive.control.base import Controller, FloatArray, no_state
from ohmdrive.reference import ReferenceSample, StepSteer
from ohmdrive.vehicle.base import Measurement


class OpenLoopController(Controller):
    """Commands the manoeuvre's steering profile, ignoring the measurements.

    Parameters
    ----------
    manoeuvre
        The open-loop steering manoeuvre.
    """

    kind = "open-loop"

    def __init__(self, manoeuvre: StepSteer) -> None:
        self.manoeuvre = manoeuvre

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
        return self.manoeuvre.steer_at(t), no_state()
