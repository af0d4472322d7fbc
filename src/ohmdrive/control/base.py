"""The controller interface and the backstepping error coordinates both designs share."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ohmdrive.reference import ReferenceSample
from ohmdrive.vehicle.base import Measurement

FloatArray = NDArray[np.float64]


class Controller(ABC):
    """A lateral controller: a command from measurements and a reference, and its own states.

    A controller never sees the plant's internals or the true fault.
    """

    kind: str
    state_names: tuple[str, ...] = ()

    def initial_state(self) -> FloatArray:
        """Initial controller state (adaptive estimates)."""
        return np.zeros(len(self.state_names))

    @abstractmethod
    def evaluate(self, t: float, z: FloatArray, m: Measurement, ref: ReferenceSample | None
                 ) -> tuple[float, FloatArray]:
        """Steering command ``v`` [rad] and the time derivative of the controller state."""


_NO_STATE: FloatArray = np.zeros(0)


def no_state() -> FloatArray:
    """The (empty) state derivative of a controller without states."""
    return _NO_STATE


@dataclass(frozen=True, slots=True)
class TrackingErrors:
    """Backstepping error coordinates.

    ``e1 = x1 - x_d``, ``alpha = -k1 e1 + x_d'``, ``e2 = x2 - alpha`` and the part of the
    control law both designs share, ``nu = -k2 e2 - e1 - k1 e1' + x_d''``
    (eq. 18 with the corrected ``-e1`` term: paper-notes section 3).
    """

    e1: float
    e2: float
    nu: float


def error_values(pos: float, vel: float, ref_pos: float, ref_vel: float, ref_acc: float,
                 k1: float, k2: float) -> tuple[float, float, float]:
    """``(e1, e2, nu)`` (scalar kernel, shared with the batch runner)."""
    e1 = pos - ref_pos
    e1_dot = vel - ref_vel
    alpha = -k1 * e1 + ref_vel
    e2 = vel - alpha
    nu = -k2 * e2 - e1 - k1 * e1_dot + ref_acc  # eq. (18), corrected: -e1 term added
    return e1, e2, nu


def tracking_errors(m: Measurement, ref: ReferenceSample, k1: float, k2: float
                    ) -> TrackingErrors:
    """Error coordinates and the shared part of the control law."""
    return TrackingErrors(*error_values(m.pos, m.vel, ref.pos, ref.vel, ref.acc, k1, k2))
