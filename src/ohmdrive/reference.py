"""Reference signals: what the lateral position should do.

A trajectory reference gives ``x_d``, ``x_d'`` and ``x_d''`` (the backstepping design needs
all three). ``StepSteer`` is not a trajectory but an open-loop steering input.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.compiled import field_columns
from ohmdrive.errors import ScenarioError
from ohmdrive.planning.path import path_at
from ohmdrive.vehicle.base import M_AX, M_STATION, M_STATION_RATE, Measurement

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """Desired lateral position [m], velocity [m/s], acceleration [m/s^2] and jerk [m/s^3].

    The jerk is used only by controllers that track a preview point.
    """

    pos: float
    vel: float
    acc: float
    jerk: float = 0.0


REFERENCE_LAYOUT = field_columns(ReferenceSample)
"""Positions of the :class:`ReferenceSample` fields in a reference array."""
R_POS, R_VEL, R_ACC, R_JERK = (REFERENCE_LAYOUT[f.name] for f in fields(ReferenceSample))
N_REFERENCE = len(REFERENCE_LAYOUT)


class Reference(ABC):
    """A lateral-position reference, evaluated at time ``t`` and the current measurement.

    A reference the batch runner can run also names its compiled leaf, ``leaf(t, m, p,
    path, out)`` (a measurement array ``m``, its :meth:`packed` parameters ``p``, the
    scenario's packed path, the reference array ``out``), and packs its parameters.
    """

    leaf: Callable[..., None] | None = None

    def packed(self) -> FloatArray:
        """The parameters of :attr:`leaf` (empty by default)."""
        return np.zeros(0)

    @abstractmethod
    def sample(self, t: float, m: Measurement) -> ReferenceSample:
        """The desired position and its first two time derivatives.

        Parameters
        ----------
        t
            Time [s].
        m
            Measurement of the vehicle (station and speed for a path).
        """


def sine_values(amplitude: float, omega: float, s: float, c: float
                ) -> tuple[float, float, float, float]:
    """``x_d = A sin(omega t)`` and its first three derivatives, given ``s = sin(omega t)`` and
    ``c = cos(omega t)`` (scalar kernel, shared with the batch runner).

    Parameters
    ----------
    amplitude
        Amplitude A [m].
    omega
        Angular frequency [rad/s].
    s
        ``sin(omega t)``.
    c
        ``cos(omega t)``.
    """
    a, w = amplitude, omega
    return a * s, a * w * c, -a * w * w * s, -a * w**3 * c


def sine_reference(t: float, m: Any, p: Any, path: Any, out: Any) -> None:
    """:class:`SineReference` at ``t`` into the reference array ``out`` (scalar kernel).

    Parameters
    ----------
    t
        Time [s].
    m
        Measurement array (unused).
    p
        ``[amplitude, omega]``.
    path
        Packed path (unused).
    out
        Reference array.
    """
    wt = p[1] * t
    out[R_POS], out[R_VEL], out[R_ACC], out[R_JERK] = sine_values(p[0], p[1], math.sin(wt),
                                                                  math.cos(wt))


@dataclass(frozen=True)
class SineReference(Reference):
    """``x_d = amplitude sin(omega t)`` (the paper's ``4 sin t``).

    Attributes
    ----------
    amplitude
        Amplitude [m].
    omega
        Angular frequency [rad/s].
    """

    amplitude: float
    omega: float
    leaf = staticmethod(sine_reference)

    def __post_init__(self) -> None:
        if not math.isfinite(self.amplitude):
            raise ScenarioError(f"must be finite, got {self.amplitude!r}", key="amplitude")
        if not math.isfinite(self.omega) or self.omega <= 0:
            raise ScenarioError(f"must be finite and > 0 rad/s, got {self.omega!r}", key="omega")

    def sample(self, t: float, m: Measurement) -> ReferenceSample:
        """The desired position and its first two time derivatives.

        Parameters
        ----------
        t
            Time [s].
        m
            Measurement of the vehicle (unused).
        """
        out = np.empty(N_REFERENCE)
        sine_reference(t, None, self._packed, None, out)
        return ReferenceSample(*(float(v) for v in out))

    def packed(self) -> FloatArray:
        """``[amplitude, omega]``."""
        return np.array([self.amplitude, self.omega], dtype=np.float64)

    @cached_property
    def _packed(self) -> list[float]:
        return [self.amplitude, self.omega]


@dataclass(frozen=True)
class StepSteer:
    """Open-loop road-wheel step of ``steer`` [rad] at ``t0`` [s] (ISO 7401 style).

    Through a rate-limited actuator the step becomes a ramp at the rate limit.

    Attributes
    ----------
    steer
        Road-wheel step [rad].
    t0
        Time of the step [s].
    """

    steer: float
    t0: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.steer):
            raise ScenarioError(f"must be finite, got {self.steer!r}", key="steer")
        if not math.isfinite(self.t0) or self.t0 < 0:
            raise ScenarioError(f"must be finite and >= 0 s, got {self.t0!r}", key="t0")

    def steer_at(self, t: float) -> float:
        """Commanded road-wheel angle [rad] at ``t``.

        Parameters
        ----------
        t
            Time [s].
        """
        return self.steer if t >= self.t0 else 0.0


class LateralPath(Protocol):
    """A path ``y(x)`` with analytic derivatives (e.g. :class:`ohmdrive.planning.Path`)."""

    def evaluate(self, x: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``y``, ``dy/dx`` and ``d2y/dx2`` at stations ``x`` [m].

        Parameters
        ----------
        x
            Stations [m].
        """
        ...

    def evaluate_at(self, x: float) -> tuple[float, float, float]:
        """The same at one station.

        Parameters
        ----------
        x
            Station [m].
        """
        ...


def path_chain_rule(at: tuple[float, float, float], d2y_ahead: float, d2y_behind: float,
                    h: float, rate: float, ax: float) -> tuple[float, float, float, float]:
    """The time derivatives of ``y(X(t))`` (:class:`PathReference`; scalar kernel).

    Parameters
    ----------
    at
        ``y, y', y''`` at the station.
    d2y_ahead
        ``y''`` at the station plus ``h``.
    d2y_behind
        ``y''`` at the station minus ``h``.
    h
        Step of the central difference [m].
    rate
        Station rate ``X'`` [m/s].
    ax
        Longitudinal acceleration, taken as ``X''`` [m/s^2].
    """
    y, dy, d2y = at
    d3y = (d2y_ahead - d2y_behind) / (2.0 * h)
    return (y, dy * rate, d2y * rate * rate + dy * ax,
            d3y * rate**3 + 3.0 * d2y * rate * ax)


def path_reference(t: float, m: Any, p: Any, path: Any, out: Any) -> None:
    """:class:`PathReference` on a packed path into ``out`` (scalar kernel).

    Parameters
    ----------
    t
        Time [s] (unused).
    m
        Measurement array (its station, station rate and acceleration).
    p
        ``[jerk_step]``.
    path
        Packed path (:attr:`ohmdrive.planning.Path.packed`).
    out
        Reference array.
    """
    h, x = p[0], m[M_STATION]
    out[R_POS], out[R_VEL], out[R_ACC], out[R_JERK] = path_chain_rule(
        path_at(x, path), path_at(x + h, path)[2], path_at(x - h, path)[2], h,
        m[M_STATION_RATE], m[M_AX])


@dataclass(frozen=True)
class PathReference(Reference):
    """Track a planned path ``y(X)`` at the car's station ``X`` along the road.

    ``x_d = y(X)``, ``x_d' = y'(X) X'`` and ``x_d'' = y''(X) X'^2 + y'(X) X''`` by the chain
    rule, with ``X''`` taken as the longitudinal acceleration ``ax`` (terms of order
    ``psi r y'`` neglected); the jerk is ``y'''(X) X'^3 + 3 y''(X) X' X''`` with ``y'''`` a
    central difference of the analytic ``y''`` over ``jerk_step`` [m]. In ``paper`` mode the
    station is ``X = int Vx dt`` (the paper's ``X = Vx t``); in ``bicycle`` mode it is the
    measured global ``X``.

    Attributes
    ----------
    path
        The planned path ``y(X)``.
    jerk_step
        Station step of the central difference of ``y''`` [m].
    """

    path: LateralPath
    jerk_step: float = 1e-3
    leaf = staticmethod(path_reference)

    def packed(self) -> FloatArray:
        """``[jerk_step]`` (the path itself travels as the scenario's packed path)."""
        return np.array([self.jerk_step], dtype=np.float64)

    def sample(self, t: float, m: Measurement) -> ReferenceSample:
        """The desired position and its first two time derivatives.

        Parameters
        ----------
        t
            Time [s].
        m
            Measurement of the vehicle (its station, speed and acceleration).
        """
        h, at = self.jerk_step, self.path.evaluate_at
        return ReferenceSample(*path_chain_rule(at(m.station), at(m.station + h)[2],
                                                at(m.station - h)[2], h, m.station_rate,
                                                m.ax))
