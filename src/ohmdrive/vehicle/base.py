"""What every vehicle model shares: the linear tyre coefficients and the model interface."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np
from numpy.typing import NDArray

from ohmdrive.params import VehicleParams

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LateralCoefficients:
    """Coefficients of eqs. (1)-(2) at one speed.

    ``vy' = a22 vy + a24 r + g1 delta`` and ``r' = a42 vy + a44 r + g2 delta``
    (units: a22, a44 [1/s]; a24 [m/s]; a42 [1/(m s)]; g1 [m/(s^2 rad)]; g2 [1/(s^2 rad)]).

    Attributes
    ----------
    a22
        Coefficient a22 of eq. (1) [1/s].
    a24
        Coefficient a24 of eq. (1) [m/s].
    a42
        Coefficient a42 of eq. (2) [1/(m s)].
    a44
        Coefficient a44 of eq. (2) [1/s].
    g1
        Input gain g1 of eq. (1) [m/(s^2 rad)].
    g2
        Input gain g2 of eq. (2) [1/(s^2 rad)].
    """

    a22: float
    a24: float
    a42: float
    a44: float
    g1: float
    g2: float


def coefficient_values(m: float, iz: float, cf: float, cr: float, lf: float, lr: float,
                       vx: float) -> tuple[float, float, float, float, float, float]:
    """``(a22, a24, a42, a44, g1, g2)`` of eqs. (1)-(2) at speed ``vx`` [m/s].

    A plain scalar kernel (no Python objects), shared by the object models and the
    compiled batch runner: the one copy of these formulas.

    Parameters
    ----------
    m
        Mass [kg].
    iz
        Yaw moment of inertia [kg m^2].
    cf
        Front cornering stiffness [N/rad].
    cr
        Rear cornering stiffness [N/rad].
    lf
        CG to front axle [m].
    lr
        CG to rear axle [m].
    vx
        Longitudinal speed [m/s].
    """
    a22 = -(cf + cr) / (m * vx)  # eq. (1)
    a24 = -((lf * cf - lr * cr) / (m * vx) + vx)  # eq. (1)
    a42 = -(lf * cf - lr * cr) / (iz * vx)  # eq. (2)
    a44 = -(lf * lf * cf + lr * lr * cr) / (iz * vx)  # eq. (2)
    return a22, a24, a42, a44, cf / m, lf * cf / iz  # g1, g2: eqs. (1)-(2)


@lru_cache(maxsize=256)
def lateral_coefficients(p: VehicleParams, vx: float) -> LateralCoefficients:
    """Linear single-track coefficients at longitudinal speed ``vx`` [m/s] (eqs. 1-2)."""
    return LateralCoefficients(*coefficient_values(p.m, p.iz, p.cf, p.cr, p.lf, p.lr, vx))


@dataclass(frozen=True, slots=True)
class Measurement:
    """What a controller sees of the vehicle.

    Attributes
    ----------
    pos : float
        The tracked lateral position x1 [m]: ``y`` in ``paper`` mode, global ``Y`` otherwise.
    vel : float
        Its time derivative x2 [m/s].
    yaw : float
        Yaw angle psi [rad].
    yaw_rate : float
        Yaw rate r [rad/s].
    vy : float
        Body lateral velocity [m/s].
    station : float
        Longitudinal position X along the road [m].
    station_rate : float
        dX/dt [m/s].
    vx : float
        Longitudinal (body) speed [m/s].
    ax : float
        Longitudinal acceleration dVx/dt [m/s^2].
    """

    pos: float
    vel: float
    yaw: float
    yaw_rate: float
    vy: float
    station: float
    station_rate: float
    vx: float
    ax: float

    def with_lateral(self, pos: float, vel: float, yaw: float, yaw_rate: float
                     ) -> Measurement:
        """A copy with the lateral channels replaced (sensors, preview point).

        Parameters
        ----------
        pos
            Lateral position [m].
        vel
            Lateral rate [m/s].
        yaw
            Heading [rad].
        yaw_rate
            Yaw rate [rad/s].
        """
        return Measurement(pos, vel, yaw, yaw_rate, self.vy, self.station, self.station_rate,
                           self.vx, self.ax)


class VehicleModel(ABC):
    """Interface of a lateral vehicle model with named states.

    A model integrates its own state vector; outside this class states are addressed by name
    (:attr:`state_names`, :meth:`index`).

    Parameters
    ----------
    params
        Vehicle parameters.
    """

    name: str
    state_names: tuple[str, ...]

    def __init__(self, params: VehicleParams) -> None:
        self.params = params

    def index(self, state: str) -> int:
        """Position of ``state`` in the state vector.

        Parameters
        ----------
        state
            Name of the state (one of :attr:`state_names`).
        """
        return self.state_names.index(state)

    def initial_state(self) -> FloatArray:
        """The state at rest on the road's reference line (all zeros)."""
        return np.zeros(len(self.state_names))

    @abstractmethod
    def state_on_reference(self, pos: float, vel: float, vx: float) -> FloatArray:
        """A state with lateral position ``pos`` [m] and rate ``vel`` [m/s], yaw rate zero.

        Parameters
        ----------
        pos
            Lateral position [m].
        vel
            Lateral rate [m/s].
        vx
            Longitudinal speed [m/s].
        """

    @abstractmethod
    def derivatives(self, x: FloatArray, delta: float, vx: float, station: float) -> FloatArray:
        """Time derivative of the state for road-wheel angle ``delta`` [rad] at speed ``vx``.

        ``station`` is the distance travelled [m], used by models without a global X state.

        Parameters
        ----------
        x
            State vector.
        delta
            Road-wheel angle [rad].
        vx
            Longitudinal speed [m/s].
        station
            Distance travelled [m] (used by models without a global X state).
        """

    @abstractmethod
    def measure(self, x: FloatArray, vx: float, ax: float, station: float) -> Measurement:
        """The measurement a controller sees at speed ``vx`` and acceleration ``ax``.

        Parameters
        ----------
        x
            State vector.
        vx
            Longitudinal speed [m/s].
        ax
            Longitudinal acceleration [m/s^2].
        station
            Distance travelled [m].
        """

    @abstractmethod
    def nominal_drift(self, m: Measurement) -> tuple[float, float]:
        """Nominal ``(f1, g1)`` with ``x2' = f1 + g1 delta`` (eqs. 4 and 11) at measurement ``m``.

        This is the model knowledge of a model-based controller: fault-free parameters.

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """

    def nominal_yaw_drift(self, m: Measurement) -> tuple[float, float]:
        """Nominal ``(f2, g2)`` with ``r' = f2 + g2 delta`` (eqs. 2 and 6).

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """
        c = lateral_coefficients(self.params, m.vx)
        return c.a42 * m.vy + c.a44 * m.yaw_rate, c.g2

    @abstractmethod
    def linearize(self, vx: float) -> control.StateSpace:
        """The LTI model at constant ``vx``: a python-control ``StateSpace``, named signals.

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
