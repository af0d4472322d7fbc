"""Longitudinal speed schedule Vx(t): the scheduling parameter of the LPV model."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ohmdrive.errors import ScenarioError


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

    def at(self, t: float) -> tuple[float, float]:
        """Speed [m/s] and acceleration [m/s^2] at time ``t`` [s].

        Parameters
        ----------
        t
            Time [s].
        """
        if self.is_constant:
            return self.speeds[0], 0.0
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        if k < 0 or k >= len(self.times) - 1:
            return (self.speeds[0] if k < 0 else self.speeds[-1]), 0.0
        t0, t1 = self.times[k], self.times[k + 1]
        v0, v1 = self.speeds[k], self.speeds[k + 1]
        slope = (v1 - v0) / (t1 - t0)
        return v0 + slope * (t - t0), slope

    def distance(self, t: float) -> float:
        """Distance travelled from t = 0 to ``t`` [m] (exact for the piecewise-linear profile).

        Parameters
        ----------
        t
            Time [s].
        """
        knots = np.array([0.0, *[s for s in self.times if 0.0 < s < t], t])
        speeds = np.array([self.at(float(s))[0] for s in knots])
        return float(np.sum(0.5 * (speeds[1:] + speeds[:-1]) * np.diff(knots)))
