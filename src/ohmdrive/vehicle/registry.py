"""The vehicle-model registry: one place that maps ``vehicle.model`` to its model.

The schema's choices (``ohmdrive.scenario.MODEL_KINDS``) derive from it. A new model is its
own module (its class with :class:`~ohmdrive.vehicle.base.ModelLeaves`) plus one line here;
both runners then run it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

from ohmdrive.params import VehicleParams
from ohmdrive.vehicle.base import VehicleModel
from ohmdrive.vehicle.bicycle import BicycleModel
from ohmdrive.vehicle.nonlinear import NonlinearModel
from ohmdrive.vehicle.paper import PaperModel
from ohmdrive.vehicle.tyres import TyreParams

ModelFactory = Callable[[VehicleParams, TyreParams | None], VehicleModel]
"""Builds a model from the vehicle's parameters and tyres (None: the defaults)."""

MODELS: Mapping[str, ModelFactory] = MappingProxyType({
    "paper": lambda params, tyres: PaperModel(params),
    "bicycle": lambda params, tyres: BicycleModel(params),
    "nonlinear": NonlinearModel,
})
"""Every vehicle model by its ``vehicle.model`` name, in documentation order."""


def build_model(kind: str, params: VehicleParams, tyres: TyreParams | None = None
                ) -> VehicleModel:
    """The model ``kind`` of a vehicle.

    Parameters
    ----------
    kind
        A key of :data:`MODELS`.
    params
        Vehicle parameters.
    tyres
        Magic-formula tyres (models with nonlinear tyres; None: the defaults).
    """
    return MODELS[kind](params, tyres)
