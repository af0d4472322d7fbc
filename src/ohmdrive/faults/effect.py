"""What a fault does, as two primitives both runners execute: an actuator effect and a
sensor effect, packed as rows of floats, and the scalar leaf kernels that apply them.

Every fault kind (:mod:`ohmdrive.faults.registry`) compiles to one primitive row:

- :class:`ActuatorEffect`: while the fault is active (``t_on <= t < t_end``) and in its
  on-phase (``(t - t_on) mod period < duty period``), the command path becomes
  ``u = p u + (d + rate (t - t_on))`` (eq. 10 with a ramped bias), and with ``hold`` the
  road-wheel angle is locked (lock-in-place).
- :class:`SensorEffect`: while active, the reading of one channel becomes
  ``x + value + rate (t - t_on)``, or with ``hold`` the last reading before the onset;
  ``signalled`` marks the held reading as invalid (a dropout the receiver notices).

Several rows compose in file order. The leaf functions below are plain scalar Python on
float arrays: :func:`ohmdrive.sim.simulate` calls them as they are and the batch kernel
compiles the same functions with Numba (:mod:`ohmdrive.sim.compose`), so the two
runners share one definition of every fault. The column positions come from the fields
of the primitives, not from hand-written numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.compiled import field_columns, field_values

FloatArray = NDArray[np.float64]

#: [s] a sample within this of an on/off switching instant of an intermittent fault
#: counts as after it (sample times are rounded multiples of dt).
PHASE_TOLERANCE = 1e-9

#: Sensor channels a sensor fault may act on, by the signal name of the schema.
SIGNALS: dict[str, str] = {"y": "pos", "psi": "yaw", "r": "yaw_rate"}


@dataclass(frozen=True)
class ActuatorEffect:
    """One actuator-path primitive (see the module docstring); times in s, angles in rad.

    Attributes
    ----------
    t_on
        Onset [s].
    t_end
        End [s] (inf: permanent).
    p
        Effectiveness.
    d
        Bias [rad].
    rate
        Ramp rate of the bias [rad/s].
    period
        Period of the on-phase [s] (inf: always on in the window).
    duty
        On fraction of each period.
    hold
        1 to lock the road-wheel angle, 0 otherwise.
    """

    t_on: float
    t_end: float = math.inf
    p: float = 1.0
    d: float = 0.0
    rate: float = 0.0
    period: float = math.inf
    duty: float = 1.0
    hold: float = 0.0

    def row(self) -> tuple[float, ...]:
        """The packed row (columns in field order)."""
        return tuple(float(v) for v in field_values(self))


@dataclass(frozen=True)
class SensorEffect:
    """One sensor-path primitive on channel ``channel`` (an index of
    :data:`ohmdrive.sensors.CHANNELS`); ``value`` in the channel's unit, ``rate`` per s.

    Attributes
    ----------
    channel
        Index of the channel in :data:`ohmdrive.sensors.CHANNELS`.
    t_on
        Onset [s].
    t_end
        End [s] (inf: permanent).
    value
        Additive offset (the channel's unit).
    rate
        Ramp rate of the offset (the channel's unit per s).
    hold
        1 to hold the last reading before the onset, 0 otherwise.
    signalled
        1 to mark the held reading invalid (a dropout), 0 otherwise.
    """

    channel: float
    t_on: float
    t_end: float = math.inf
    value: float = 0.0
    rate: float = 0.0
    hold: float = 0.0
    signalled: float = 0.0

    def row(self) -> tuple[float, ...]:
        """The packed row (columns in field order)."""
        return tuple(float(v) for v in field_values(self))



_A = field_columns(ActuatorEffect)
N_ACTUATOR_COLUMNS = len(_A)
A_T_ON, A_T_END, A_P, A_D = _A["t_on"], _A["t_end"], _A["p"], _A["d"]
A_RATE, A_PERIOD, A_DUTY, A_HOLD = _A["rate"], _A["period"], _A["duty"], _A["hold"]
_S = field_columns(SensorEffect)
N_SENSOR_COLUMNS = len(_S)
S_CH, S_T_ON, S_T_END, S_VALUE = _S["channel"], _S["t_on"], _S["t_end"], _S["value"]
S_RATE, S_HOLD, S_SIGNALLED = _S["rate"], _S["hold"], _S["signalled"]

#: A padding row that is never active (the batch kernel packs a fixed number of rows).
INACTIVE_ACTUATOR_ROW = ActuatorEffect(t_on=math.inf).row()
INACTIVE_SENSOR_ROW = SensorEffect(channel=-1.0, t_on=math.inf).row()


def pack(rows: list[tuple[float, ...]] | tuple[tuple[float, ...], ...], n_columns: int,
         n_rows: int | None = None, pad: tuple[float, ...] | None = None) -> FloatArray:
    """Rows as a C-contiguous ``(n_rows, n_columns)`` array, padded with ``pad``.

    Parameters
    ----------
    rows
        The rows (tuples of floats).
    n_columns
        Number of columns.
    n_rows
        Number of rows of the array (None: as many as given).
    pad
        Row used to pad up to ``n_rows``.
    """
    n = len(rows) if n_rows is None else n_rows
    if n == len(rows) and all(len(r) == n_columns for r in rows):
        return np.array(rows, dtype=np.float64).reshape(n, n_columns)  # nothing to pad
    out = np.empty((n, n_columns))
    for i in range(n):
        out[i] = rows[i] if i < len(rows) else (pad if pad is not None else np.nan)
    return out


def on_phase(t: float, t_on: float, t_end: float, period: float, duty: float) -> bool:
    """Whether a fault active on ``[t_on, t_end)`` is on at ``t``: in the window and, for
    an intermittent fault, in the first ``duty`` fraction of its ``period`` (scalar kernel;
    ``period = inf``: always on in the window).

    Parameters
    ----------
    t
        Time [s].
    t_on
        Onset [s].
    t_end
        End [s].
    period
        Period [s] (inf: always on in the window).
    duty
        On fraction of each period.
    """
    if not (t >= t_on and t < t_end):
        return False
    if period == math.inf:
        return duty > 0.0
    # PHASE_TOLERANCE: t - t_on of a sample at a period's start may round just below it
    x = t - t_on + PHASE_TOLERANCE
    return x - period * math.floor(x / period) < duty * period


def actuator_affine(t: float, rows: Any) -> tuple[float, float, bool]:
    """Composed actuator effect at ``t``: ``u = g v + o`` and whether the angle is held.

    ``rows``: packed :class:`ActuatorEffect` rows, applied in order (scalar kernel). With
    no row on, ``(1, 0, False)``; one ``actuator`` fault gives ``(p, d, False)`` (eq. 10).

    Parameters
    ----------
    t
        Time [s].
    rows
        Packed :class:`ActuatorEffect` rows.
    """
    g = 1.0
    o = 0.0
    hold = False
    for i in range(rows.shape[0]):
        if on_phase(t, rows[i, A_T_ON], rows[i, A_T_END], rows[i, A_PERIOD],
                    rows[i, A_DUTY]):
            p = rows[i, A_P]
            g = p * g
            o = p * o + (rows[i, A_D] + rows[i, A_RATE] * (t - rows[i, A_T_ON]))  # eq. (10)
            if rows[i, A_HOLD] != 0.0:
                hold = True
    return g, o, hold


def held_angle(target: float, hold: bool, held: float, first: bool) -> tuple[float, float]:
    """The road-wheel angle of an algebraic actuator with lock-in-place (scalar kernel).

    ``held`` is the angle of the last sample before the lock (updated at a step's first
    stage, ``first``, while not held; NaN before any sample). Returns ``(angle, held)``.

    Parameters
    ----------
    target
        The angle the actuator would take [rad].
    hold
        Whether the angle is locked.
    held
        Angle of the last sample before the lock [rad] (NaN before any).
    first
        Whether this is the step's first stage.
    """
    if first and (not hold or held != held):
        held = target
    return (held if hold else target), held


def sensor_reading(t: float, x: float, channel: int, rows: Any, memory: Any, first: bool
                   ) -> tuple[float, bool]:
    """A channel's reading with the sensor faults of ``rows`` applied (scalar kernel).

    ``x`` is the healthy reading (with the sensor's own noise, bias and delay). An additive
    row adds ``value + rate (t - t_on)``; a hold row replaces the reading by ``memory[i]``,
    the reading of the last sample (``first`` stage of a step) before its onset (or of the
    first sample if the fault starts at once), and a ``signalled`` hold marks the result
    invalid. Returns ``(reading, valid)``.

    Parameters
    ----------
    t
        Time [s].
    x
        The healthy reading.
    channel
        Index of the channel.
    rows
        Packed :class:`SensorEffect` rows.
    memory
        Held reading of each row (updated in place).
    first
        Whether this is the step's first stage (a sample).
    """
    out = x
    valid = True
    for i in range(rows.shape[0]):
        if rows[i, S_CH] != channel:
            continue
        on = on_phase(t, rows[i, S_T_ON], rows[i, S_T_END], math.inf, 1.0)
        if rows[i, S_HOLD] != 0.0:
            if first and (not on or memory[i] != memory[i]):
                memory[i] = out
            if on:
                out = memory[i]
                if rows[i, S_SIGNALLED] != 0.0:
                    valid = False
        elif on:
            out = out + (rows[i, S_VALUE] + rows[i, S_RATE] * (t - rows[i, S_T_ON]))
    return out, valid
