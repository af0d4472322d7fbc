"""Pure pursuit (Coulter, CMU-RI-TR-92-01, 1992), a geometric path tracker.

The rear axle is steered onto a circle through a goal point on the path a lookahead
distance ahead: ``delta = atan(2 L sin(alpha) / l_d)``, with ``alpha`` the angle of the goal
point from the heading and ``l_d`` its distance from the rear axle. The lookahead grows with
speed, ``L_d = max(lookahead_min, lookahead_time * Vx)`` (Snider, CMU-RI-TR-09-08, 2009,
recommends a speed-proportional lookahead).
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

    def __init__(self, gains: PurePursuitGains, params: VehicleParams, path: LateralPath
                 ) -> None:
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
        p, g = self.params, self.gains
        x_r = m.station - p.lr * math.cos(m.yaw)  # rear axle
        y_r = m.pos - p.lr * math.sin(m.yaw)
        lookahead = max(g.lookahead_min, g.lookahead_time * m.vx)
        x_goal = x_r + lookahead
        y_goal = self.path.evaluate_at(x_goal)[0]
        alpha = math.atan2(y_goal - y_r, x_goal - x_r) - m.yaw
        l_d = math.hypot(x_goal - x_r, y_goal - y_r)
        return math.atan(2.0 * p.wheelbase * math.sin(alpha) / l_d), no_state()
