"""Longitudinal speed schedule Vx(t): the scheduling parameter of the LPV model."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import ScenarioError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SpeedProfile:
    """Piecewise-linear longitudinal speed ``Vx(t)`` [m/s], held constant outside its knots.

    Parameters
    ----------
    times : tuple of float
        Strictly increasing knot times [s]; a single knot means constant speed.
    speeds : tuple of float
        Speed at each knot [m/s], each > 0.
    """

    times: tuple[float, ...]
    speeds: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.speeds) or not self.times:
            raise ScenarioError("times and speeds must be non-empty and of equal length",
                                key="vx_profile")
        if any(not math.isfinite(v) or v <= 0 for v in self.speeds):
            raise ScenarioError("every speed must be finite and > 0 m/s", key="vx")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ScenarioError("knot times must be strictly increasing", key="vx_profile.t")

    @classmethod
    def constant(cls, vx: float) -> SpeedProfile:
        """A constant speed ``vx`` [m/s]."""
        return cls((0.0,), (float(vx),))

    @property
    def is_constant(self) -> bool:
        """True when the speed never changes."""
        return len(self.speeds) == 1 or len(set(self.speeds)) == 1

    @cached_property
    def packed(self) -> FloatArray:
        """The profile as :func:`speed_values` reads it: ``[n, t_1..t_n, v_1..v_n]`` (one
        knot when the speed is constant)."""
        times, speeds = ((0.0,), self.speeds[:1]) if self.is_constant else (self.times,
                                                                             self.speeds)
        return np.array([float(len(times)), *times, *speeds], dtype=np.float64)

    @cached_property
    def _packed_list(self) -> list[float]:
        return [float(v) for v in self.packed]

    def at(self, t: float) -> tuple[float, float]:
        """Speed [m/s] and acceleration [m/s^2] at time ``t`` [s].

        Parameters
        ----------
        t
            Time [s].
        """
        vx, ax, _ = speed_values(t, self._packed_list)
        return vx, ax

    def distance(self, t: float) -> float:
        """Distance travelled from t = 0 to ``t`` [m] (exact for the piecewise-linear profile).

        Parameters
        ----------
        t
            Time [s].
        """
        return speed_values(t, self._packed_list)[2]


def _speed_at(t: float, p: Any, n: int) -> tuple[float, float]:
    """Speed and acceleration of the packed profile ``p`` with ``n > 1`` knots at ``t``."""
    k = -1
    while k + 1 < n and p[1 + k + 1] <= t:  # searchsorted(times, t, side="right") - 1
        k += 1
    if k < 0 or k >= n - 1:
        return (p[1 + n] if k < 0 else p[2 * n]), 0.0
    t0, t1, v0, v1 = p[1 + k], p[2 + k], p[1 + n + k], p[2 + n + k]
    slope = (v1 - v0) / (t1 - t0)
    return v0 + slope * (t - t0), slope


def speed_values(t: float, p: Any) -> tuple[float, float, float]:
    """Speed [m/s], acceleration [m/s^2] and distance travelled since t = 0 [m] of the
    packed profile ``p`` (:attr:`SpeedProfile.packed`) at ``t`` (scalar kernel, shared by
    :class:`SpeedProfile` and the batch runner); the distance is exact (trapezoids between
    the knots).

    Parameters
    ----------
    t
        Time [s].
    p
        Packed profile.
    """
    n = int(p[0])
    if n == 1:
        return p[2], 0.0, p[2] * t
    vx, ax = _speed_at(t, p, n)
    dist = 0.0
    a, va = 0.0, _speed_at(0.0, p, n)[0]
    for i in range(n):
        b = p[1 + i]
        if 0.0 < b < t:
            vb = _speed_at(b, p, n)[0]
            dist += 0.5 * (vb + va) * (b - a)
            a, va = b, vb
    return vx, ax, dist + 0.5 * (vx + va) * (t - a)
