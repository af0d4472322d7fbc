"""The compiled kernel of the batched simulator (Numba).

This module holds no model or controller equations of its own: it compiles the scalar leaf
kernels of the object models (``coefficient_values``, ``paper_rhs``, ``paper_drift``,
``bicycle_rhs``, ``bicycle_drift``, ``error_values``, ``ftc_law``, ``actuator_target``,
``actuator_rate``) with :func:`numba.njit` and strings them together in the RK4 stage
structure of :func:`ohmdrive.sim.simulate.simulate`. The only new leaf is
:func:`rbf_axis`, the separable evaluation of the Gaussian RBF layer on a grid of centres
(eq. 8), checked against :meth:`ohmdrive.rbf.RBFNetwork.activations` by the tests.

Numba's on-disk cache (``cache=True``) keys a compiled function by its own source file only:
an edit of a leaf kernel in another module would not invalidate it. The kernel is therefore
built as a closure over a digest of the leaf kernels' sources (Numba hashes closure
variables into the cache index), so any such edit forces a recompilation.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import math
import types
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from ohmdrive.control.base import error_values
from ohmdrive.control.ftc import ftc_law
from ohmdrive.faults import actuator_rate, actuator_target
from ohmdrive.faults.effect import actuator_affine, held_angle, on_phase, sensor_reading
from ohmdrive.reference import sine_values
from ohmdrive.sensors import CHANNELS
from ohmdrive.vehicle.base import coefficient_values
from ohmdrive.vehicle.bicycle import BicycleModel, bicycle_drift, bicycle_rhs
from ohmdrive.vehicle.paper import PaperModel, paper_drift, paper_rhs

# Structure codes (compile-time constants of the kernel).
MODEL_PAPER = 0
MODEL_BICYCLE = 1
CTRL_BACKSTEPPING = 0
CTRL_RBF_FTC = 1

# Plant state positions, read from the models' own ``state_names`` (the order their ``*_rhs``
# kernels return the derivatives in), not written here as numbers.
PAPER_Y, PAPER_VY, PAPER_PSI, PAPER_R = (
    PaperModel.state_names.index(name) for name in ("y", "vy", "psi", "r")
)
N_PAPER = len(PaperModel.state_names)
BIKE_X, BIKE_Y, BIKE_VY, BIKE_PSI, BIKE_R = (
    BicycleModel.state_names.index(name) for name in ("X", "Y", "vy", "psi", "r")
)
N_BICYCLE = len(BicycleModel.state_names)

# Columns of the per-scenario parameter matrix.
# (The faults are not parameters: each scenario's packed ActuatorEffect rows travel in a
# separate array, ohmdrive.faults.effect; fault_t is only the start of the after-fault
# metrics window.)
PARAM_NAMES: tuple[str, ...] = (
    "m", "iz", "cf", "cr", "lf", "lr", "vx", "amplitude", "omega", "fault_t",
    "k1", "k2", "r1", "r2", "r3", "theta0_ratio", "theta_min_ratio",
    "theta_max_ratio", "rbf_lower", "rbf_upper", "rbf_width", "steer_max", "rate_max",
    "bandwidth", "settle_time", "on_reference", "has_fault",
)
P_M, P_IZ, P_CF, P_CR, P_LF, P_LR, P_VX, P_AMP, P_OMEGA, P_FT = (
    PARAM_NAMES.index(n) for n in ("m", "iz", "cf", "cr", "lf", "lr", "vx", "amplitude",
                                   "omega", "fault_t"))
P_K1, P_K2, P_R1, P_R2, P_R3, P_TH0, P_THMIN, P_THMAX = (
    PARAM_NAMES.index(n) for n in ("k1", "k2", "r1", "r2", "r3", "theta0_ratio",
                                   "theta_min_ratio", "theta_max_ratio"))
P_RBF_LO, P_RBF_HI, P_RBF_W, P_SMAX, P_RMAX, P_BW, P_SETTLE, P_ONREF, P_HASFAULT = (
    PARAM_NAMES.index(n) for n in ("rbf_lower", "rbf_upper", "rbf_width", "steer_max",
                                   "rate_max", "bandwidth", "settle_time", "on_reference",
                                   "has_fault"))

# Columns of the per-scenario output matrix.
OUT_NAMES: tuple[str, ...] = (
    "rms_error", "max_error", "rms_error_after_fault", "peak_steer", "peak_steer_cmd",
    "peak_steer_rate", "theta_hat_end", "h_hat_end", "fail_time",
)
O_RMS, O_MAX, O_RMSF, O_PS, O_PSC, O_PSR, O_TH_END, O_H_END, O_FAIL_T = range(9)

# Failure bits and bounds vector.
FAIL_DIVERGED = 1
FAIL_LEFT_LANE = 2
FAIL_ESTIMATES = 4
B_ERROR, B_LANE, B_ESTIMATE = range(3)

# Leading trace columns (then the augmented state).
TRACE_NAMES: tuple[str, ...] = ("t", "y_ref", "y_ref_dot", "y_ref_ddot", "y", "y_dot",
                                "delta_cmd", "delta")
N_TRACE_FIXED = len(TRACE_NAMES)

# Below this, the anchor activation of the recurrence would lose digits: evaluate directly.
_RBF_TINY = 1e-100


def rbf_axis(x: float, lower: float, upper: float, n: int, inv_two_b2: float,
             out: np.ndarray[Any, np.dtype[np.float64]], j: int) -> None:
    """``out[j, i] = exp(-(x - c_i)^2 / (2 b^2))``, centres ``c = linspace(lower, upper, n)``.

    The 2-D RBF layer on a grid of centres (eq. 8) is separable: ``h_{ik} = g_i(x2) g_k(r)``,
    so a 7 x 7 layer needs 2 x 7 one-dimensional factors instead of 49 exponentials. The
    factors themselves follow a recurrence from the middle centre ``m``:
    ``g_{i+1} = g_i q_i`` with ``q_{i+1} = q_i K``, ``K = exp(-2 s^2 / (2 b^2))`` (and the
    mirror image downwards, whose first ratio is K over the upward one), so one axis costs
    2 exponentials whatever ``n``. Far from the grid (anchor below 1e-100) it falls back to
    direct evaluation.
    """
    if n == 1:
        d = x - 0.5 * (lower + upper)
        out[j, 0] = math.exp(-(d * d) * inv_two_b2)
        return
    step = (upper - lower) / (n - 1)
    mid = n // 2
    dm = x - (lower + mid * step)
    g_mid = math.exp(-(dm * dm) * inv_two_b2)
    if g_mid > _RBF_TINY:
        k = math.exp(-2.0 * step * step * inv_two_b2)
        out[j, mid] = g_mid
        q0 = math.exp(step * (2.0 * dm - step) * inv_two_b2)
        q = q0
        g = g_mid
        for i in range(mid + 1, n):
            g *= q
            q *= k
            out[j, i] = g
        q = k / q0  # exp(-s (2 dm + s) / (2 b^2)): the downward ratio
        g = g_mid
        for i in range(mid - 1, -1, -1):
            g *= q
            q *= k
            out[j, i] = g
    else:
        for i in range(n):
            c = upper if i == n - 1 else lower + i * step
            d = x - c
            out[j, i] = math.exp(-(d * d) * inv_two_b2)


def _leaf_digest() -> int:
    """A digest of the sources the kernel compiles (see the module docstring)."""
    h = hashlib.sha256()
    for fn in (coefficient_values, paper_rhs, paper_drift, bicycle_rhs, bicycle_drift,
               error_values, ftc_law, actuator_target, actuator_rate, sine_values, rbf_axis,
               on_phase, actuator_affine, held_angle, sensor_reading):
        h.update(inspect.getsource(fn).encode())
    h.update(repr((PaperModel.state_names, BicycleModel.state_names)).encode())  # the layout
    return int.from_bytes(h.digest()[:7], "big")


_literally: Callable[[Any], Any] = numba.literally  # type: ignore[attr-defined]
_coefficients = numba.njit(nogil=True, error_model="numpy")(coefficient_values)
_p_rhs = numba.njit(nogil=True, error_model="numpy")(paper_rhs)
_p_drift = numba.njit(nogil=True, error_model="numpy")(paper_drift)
_b_rhs = numba.njit(nogil=True, error_model="numpy")(bicycle_rhs)
_b_drift = numba.njit(nogil=True, error_model="numpy")(bicycle_drift)
_errors = numba.njit(nogil=True, error_model="numpy")(error_values)
_law = numba.njit(nogil=True, error_model="numpy")(ftc_law)
_target = numba.njit(nogil=True, error_model="numpy")(actuator_target)
_rate = numba.njit(nogil=True, error_model="numpy")(actuator_rate)
_sine = numba.njit(nogil=True, error_model="numpy")(sine_values)
_axis = numba.njit(nogil=True, error_model="numpy", inline="always")(rbf_axis)


def _jit_with(fn: Callable[..., Any], **callees: Any) -> Any:
    """Compile ``fn`` with the plain-Python functions it calls replaced by compiled ones
    (the leaf stays plain Python for :func:`ohmdrive.sim.simulate`)."""
    rebound = types.FunctionType(fn.__code__, {**fn.__globals__, **callees}, fn.__name__,
                                 fn.__defaults__, fn.__closure__)
    return numba.njit(nogil=True, error_model="numpy")(rebound)


_on_phase = numba.njit(nogil=True, error_model="numpy")(on_phase)
_affine = _jit_with(actuator_affine, on_phase=_on_phase)  # the fault rows, composed
_held = numba.njit(nogil=True, error_model="numpy")(held_angle)
_sense = _jit_with(sensor_reading, on_phase=_on_phase)  # the sensor-fault rows
CH_POS, CH_YAW, CH_R = (CHANNELS.index(c) for c in ("pos", "yaw", "yaw_rate"))


@numba.njit(cache=False, nogil=True, error_model="numpy", inline="always")
def _stage(model: int, ctrl: int, limits: bool, npts: int, sensing: bool, t: float, s: float,
          co: float,
          z: Any, dz: Any, p: Any, fr: Any, sr: Any, mem: Any, c: Any, w: Any, gx: Any,
          gy: Any, cur: int, prev: int, a_prev: float, held: float
          ) -> tuple[float, float, float, float, float, float, float, float, float]:
    """One evaluation of the augmented right-hand side (``_Dynamics.__call__``).

    ``z``/``dz``: plant, actuator, theta^, h^ (the small state). The activation factors
    of this stage go to ``gx[cur]``, ``gy[cur]``. The RBF weights of this stage are
    ``w + a_prev h_prev`` (``h_prev = gx[prev] (x) gy[prev]``, the previous stage's
    activations, ``a_prev`` its RK4 coefficient times its ``c``): never formed, since
    ``(w + a h_prev) . h = w . h + a (gx[prev] . gx[cur]) (gy[prev] . gy[cur])`` on a
    separable layer. (Arrays are passed whole with stage indices, not as row views: a
    view costs two atomic reference-count updates per call.)
    ``fr``: the scenario's packed actuator-fault rows; ``held``: the locked angle of an
    algebraic actuator (:func:`ohmdrive.faults.effect.held_angle`, updated at stage 0);
    ``sr``, ``mem``: its packed sensor-fault rows and their held readings (the controller
    reads the faulted position, yaw angle and yaw rate; the metrics the true ones).
    Returns ``(v, delta, x_d, x_d', x_d'', x1, x2, c, held)`` with ``w^' = c h``.
    """
    a22, a24, a42, a44, g1, g2 = c[0], c[1], c[2], c[3], c[4], c[5]
    vx = p[P_VX]
    amp, om = p[P_AMP], p[P_OMEGA]
    rp, rv, ra, _ = _sine(amp, om, s, co)  # SineReference.sample
    if model == MODEL_PAPER:
        pos, vy, yaw, r = z[PAPER_Y], z[PAPER_VY], z[PAPER_PSI], z[PAPER_R]
        vel = vy  # y' = vy, eq. (3)
        n_plant = N_PAPER
    else:
        pos, vy, yaw, r = z[BIKE_Y], z[BIKE_VY], z[BIKE_PSI], z[BIKE_R]
        vel = _b_rhs(vy, yaw, r, 0.0, vx, a22, a24, a42, a44, g1, g2)[BIKE_Y]  # Y'
        n_plant = N_BICYCLE
    ic = n_plant + 1 if limits else n_plant
    if sensing:  # SensorSampler.sense: the measurement path (compiled out without faults)
        first = cur == 0
        pos_s = _sense(t, pos, CH_POS, sr, mem, first)[0]
        yaw_s = _sense(t, yaw, CH_YAW, sr, mem, first)[0]
        r_s = _sense(t, r, CH_R, sr, mem, first)[0]
    else:
        pos_s, yaw_s, r_s = pos, yaw, r
    _e1, e2, nu = _errors(pos_s, vel, rp, rv, ra, p[P_K1], p[P_K2])
    c_w = 0.0
    if ctrl == CTRL_BACKSTEPPING:
        if model == MODEL_PAPER:
            f1, gain = _p_drift(vy, r_s, a22, a24), g1
        else:
            f1, gain = _b_drift(vy, yaw_s, r_s, vx, 0.0, a22, a24, g1)
        v = (nu - f1) / gain
    else:
        inv = 1.0 / (2.0 * p[P_RBF_W] ** 2)
        _axis(vel, p[P_RBF_LO], p[P_RBF_HI], npts, inv, gx, cur)  # RBF inputs [x2, r]
        _axis(r_s, p[P_RBF_LO], p[P_RBF_HI], npts, inv, gy, cur)
        wh = 0.0
        for i in range(npts):
            row = 0.0
            for k in range(npts):
                row += w[i, k] * gy[cur, k]
            wh += gx[cur, i] * row
        if a_prev != 0.0:
            sx = 0.0
            sy = 0.0
            for i in range(npts):
                sx += gx[prev, i] * gx[cur, i]
                sy += gy[prev, i] * gy[cur, i]
            wh += a_prev * sx * sy
        v, d_theta, d_h, c_w = _law(nu, e2, wh, z[ic + 1], z[ic], p[P_THMIN] * g1,
                                   p[P_THMAX] * g1, p[P_R1], p[P_R2], p[P_R3])
        dz[ic] = d_theta
        dz[ic + 1] = d_h
    fg, fo, hold = _affine(t, fr)  # Actuator.command: u = g v + o, lock-in-place
    if limits:
        delta = z[n_plant]
        dz[n_plant] = 0.0 if hold else _rate(_target(v, fg, fo, p[P_SMAX]), delta, p[P_BW],
                                             p[P_RMAX])
    else:
        delta, held = _held(_target(v, fg, fo, math.inf), hold, held, cur == 0)
    if model == MODEL_PAPER:
        d = _p_rhs(vy, r, delta, a22, a24, a42, a44, g1, g2)
        dz[PAPER_Y], dz[PAPER_VY], dz[PAPER_PSI], dz[PAPER_R] = (
            d[PAPER_Y], d[PAPER_VY], d[PAPER_PSI], d[PAPER_R]
        )
    else:
        d5 = _b_rhs(vy, yaw, r, delta, vx, a22, a24, a42, a44, g1, g2)
        dz[BIKE_X], dz[BIKE_Y], dz[BIKE_VY], dz[BIKE_PSI], dz[BIKE_R] = (
            d5[BIKE_X], d5[BIKE_Y], d5[BIKE_VY], d5[BIKE_PSI], d5[BIKE_R]
        )
    return v, delta, rp, rv, ra, pos, vel, c_w, held

@numba.njit(cache=False, nogil=True, error_model="numpy")
def _run_one(model: int, ctrl: int, limits: bool, sensing: bool, steps: int, dt: float,
            npts: int,
            p: Any, fr: Any, sr: Any, bounds: Any, slot: int, every: int, traces: Any,
            o: Any) -> int:
    """Integrate one scenario (``simulate``'s loop) with metrics computed online."""
    _literally(model)
    _literally(ctrl)
    _literally(limits)
    _literally(npts)
    _literally(sensing)
    c = np.empty(6)
    c[0], c[1], c[2], c[3], c[4], c[5] = _coefficients(p[P_M], p[P_IZ], p[P_CF], p[P_CR],
                                                      p[P_LF], p[P_LR], p[P_VX])
    n_plant = N_PAPER if model == MODEL_PAPER else N_BICYCLE
    ic = n_plant + 1 if limits else n_plant
    rbf = ctrl == CTRL_RBF_FTC
    nz = ic + 2 if rbf else ic  # small state; the weights live in w
    z = np.zeros(nz)
    zt = np.empty(nz)
    k1 = np.zeros(nz)
    k2 = np.zeros(nz)
    k3 = np.zeros(nz)
    k4 = np.zeros(nz)
    w = np.zeros((npts, npts))  # w[i, k] is state w_{i npts + k}
    gx = np.zeros((4, npts))  # activation factors of the four stages
    gy = np.zeros((4, npts))
    # ClosedLoop.initial_state with a sine reference: pos(0) = A sin 0, vel(0) = A w cos 0.
    amp, om = p[P_AMP], p[P_OMEGA]
    pos0 = amp * math.sin(om * 0.0)
    vel0 = amp * om * math.cos(om * 0.0) if p[P_ONREF] != 0.0 else 0.0
    if model == MODEL_PAPER:  # PaperModel.state_on_reference
        z[PAPER_Y], z[PAPER_VY] = pos0, vel0
    else:  # BicycleModel.state_on_reference: no sideslip, heading with Y' = vel
        z[BIKE_Y], z[BIKE_PSI] = pos0, math.asin(vel0 / p[P_VX])
    if rbf:
        z[ic] = p[P_TH0] * c[4]
    settle = p[P_SETTLE] - 1e-12
    t_fault = p[P_FT] - 1e-12
    has_fault = p[P_HASFAULT] != 0.0
    e_bound, lane, est = bounds[B_ERROR], bounds[B_LANE], bounds[B_ESTIMATE]
    se2 = 0.0
    nwin = 0
    sf = 0.0
    nf = 0
    max_e = 0.0
    ps = 0.0
    psc = 0.0
    psr = 0.0
    prev_delta = 0.0
    prev_t = 0.0
    status = 0
    fail_t = math.nan
    w_max = 0.0  # max |w_j| of the current state (all zero at t = 0)
    half = 0.5 * dt
    sixth = dt / 6.0
    held = math.nan
    mem = np.full(sr.shape[0], math.nan)  # held readings of the sensor-fault rows
    # sin and cos of omega t at the stage times: exact at t = k dt, rotated from there by
    # omega dt / 2 and omega dt (one sin/cos pair per step instead of four; the values
    # agree with a direct evaluation to rounding).
    sh, ch = math.sin(om * half), math.cos(om * half)
    sd, cd = math.sin(om * dt), math.cos(om * dt)
    for step in range(steps + 1):
        t = step * dt
        s0, c0 = math.sin(om * t), math.cos(om * t)
        v, delta, rp, rv, ra, pos, vel, cw1, held = _stage(
            model, ctrl, limits, npts, sensing, t, s0, c0, z, k1, p, fr, sr, mem, c, w, gx,
            gy, 0, 3, 0.0, held)
        e = pos - rp
        if slot >= 0 and step % every == 0:
            r_ = step // every
            traces[slot, r_, 0], traces[slot, r_, 1], traces[slot, r_, 2] = t, rp, rv
            traces[slot, r_, 3], traces[slot, r_, 4], traces[slot, r_, 5] = ra, pos, vel
            traces[slot, r_, 6], traces[slot, r_, 7] = v, delta
            for i in range(nz):
                traces[slot, r_, N_TRACE_FIXED + i] = z[i]
            for i in range(npts if rbf else 0):
                for k in range(npts):
                    traces[slot, r_, N_TRACE_FIXED + nz + i * npts + k] = w[i, k]
        if not abs(e) <= e_bound:
            status |= FAIL_DIVERGED
            if status == FAIL_DIVERGED:
                fail_t = t
            break
        if t >= settle:
            se2 += e * e
            nwin += 1
            ae = abs(e)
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
        if rbf and (status & FAIL_ESTIMATES) == 0:
            if max(abs(z[ic + 1]), w_max) > est:
                if status == 0:
                    fail_t = t
                status |= FAIL_ESTIMATES
        prev_delta, prev_t = delta, t
        if step == steps:
            break
        for i in range(nz):
            zt[i] = z[i] + half * k1[i]
        s1, c1 = s0 * ch + c0 * sh, c0 * ch - s0 * sh
        cw2 = _stage(model, ctrl, limits, npts, sensing, t + half, s1, c1, zt, k2, p, fr, sr,
                    mem, c, w, gx, gy, 1, 0, half * cw1, held)[7]
        for i in range(nz):
            zt[i] = z[i] + half * k2[i]
        cw3 = _stage(model, ctrl, limits, npts, sensing, t + half, s1, c1, zt, k3, p, fr, sr,
                    mem, c, w, gx, gy, 2, 1, half * cw2, held)[7]
        for i in range(nz):
            zt[i] = z[i] + dt * k3[i]
        s4, c4 = s0 * cd + c0 * sd, c0 * cd - s0 * sd
        cw4 = _stage(model, ctrl, limits, npts, sensing, t + dt, s4, c4, zt, k4, p, fr, sr, mem, c,
                    w, gx, gy, 3, 2, dt * cw3, held)[7]
        for i in range(nz):
            z[i] = z[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if rbf:
            w_max = 0.0  # max |w_j| of the new state, for the next sample's check
            for i in range(npts):
                a1 = cw1 * gx[0, i]
                a2 = 2.0 * cw2 * gx[1, i]
                a3 = 2.0 * cw3 * gx[2, i]
                a4 = cw4 * gx[3, i]
                for k in range(npts):
                    wik = w[i, k] + sixth * (a1 * gy[0, k] + a2 * gy[1, k] + a3 * gy[2, k]
                                             + a4 * gy[3, k])
                    w[i, k] = wik
                    w_max = max(w_max, abs(wik))
    if status & FAIL_DIVERGED:
        for i in range(O_FAIL_T):
            o[i] = math.nan
    else:
        o[O_RMS] = math.sqrt(se2 / nwin) if nwin > 0 else math.nan
        o[O_MAX] = max_e
        o[O_RMSF] = math.sqrt(sf / nf) if has_fault and nf > 0 else math.nan
        o[O_PS], o[O_PSC], o[O_PSR] = ps, psc, psr
        o[O_TH_END] = z[ic] if rbf else math.nan
        o[O_H_END] = z[ic + 1] if rbf else math.nan
    o[O_FAIL_T] = fail_t
    return status


def _build(model: int, ctrl: int, limits: bool, npts: int, sensing: bool
           ) -> Callable[..., None]:
    """The kernel of one structure: plant ``model``, controller ``ctrl``, actuator
    ``limits``, ``npts`` RBF centres per input, ``sensing``: sensor faults applied.

    A closure over these (and the leaf digest) only: they reach :func:`_run_one` as literal
    arguments (``numba.literally``), so the stage code inlined there is specialised (dead
    branches vanish, the 7-point loops unroll), and they key the cache entry; closing over
    plain integers keeps that key deterministic.
    """
    salt = _leaf_digest()

    def kernel(steps: int, dt: float, params: Any, faults: Any, sensor_faults: Any,
               bounds: Any, slots: Any, every: int, traces: Any, out: Any,
               status: Any) -> None:
        if salt + model + ctrl + limits + npts + sensing < 0:  # never: keys the cache
            return
        for i in range(params.shape[0]):
            status[i] = _run_one(model, ctrl, limits, sensing, steps, dt, npts, params[i],
                                faults[i], sensor_faults[i], bounds, slots[i], every, traces,
                                out[i])

    compiled: Callable[..., None] = numba.njit(cache=True, nogil=True,
                                                 error_model="numpy")(kernel)
    return compiled


@functools.cache
def batch_kernel(model: int, ctrl: int, limits: bool, npts: int, sensing: bool = False
                 ) -> Callable[..., None]:
    """The compiled kernel of one structure (compiled, or loaded from Numba's cache, on
    first call).

    ``kernel(steps, dt, params, faults, sensor_faults, bounds, slots, every, traces, out,
    status)`` integrates every row of ``params`` (columns :data:`PARAM_NAMES`) with the
    faults ``faults[i]`` and ``sensor_faults[i]`` (packed
    :class:`~ohmdrive.faults.effect.ActuatorEffect` and ``SensorEffect`` rows),
    writing metrics into ``out`` (:data:`OUT_NAMES`), failure bits into ``status`` and the
    decimated traces of rows with ``slots[i] >= 0`` into ``traces[slots[i]]``.
    """
    return _build(model, ctrl, limits, npts, sensing)
