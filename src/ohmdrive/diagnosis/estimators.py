"""State estimators of the lateral dynamics for residual generation.

Both filters estimate the lateral state ``x = [Y, vy, psi, r]`` of the single-track model
(eqs. 1-2 with the global pose of :mod:`~ohmdrive.vehicle.bicycle`) from the nominal
road-wheel angle and a subset of the measured signals ``y``, ``psi``, ``r``. A filter that
does not measure ``y`` drops the ``Y`` state: nothing else depends on it, so it is
unobservable from ``psi`` and ``r`` (and the Riccati equation would have no stabilising
solution).

- :class:`LinearKalman`: the linear bicycle, discretised with zero-order hold
  (``control.c2d``) at sample time ``Td``, with the steady-state gain from
  ``scipy.linalg.solve_discrete_are`` (checked against ``control.dlqe`` in the tests),
  scheduled on the speed (one gain per 0.1 m/s).
- :class:`ExtendedKalman`: the nonlinear plant (magic-formula tyres,
  :func:`~ohmdrive.vehicle.nonlinear.nonlinear_rhs`, or the linear tyres of
  :func:`~ohmdrive.vehicle.bicycle.bicycle_rhs` and the exact ``sin``/``cos`` kinematics),
  integrated with RK4 over ``Td``, its Jacobian by central differences.

The innovation ``e_k = z_k - H x_k^-`` and its covariance ``S_k = H P_k^- H' + R`` are the
residual; ``e_k / sqrt(diag S_k)`` is zero-mean, unit-variance and white when the model and
the noise model are right.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import lru_cache

import control
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ohmdrive.params import GRAVITY, VehicleParams
from ohmdrive.vehicle.base import lateral_coefficients
from ohmdrive.vehicle.bicycle import BicycleModel, bicycle_rhs
from ohmdrive.vehicle.nonlinear import nonlinear_rhs
from ohmdrive.vehicle.tyres import TyreParams

FloatArray = NDArray[np.float64]
SIGNALS = ("y", "psi", "r")  # the measured signals, in the column order of ``z``
STATE_NAMES = ("Y", "vy", "psi", "r")
_MEASURED_STATE = {"y": "Y", "psi": "psi", "r": "r"}
SPEED_GRID = 0.1  # m/s: the linear filter's gain is scheduled on vx rounded to this


@dataclass(frozen=True)
class NoiseModel:
    """Noise of the estimators' model.

    Attributes
    ----------
    meas_std : tuple of float
        Standard deviation of the (block-averaged) ``y`` [m], ``psi`` [rad], ``r`` [rad/s]
        measurements the filter is given.
    q_vy : float
        Spectral density [m^2/s^3] of the process noise on ``vy'``: the model mismatch
        (tyres, actuator lag, road curvature) as a white lateral-acceleration error.
    q_r : float
        Spectral density [rad^2/s^3] of the process noise on ``r'``.
    """

    meas_std: tuple[float, float, float]
    q_vy: float = 0.01
    q_r: float = 5e-5

    def measurement_cov(self, signals: tuple[str, ...]) -> FloatArray:
        """``R`` of the measured ``signals``.

        Parameters
        ----------
        signals
            The measured signals, a subset of :data:`SIGNALS`.
        """
        return np.diag([self.meas_std[SIGNALS.index(s)] ** 2 for s in signals])

    def process_cov(self, states: tuple[str, ...], td: float) -> FloatArray:
        """Discrete ``Q = Qc Td`` on ``vy`` and ``r`` (first-order in ``Td``).

        Parameters
        ----------
        states
            The filter's states (:func:`filter_states`); they include ``vy`` and ``r``.
        td
            Sample time ``Td`` [s].
        """
        q = np.zeros((len(states), len(states)))
        q[states.index("vy"), states.index("vy")] = self.q_vy * td
        q[states.index("r"), states.index("r")] = self.q_r * td
        return q


def filter_states(signals: tuple[str, ...]) -> tuple[str, ...]:
    """The states a filter measuring ``signals`` estimates (``Y`` only if ``y`` is measured).

    Parameters
    ----------
    signals
        The measured signals, a subset of :data:`SIGNALS`.
    """
    return STATE_NAMES if "y" in signals else STATE_NAMES[1:]


def output_matrix(signals: tuple[str, ...]) -> FloatArray:
    """``H``: which state each measured signal reads.

    Parameters
    ----------
    signals
        The measured signals, a subset of :data:`SIGNALS`.
    """
    states = filter_states(signals)
    h = np.zeros((len(signals), len(states)))
    for i, s in enumerate(signals):
        h[i, states.index(_MEASURED_STATE[s])] = 1.0
    return h


@dataclass(frozen=True)
class FilterOutput:
    """Innovations of one filter over a run.

    Attributes
    ----------
    innovation : ndarray, shape (n, m)
        ``e_k = z_k - H x_k^-`` for the ``m`` measured signals.
    std : ndarray, shape (n, m)
        ``sqrt(diag S_k)``.
    estimate : ndarray, shape (n, len(states))
        The a posteriori state estimate ``x_k^+``.
    """

    innovation: FloatArray
    std: FloatArray
    estimate: FloatArray

    @property
    def normalised(self) -> FloatArray:
        """``e_k / sqrt(diag S_k)``."""
        return self.innovation / self.std


class LateralFilter(ABC):
    """A Kalman-type filter on the lateral state from a subset of ``y``, ``psi``, ``r``.

    Parameters
    ----------
    params
        Vehicle parameters (the nominal model).
    signals
        The measured signals this filter uses, a subset of :data:`SIGNALS`.
    noise
        Noise model.
    td
        Sample time [s].
    """

    def __init__(self, params: VehicleParams, signals: tuple[str, ...], noise: NoiseModel,
                 td: float) -> None:
        self.params = params
        self.signals = signals
        self.states = filter_states(signals)
        self.noise = noise
        self.td = td
        self.h = output_matrix(signals)
        self.r_cov = noise.measurement_cov(signals)
        self.q_cov = noise.process_cov(self.states, td)
        self._cols = [SIGNALS.index(s) for s in signals]
        self.x = np.zeros(len(self.states))  # a priori before correct, a posteriori after
        self._started = False

    def start(self, z0: FloatArray) -> None:
        """Start a run at the first measurement ``z0`` (3,) in :data:`SIGNALS` order.

        Parameters
        ----------
        z0
            First measurement: ``y`` [m], ``psi`` [rad], ``r`` [rad/s].
        """
        self.x = self.initial_state(z0)
        self._started = False

    @abstractmethod
    def correct(self, z: FloatArray, vx: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Measurement update with ``z`` (3,) in :data:`SIGNALS` order (only this filter's
        columns are read) at speed ``vx`` [m/s]: ``(innovation, sqrt(diag S), x^+)``.

        Parameters
        ----------
        z
            Measurement (3,): ``y`` [m], ``psi`` [rad], ``r`` [rad/s].
        vx
            Longitudinal speed [m/s].
        """

    @abstractmethod
    def predict(self, u: float, vx: float) -> None:
        """Time update over one sample with the input ``u`` [rad] held, at speed ``vx``.

        Parameters
        ----------
        u
            Nominal road-wheel angle [rad], held over the sample.
        vx
            Longitudinal speed [m/s].
        """

    def run(self, u: FloatArray, z: FloatArray, vx: FloatArray) -> FilterOutput:
        """Filter a run: inputs ``u`` [rad] (n,), measurements ``z`` (n, 3) in
        :data:`SIGNALS` order (only this filter's columns are read), speeds ``vx`` (n,).

        The same :meth:`correct` and :meth:`predict` steps the online monitor calls one
        sample at a time.

        Parameters
        ----------
        u
            Nominal road-wheel angle [rad] of each sample, shape (n,), held until the next.
        z
            Measurements, shape (n, 3): ``y`` [m], ``psi`` [rad], ``r`` [rad/s].
        vx
            Longitudinal speed [m/s] of each sample, shape (n,).
        """
        n, m = len(u), len(self.signals)
        innov, std = np.empty((n, m)), np.empty((n, m))
        est = np.empty((n, len(self.states)))
        self.start(z[0])
        for k in range(n):
            innov[k], std[k], est[k] = self.correct(z[k], float(vx[k]))
            self.predict(float(u[k]), float(vx[k]))
        return FilterOutput(innov, std, est)

    def initial_state(self, z0: FloatArray) -> FloatArray:
        """The first measurement ``z0`` of every measured state the filter has, also of the
        signals it leaves out (``vy`` zero).

        A filter that leaves out ``psi`` would otherwise start from ``psi = 0``: on a car
        that starts on a winding road at 0.2 rad of heading, its ``Y`` prediction is off by
        ``vx psi`` and its steady-state gain (small, since only ``vy'`` and ``r'`` have
        process noise) takes seconds to correct it (measured: ``res_no-psi_y`` RMS 17 over
        10 s on the ``sweeps/diagnosis-realistic.toml`` curves). So the left-out signal is
        decoupled from the residual for faults after the start, not for one present at it.

        Parameters
        ----------
        z0
            First measurement (3,): ``y`` [m], ``psi`` [rad], ``r`` [rad/s].
        """
        x0 = np.zeros(len(self.states))
        for signal, value in zip(SIGNALS, z0.tolist(), strict=True):
            state = _MEASURED_STATE[signal]
            if state in self.states:
                x0[self.states.index(state)] = value
        return x0


