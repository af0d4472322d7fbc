"""LQR path tracking with gains from python-control's ``lqr``, rescheduled with Vx.

State error ``x = [Y - y_p, vy, psi - psi_p, r - Vx kappa]`` on the linear bicycle's lateral
states (``BicycleModel.linearize(Vx)``: about a straight path this *is* the lateral error
model of Rajamani, *Vehicle Dynamics and Control*, 2nd ed., sec. 2.5), with ``y_p``,
``psi_p = atan(y'(X))`` and ``kappa`` the path's position, heading and curvature at the
car's station. ``delta = delta_ff - K x`` with the steady-cornering feedforward
``delta_ff = (L + K_us Vx^2) kappa`` (Rajamani sec. 3.3). Weights by Bryson's rule from
acceptable excursions of 0.1 m, 0.5 m/s, 0.05 rad, 0.1 rad/s and 0.05 rad of steering.
The gain is recomputed for every 0.1 m/s of speed: python-control cannot run compiled, so
the controller packs a gain table (:func:`schedule`) with one row per 0.1 m/s over the
scenario's speeds, and the compiled law :func:`lqr_law` picks the row of ``round(Vx, 1)``
(:func:`round_tenths`, Python's rounding).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any

import control
import numpy as np

from ohmdrive.compiled import field_columns, field_values
from ohmdrive.control.base import Controller, FloatArray, evaluate_law
from ohmdrive.control.context import evaluate_path_law, packed_path_of
from ohmdrive.errors import require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.planning.path import path_at
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import M_POS, M_R, M_STATION, M_VX, M_VY, M_YAW, Measurement
from ohmdrive.vehicle.bicycle import BicycleModel


@dataclass(frozen=True)
class LQRGains:
    """Acceptable excursions for Bryson's rule (Q = diag(1/x_max^2), R = 1/delta_max^2).

    Attributes
    ----------
    max_lateral
        Acceptable lateral error [m].
    max_vy
        Acceptable lateral velocity [m/s].
    max_heading
        Acceptable heading error [rad].
    max_yaw_rate
        Acceptable yaw-rate error [rad/s].
    max_steer
        Acceptable steering angle [rad].
    """

    max_lateral: float = 0.1
    max_vy: float = 0.5
    max_heading: float = 0.05
    max_yaw_rate: float = 0.1
    max_steer: float = 0.05

    def __post_init__(self) -> None:
        require_positive(self, "max_lateral", "max_vy", "max_heading", "max_yaw_rate", "max_steer")


@lru_cache(maxsize=1024)
def lqr_gain(params: VehicleParams, gains: LQRGains, vx: float) -> tuple[float, ...]:
    """State-feedback gain ``K`` on ``[Y, vy, psi, r]`` at speed ``vx`` (python-control)."""
    sys = BicycleModel(params).linearize(vx)
    q = np.diag(np.array([gains.max_lateral, gains.max_vy, gains.max_heading,
                          gains.max_yaw_rate]) ** -2.0)
    k, _, _ = control.lqr(sys.A, sys.B, q, np.array([[gains.max_steer**-2.0]]))
    return tuple(float(v) for v in np.asarray(k).ravel())


def round_tenths(x: float) -> int:
    """``k`` with ``k / 10 == round(x, 1)`` (Python's correctly rounded ``round``: half to
    even on the exact binary value; scalar kernel).

    ``20 x = 16 x + 4 x`` exactly as ``s + e`` (both terms are exact power-of-two scalings;
    Knuth's TwoSum), so the floor of ``20 x`` and whether ``10 x`` is an exact tie are exact;
    ``np.round``'s ``rint(10 x) / 10`` is not (it rounds 12.35, i.e. 12.3499999..., up).

    Parameters
    ----------
    x
        A finite value (a speed [m/s]).
    """
    a = 16.0 * x
    b = 4.0 * x
    s = a + b
    bb = s - a
    e = (a - (s - bb)) + (b - bb)  # s + e == 20 x exactly
    n = math.floor(s)
    if n == s and e < 0.0:
        n -= 1  # floor(20 x), exact
    if n % 2 == 0:
        return n // 2  # 10 x in [n/2, n/2 + 1/2)
    j = (n - 1) // 2  # 10 x in [j + 1/2, j + 1)
    if n == s and e == 0.0 and j % 2 == 0:
        return j  # an exact tie: to even
    return j + 1


@dataclass(frozen=True)
class ScheduleHeader:
    """The leading columns of a packed gain schedule (:func:`schedule`); then ``rows`` rows
    of ``width`` gains, row ``i`` at the speed ``(first_tenth + i) / 10`` m/s.

    Attributes
    ----------
    wheelbase : float
        ``L = lf + lr`` [m] (feedforward).
    understeer_gradient : float
        ``K_us`` [rad s^2/m] (feedforward).
    first_tenth : float
        ``10 Vx`` of the first row.
    rows : float
        Number of rows.
    width : float
        Gains per row.
    """

    wheelbase: float
    understeer_gradient: float
    first_tenth: float
    rows: float
    width: float


_H = field_columns(ScheduleHeader)
C_WHEELBASE, C_KUS, C_FIRST, C_ROWS, C_WIDTH = (_H[f.name] for f in fields(ScheduleHeader))
N_HEADER = len(_H)


def tenths_covering(speeds: Iterable[float]) -> tuple[int, int]:
    """First and last ``10 round(Vx, 1)`` of a table covering ``speeds``, with one row of
    margin each side (a linearly interpolated speed may stray an ulp past a knot), never
    below 0.1 m/s.

    Parameters
    ----------
    speeds
        The speeds to cover [m/s] (at least one).
    """
    ks = [round(round(v, 1) * 10) for v in speeds]
    return max(min(ks) - 1, 1), max(ks) + 1


def schedule(params: VehicleParams, gain: Callable[[float], tuple[float, ...]],
             tenths: tuple[int, int]) -> FloatArray:
    """The packed gain schedule: :class:`ScheduleHeader` then ``gain(k / 10)`` for every
    ``k`` in ``tenths`` (inclusive).

    Parameters
    ----------
    params
        Vehicle parameters (the feedforward's ``L`` and ``K_us``).
    gain
        The gain at a speed [m/s] (python-control).
    tenths
        First and last ``k``.
    """
    lo, hi = tenths
    rows = [gain(k / 10.0) for k in range(lo, hi + 1)]
    header = ScheduleHeader(params.wheelbase, params.understeer_gradient, float(lo),
                            float(len(rows)), float(len(rows[0])))
    return np.array([*field_values(header), *(g for row in rows for g in row)], dtype=np.float64)


def scheduled_row(vx: float, p: Any) -> int:
    """Index in ``p`` of the gain row of ``round(vx, 1)`` (-1 off the table; scalar kernel).

    Parameters
    ----------
    vx
        Longitudinal speed [m/s].
    p
        Packed schedule (:func:`schedule`).
    """
    i = round_tenths(vx) - int(p[C_FIRST])
    if i < 0 or i >= int(p[C_ROWS]):
        return -1
    return N_HEADER + i * int(p[C_WIDTH])


def path_station(m: Any, p: Any) -> float:
    """Where ``lqr`` and ``lqi`` read the path: the car's station [m] (scalar kernel).

    Parameters
    ----------
    m
        Measurement array.
    p
        Packed schedule (unused).
    """
    return float(m[M_STATION])


def path_error_values(m: Any, p: Any, y_p: float, slope: float, curv: float
                      ) -> tuple[float, float, float, float, float]:
    """Error state ``[Y - y_p, vy, psi - psi_p, r - Vx kappa]`` and the curvature
    feedforward ``(L + K_us Vx^2) kappa`` from the path's ``y, y', y''`` at the car's
    station (scalar kernel, shared with ``lqi``).

    Parameters
    ----------
    m
        Measurement array.
    p
        Packed schedule (:class:`ScheduleHeader` columns).
    y_p
        Path position [m].
    slope
        Path slope ``dy/dx`` [-].
    curv
        ``d2y/dx2`` [1/m].
    """
    kappa = curv / (1.0 + slope * slope) ** 1.5
    vx = m[M_VX]
    return (m[M_POS] - y_p, m[M_VY], m[M_YAW] - math.atan(slope), m[M_R] - vx * kappa,
            (p[C_WHEELBASE] + p[C_KUS] * vx**2) * kappa)


def lqr_command(t: float, z: Any, ic: int, m: Any, ref: Any, p: Any, y_p: float,
                slope: float, curv: float, dz: Any) -> float:
    """``delta = delta_ff - K x`` from the path's values at the station (scalar kernel).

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
        Packed schedule (4 gains a row).
    y_p
        Path position [m].
    slope
        Path slope [-].
    curv
        ``d2y/dx2`` of the path [1/m].
    dz
        Derivative of the augmented state (untouched).
    """
    e0, e1, e2, e3, feedforward = path_error_values(m, p, y_p, slope, curv)
    r = scheduled_row(m[M_VX], p)
    if r < 0:
        return math.nan  # a speed off the packed table
    acc = 0.0
    acc += p[r] * e0
    acc += p[r + 1] * e1
    acc += p[r + 2] * e2
    acc += p[r + 3] * e3
    v: float = feedforward - acc
    return v


def lqr_law(t: float, z: Any, ic: int, m: Any, ref: Any, nom: Any, p: Any, path: Any,
            dz: Any, work: Any) -> float:
    """Gain-scheduled LQR with curvature feedforward (module docstring; a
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
        Packed schedule (:func:`schedule`).
    path
        Packed path (:func:`~ohmdrive.planning.path.path_at`).
    dz
        Derivative of the augmented state (untouched).
    work
        Scratch space (:attr:`~ohmdrive.control.base.Controller.work_size` floats).
    """
    y_p, slope, curv = path_at(path_station(m, p), path)
    return lqr_command(t, z, ic, m, ref, p, y_p, slope, curv, dz)


class LQRController(Controller):
    """Gain-scheduled LQR with curvature feedforward on a planned path ``y(X)``.

    Parameters
    ----------
    gains
        The controller's gains (:class:`LQRGains`).
    params
        Vehicle parameters.
    path
        The planned path to track.
    speeds
        The speeds [m/s] the packed gain table covers (its builder passes the scenario's
        speed range). A speed met outside it widens the table for :meth:`evaluate`; the
        batch runner packs the table once, and its law commands NaN off the table.
    """

    kind = "lqr"
    law = staticmethod(lqr_law)
    command = staticmethod(lqr_command)

    def __init__(self, gains: LQRGains, params: VehicleParams, path: LateralPath,
                 speeds: Iterable[float] = (10.0,)) -> None:
        self.gains, self.params, self.path = gains, params, path
        self.tenths = tenths_covering(speeds)

    def gain(self, vx: float) -> tuple[float, ...]:
        """The feedback gain at speed ``vx`` [m/s] (python-control; cached).

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
        return lqr_gain(self.params, self.gains, vx)

    def packed(self) -> FloatArray:
        """The gain schedule over :attr:`tenths` (:func:`schedule`)."""
        return schedule(self.params, self.gain, self.tenths)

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
        if math.isfinite(m.vx):
            k = round(round(m.vx, 1) * 10)
            lo, hi = self.tenths
            if not lo <= k <= hi:  # widen the table to the speed met (python-control)
                self.tenths = (max(min(lo, k - 1), 1), max(hi, k + 1))
                self.repack()
        if getattr(self.path, "packed", None) is None:
            return evaluate_path_law(self, self.path, path_station, type(self).command, t, z,
                                     m, ref)
        return evaluate_law(self, t, z, m, ref)
