"""Drivability bounds of a planned path: lateral acceleration, lateral jerk, curvature.

At a constant speed ``v`` along a path of curvature ``kappa(s)`` (``s`` the arc length), the
lateral acceleration is ``v^2 kappa`` and the lateral jerk ``d(v^2 kappa)/dt = v^3
dkappa/ds``. So the three bounds of a plan are two geometric ones:

* ``|kappa| <= min(max_lateral_accel / v^2, 1 / min_turning_radius)`` [1/m];
* ``|dkappa/ds| <= max_lateral_jerk / v^3`` [1/m^2].

For ``y(x)`` (slope ``p = y'``): ``kappa = y'' / (1 + p^2)^1.5`` and
``dkappa/ds = (y''' (1 + p^2) - 3 p y''^2) / (1 + p^2)^3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import NoPathError

FloatArray = NDArray[np.float64]

#: Peak ``|b''(s)|`` and ``|b'''(s)|`` of the unit quintic ``10 s^3 - 15 s^4 + 6 s^5``.
QUINTIC_PEAK_D2 = 10.0 / math.sqrt(3.0)
QUINTIC_PEAK_D3 = 60.0


@dataclass(frozen=True)
class DriveBounds:
    """Geometric bounds that make a path drivable at one speed.

    Parameters
    ----------
    speed
        Speed along the path [m/s] (> 0).
    max_lateral_accel
        Lateral acceleration bound [m/s^2].
    max_lateral_jerk
        Lateral jerk bound [m/s^3].
    min_turning_radius
        The vehicle's minimum turning radius [m] (0: no vehicle limit).
    """

    speed: float
    max_lateral_accel: float
    max_lateral_jerk: float
    min_turning_radius: float = 0.0

    @property
    def max_curvature(self) -> float:
        """Curvature bound [1/m]: the tighter of the lateral-acceleration and turning limits."""
        accel = self.max_lateral_accel / self.speed**2
        if self.min_turning_radius > 0.0:
            return min(accel, 1.0 / self.min_turning_radius)
        return accel

    @property
    def curvature_binding(self) -> str:
        """Name of the bound that sets :attr:`max_curvature`."""
        if self.min_turning_radius > 0.0 and \
                1.0 / self.min_turning_radius < self.max_lateral_accel / self.speed**2:
            return "vehicle.min_turning_radius"
        return "planner.max_lateral_accel"

    @property
    def max_curvature_rate(self) -> float:
        """Bound of ``|dkappa/ds|`` [1/m^2]: ``max_lateral_jerk / v^3``."""
        return self.max_lateral_jerk / self.speed**3

    def quintic_length(self, rise: float) -> float:
        """Shortest quintic blend [m] for a lateral ``rise`` [m] within both bounds.

        ``|y''| <= 10/sqrt(3) |rise| / L^2`` and ``|y'''| <= 60 |rise| / L^3`` bound the
        curvature and (to first order in the slope) its rate.

        Parameters
        ----------
        rise
            Lateral rise of the blend [m].
        """
        r = abs(rise)
        return max(math.sqrt(QUINTIC_PEAK_D2 * r / self.max_curvature),
                   float((QUINTIC_PEAK_D3 * r / self.max_curvature_rate) ** (1.0 / 3.0)))


def curvature_and_rate(
    dy: FloatArray, d2y: FloatArray, d3y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Curvature ``kappa`` [1/m] and its arc-length rate ``dkappa/ds`` [1/m^2] from ``y(x)``'s
    first three derivatives.

    Parameters
    ----------
    dy
        First derivative ``dy/dx``.
    d2y
        Second derivative [1/m].
    d3y
        Third derivative [1/m^2].
    """
    q = 1.0 + dy * dy
    kappa = d2y / q**1.5
    rate = (d3y * q - 3.0 * dy * d2y * d2y) / q**3
    return kappa, rate


@dataclass(frozen=True)
class Drivability:
    """Peak lateral acceleration and jerk of a path, and the bound they break (if any).

    Attributes
    ----------
    peak_lateral_accel
        ``max v^2 |kappa|`` [m/s^2].
    peak_lateral_jerk
        ``max v^3 |dkappa/ds|`` [m/s^3] (``inf`` where the curvature steps).
    x_accel, x_jerk
        Where the peaks are [m].
    violation
        ``None``, or ``(key, message)`` of the first violated bound.
    """

    peak_lateral_accel: float
    peak_lateral_jerk: float
    x_accel: float
    x_jerk: float
    violation: tuple[str, str] | None


#: Relative slack of the bound checks (rounding of the samples and the optimizer's tolerance).
BOUND_RTOL = 1e-6


def assess(
    x: FloatArray, kappa: FloatArray, rate: FloatArray, bounds: DriveBounds
) -> Drivability:
    """Peaks of the sampled curvature and curvature rate against ``bounds``.

    Parameters
    ----------
    x
        Sample positions [m].
    kappa, rate
        Curvature [1/m] and ``dkappa/ds`` [1/m^2] at the samples (``rate`` may be ``inf``
        where the curvature steps).
    bounds
        The bounds.

    Returns
    -------
    Drivability
        The peaks and the first violated bound (curvature first, then jerk).
    """
    v = bounds.speed
    ka = np.abs(kappa)
    ra = np.abs(rate)
    i_a = int(np.argmax(ka))
    i_j = int(np.argmax(ra))
    accel = float(ka[i_a]) * v * v
    jerk = float(ra[i_j]) * v**3
    violation: tuple[str, str] | None = None
    if ka[i_a] > bounds.max_curvature * (1.0 + BOUND_RTOL):
        key = bounds.curvature_binding
        limit = (f"max_lateral_accel = {bounds.max_lateral_accel:g} m/s^2"
                 if key == "planner.max_lateral_accel"
                 else f"min_turning_radius = {bounds.min_turning_radius:g} m")
        violation = (key, f"curvature {ka[i_a]:.4g} 1/m (lateral acceleration {accel:.3g} "
                          f"m/s^2) at x={x[i_a]:.4g} m exceeds the bound of {limit}")
    elif ra[i_j] > bounds.max_curvature_rate * (1.0 + BOUND_RTOL):
        what = (f"the curvature steps at x={x[i_j]:.4g} m (unbounded lateral jerk)"
                if math.isinf(jerk) else f"lateral jerk {jerk:.3g} m/s^3 at x={x[i_j]:.4g} m")
        violation = ("planner.max_lateral_jerk",
                     f"{what} exceeds max_lateral_jerk = {bounds.max_lateral_jerk:g} m/s^3")
    return Drivability(accel, jerk, float(x[i_a]), float(x[i_j]), violation)


def over_limit_error(drive: Drivability, smoothing: str) -> NoPathError:
    """The :class:`NoPathError` for a path that breaks a bound (one line, the binding bound
    and where; how to accept it).

    Parameters
    ----------
    drive
        The drivability figures of the path.
    smoothing
        The smoothing method that produced the path (named in the message).
    """
    if drive.violation is None:
        raise ValueError("the path meets every bound")
    key, message = drive.violation
    return NoPathError(f"no drivable path with smoothing {smoothing!r}: {message} "
                       "(set planner.allow_over_limit = true to accept it)", key=key)
