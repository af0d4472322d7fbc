"""Sensor models: Gaussian noise, bias and a constant delay on the measured channels.

Channels: ``pos`` (lateral position x1 [m]), ``vel`` (its rate x2 [m/s]), ``yaw`` [rad] and
``yaw_rate`` [rad/s]. Noise is drawn once per integration step from a seeded generator and
held over the step's RK4 stages (a sample-and-hold sensor), so runs are reproducible. The
delay is rounded to a whole number of steps; a delayed channel holds the value measured that
many steps earlier (the first value before that). Other signals (speed, body lateral velocity,
station) are taken as known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import ScenarioError
from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.faults.effect import N_SENSOR_COLUMNS, pack, sensor_reading
from ohmdrive.vehicle.base import Measurement

CHANNELS = ("pos", "vel", "yaw", "yaw_rate")
N_CHANNELS = len(CHANNELS)


@dataclass(frozen=True)
class Channel:
    """Noise on one channel: standard deviation ``std`` (>= 0) and constant ``bias``.

    Attributes
    ----------
    std
        Standard deviation of the noise (the channel's unit).
    bias
        Constant bias (the channel's unit).
    """

    std: float = 0.0
    bias: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.std) or self.std < 0:
            raise ScenarioError(f"a standard deviation must be finite and >= 0, got {self.std}",
                                key="std")
        if not math.isfinite(self.bias):
            raise ScenarioError(f"must be finite, got {self.bias}", key="bias")


@dataclass(frozen=True)
class Sensors:
    """Noise, bias and delay of the measurements a controller sees.

    Attributes
    ----------
    pos, vel, yaw, yaw_rate : Channel
        Per-channel noise and bias (units of the channel).
    delay : float
        Constant measurement delay [s], >= 0, applied to all four channels.
    seed : int
        Seed of the noise generator.
    """

    pos: Channel = field(default_factory=Channel)
    vel: Channel = field(default_factory=Channel)
    yaw: Channel = field(default_factory=Channel)
    yaw_rate: Channel = field(default_factory=Channel)
    delay: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not math.isfinite(self.delay) or self.delay < 0:
            raise ScenarioError(f"must be finite and >= 0 s, got {self.delay}", key="delay")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ScenarioError(f"must be an integer >= 0, got {self.seed!r}", key="seed")

    @property
    def ideal(self) -> bool:
        """True when the sensors add nothing (no noise, bias or delay)."""
        return self.delay == 0 and all(getattr(self, c) == Channel() for c in CHANNELS)


def healthy_reading(base: Any, bias: Any, noise: Any, ch: int) -> float:
    """Channel ``ch``'s reading before any sensor fault: ``base + bias + noise`` (scalar
    kernel, shared with the batch runner).

    Parameters
    ----------
    base
        True (or delayed) value of each channel (:data:`CHANNELS` order).
    bias
        Each channel's bias.
    noise
        Each channel's noise sample of this step.
    ch
        The channel.
    """
    return float((base[ch] + bias[ch]) + noise[ch])


def sensed_channels(base: Any, bias: Any, noise: Any, t: float, rows: Any, memory: Any,
                    first: bool, out: Any, valid: Any) -> None:
    """What the controller reads on each channel (scalar kernel, shared with the batch
    runner): ``base + bias + noise`` then the sensor faults of ``rows``
    (:func:`~ohmdrive.faults.effect.sensor_reading`).

    Parameters
    ----------
    base
        True (or delayed) value of each channel (:data:`CHANNELS` order).
    bias
        Each channel's bias.
    noise
        Each channel's noise sample of this step.
    t
        Time of the stage [s].
    rows
        Packed sensor-fault rows.
    memory
        Held readings of the rows (updated in place).
    first
        Whether this is the step's first stage (a sample).
    out
        The readings.
    valid
        1.0 where the reading is valid, 0.0 where a dropout is signalled.
    """
    for ch in range(N_CHANNELS):
        reading, ok = sensor_reading(t, healthy_reading(base, bias, noise, ch), ch, rows,
                                     memory, first)
        out[ch] = reading
        valid[ch] = 1.0 if ok else 0.0


def draw_noise(sensors: Sensors, out: NDArray[np.float64]) -> None:
    """Fill ``out`` (shape (steps + 1, 4), C-contiguous) with the noise of each step: a
    standard normal per channel from ``sensors.seed``'s generator, times the channel's
    standard deviation (what :class:`SensorSampler` and the batch runner both draw).

    Parameters
    ----------
    sensors
        The sensors.
    out
        Where to draw, one row per step (``t = 0`` included).
    """
    std = np.array([getattr(sensors, c).std for c in CHANNELS])
    np.random.default_rng(sensors.seed).standard_normal(out=out)
    out *= std


def noisy(sensors: Sensors | None) -> bool:
    """Whether the sensors add noise on some channel (a standard deviation > 0).

    Parameters
    ----------
    sensors
        The sensors (None: ideal).
    """
    return sensors is not None and any(getattr(sensors, c).std > 0 for c in CHANNELS)


def sensor_bias(sensors: Sensors | None) -> NDArray[np.float64]:
    """The constant bias of each channel (:data:`CHANNELS` order).

    Parameters
    ----------
    sensors
        The sensors (None: ideal).
    """
    sensors = sensors or Sensors()
    return np.array([getattr(sensors, c).bias for c in CHANNELS])


def sensor_lag(sensors: Sensors | None, dt: float) -> int:
    """The sensors' delay in whole steps of ``dt``.

    Parameters
    ----------
    sensors
        The sensors (None: ideal).
    dt
        Step [s].
    """
    return round((sensors or Sensors()).delay / dt)


def sensor_fault_rows(faults: tuple[SensorFaultKind, ...]) -> NDArray[np.float64]:
    """The packed :class:`~ohmdrive.faults.effect.SensorEffect` rows of ``faults``.

    Parameters
    ----------
    faults
        The sensor faults of a run.
    """
    return pack([f.effect().row() for f in faults], N_SENSOR_COLUMNS)


def faulted_channels(faults: tuple[SensorFaultKind, ...]) -> tuple[int, ...]:
    """The channels some of ``faults`` act on, sorted.

    Parameters
    ----------
    faults
        The sensor faults of a run.
    """
    return tuple(sorted({f.channel for f in faults}))


class SensorSampler:
    """Applies :class:`Sensors` and the sensor faults along one simulation of ``steps``
    steps of ``dt``.

    Sensor faults (:mod:`ohmdrive.faults`) act on what reaches the controller at time ``t``,
    after the sensor's own noise, bias and delay (:func:`ohmdrive.faults.effect.
    sensor_reading`). At each step's first stage the injected error (faulted minus healthy
    reading) and the valid flag of every channel are recorded for the trace.

    Parameters
    ----------
    sensors
        The sensors (None: ideal, no noise, bias or delay).
    steps
        Number of simulation steps.
    dt
        Step [s].
    faults
        The sensor faults of the run.
    """

    def __init__(self, sensors: Sensors | None, steps: int, dt: float,
                 faults: tuple[SensorFaultKind, ...] = ()) -> None:
        self.bias = sensor_bias(sensors)
        self.noise: NDArray[np.float64] = np.empty((steps + 1, N_CHANNELS))
        draw_noise(sensors or Sensors(), self.noise)
        self.lag = sensor_lag(sensors, dt)
        self.history = np.zeros((steps + 1, 4))
        self.k = 0
        self.rows = sensor_fault_rows(faults)
        self.memory = np.full(len(faults), np.nan)
        self.channels = faulted_channels(faults)
        self.fault_error = np.full((steps + 1, 4), np.nan)
        self.valid = np.full((steps + 1, 4), np.nan)

    def begin_step(self, k: int, true: Measurement) -> None:
        """Record the true measurement at the start of step ``k``.

        Parameters
        ----------
        k
            Index of the step.
        true
            The true measurement.
        """
        self.k = k
        self.history[k] = (true.pos, true.vel, true.yaw, true.yaw_rate)

    def sense(self, true: Measurement, t: float = 0.0, first: bool = False) -> Measurement:
        """What the controller sees at a stage (at time ``t``) of the current step;
        ``first``: the step's first stage (the sample).

        Parameters
        ----------
        true
            The true measurement at the stage.
        t
            Time of the stage [s].
        first
            Whether this is the step's first stage (the sample).
        """
        if self.lag:
            base = self.history[max(self.k - self.lag, 0)]
        else:
            base = np.array((true.pos, true.vel, true.yaw, true.yaw_rate))
        read, valid = np.empty(N_CHANNELS), np.empty(N_CHANNELS)
        sensed_channels(base, self.bias, self.noise[self.k], t, self.rows, self.memory, first,
                        read, valid)
        if first:
            for ch in self.channels:
                self.fault_error[self.k, ch] = read[ch] - healthy_reading(
                    base, self.bias, self.noise[self.k], ch)
                self.valid[self.k, ch] = valid[ch]
        pos, vel, yaw, yaw_rate = read
        return true.with_lateral(float(pos), float(vel), float(yaw), float(yaw_rate))
