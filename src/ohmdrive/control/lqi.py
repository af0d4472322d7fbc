"""LQR with integral action on the lateral error (kind ``lqi``).

The ``lqr`` baseline's error model ``x = [Y - y_p, vy, psi - psi_p, r - Vx kappa]``
(``BicycleModel.linearize(Vx)``) augmented with ``xi = int (Y - y_p) dt``, the controller's
state (``xi' = e_y``). The gain of ``delta = delta_ff - K [x; xi]`` comes from
python-control's ``lqr`` on the augmented model ``A_i = [[A, 0], [C_y, 0]]``,
``B_i = [B; 0]`` with the ``lqr`` Bryson weights and ``1 / max_integral^2`` on ``xi``
(Franklin, Powell and Emami-Naeini, *Feedback Control of Dynamic Systems*, sec. 7.12; the
textbook remedy for a constant disturbance such as a steering bias). Feedforward and speed
rescheduling (a packed gain table, :func:`~ohmdrive.control.lqr.schedule`) as for
``lqr``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import control
import numpy as np

from ohmdrive.control.context import ControllerContext
from ohmdrive.control.lqr import (
    LQRController,
    LQRGains,
    path_error_values,
    path_station,
    scheduled_row,
)
from ohmdrive.errors import require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.planning.path import path_at
from ohmdrive.vehicle.base import M_VX
from ohmdrive.vehicle.bicycle import BicycleModel


@dataclass(frozen=True)
class LQIGains(LQRGains):
    """The ``lqr`` excursions plus ``max_integral`` [m s] for the integral state.

    Attributes
    ----------
    max_integral
        Acceptable integral of the lateral error [m s].
    """

    max_integral: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        require_positive(self, "max_integral")


def augmented_model(params: VehicleParams, vx: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A_i, B_i)`` of ``[Y, vy, psi, r, xi]`` with ``xi' = Y``.

    Parameters
    ----------
    params
        Vehicle parameters.
    vx
        Longitudinal speed [m/s].
    """
    sys = BicycleModel(params).linearize(vx)
    a = np.zeros((5, 5))
    a[:4, :4] = sys.A
    a[4, 0] = 1.0
    b = np.zeros((5, 1))
    b[:4] = sys.B
    return a, b


def lqi_weights(gains: LQIGains) -> tuple[np.ndarray, np.ndarray]:
    """Bryson ``Q`` (5 x 5) and ``R`` (1 x 1).

    Parameters
    ----------
    gains
        The LQI gains (acceptable excursions).
    """
    x_max = np.array([gains.max_lateral, gains.max_vy, gains.max_heading, gains.max_yaw_rate,
                      gains.max_integral])
    return np.diag(x_max**-2.0), np.array([[gains.max_steer**-2.0]])


@lru_cache(maxsize=1024)
def lqi_gain(params: VehicleParams, gains: LQIGains, vx: float) -> tuple[float, ...]:
    """Gain ``K`` on ``[Y, vy, psi, r, xi]`` at speed ``vx`` (python-control ``lqr``)."""
    a, b = augmented_model(params, vx)
    q, r = lqi_weights(gains)
    k, _, _ = control.lqr(a, b, q, r)
    return tuple(float(v) for v in np.asarray(k).ravel())


def lqi_command(t: float, z: Any, ic: int, m: Any, ref: Any, p: Any, y_p: float,
                slope: float, curv: float, dz: Any) -> float:
    """``delta = delta_ff - K [x; xi]`` and ``xi' = Y - y_p`` from the path's values at the
    station (scalar kernel).

    Parameters
    ----------
    t
        Time [s].
    z
        Augmented state.
    ic
        Index of ``xi`` in ``z``.
    m
        Measurement array.
    ref
        Reference array (unused).
    p
        Packed schedule (:func:`~ohmdrive.control.lqr.schedule`, 5 gains a row).
    y_p
        Path position [m].
    slope
        Path slope [-].
    curv
        ``d2y/dx2`` of the path [1/m].
    dz
        Derivative of the augmented state (``dz[ic]`` written).
    """
    e0, e1, e2, e3, feedforward = path_error_values(m, p, y_p, slope, curv)
    dz[ic] = e0
    r = scheduled_row(m[M_VX], p)
    if r < 0:
        return math.nan  # a speed off the packed table
    acc = 0.0
    acc += p[r] * e0
    acc += p[r + 1] * e1
    acc += p[r + 2] * e2
    acc += p[r + 3] * e3
    acc += p[r + 4] * z[ic]
    v: float = feedforward - acc
    return v


def lqi_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any, path: Any,
            dz: Any, work: Any) -> float:
    """LQR with integral action and curvature feedforward (module docstring; a
    :data:`~ohmdrive.control.base.ControllerLaw`).

    Parameters
    ----------
    t
        Time [s].
    z
        Augmented state.
    ic
        Index of ``xi`` in ``z``.
    m
        Measurement array.
    ref
        Reference array (unused).
    nom
        Nominal model (unused).
    p
        Packed schedule (:func:`~ohmdrive.control.lqr.schedule`).
    path
        Packed path (:func:`~ohmdrive.planning.path.path_at`).
    dz
        Derivative of the augmented state (``dz[ic]`` written).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    y_p, slope, curv = path_at(path_station(m, p), path)
    return lqi_command(t, z, ic, m, ref, p, y_p, slope, curv, dz)


class LQIController(LQRController):
    """Gain-scheduled LQR with integral action and curvature feedforward on a path.

    Parameters
    ----------
    gains
        The controller's gains (:class:`LQIGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    speeds
        The speeds [m/s] the packed gain table covers (as :class:`LQRController`).
    """

    kind = "lqi"
    state_names = ("lqi_integral",)
    law = staticmethod(lqi_law)
    command = staticmethod(lqi_command)
    gains: LQIGains

    def gain(self, vx: float) -> tuple[float, ...]:
        """The gain on ``[x; xi]`` at speed ``vx`` [m/s] (python-control; cached).

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
        return lqi_gain(self.params, self.gains, vx)


def build_lqi(ctx: ControllerContext) -> LQIController:
    """The ``lqi`` controller of a scenario.

    Parameters
    ----------
    ctx
        The scenario's controller context (vehicle, gains, path, limits).
    """
    return LQIController(ctx.gains, ctx.params, ctx.require_path("lqi"), ctx.speed_range)