def _linear_ct(params: VehicleParams, vx: float) -> tuple[FloatArray, FloatArray]:
    sys = BicycleModel(params).linearize(vx)  # states Y, vy, psi, r
    return np.asarray(sys.A), np.asarray(sys.B)


@lru_cache(maxsize=512)
def _steady_state(params: VehicleParams, signals: tuple[str, ...], noise: NoiseModel,
                  td: float, vx: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(Ad, Bd, P, K)``: ZOH model and steady-state a priori covariance and gain."""
    a, b = _linear_ct(params, vx)
    keep = [STATE_NAMES.index(s) for s in filter_states(signals)]
    a, b = a[np.ix_(keep, keep)], b[keep]
    sysd = control.c2d(control.ss(a, b, np.eye(len(keep)), np.zeros((len(keep), 1))), td,
                       "zoh")
    ad, bd = np.asarray(sysd.A), np.asarray(sysd.B)
    h = output_matrix(signals)
    q = noise.process_cov(filter_states(signals), td)
    r = noise.measurement_cov(signals)
    p = scipy.linalg.solve_discrete_are(ad.T, h.T, q, r)  # a priori covariance
    k = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
    return ad, bd, p, k


class LinearKalman(LateralFilter):
    """Steady-state Kalman filter on the linear bicycle (gain scheduled on the speed)."""

    def __init__(self, params: VehicleParams, signals: tuple[str, ...], noise: NoiseModel,
                 td: float) -> None:
        super().__init__(params, signals, noise, td)
        empty = np.empty(0)
        self._ad = self._bd = self._gain = self._s_std = empty
        self._grid = math.nan

    def matrices(self, vx: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(Ad, Bd, P, K)`` at speed ``vx`` [m/s] (rounded to :data:`SPEED_GRID`).

        Parameters
        ----------
        vx
            Longitudinal speed [m/s]; the gain is that of the nearest grid speed, at least
            :data:`SPEED_GRID`.
        """
        vx_grid = max(SPEED_GRID, round(vx / SPEED_GRID) * SPEED_GRID)
        return _steady_state(self.params, self.signals, self.noise, self.td, vx_grid)

    def correct(self, z: FloatArray, vx: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Measurement update with the steady-state gain at the grid speed of ``vx``:
        ``(innovation, sqrt(diag S), x^+)``.

        Parameters
        ----------
        z
            Measurement (3,): ``y`` [m], ``psi`` [rad], ``r`` [rad/s]; only this filter's
            columns are read.
        vx
            Longitudinal speed [m/s].
        """
        grid = max(SPEED_GRID, round(vx / SPEED_GRID) * SPEED_GRID)
        if not self._started or grid != self._grid:
            self._ad, self._bd, p, self._gain = self.matrices(vx)
            self._s_std = np.sqrt(np.diag(self.h @ p @ self.h.T) + np.diag(self.r_cov))
            self._grid, self._started = grid, True
        e = z[self._cols] - self.h @ self.x
        self.x = self.x + self._gain @ e
        return e, self._s_std, self.x

    def predict(self, u: float, vx: float) -> None:
        """Time update with the ZOH model of the last :meth:`correct`'s grid speed.

        Parameters
        ----------
        u
            Nominal road-wheel angle [rad], held over the sample.
        vx
            Longitudinal speed [m/s] (the model is that of the last correction's speed).
        """
        self.x = self._ad @ self.x + self._bd[:, 0] * u


@dataclass(frozen=True)
class _Rhs:
    """Continuous lateral dynamics of the estimator: linear or magic-formula tyres."""

    params: VehicleParams
    tyres: TyreParams | None
    loads: tuple[float, float] = field(init=False)

    def __post_init__(self) -> None:
        load = self.params.m * GRAVITY / self.params.wheelbase
        object.__setattr__(self, "loads", (load * self.params.lr, load * self.params.lf))

    def __call__(self, x4: FloatArray, delta: float, vx: float) -> FloatArray:
        _, vy, psi, r = x4.tolist()
        p = self.params
        if self.tyres is None:
            c = lateral_coefficients(p, vx)
            d = bicycle_rhs(vy, psi, r, delta, vx, c.a22, c.a24, c.a42, c.a44, c.g1, c.g2)
        else:
            t = self.tyres
            d = nonlinear_rhs(vy, psi, r, delta, vx, p.m, p.iz, p.cf, p.cr, p.lf, p.lr,
                              self.loads[0], self.loads[1], t.mu, t.shape, t.curvature)
        return np.array(d[1:])  # (Y', vy', psi', r'): X' is not needed


class ExtendedKalman(LateralFilter):
    """Extended Kalman filter on the nonlinear plant, driven by the nominal steering angle.

    Parameters
    ----------
    tyres
        Magic-formula tyres of the plant model (None: linear tyres, exact kinematics).
    """

    def __init__(self, params: VehicleParams, signals: tuple[str, ...], noise: NoiseModel,
                 td: float, tyres: TyreParams | None) -> None:
        super().__init__(params, signals, noise, td)
        self.rhs = _Rhs(params, tyres)
        self._full = "Y" in self.states
        self.p = np.empty((0, 0))

    def step(self, x: FloatArray, u: float, vx: float) -> FloatArray:
        """One RK4 step of ``Td`` from the filter state ``x`` with input ``u`` held.

        Parameters
        ----------
        x
            Filter state: ``Y`` [m] (if ``y`` is measured), ``vy`` [m/s], ``psi`` [rad],
            ``r`` [rad/s].
        u
            Road-wheel angle [rad], held over the step.
        vx
            Longitudinal speed [m/s].
        """
        x4 = x if self._full else np.concatenate(([0.0], x))
        h = self.td
        k1 = self.rhs(x4, u, vx)
        k2 = self.rhs(x4 + 0.5 * h * k1, u, vx)
        k3 = self.rhs(x4 + 0.5 * h * k2, u, vx)
        k4 = self.rhs(x4 + h * k3, u, vx)
        out = x4 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return out if self._full else out[1:]

    def jacobian(self, x: FloatArray, u: float, vx: float) -> FloatArray:
        """``d step / dx`` by central differences.

        Parameters
        ----------
        x
            Filter state at which to differentiate: ``Y`` [m] (if ``y`` is measured),
            ``vy`` [m/s], ``psi`` [rad], ``r`` [rad/s].
        u
            Road-wheel angle [rad], held over the step.
        vx
            Longitudinal speed [m/s].
        """
        n = len(x)
        jac = np.empty((n, n))
        for i in range(n):
            eps = 1e-6 * max(1.0, abs(float(x[i])))
            dx = np.zeros(n)
            dx[i] = eps
            jac[:, i] = (self.step(x + dx, u, vx) - self.step(x - dx, u, vx)) / (2 * eps)
        return jac

    def correct(self, z: FloatArray, vx: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Measurement update with the propagated covariance (the first one starts from the
        linear filter's steady-state covariance at ``vx``): ``(innovation, sqrt(diag S),
        x^+)``.

        Parameters
        ----------
        z
            Measurement (3,): ``y`` [m], ``psi`` [rad], ``r`` [rad/s]; only this filter's
            columns are read.
        vx
            Longitudinal speed [m/s].
        """
        if not self._started:
            # start from the linear filter's steady-state covariance at the first speed
            self.p = _steady_state(self.params, self.signals, self.noise, self.td,
                                   max(SPEED_GRID, round(vx / SPEED_GRID) * SPEED_GRID))[2]
            self._started = True
        s = self.h @ self.p @ self.h.T + self.r_cov
        e = z[self._cols] - self.h @ self.x
        gain = self.p @ self.h.T @ np.linalg.inv(s)
        self.x = self.x + gain @ e
        self.p = (np.eye(len(self.x)) - gain @ self.h) @ self.p
        return e, np.sqrt(np.diag(s)), self.x

    def predict(self, u: float, vx: float) -> None:
        """Time update: :meth:`step` for the state, its :meth:`jacobian` for the covariance.

        Parameters
        ----------
        u
            Nominal road-wheel angle [rad], held over the sample.
        vx
            Longitudinal speed [m/s].
        """
        f = self.jacobian(self.x, u, vx)
        self.x = self.step(self.x, u, vx)
        self.p = f @ self.p @ f.T + self.q_cov


def block_std(std: float, block: int, floor: float) -> float:
    """Standard deviation of the mean of ``block`` white samples of ``std`` (at least ``floor``).

    Parameters
    ----------
    std
        Standard deviation of one sample, in the signal's unit (m, rad or rad/s).
    block
        Number of samples averaged, >= 1.
    floor
        Lower bound, in the same unit.
    """
    return max(std / math.sqrt(block), floor)
