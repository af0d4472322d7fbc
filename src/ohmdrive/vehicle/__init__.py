"""Vehicle models: the paper's LPV model (eqs. 1-6) and the physical bicycle with global pose."""

from ohmdrive.vehicle.base import Measurement, VehicleModel, lateral_coefficients
from ohmdrive.vehicle.bicycle import BicycleModel
from ohmdrive.vehicle.paper import PaperModel
from ohmdrive.vehicle.speed import SpeedProfile

__all__ = [
    "BicycleModel",
    "Measurement",
    "PaperModel",
    "SpeedProfile",
    "VehicleModel",
    "lateral_coefficients",
]
