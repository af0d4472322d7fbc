"""The Stanley controller (Thrun et al., J. Field Robotics 23(9), 2006; Hoffmann et al.,
ACC 2007), the front-axle path tracker of the DARPA Grand Challenge winner.

``delta = -(psi - psi_path) - atan(k e / (k_soft + Vx))`` with ``e`` the cross-track error
of the front axle (positive to the left of the path) and ``psi_path`` the path's heading
there. Gains as in Hoffmann et al.: ``k = 2.5``, softening ``k_soft = 1 m/s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ohmdrive.compiled import field_columns, field_values
from ohmdrive.control.base import Controller, FloatArray, evaluate_law
from ohmdrive.control.context import evaluate_path_law, packed_path_of
from ohmdrive.errors import require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.planning.path import path_at
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import M_POS, M_STATION, M_VX, M_YAW, Measurement


@dataclass(frozen=True)
class StanleyGains:
    """Stanley tuning: cross-track gain ``k`` [1/s] and softening speed ``k_soft`` [m/s].

    Attributes
    ----------
    k
        Cross-track gain [1/s].
    k_soft
        Softening speed [m/s].
    """

    k: float = 2.5
    k_soft: float = 1.0

    def __post_init__(self) -> None:
        require_positive(self, "k", "k_soft")


_G = field_columns(StanleyGains)
C_K, C_SOFT = (_G[f.name] for f in fields(StanleyGains))
C_LF = len(_G)  # then the front axle's distance from the CG


def front_axle_station(m: Any, p: Any) -> float:
    """Station of the front axle ``X + lf cos psi`` [m], where Stanley reads the path
    (scalar kernel).

    Parameters
    ----------
    m
        Measurement array.
    p
        ``k, k_soft, lf``.
    """
    x_f: float = m[M_STATION] + p[C_LF] * math.cos(m[M_YAW])
    return x_f


def stanley_command(t: float, z: Any, ic: int, m: Any, ref: Any, p: Any, y_path: float,
                    slope: float, curv: float, dz: Any) -> float:
    """``-(psi - psi_path) - atan(k e / (k_soft + Vx))`` from the path's values at the front
    axle (scalar kernel).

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
        Reference array (unused).
    p
        ``k, k_soft, lf``.
    y_path
        Path position at the front axle's station [m].
    slope
        Path slope there [-].
    curv
        ``d2y/dx2`` there (unused) [1/m].
    dz
        Derivative of the augmented state (untouched).
    """
    y_f = m[M_POS] + p[C_LF] * math.sin(m[M_YAW])  # front axle
    psi_path = math.atan(slope)
    cross_track = (y_f - y_path) * math.cos(psi_path)
    heading_error = m[M_YAW] - psi_path
    v: float = -heading_error - math.atan(p[C_K] * cross_track / (p[C_SOFT] + m[M_VX]))
    return v


def stanley_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any, path: Any,
                dz: Any, work: Any) -> float:
    """Stanley's front-axle law (module docstring; a
    :data:`~ohmdrive.control.base.ControllerLaw`).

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
        Reference array (unused).
    nom
        Nominal model (unused).
    p
        ``k, k_soft`` (the fields of :class:`StanleyGains`), then ``lf`` [m].
    path
        Packed path (:func:`~ohmdrive.planning.path.path_at`).
    dz
        Derivative of the augmented state (untouched).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    y_path, slope, curv = path_at(front_axle_station(m, p), path)
    return stanley_command(t, z, ic, m, ref, p, y_path, slope, curv, dz)


class StanleyController(Controller):
    """Stanley's front-axle controller on a planned path ``y(X)``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`StanleyGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    """

    kind = "stanley"
    law = staticmethod(stanley_law)

    def __init__(self, gains: StanleyGains, params: VehicleParams, path: LateralPath) -> None:
        self.gains, self.params, self.path = gains, params, path

    def packed(self) -> FloatArray:
        """``k, k_soft`` (the fields of :class:`StanleyGains`), then ``lf`` [m]."""
        return np.array([*field_values(self.gains), self.params.lf], dtype=np.float64)

    def packed_path(self) -> FloatArray:
        """The path's packed array (flat at 0 for a path without one)."""
        return packed_path_of(self.path)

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
        if getattr(self.path, "packed", None) is None:
            return evaluate_path_law(self, self.path, front_axle_station, stanley_command, t,
                                     z, m, ref)
        return evaluate_law(self, t, z, m, ref)
