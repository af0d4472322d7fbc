"""The batch kernel's integration loop: the template :mod:`ohmdrive.sim.compose` binds.

This module is not imported as it is: :func:`ohmdrive.sim.compose.kernel` copies it to a
cache file named by a digest of the structure and of every leaf's source, binds the
structure's compiled leaves and sizes as its globals (the names declared below), and
imports it, so that Numba's on-disk cache keys each structure's kernel by that file (an
edit of any leaf gives a new file, never a stale kernel). The loop is
:func:`ohmdrive.sim.simulate`'s, with the metrics of :mod:`ohmdrive.metrics` computed
online.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numba
import numpy as np

from ohmdrive.compiled import borrowed
from ohmdrive.reference import N_REFERENCE, R_ACC, R_POS, R_VEL
from ohmdrive.sensors import N_CHANNELS
from ohmdrive.sim.layout import (
    B_ERROR,
    B_ESTIMATE,
    B_LANE,
    FAIL_DIVERGED,
    FAIL_ESTIMATES,
    FAIL_LEFT_LANE,
    N_TRACE_FIXED,
    O_DIAG,
    O_DIAG_END,
    O_FAIL_T,
    O_H,
    O_MAX,
    O_MAXF,
    O_PS,
    O_PSC,
    O_PSR,
    O_RMS,
    O_RMSF,
    O_TH,
    P_BW,
    P_FAULT_T,
    P_HAS_FAULT,
    P_LAG,
    P_PREVIEW,
    P_RMAX,
    P_SETTLE,
    P_SMAX,
    T_CMD,
    T_DELTA,
    T_FAULT,
    T_GAIN,
    T_POS,
    T_POS_MEAS,
    T_R_MEAS,
    T_REF,
    T_REF_DDOT,
    T_REF_DOT,
    T_T,
    T_VALID,
    T_VEL,
    T_VX,
    T_YAW_MEAS,
)
from ohmdrive.vehicle.base import M_POS, M_R, M_VEL, M_YAW, N_MEASUREMENT, N_NOMINAL

if TYPE_CHECKING:  # bound by ohmdrive.sim.compose.kernel before the module runs
    measure: Any = None
    rhs: Any = None
    nominal: Any = None
    law: Any = None
    reference: Any = None
    speed_at: Any = None
    sense: Any = None
    affine: Any = None
    target: Any = None
    rate: Any = None
    hold_at: Any = None
    monitor: Any = None
    monitor_end: Any = None
    tracked: Any = None
    healthy: Any = None
    n_plant: int = 0
    n_act: int = 0
    ic: int = 0
    nz: int = 0
    sensing: bool = False
    estimates: Any = None
    i_theta: int = 0
    i_h: int = 0
    work_size: int = 0

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")
_F = TypeVar("_F", bound=Callable[..., Any])


def _uncounted(inline: str) -> Callable[[_F], _F]:
    """Numba's decorator, cached, without reference counting (``_nrt`` is not in Numba's
    type stubs)."""
    options: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy",
                               "_nrt": False, "inline": inline}
    return cast(Callable[[_F], _F], numba.njit(**options))


#: The loop and its stage allocate nothing: no reference counting (as the leaves,
#: :func:`ohmdrive.compiled.compiled`; each count is a call that spills the registers).
_loop = _uncounted("never")
_inlined = _uncounted("always")


@_inlined
def stage(t: float, z: Any, dz: Any, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
          speed: Any, act: Any, srows: Any, bias: Any, noise: Any, mem: Any, base: Any,
          delayed: bool, first: bool, held: float, m: Any, ms: Any, ref: Any, nom: Any,
          read: Any, valid: Any, work: Any, pmon: Any, smon: Any,
          cmd: float) -> tuple[float, float, float]:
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
    monitor(t, ms, cmd, z[i_theta] if i_theta >= 0 else math.nan,  # the fault monitor
            z[i_h] if i_h >= 0 else math.nan, first, pmon, smon)  # what the controller reads
    nominal(ms, pm, nom)
    v = law(t, z, ic, ms, ref, nom, pc, path, dz, work)
    g, o, hold = affine(t, act)
    if n_act > 0:
        delta = z[n_plant]
        dz[n_plant] = 0.0 if hold else rate(target(v, g, o, run[P_SMAX]), delta,
                                            run[P_BW], run[P_RMAX])
    else:
        delta, held = hold_at(target(v, g, o, math.inf), hold, held, first)
    rhs(z, delta, vx, station, pm, dz)
    return v, delta, held

@_inlined
def record(row: Any, t: float, ref: Any, m: Any, v: float, delta: float, vx: float,
           read: Any, valid: Any, base: Any, bias: Any, nk: Any, z: Any, pm: Any,
           preview: float, nom: Any) -> None:
    """One trace row (:data:`~ohmdrive.sim.layout.TRACE_NAMES`, the sensor-fault errors and
    valid flags, the augmented state) at a step's first stage; ``nom``: scratch."""
    row[T_T], row[T_REF], row[T_REF_DOT], row[T_REF_DDOT] = t, ref[R_POS], ref[R_VEL], ref[R_ACC]
    row[T_POS], row[T_VEL], row[T_CMD], row[T_DELTA], row[T_VX] = (m[M_POS], m[M_VEL], v,
                                                                    delta, vx)
    nominal(m, pm, nom)  # the true state's nominal model (control.base.tracked_gain)
    row[T_GAIN] = tracked(m, ref, nom, preview)[6]
    if sensing:  # what the sensors gave (read before a reconfiguring monitor)
        row[T_POS_MEAS], row[T_YAW_MEAS], row[T_R_MEAS] = read[0], read[2], read[3]
        for ch in range(N_CHANNELS):  # SensorSampler.fault_error and .valid
            row[T_FAULT + ch] = read[ch] - healthy(base, bias, nk, ch)
            row[T_VALID + ch] = valid[ch]
    else:
        row[T_POS_MEAS], row[T_YAW_MEAS], row[T_R_MEAS] = m[M_POS], m[M_YAW], m[M_R]
    for i in range(nz):
        row[N_TRACE_FIXED + i] = z[i]


