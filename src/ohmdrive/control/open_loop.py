"""Open-loop steering for manoeuvres such as the step steer."""

from __future__ import annotations

from ohmdrive.control.base import Controller, FloatArray, no_state
from ohmdrive.reference import ReferenceSample, StepSteer
from ohmdrive.vehicle.base import Measurement


class OpenLoopController(Controller):
    """Commands the manoeuvre's steering profile, ignoring the measurements."""

    kind = "open-loop"

    def __init__(self, manoeuvre: StepSteer) -> None:
        self.manoeuvre = manoeuvre

    def evaluate(self, t: float, z: FloatArray, m: Measurement, ref: ReferenceSample | None
                 ) -> tuple[float, FloatArray]:
        return self.manoeuvre.steer_at(t), no_state()
