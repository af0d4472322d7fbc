"""What a controller factory may use to build a controller (:mod:`ohmdrive.control.registry`),
and how a path controller's compiled leaves run on a path without a packed array."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ohmdrive.compiled import compiled
from ohmdrive.control.base import Controller, FloatArray, reference_array
from ohmdrive.errors import ScenarioError
from ohmdrive.faults import SteeringLimits
from ohmdrive.params import VehicleParams
from ohmdrive.planning.path import NO_PATH
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import Measurement, VehicleModel, measurement_array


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
    speeds : tuple of float
        Every speed [m/s] of the scenario's speed profile (its knots; empty: ``vx`` only):
        the range a gain-scheduled controller packs its table over.
    """

    gains: Any
    params: VehicleParams
    vx: float
    limits: SteeringLimits | None
    model: VehicleModel
    path: LateralPath | None
    manoeuvre: Any = None
    speeds: tuple[float, ...] = ()

    @property
    def speed_range(self) -> tuple[float, ...]:
        """``vx`` and every knot of the speed profile [m/s]."""
        return (self.vx, *self.speeds)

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


def packed_path_of(path: LateralPath) -> FloatArray:
    """``path.packed`` (:attr:`ohmdrive.planning.Path.packed`), or the flat default for a
    path without one (a CommonRoad route's :class:`LocalPath`, evaluated by the object).

    Parameters
    ----------
    path
        The tracked path.
    """
    packed = getattr(path, "packed", None)
    return np.array(NO_PATH if packed is None else packed, dtype=np.float64)


def evaluate_path_law(controller: Controller, path: LateralPath, station: Callable[..., float],
                      command: Callable[..., float], t: float, z: FloatArray, m: Measurement,
                      ref: ReferenceSample | None) -> tuple[float, FloatArray]:
    """A path controller's compiled law on a path without a packed array.

    The law is ``command(t, z, ic, m, ref, p, *path_at(station(m, p), path), dz)``; here
    the same compiled ``station`` and ``command`` leaves run with the path evaluated by
    ``path.evaluate_at`` between them.

    Parameters
    ----------
    controller
        The controller (its :meth:`~ohmdrive.control.base.Controller.packed` parameters).
    path
        The tracked path.
    station
        Leaf ``(m, p) -> x``: where the law reads the path [m].
    command
        Leaf ``(t, z, ic, m, ref, p, y, dy, d2y, dz) -> v``.
    t
        Time [s].
    z
        The controller's state.
    m
        Measurement of the vehicle.
    ref
        Reference sample (None for an open-loop manoeuvre).
    """
    ma = measurement_array(m)
    p = controller._packed_params
    y, dy, d2y = path.evaluate_at(float(compiled(station)(ma, p)))
    dz = np.empty(len(z))
    v = compiled(command)(t, np.ascontiguousarray(z, dtype=np.float64), 0, ma,
                          reference_array(ref), p, y, dy, d2y, dz)
    return float(v), dz
