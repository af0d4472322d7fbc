"""The Stanley controller (Thrun et al., J. Field Robotics 23(9), 2006; Hoffmann et al.,
ACC 2007), the front-axle path tracker of the DARPA Grand Challenge winner.

``delta = -(psi - psi_path) - atan(k e / (k_soft + Vx))`` with ``e`` the cross-track error
of the front axle (positive to the left of the path) and ``psi_path`` the path's heading
there. Gains as in Hoffmann et al.: ``k = 2.5``, softening ``k_soft = 1 m/s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ohmdrive.control.base import Controller, FloatArray, no_state
from ohmdrive.errors import require_positive
from ohmdrive.params import VehicleParams
from ohmdrive.reference import LateralPath, ReferenceSample
from ohmdrive.vehicle.base import Measurement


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

    def __init__(self, gains: StanleyGains, params: VehicleParams, path: LateralPath) -> None:
        self.gains, self.params, self.path = gains, params, path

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
        lf = self.params.lf
        x_f = m.station + lf * math.cos(m.yaw)  # front axle
        y_f = m.pos + lf * math.sin(m.yaw)
        y_path, slope, _ = self.path.evaluate_at(x_f)
        psi_path = math.atan(slope)
        cross_track = (y_f - y_path) * math.cos(psi_path)
        heading_error = m.yaw - psi_path
        g = self.gains
        return -heading_error - math.atan(g.k * cross_track / (g.k_soft + m.vx)), no_state()
