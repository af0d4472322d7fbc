"""What every vehicle model shares: the linear tyre coefficients and the model interface."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any, ClassVar

import control
import numpy as np
from numpy.typing import NDArray

from ohmdrive.compiled import field_columns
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



#: Positions of the :class:`Measurement` fields in a measurement array (the compiled
#: components exchange measurements as float arrays in field order).
MEASUREMENT_LAYOUT = field_columns(Measurement)
N_MEASUREMENT = len(MEASUREMENT_LAYOUT)
M_POS, M_VEL, M_YAW, M_R, M_VY, M_STATION, M_STATION_RATE, M_VX, M_AX = (
    MEASUREMENT_LAYOUT[f.name] for f in fields(Measurement))
#: Positions in a nominal-model array: ``x2' = f1 + g1 delta``, ``r' = f2 + g2 delta``.
NOM_F1, NOM_G1, NOM_F2, NOM_G2 = range(4)
N_NOMINAL = 4


def measurement_array(m: Measurement) -> FloatArray:
    """``m`` as a float array in field order (:data:`MEASUREMENT_LAYOUT`).

    Parameters
    ----------
    m
        The measurement.
    """
    return np.array([getattr(m, name) for name in MEASUREMENT_LAYOUT])


def measurement_of(a: FloatArray) -> Measurement:
    """The :class:`Measurement` of a measurement array.

    Parameters
    ----------
    a
        A measurement array (:data:`MEASUREMENT_LAYOUT`).
    """
    return Measurement(*(float(v) for v in a[:N_MEASUREMENT]))


@dataclass(frozen=True)
class ModelLeaves:
    """A vehicle model's compiled definition: plain scalar functions on float arrays that
    :mod:`ohmdrive.sim.compose` compiles with Numba and the object model calls as they are.

    ``p`` is the model's packed parameter array (:meth:`VehicleModel.packed`), ``z`` the
    augmented state (the plant's states first, in :attr:`VehicleModel.state_names` order).

    Attributes
    ----------
    measure
        ``measure(z, vx, ax, station, p, out)``: fills the measurement array ``out``.
    rhs
        ``rhs(z, delta, vx, station, p, dz)``: writes the plant's derivatives into ``dz``.
    nominal
        ``nominal(m, p, out)``: the nominal ``(f1, g1, f2, g2)`` at measurement array ``m``
        (the model knowledge of a model-based controller).
    """

    measure: Callable[..., None]
    rhs: Callable[..., None]
    nominal: Callable[..., None]


def linear_nominal(m: Any, p: Any, out: Any) -> None:
    """Nominal yaw channel ``(f2, g2)`` of eq. (2) into ``out[2:4]`` (scalar kernel).

    Parameters
    ----------
    m
        Measurement array.
    p
        Packed parameters ``m, iz, cf, cr, lf, lr`` (first six).
    out
        Nominal array (:data:`NOM_F1` ...).
    """
    _a22, _a24, a42, a44, _g1, g2 = coefficient_values(p[0], p[1], p[2], p[3], p[4], p[5],
                                                        m[M_VX])
    out[NOM_F2] = a42 * m[M_VY] + a44 * m[M_R]
    out[NOM_G2] = g2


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
    leaves: ClassVar[ModelLeaves]

    def __init__(self, params: VehicleParams) -> None:
        self.params = params

    def packed(self) -> FloatArray:
        """The parameter array of :attr:`leaves`: ``m, iz, cf, cr, lf, lr`` (the fields of
        :class:`~ohmdrive.params.VehicleParams` the lateral model uses)."""
        p = self.params
        return np.array([p.m, p.iz, p.cf, p.cr, p.lf, p.lr], dtype=np.float64)

    def measure_array(self, x: FloatArray, vx: float, ax: float, station: float) -> FloatArray:
        """:meth:`measure` as a measurement array, from :attr:`leaves`.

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
        out = np.empty(N_MEASUREMENT)
        self.leaves.measure(x, vx, ax, station, self._packed, out)
        return out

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
        return measurement_of(self.measure_array(x, vx, ax, station))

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
        dz = np.empty(len(self.state_names))
        self.leaves.rhs(x, delta, vx, station, self._packed, dz)
        return dz

    def nominal_array(self, m: Measurement) -> FloatArray:
        """Nominal ``(f1, g1, f2, g2)`` at ``m`` (:attr:`ModelLeaves.nominal`).

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """
        out = np.empty(N_NOMINAL)
        self.leaves.nominal(measurement_array(m), self._packed, out)
        return out

    def nominal_drift(self, m: Measurement) -> tuple[float, float]:
        """Nominal ``(f1, g1)`` with ``x2' = f1 + g1 delta`` (eqs. 4 and 11) at measurement ``m``.

        This is the model knowledge of a model-based controller: fault-free parameters.

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """
        nom = self.nominal_array(m)
        return float(nom[NOM_F1]), float(nom[NOM_G1])

    def nominal_yaw_drift(self, m: Measurement) -> tuple[float, float]:
        """Nominal ``(f2, g2)`` with ``r' = f2 + g2 delta`` (eqs. 2 and 6).

        Parameters
        ----------
        m
            Measurement of the vehicle.
        """
        nom = self.nominal_array(m)
        return float(nom[NOM_F2]), float(nom[NOM_G2])

    @property
    def _packed(self) -> FloatArray:
        cached: FloatArray | None = self.__dict__.get("_packed_cache")
        if cached is None:
            cached = self.packed()
            self.__dict__["_packed_cache"] = cached
        return cached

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
    def linearize(self, vx: float) -> control.StateSpace:
        """The LTI model at constant ``vx``: a python-control ``StateSpace``, named signals.

        Parameters
        ----------
        vx
            Longitudinal speed [m/s].
        """
