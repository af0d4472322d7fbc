"""Reference signals: what the lateral position should do.

A trajectory reference gives ``x_d``, ``x_d'`` and ``x_d''`` (the backstepping design needs
all three). ``StepSteer`` is not a trajectory but an open-loop steering input.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.errors import ScenarioError
from ohmdrive.vehicle.base import Measurement


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """Desired lateral position [m], velocity [m/s], acceleration [m/s^2] and jerk [m/s^3].

    The jerk is used only by controllers that track a preview point.
    """

    pos: float
    vel: float
    acc: float
    jerk: float = 0.0


class Reference(ABC):
    """A lateral-position reference, evaluated at time ``t`` and the current measurement."""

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
        wt = self.omega * t
        return ReferenceSample(*sine_values(self.amplitude, self.omega, math.sin(wt),
                                            math.cos(wt)))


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

    def sample(self, t: float, m: Measurement) -> ReferenceSample:
        """The desired position and its first two time derivatives.

        Parameters
        ----------
        t
            Time [s].
        m
            Measurement of the vehicle (its station, speed and acceleration).
        """
        h = self.jerk_step
        y, dy, d2y = self.path.evaluate_at(m.station)
        d3y = (self.path.evaluate_at(m.station + h)[2]
               - self.path.evaluate_at(m.station - h)[2]) / (2.0 * h)
        rate = m.station_rate
        return ReferenceSample(y, dy * rate, d2y * rate * rate + dy * m.ax,
                               d3y * rate**3 + 3.0 * d2y * rate * m.ax)
