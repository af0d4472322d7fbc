"""Pure pursuit (Coulter, CMU-RI-TR-92-01, 1992), a geometric path tracker.

The rear axle is steered onto a circle through a goal point on the path a lookahead
distance ahead: ``delta = atan(2 L sin(alpha) / l_d)``, with ``alpha`` the angle of the goal
point from the heading and ``l_d`` its distance from the rear axle. The lookahead grows with
speed, ``L_d = max(lookahead_min, lookahead_time * Vx)`` (Snider, CMU-RI-TR-09-08, 2009,
recommends a speed-proportional lookahead).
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
class PurePursuitGains:
    """Pure-pursuit tuning.

    Attributes
    ----------
    lookahead_time : float
        Lookahead per unit speed [s] (default 0.8 s).
    lookahead_min : float
        Smallest lookahead distance [m] (default 4 m).
    """

    lookahead_time: float = 0.8
    lookahead_min: float = 4.0

    def __post_init__(self) -> None:
        require_positive(self, "lookahead_time", "lookahead_min")


_G = field_columns(PurePursuitGains)
C_TIME, C_MIN = (_G[f.name] for f in fields(PurePursuitGains))
C_LR, C_WHEELBASE = len(_G), len(_G) + 1  # then lr and the wheelbase [m]


def rear_axle(m: Any, p: Any) -> tuple[float, float]:
    """Position ``(x_r, y_r)`` of the rear axle [m] (scalar kernel).

    Parameters
    ----------
    m
        Measurement array.
    p
        ``lookahead_time, lookahead_min, lr, wheelbase``.
    """
    return (m[M_STATION] - p[C_LR] * math.cos(m[M_YAW]),
            m[M_POS] - p[C_LR] * math.sin(m[M_YAW]))


def goal_station(m: Any, p: Any) -> float:
    """Station of the goal point ``x_r + max(lookahead_min, lookahead_time Vx)`` [m]
    (scalar kernel).

    Parameters
    ----------
    m
        Measurement array.
    p
        ``lookahead_time, lookahead_min, lr, wheelbase``.
    """
    x_r = rear_axle(m, p)[0]
    x_goal: float = x_r + max(p[C_MIN], p[C_TIME] * m[M_VX])
    return x_goal


def pure_pursuit_command(t: float, z: Any, ic: int, m: Any, ref: Any, p: Any, y_goal: float,
                         slope: float, curv: float, dz: Any) -> float:
    """``atan(2 L sin(alpha) / l_d)`` from the path's position at the goal station (scalar
    kernel).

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
        ``lookahead_time, lookahead_min, lr, wheelbase``.
    y_goal
        Path position at the goal station [m].
    slope
        Path slope there (unused) [-].
    curv
        ``d2y/dx2`` there (unused) [1/m].
    dz
        Derivative of the augmented state (untouched).
    """
    x_r, y_r = rear_axle(m, p)
    x_goal = goal_station(m, p)
    alpha = math.atan2(y_goal - y_r, x_goal - x_r) - m[M_YAW]
    l_d = math.hypot(x_goal - x_r, y_goal - y_r)
    return math.atan(2.0 * p[C_WHEELBASE] * math.sin(alpha) / l_d)


def pure_pursuit_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any,
                     path: Any, dz: Any, work: Any) -> float:
    """Pure pursuit (module docstring; a :data:`~ohmdrive.control.base.ControllerLaw`).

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
        ``lookahead_time, lookahead_min`` (the fields of :class:`PurePursuitGains`), then
        ``lr`` and the wheelbase [m].
    path
        Packed path (:func:`~ohmdrive.planning.path.path_at`).
    dz
        Derivative of the augmented state (untouched).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    y_goal, slope, curv = path_at(goal_station(m, p), path)
    return pure_pursuit_command(t, z, ic, m, ref, p, y_goal, slope, curv, dz)


class PurePursuitController(Controller):
    """Pure pursuit on a planned path ``y(X)``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`PurePursuitGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    """

    kind = "pure-pursuit"
    law = staticmethod(pure_pursuit_law)

    def __init__(self, gains: PurePursuitGains, params: VehicleParams, path: LateralPath
                 ) -> None:
        self.gains, self.params, self.path = gains, params, path

    def packed(self) -> FloatArray:
        """``lookahead_time, lookahead_min`` (the fields of :class:`PurePursuitGains`), then
        ``lr`` and the wheelbase [m]."""
        return np.array([*field_values(self.gains), self.params.lr, self.params.wheelbase],
                        dtype=np.float64)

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
            return evaluate_path_law(self, self.path, goal_station, pure_pursuit_command, t,
                                     z, m, ref)
        return evaluate_law(self, t, z, m, ref)
