"""What a controller factory may use to build a controller (:mod:`ohmdrive.control.registry`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ohmdrive.errors import ScenarioError
from ohmdrive.faults import SteeringLimits
from ohmdrive.params import VehicleParams
from ohmdrive.reference import LateralPath
from ohmdrive.vehicle.base import VehicleModel


@dataclass(frozen=True)
class ControllerContext:
    """The parts of a validated scenario a controller is built from.

    Attributes
    ----------
    gains : object or None
        The kind's gains dataclass (None for a kind without gains).
    params : VehicleParams
        Nominal vehicle parameters (the controller's model knowledge).
    vx : float
        Initial longitudinal speed [m/s].
    limits : SteeringLimits or None
        The actuator's specified limits (None: unlimited, the paper's assumption).
    model : VehicleModel
        The plant model, for its nominal drift (never its state or the fault).
    path : LateralPath or None
        The planned path (kinds that need one get it; None otherwise).
    manoeuvre : object or None
        The open-loop manoeuvre (``StepSteer``) of an open-loop run.
    """

    gains: Any
    params: VehicleParams
    vx: float
    limits: SteeringLimits | None
    model: VehicleModel
    path: LateralPath | None
    manoeuvre: Any = None

    def require_path(self, kind: str) -> LateralPath:
        """The planned path; a path controller built without one is an input error.

        Parameters
        ----------
        kind
            The controller kind, named in the error.
        """
        if self.path is None:
            raise ScenarioError(f"{kind!r} tracks a planned path: needs reference.kind = "
                                "'lane-change'", key="controller.kind")
        return self.path
