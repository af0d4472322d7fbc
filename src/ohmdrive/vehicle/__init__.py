"""Vehicle models: the paper's LPV model (eqs. 1-6), the bicycle with global pose, and the
nonlinear-tyre bicycle."""

from ohmdrive.vehicle.base import Measurement, VehicleModel, lateral_coefficients
from ohmdrive.vehicle.bicycle import BicycleModel
from ohmdrive.vehicle.nonlinear import NonlinearModel
from ohmdrive.vehicle.paper import PaperModel
from ohmdrive.vehicle.speed import SpeedProfile
from ohmdrive.vehicle.tyres import TyreParams

__all__ = [
    "BicycleModel",
    "Measurement",
    "NonlinearModel",
    "PaperModel",
    "SpeedProfile",
    "TyreParams",
    "VehicleModel",
    "lateral_coefficients",
]
