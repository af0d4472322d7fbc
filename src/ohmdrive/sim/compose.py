"""The batch kernel, composed per structure from the components' compiled leaves.

A *structure* names one leaf of each component: the vehicle model's
(:class:`~ohmdrive.vehicle.base.ModelLeaves`), the controller's law
(:data:`~ohmdrive.control.base.ControllerLaw`), the reference's, and the sizes of the state
blocks. :func:`kernel` composes them into one RK4 stage in the order of
:func:`ohmdrive.sim.simulate` (speed, measurement, reference, sensors, nominal model,
controller, actuator with its faults, plant) and compiles that stage, the integration loop
and the online metrics with Numba; everything numeric (vehicle and tyre parameters, gains,
paths, speed profiles, fault rows, sensor noise) is data, packed by
:mod:`ohmdrive.sim.batch` from the same objects ``simulate`` runs. No equation is written
here: adding a model, controller or fault kind adds its own leaf, never an edit of this
module.

The per-scenario scalars (:class:`RunParams`) and metrics (:class:`RunMetrics`) are named
by the fields of those dataclasses; their columns are derived, not numbered by hand.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numba
import numpy as np

from ohmdrive.compiled import compiled
from ohmdrive.faults import actuator_rate, actuator_target
from ohmdrive.faults.effect import actuator_affine, held_angle
from ohmdrive.reference import N_REFERENCE, R_POS, R_VEL
from ohmdrive.sensors import N_CHANNELS, sensed_channels
from ohmdrive.vehicle.base import (
    M_POS,
    M_R,
    M_VEL,
    M_YAW,
    N_MEASUREMENT,
    N_NOMINAL,
    ModelLeaves,
)
from ohmdrive.vehicle.speed import speed_values


@dataclass(frozen=True)
class RunParams:
    """Per-scenario scalars of the kernel (one column per field).

    Attributes
    ----------
    settle_time
        Start of the metrics window [s].
    fault_t
        Onset of the first fault [s] (start of the after-fault metrics).
    has_fault
        1 with a fault, else 0.
    steer_max, rate_max, bandwidth
        Actuator limits (unused without limits).
    lag
        Sensor delay in steps.
    """

    settle_time: float
    fault_t: float
    has_fault: float
    steer_max: float
    rate_max: float
    bandwidth: float
    lag: float


@dataclass(frozen=True)
class RunMetrics:
    """Per-scenario outputs of the kernel (one column per field; :mod:`ohmdrive.metrics`).

    Attributes
    ----------
    rms_error, max_error
        Over the window ``t >= settle_time`` [m].
    rms_error_after_fault, max_error_after_fault
        Over ``t >= fault_t`` [m] (NaN without a fault).
    peak_steer, peak_steer_cmd, peak_steer_rate
        Over the window [rad, rad, rad/s].
    theta_hat_end, h_hat_end
        Final adaptive estimates (NaN for a controller without them).
    fail_time
        Time of the first failure [s] (NaN if none).
    """

    rms_error: float
    max_error: float
    rms_error_after_fault: float
    max_error_after_fault: float
    peak_steer: float
    peak_steer_cmd: float
    peak_steer_rate: float
    theta_hat_end: float
    h_hat_end: float
    fail_time: float


def _columns(cls: type[Any]) -> dict[str, int]:
    return {f.name: i for i, f in enumerate(fields(cls))}


RUN_COLUMNS = _columns(RunParams)
METRIC_COLUMNS = _columns(RunMetrics)
OUT_NAMES: tuple[str, ...] = tuple(METRIC_COLUMNS)
_P = RUN_COLUMNS
_O = METRIC_COLUMNS
P_SETTLE, P_FAULT_T, P_HAS_FAULT = _P["settle_time"], _P["fault_t"], _P["has_fault"]
P_SMAX, P_RMAX, P_BW, P_LAG = _P["steer_max"], _P["rate_max"], _P["bandwidth"], _P["lag"]
O_RMS, O_MAX, O_RMSF, O_MAXF = (_O["rms_error"], _O["max_error"],
                                _O["rms_error_after_fault"], _O["max_error_after_fault"])
O_PS, O_PSC, O_PSR = _O["peak_steer"], _O["peak_steer_cmd"], _O["peak_steer_rate"]
O_TH, O_H, O_FAIL_T = _O["theta_hat_end"], _O["h_hat_end"], _O["fail_time"]

# Failure bits and the bounds vector.
FAIL_DIVERGED = 1
FAIL_LEFT_LANE = 2
FAIL_ESTIMATES = 4
B_ERROR, B_LANE, B_ESTIMATE = range(3)

#: Leading trace columns (then the augmented state).
TRACE_NAMES: tuple[str, ...] = ("t", "y_ref", "y_ref_dot", "y_ref_ddot", "y", "y_dot",
                                "delta_cmd", "delta")
N_TRACE_FIXED = len(TRACE_NAMES)


def no_reference(t: float, m: Any, p: Any, path: Any, out: Any) -> None:
    """The reference of an open-loop manoeuvre: NaN (scalar kernel).

    Parameters
    ----------
    t
        Time [s].
    m
        Measurement array.
    p
        Parameters (unused).
    path
        Packed path (unused).
    out
        Reference array.
    """
    for i in range(out.shape[0]):
        out[i] = math.nan


@dataclass(frozen=True)
class Structure:
    """What must match for scenarios to share a compiled kernel.

    Attributes
    ----------
    model
        The plant's leaves.
    law
        The controller's law.
    reference
        The reference's leaf (:func:`no_reference` for an open-loop manoeuvre).
    n_plant, n_actuator, n_controller
        Sizes of the state blocks.
    sensing
        Whether the sensors or sensor faults act (else the controller reads the truth).
    estimates
        Indices of the states the ``estimates`` failure check bounds.
    theta, h
        Indices of ``theta^`` and ``h^`` (-1: none).
    """

    model: ModelLeaves
    law: Callable[..., float]
    reference: Callable[..., None]
    n_plant: int
    n_actuator: int
    n_controller: int
    sensing: bool
    estimates: tuple[int, ...]
    theta: int
    h: int


@functools.cache
def kernel(structure: Structure) -> Callable[..., None]:
    """The compiled kernel of ``structure`` (compiled on first use in the process).

    ``kernel(steps, dt, run, pm, pc, pr, path, speed, act, srows, bias, noise, z0, bounds,
    slots, every, traces, out, status)`` integrates row ``i`` of every per-scenario array:
    :class:`RunParams` ``run``, the packed model, controller and reference parameters, path,
    speed profile, actuator-fault rows, sensor-fault rows, sensor bias and noise (``noise[i,
    k]``: step ``k``'s sample; one row when noise-free), initial state ``z0``. It writes
    :class:`RunMetrics` into ``out``, failure bits into ``status`` and the decimated traces
    of rows with ``slots[i] >= 0`` into ``traces[slots[i]]``.

    Parameters
    ----------
    structure
        The structure.
    """
    return _compose(structure)


def _compose(st: Structure) -> Callable[..., None]:
    measure = compiled(st.model.measure)
    rhs = compiled(st.model.rhs)
    nominal = compiled(st.model.nominal)
    law = compiled(st.law)
    reference = compiled(st.reference)
    speed_at = compiled(speed_values)
    sense = compiled(sensed_channels)
    affine = compiled(actuator_affine)
    target = compiled(actuator_target)
    rate = compiled(actuator_rate)
    hold_at = compiled(held_angle)
    n_plant, n_act, n_ctrl = st.n_plant, st.n_actuator, st.n_controller
    ic = n_plant + n_act
    nz = ic + n_ctrl
    sensing = st.sensing
    estimates = np.array(st.estimates, dtype=np.int64)
    i_theta, i_h = st.theta, st.h
    njit = numba.njit(nogil=True, error_model="numpy")

    @njit
    def stage(t: float, z: Any, dz: Any, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
              speed: Any, act: Any, srows: Any, bias: Any, noise: Any, mem: Any, base: Any,
              delayed: bool, first: bool, held: float, m: Any, ms: Any, ref: Any, nom: Any,
              read: Any, valid: Any) -> tuple[float, float, float]:
        """``_Dynamics.__call__`` of :mod:`ohmdrive.sim.simulate`: ``(v, delta, held)``."""
        vx, ax, station = speed_at(t, speed)
        measure(z, vx, ax, station, pm, m)
        reference(t, m, pr, path, ref)  # from the true station
        for i in range(N_MEASUREMENT):
            ms[i] = m[i]
        if sensing:
            if not delayed:
                base[0], base[1], base[2], base[3] = m[M_POS], m[M_VEL], m[M_YAW], m[M_R]
            sense(base, bias, noise, t, srows, mem, first, read, valid)
            ms[M_POS], ms[M_VEL], ms[M_YAW], ms[M_R] = read[0], read[1], read[2], read[3]
        nominal(ms, pm, nom)
        v = law(t, z, ic, ms, ref, nom, pc, path, dz)
        g, o, hold = affine(t, act)
        if n_act > 0:
            delta = z[n_plant]
            dz[n_plant] = 0.0 if hold else rate(target(v, g, o, run[P_SMAX]), delta,
                                                run[P_BW], run[P_RMAX])
        else:
            delta, held = hold_at(target(v, g, o, math.inf), hold, held, first)
        rhs(z, delta, vx, station, pm, dz)
        return v, delta, held

    @njit
    def run_one(steps: int, dt: float, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
                speed: Any, act: Any, srows: Any, bias: Any, noise: Any, z0: Any,
                bounds: Any, slot: int, every: int, traces: Any, o: Any) -> int:
        """One scenario: ``simulate``'s loop with the metrics computed online."""
        z = z0.copy()
        zt = np.empty(nz)
        k1 = np.zeros(nz)
        k2 = np.zeros(nz)
        k3 = np.zeros(nz)
        k4 = np.zeros(nz)
        m = np.empty(N_MEASUREMENT)
        ms = np.empty(N_MEASUREMENT)
        ref = np.empty(N_REFERENCE)
        nom = np.empty(N_NOMINAL)
        read = np.empty(N_CHANNELS)
        valid = np.empty(N_CHANNELS)
        base = np.zeros(N_CHANNELS)
        mem = np.full(srows.shape[0], math.nan)
        lag = int(run[P_LAG])
        ring = np.zeros((lag + 1, N_CHANNELS))  # the true channels of the last lag+1 steps
        noisy = noise.shape[0] > 1
        settle = run[P_SETTLE] - 1e-12
        t_fault = run[P_FAULT_T] - 1e-12
        has_fault = run[P_HAS_FAULT] != 0.0
        e_bound, lane, est = bounds[B_ERROR], bounds[B_LANE], bounds[B_ESTIMATE]
        se2 = 0.0
        nwin = 0
        sf = 0.0
        nf = 0
        max_e = 0.0
        max_f = 0.0
        ps = 0.0
        psc = 0.0
        psr = 0.0
        prev_delta = 0.0
        prev_t = 0.0
        status = 0
        fail_t = math.nan
        held = math.nan
        half = 0.5 * dt
        sixth = dt / 6.0
        for step in range(steps + 1):
            t = step * dt
            nk = noise[step] if noisy else noise[0]
            if sensing and lag > 0:  # SensorSampler.begin_step: the delayed reading
                vx, ax, station = speed_at(t, speed)
                measure(z, vx, ax, station, pm, m)
                row = ring[step % (lag + 1)]
                row[0], row[1], row[2], row[3] = m[M_POS], m[M_VEL], m[M_YAW], m[M_R]
                old = ring[max(step - lag, 0) % (lag + 1)]
                base[0], base[1], base[2], base[3] = old[0], old[1], old[2], old[3]
            v, delta, held = stage(t, z, k1, run, pm, pc, pr, path, speed, act, srows, bias,
                                   nk, mem, base, lag > 0, True, held, m, ms, ref, nom, read,
                                   valid)
            rp, rv = ref[R_POS], ref[R_VEL]
            pos = m[M_POS]
            e = pos - rp
            if slot >= 0 and step % every == 0:
                r_ = step // every
                traces[slot, r_, 0], traces[slot, r_, 1], traces[slot, r_, 2] = t, rp, rv
                traces[slot, r_, 3], traces[slot, r_, 4] = ref[2], pos
                traces[slot, r_, 5], traces[slot, r_, 6] = m[M_VEL], v
                traces[slot, r_, 7] = delta
                for i in range(nz):
                    traces[slot, r_, N_TRACE_FIXED + i] = z[i]
            finite = math.isfinite(v)
            for i in range(nz):
                if not math.isfinite(z[i]):
                    finite = False
            if not finite or abs(e) > e_bound:  # simulate's _diverged (NaN e: open loop)
                status |= FAIL_DIVERGED
                if status == FAIL_DIVERGED:
                    fail_t = t
                break
            ae = abs(e)
            if t >= settle:
                se2 += e * e
                nwin += 1
                max_e = max(max_e, ae)
                ps = max(ps, abs(delta))
                psc = max(psc, abs(v))
                if step > 0:
                    psr = max(psr, abs(delta - prev_delta) / (t - prev_t))
                if ae > lane and (status & FAIL_LEFT_LANE) == 0:
                    if status == 0:
                        fail_t = t
                    status |= FAIL_LEFT_LANE
            if has_fault and t >= t_fault:
                sf += e * e
                nf += 1
                max_f = max(max_f, ae)
            if (status & FAIL_ESTIMATES) == 0:
                for i in estimates:
                    if abs(z[i]) > est:
                        if status == 0:
                            fail_t = t
                        status |= FAIL_ESTIMATES
                        break
            prev_delta, prev_t = delta, t
            if step == steps:
                break
            for i in range(nz):
                zt[i] = z[i] + half * k1[i]
            stage(t + half, zt, k2, run, pm, pc, pr, path, speed, act, srows, bias, nk, mem,
                  base, lag > 0, False, held, m, ms, ref, nom, read, valid)
            for i in range(nz):
                zt[i] = z[i] + half * k2[i]
            stage(t + half, zt, k3, run, pm, pc, pr, path, speed, act, srows, bias, nk, mem,
                  base, lag > 0, False, held, m, ms, ref, nom, read, valid)
            for i in range(nz):
                zt[i] = z[i] + dt * k3[i]
            stage(t + dt, zt, k4, run, pm, pc, pr, path, speed, act, srows, bias, nk, mem,
                  base, lag > 0, False, held, m, ms, ref, nom, read, valid)
            for i in range(nz):
                z[i] = z[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        tracking = math.isfinite(se2)  # an open-loop manoeuvre has no reference: NaN errors
        if status & FAIL_DIVERGED:
            for i in range(O_FAIL_T):
                o[i] = math.nan
        else:
            o[O_RMS] = math.sqrt(se2 / nwin) if nwin > 0 and tracking else math.nan
            o[O_MAX] = max_e if nwin > 0 and tracking else math.nan
            o[O_RMSF] = math.sqrt(sf / nf) if has_fault and nf > 0 else math.nan
            o[O_MAXF] = max_f if has_fault and nf > 0 else math.nan
            o[O_PS], o[O_PSC], o[O_PSR] = ps, psc, psr
            o[O_TH] = z[i_theta] if i_theta >= 0 else math.nan
            o[O_H] = z[i_h] if i_h >= 0 else math.nan
        o[O_FAIL_T] = fail_t
        return status

    @njit
    def run_group(steps: int, dt: float, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
                  speed: Any, act: Any, srows: Any, bias: Any, noise: Any, z0: Any,
                  bounds: Any, slots: Any, every: int, traces: Any, out: Any,
                  status: Any) -> None:
        for i in range(run.shape[0]):
            status[i] = run_one(steps, dt, run[i], pm[i], pc[i], pr[i], path[i], speed[i],
                                act[i], srows[i], bias[i], noise[i], z0[i], bounds, slots[i],
                                every, traces, out[i])

    compiled_group: Callable[..., None] = run_group
    return compiled_group