@_njit
def run_one(steps: int, dt: float, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
            speed: Any, act: Any, srows: Any, bias: Any, noise: Any, z0: Any,
            pmon: Any, smon: Any, bounds: Any, slot: int, every: int, traces: Any,
            o: Any) -> int:
    """One scenario: ``simulate``'s loop with the metrics computed online (the scratch
    arrays allocated here, the loop in :func:`integrate`)."""
    lag = int(run[P_LAG])
    status: int = integrate(
        steps, dt, run, pm, pc, pr, path, speed, act, srows, bias, noise, pmon, smon, bounds,
        slot, every, traces, o, z0.copy(), np.empty(nz), np.zeros(nz), np.zeros(nz),
        np.zeros(nz), np.zeros(nz), np.empty(N_MEASUREMENT), np.empty(N_MEASUREMENT),
        np.empty(N_REFERENCE), np.empty(N_NOMINAL), np.empty(N_NOMINAL),
        np.empty(max(work_size, 1)), np.empty(N_CHANNELS), np.empty(N_CHANNELS),
        np.zeros(N_CHANNELS),
        np.full(srows.shape[0], math.nan), np.zeros((lag + 1, N_CHANNELS)))
    return status


@_loop
def integrate(steps: int, dt: float, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
              speed: Any, act: Any, srows: Any, bias: Any, noise: Any, pmon: Any,
              smon: Any, bounds: Any, slot: int, every: int, traces: Any, o: Any, z: Any,
              zt: Any, k1: Any, k2: Any, k3: Any, k4: Any, m: Any, ms: Any, ref: Any,
              nom: Any, nom_t: Any, work: Any, read: Any, valid: Any, base: Any, mem: Any,
              ring: Any) -> int:
    """The loop of :func:`run_one` on its scratch arrays (``z``: the initial state, then
    the state; ``ring``: the true channels of the last ``lag + 1`` steps), without
    Numba's reference counting (it allocates nothing, and the caller holds every array)."""
    lag = int(run[P_LAG])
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
    cmd = math.nan  # the previous step's command, for the monitor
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
                               valid, work, pmon, smon, cmd)
        cmd = v
        rp = ref[R_POS]
        pos = m[M_POS]
        e = pos - rp
        if slot >= 0 and step % every == 0:
            record(traces[slot, step // every], t, ref, m, v, delta, speed_at(t, speed)[0],
                   read, valid, base, bias, nk, z, pm, run[P_PREVIEW], nom_t)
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
              base, lag > 0, False, held, m, ms, ref, nom, read, valid, work, pmon,
              smon, cmd)
        for i in range(nz):
            zt[i] = z[i] + half * k2[i]
        stage(t + half, zt, k3, run, pm, pc, pr, path, speed, act, srows, bias, nk, mem,
              base, lag > 0, False, held, m, ms, ref, nom, read, valid, work, pmon,
              smon, cmd)
        for i in range(nz):
            zt[i] = z[i] + dt * k3[i]
        stage(t + dt, zt, k4, run, pm, pc, pr, path, speed, act, srows, bias, nk, mem,
              base, lag > 0, False, held, m, ms, ref, nom, read, valid, work, pmon,
              smon, cmd)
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
    monitor_end(pmon, smon, o[O_DIAG:O_DIAG_END])
    return status

@_njit
def run_group(steps: int, dt: float, run: Any, pm: Any, pc: Any, pr: Any, path: Any,
              speed: Any, act: Any, srows: Any, bias: Any, noise: Any, z0: Any,
              pmon: Any, smon: Any, bounds: Any, slots: Any, every: int, traces: Any,
              out: Any, status: Any) -> None:
    # The caller holds every array for the call: borrowed views need no reference counts.
    run, pm, pc, pr, path = borrowed(run), borrowed(pm), borrowed(pc), borrowed(pr), \
        borrowed(path)
    speed, act, srows, bias = borrowed(speed), borrowed(act), borrowed(srows), borrowed(bias)
    noise, z0, bounds, traces = borrowed(noise), borrowed(z0), borrowed(bounds), \
        borrowed(traces)
    out, pmon, smon = borrowed(out), borrowed(pmon), borrowed(smon)
    for i in range(run.shape[0]):
        status[i] = run_one(steps, dt, run[i], pm[i], pc[i], pr[i], path[i], speed[i],
                            act[i], srows[i], bias[i], noise[i], z0[i], pmon[i], smon[i],
                            bounds, slots[i], every, traces, out[i])

