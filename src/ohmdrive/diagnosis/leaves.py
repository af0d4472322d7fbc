"""The fault monitor's per-sample computation as compiled leaves (issue 13, issue 11).

One definition, run compiled by both runners: the object
:class:`~ohmdrive.diagnosis.online.OnlineMonitor` of :func:`ohmdrive.sim.simulate` calls
:func:`monitor_step` once per step, and the batch kernel composes :func:`monitor_stage`
into its RK4 stage (:mod:`ohmdrive.sim.compose`). The functions are plain scalar Python on
the packed parameters ``p`` and state ``s`` of :mod:`ohmdrive.diagnosis.packing`:

1. the nominal actuator turns the previous step's command into the nominal angle;
2. each block of ``sample_time`` (due ``lag`` steps after its last state) is averaged;
3. the filters of the residual bank correct and predict, their innovations normalised by
   ``sqrt(diag S)`` (zero in the warm-up): the steady-state Kalman filters (``kf``) or the
   extended ones on the plant's tyre model (``ekf``: :func:`ekf_correct`,
   :func:`ekf_predict`, the offline
   :class:`~ohmdrive.diagnosis.estimators.ExtendedKalman`'s steps);
4. each channel's CUSUM (B&N 1993 eq. 2.2.11) or windowed GLR (eq. 2.4.40) is updated for
   every detector configuration, with the stuck test's chi-square statistic and, with the
   adaptive controller, the windowed test of the steering offset ``h^ / theta^`` its
   adaptive law compensates (:func:`~ohmdrive.diagnosis.monitor.adaptive_alarms`);
5. configuration 0 decides online (detection, isolation signature, the virtual sensor of
   the reconfiguration); every configuration's report (false alarms before the onset, the
   first alarm at or after it, the isolation signature of the window after it) counts the
   blocks of the run's whole blocks (:func:`~ohmdrive.diagnosis.monitor.block_count`).

The results equal the offline :func:`~ohmdrive.diagnosis.monitor.diagnose` on the trace
(``tests/diagnosis/test_online.py``, ``tests/diagnosis/test_batch_diagnosis.py``).
"""

from __future__ import annotations

import math
from typing import Any

from ohmdrive.diagnosis.estimators import SPEED_GRID
from ohmdrive.diagnosis.monitor import nominal_angle_step
from ohmdrive.diagnosis.packing import (
    B_ADAPT,
    B_STUCK,
    C_H,
    C_HA,
    C_METHOD,
    C_Q,
    C_STRIDE,
    E_Q,
    E_R,
    E_STRIDE,
    F_ADAPT,
    G_CHAN,
    G_COLS,
    G_HIDX,
    G_M,
    G_NS,
    G_STATES,
    G_STRIDE,
    H_ADAPT,
    H_ANCHOR,
    H_ASCALE,
    H_AWIN,
    H_BLOCK,
    H_BW,
    H_DT,
    H_EKF,
    H_GMIN,
    H_HALF,
    H_HIST,
    H_ISO,
    H_LAG,
    H_LIMITS,
    H_NCFG,
    H_NGRID,
    H_NRING,
    H_NU,
    H_OCFG,
    H_OEKF,
    H_OGRP,
    H_OKF,
    H_OLAB,
    H_ONSET,
    H_RECONF,
    H_RMAX,
    H_SADAPT,
    H_SANG,
    H_SBLK,
    H_SCOV,
    H_SDET,
    H_SGRID,
    H_SHELD,
    H_SHIST,
    H_SMAX,
    H_SPEND,
    H_SRAW,
    H_SREP,
    H_STD,
    H_SVX,
    H_SX,
    H_TD,
    H_TESTED,
    H_TYRES,
    H_VEH,
    H_WARMUP,
    H_WINDOW,
    K_AD,
    K_BD,
    K_GAIN,
    K_P,
    K_SSTD,
    K_STRIDE,
    N_GROUPS,
    N_ISOLATION,
    N_RESIDUALS,
    N_SIGNALS,
    O_BITS,
    O_OFFSET,
    O_RES,
    O_STAT,
    O_TIME,
    PENDING,
    R_FALSE,
    R_FIRED,
    R_STRIDE,
    R_STUCK,
    R_TDET,
    S_ANCDR,
    S_ANCY,
    S_ANGLE,
    S_BLOCKS,
    S_COMMITTED,
    S_DECIDED,
    S_DETB,
    S_FIRED,
    S_LABEL,
    S_NOK,
    S_NPEND,
    S_PPSI,
    S_PVY,
    S_STEP,
    S_STOPPED,
    S_STUCK,
    S_TDET,
    S_VALUE,
    S_VIRTUAL,
    S_YDR,
)
from ohmdrive.vehicle.base import M_POS, M_R, M_VX, M_YAW, N_MEASUREMENT, coefficient_values
from ohmdrive.vehicle.bicycle import bicycle_rhs
from ohmdrive.vehicle.nonlinear import nonlinear_rhs

_Y, _VY, _PSI, _R = 0, 1, 2, 3  # STATE_NAMES positions in a group's state table
_TOL = 1e-12  # s: the time comparisons of the offline monitor


def pairwise_sum(a: Any, start: int, n: int) -> float:
    """``sum(a[start:start + n])`` in NumPy's order for a short contiguous vector (eight
    partial sums when ``n >= 8``), so the block means are NumPy's to the last bit.

    Parameters
    ----------
    a
        Float array.
    start, n
        First index and number of values (``n < 128``).
    """
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[start + i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - n % 8:
        r0 += a[start + i]
        r1 += a[start + i + 1]
        r2 += a[start + i + 2]
        r3 += a[start + i + 3]
        r4 += a[start + i + 4]
        r5 += a[start + i + 5]
        r6 += a[start + i + 6]
        r7 += a[start + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return float(res)


def cusum_update(d: Any, x: float, nu: float, h: float) -> bool:
    """Two-sided CUSUM with restart (B&N 1993 eq. 2.2.11, ``s = nu x - nu^2 / 2``) on the
    detector state ``d = [g+, g-]``: whether sample ``x`` alarms.

    Parameters
    ----------
    d
        Detector state (updated in place).
    x
        Normalised residual.
    nu, h
        Design change and threshold.
    """
    half = 0.5 * nu * nu
    d[0] = max(0.0, d[0] + nu * x - half)
    d[1] = max(0.0, d[1] - nu * x - half)
    if max(d[0], d[1]) > h:
        d[0] = 0.0
        d[1] = 0.0
        return True
    return False


def glr_update(d: Any, x: float, window: int, h: float) -> bool:
    """Windowed GLR with restart (B&N 1993 eq. 2.4.40): ``max_j (sum_{i=j}^k x_i)^2 /
    (2 (k - j + 1))`` over the last ``window`` samples since the restart, on the detector
    state ``d = [count, head, ring of window samples]``: whether sample ``x`` alarms.

    Parameters
    ----------
    d
        Detector state (updated in place).
    x
        Normalised residual.
    window, h
        Window [samples] and threshold.
    """
    head = int(d[1])
    d[2 + head] = x
    head = (head + 1) % window
    d[1] = head
    n = min(int(d[0]) + 1, window)
    d[0] = n
    total = 0.0
    g = 0.0
    for length in range(1, n + 1):
        total += d[2 + (head - length) % window]
        g = max(g, total * total / (2.0 * length))
    if g > h:
        d[0] = 0.0
        return True
    return False


def kf_start(p: Any, s: Any, g: int, z: Any) -> None:
    """Start group ``g``'s filter at the first block mean ``z`` (``y, psi, r``): every
    measured state it has from ``z``, ``vy`` zero
    (:meth:`~ohmdrive.diagnosis.estimators.LateralFilter.initial_state`).

    Parameters
    ----------
    p, s
        Packed parameters and state.
    g
        Group index.
    z
        Block mean (3,).
    """
    row = int(p[H_OGRP]) + g * G_STRIDE
    x = int(p[H_SX]) + 4 * g
    for i in range(4):
        s[x + i] = 0.0
    for c, state in ((0, _Y), (1, _PSI), (2, _R)):
        at = int(p[row + G_STATES + state])
        if at >= 0:
            s[x + at] = z[c]
    s[int(p[H_SGRID]) + g] = -1.0


def kf_table(p: Any, g: int, gi: int) -> int:
    """Offset in ``p`` of group ``g``'s steady-state matrices at grid index ``gi`` (-1
    outside the packed grid).

    Parameters
    ----------
    p
        Packed parameters.
    g, gi
        Group and absolute speed-grid index.
    """
    i = gi - int(p[H_GMIN])
    if i < 0 or i >= int(p[H_NGRID]):
        return -1
    return int(p[H_OKF]) + (i * N_GROUPS + g) * K_STRIDE


def kf_predict(p: Any, s: Any, g: int, u: float) -> None:
    """Time update ``x = Ad x + Bd u`` with the matrices of the last correction's speed.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    g
        Group index.
    u
        Block-mean nominal angle [rad].
    """
    ns = int(p[int(p[H_OGRP]) + g * G_STRIDE + G_NS])
    x = int(p[H_SX]) + 4 * g
    k = kf_table(p, g, int(s[int(p[H_SGRID]) + g]))
    x0, x1, x2, x3 = s[x], s[x + 1], s[x + 2], s[x + 3]
    old = (x0, x1, x2, x3)
    for r in range(ns):
        acc = 0.0
        for c in range(ns):
            acc += p[k + K_AD + 4 * r + c] * old[c]
        s[x + r] = acc + p[k + K_BD + r] * u


def kf_correct(p: Any, s: Any, g: int, z: Any, vx: float, warm: bool, out: int) -> bool:
    """Measurement update of group ``g`` with the steady-state gain at the grid speed of
    ``vx``; writes its normalised innovations (zero in the warm-up) at ``s[out + channel]``.
    False when ``vx`` is outside the packed grid.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    g
        Group index.
    z
        Block mean (3,): ``y`` [m], ``psi`` [rad], ``r`` [rad/s].
    vx
        Speed [m/s] at the block's first step.
    warm
        Whether the block is in the warm-up.
    out
        Offset of the residual outputs in ``s``.
    """
    row = int(p[H_OGRP]) + g * G_STRIDE
    ns, m = int(p[row + G_NS]), int(p[row + G_M])
    gi = max(1, round(vx / SPEED_GRID))
    s[int(p[H_SGRID]) + g] = gi
    k = kf_table(p, g, gi)
    if k < 0:
        return False
    x = int(p[H_SX]) + 4 * g
    e0 = z[int(p[row + G_COLS])] - s[x + int(p[row + G_HIDX])]
    e1 = z[int(p[row + G_COLS + 1])] - s[x + int(p[row + G_HIDX + 1])]
    e2 = 0.0
    if m == 3:
        e2 = z[int(p[row + G_COLS + 2])] - s[x + int(p[row + G_HIDX + 2])]
    e = (e0, e1, e2)
    for r in range(ns):
        acc = 0.0
        for c in range(m):
            acc += p[k + K_GAIN + 3 * r + c] * e[c]
        s[x + r] = s[x + r] + acc
    chan = int(p[row + G_CHAN])
    for i in range(m):
        s[out + chan + i] = 0.0 if warm else e[i] / p[k + K_SSTD + i]
    return True


def ekf_rhs(p: Any, vy: float, psi: float, r: float, u: float, vx: float
            ) -> tuple[float, float, float, float]:
    """``(Y', vy', psi', r')`` of the EKF's model: the magic-formula tyres
    (:func:`~ohmdrive.vehicle.nonlinear.nonlinear_rhs`) or the linear ones (eqs. 1-2,
    :func:`~ohmdrive.vehicle.bicycle.bicycle_rhs`), exact kinematics.

    Parameters
    ----------
    p
        Packed parameters.
    vy, psi, r
        Lateral velocity [m/s], heading [rad], yaw rate [rad/s].
    u
        Road-wheel angle [rad].
    vx
        Longitudinal speed [m/s].
    """
    v = H_VEH
    if p[H_TYRES] != 0.0:
        d = nonlinear_rhs(vy, psi, r, u, vx, p[v], p[v + 1], p[v + 2], p[v + 3], p[v + 4],
                          p[v + 5], p[v + 6], p[v + 7], p[v + 8], p[v + 9], p[v + 10])
    else:
        a22, a24, a42, a44, g1, g2 = coefficient_values(p[v], p[v + 1], p[v + 2], p[v + 3],
                                                        p[v + 4], p[v + 5], vx)
        d = bicycle_rhs(vy, psi, r, u, vx, a22, a24, a42, a44, g1, g2)
    return d[1], d[2], d[3], d[4]


def ekf_step(p: Any, x: Any, u: float, vx: float, out: Any) -> None:
    """One RK4 step of the block length from ``x = (Y, vy, psi, r)`` with ``u`` held, into
    ``out`` (:meth:`~ohmdrive.diagnosis.estimators.ExtendedKalman.step`, in its order of
    operations).

    Parameters
    ----------
    p
        Packed parameters.
    x
        State (4,): ``Y`` [m] (0 for a filter without it), ``vy``, ``psi``, ``r``.
    u
        Road-wheel angle [rad].
    vx
        Longitudinal speed [m/s].
    out
        The state after the step (4,).
    """
    h = p[H_TD]
    y0, v0, s0, r0 = x[0], x[1], x[2], x[3]
    a0, a1, a2, a3 = ekf_rhs(p, v0, s0, r0, u, vx)
    b0, b1, b2, b3 = ekf_rhs(p, v0 + 0.5 * h * a1, s0 + 0.5 * h * a2, r0 + 0.5 * h * a3, u, vx)
    c0, c1, c2, c3 = ekf_rhs(p, v0 + 0.5 * h * b1, s0 + 0.5 * h * b2, r0 + 0.5 * h * b3, u, vx)
    d0, d1, d2, d3 = ekf_rhs(p, v0 + h * c1, s0 + h * c2, r0 + h * c3, u, vx)
    k = h / 6.0
    out[0] = y0 + k * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
    out[1] = v0 + k * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
    out[2] = s0 + k * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    out[3] = r0 + k * (a3 + 2.0 * b3 + 2.0 * c3 + d3)


def ekf_predict(p: Any, s: Any, g: int, u: float, vx: float) -> None:
    """EKF time update of group ``g``: the state by :func:`ekf_step`, the covariance
    ``P = F P F^T + Q`` with ``F`` its central-difference Jacobian (step
    ``1e-6 max(1, |x_i|)``), as :meth:`~ohmdrive.diagnosis.estimators.ExtendedKalman.predict`.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    g
        Group index.
    u
        Block-mean nominal angle [rad].
    vx
        Speed [m/s] of the last correction's block.
    """
    row = int(p[H_OGRP]) + g * G_STRIDE
    ns = int(p[row + G_NS])
    off = 4 - ns  # a filter without Y: its states are vy, psi, r (Y = 0 in the step)
    x = int(p[H_SX]) + 4 * g
    cov = int(p[H_SCOV]) + 16 * g
    q = int(p[H_OEKF]) + g * E_STRIDE + E_Q
    x4 = [0.0, 0.0, 0.0, 0.0]
    for i in range(ns):
        x4[off + i] = s[x + i]
    f = [[0.0] * 4 for _ in range(4)]
    plus, minus = [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]
    for c in range(ns):
        eps = 1e-6 * max(1.0, abs(x4[off + c]))
        x4[off + c] += eps
        ekf_step(p, x4, u, vx, plus)
        x4[off + c] = s[x + c] - eps
        ekf_step(p, x4, u, vx, minus)
        x4[off + c] = s[x + c]
        for r in range(ns):
            f[r][c] = (plus[off + r] - minus[off + r]) / (2.0 * eps)
    ekf_step(p, x4, u, vx, plus)
    for i in range(ns):
        s[x + i] = plus[off + i]
    fp = [[0.0] * 4 for _ in range(4)]
    for r in range(ns):
        for c in range(ns):
            acc = 0.0
            for k in range(ns):
                acc += f[r][k] * s[cov + 4 * k + c]
            fp[r][c] = acc
    for r in range(ns):
        for c in range(ns):
            acc = 0.0
            for k in range(ns):
                acc += fp[r][k] * f[c][k]
            s[cov + 4 * r + c] = acc + p[q + 4 * r + c]


def invert_small(a: Any, m: int, out: Any) -> None:
    """``out = a^-1`` of the leading ``m x m`` block (``m <= 3``) of the row-major ``a``
    (Gauss-Jordan with partial pivoting).

    Parameters
    ----------
    a
        Matrix (``m x m`` leading block of a 3 x 3 row-major list, not modified).
    m
        Size.
    out
        The inverse (3 x 3 row-major list; leading block written).
    """
    w = [[0.0] * 6 for _ in range(3)]
    for r in range(m):
        for c in range(m):
            w[r][c] = a[3 * r + c]
        w[r][m + r] = 1.0
    for c in range(m):
        piv = c
        for r in range(c + 1, m):
            if abs(w[r][c]) > abs(w[piv][c]):
                piv = r
        w[c], w[piv] = w[piv], w[c]
        d = w[c][c]
        for k in range(2 * m):
            w[c][k] = w[c][k] / d
        for r in range(m):
            if r != c:
                fac = w[r][c]
                for k in range(2 * m):
                    w[r][k] = w[r][k] - fac * w[c][k]
    for r in range(m):
        for c in range(m):
            out[3 * r + c] = w[r][m + c]


def ekf_correct(p: Any, s: Any, g: int, z: Any, vx: float, first: bool, warm: bool,
                out: int) -> bool:
    """EKF measurement update of group ``g`` with the propagated covariance (the first
    one from the steady-state covariance at the grid speed of ``vx``), as
    :meth:`~ohmdrive.diagnosis.estimators.ExtendedKalman.correct`; writes its normalised
    innovations (zero in the warm-up) at ``s[out + channel]``. False when ``vx`` is
    outside the packed grid.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    g
        Group index.
    z
        Block mean (3,): ``y`` [m], ``psi`` [rad], ``r`` [rad/s].
    vx
        Speed [m/s] at the block's first step.
    first
        Whether this is the run's first block.
    warm
        Whether the block is in the warm-up.
    out
        Offset of the residual outputs in ``s``.
    """
    row = int(p[H_OGRP]) + g * G_STRIDE
    ns, m = int(p[row + G_NS]), int(p[row + G_M])
    x = int(p[H_SX]) + 4 * g
    cov = int(p[H_SCOV]) + 16 * g
    if first:
        k = kf_table(p, g, max(1, round(vx / SPEED_GRID)))
        if k < 0:
            return False
        for i in range(16):
            s[cov + i] = p[k + K_P + i]
    rr = int(p[H_OEKF]) + g * E_STRIDE + E_R
    hidx = [int(p[row + G_HIDX + a]) for a in range(3)]
    smat = [0.0] * 9
    e = [0.0, 0.0, 0.0]
    for a in range(m):
        for b in range(m):
            smat[3 * a + b] = s[cov + 4 * hidx[a] + hidx[b]] + p[rr + 3 * a + b]
        e[a] = z[int(p[row + G_COLS + a])] - s[x + hidx[a]]
    sinv = [0.0] * 9
    invert_small(smat, m, sinv)
    gain = [0.0] * 12
    for r in range(ns):
        for a in range(m):
            acc = 0.0
            for b in range(m):
                acc += s[cov + 4 * r + hidx[b]] * sinv[3 * b + a]
            gain[3 * r + a] = acc
    for r in range(ns):
        acc = 0.0
        for a in range(m):
            acc += gain[3 * r + a] * e[a]
        s[x + r] = s[x + r] + acc
    new = [0.0] * 16
    for r in range(ns):
        for c in range(ns):
            acc = 0.0
            for a in range(m):
                acc += gain[3 * r + a] * s[cov + 4 * hidx[a] + c]
            new[4 * r + c] = s[cov + 4 * r + c] - acc
    for i in range(16):
        s[cov + i] = new[i]
    chan = int(p[row + G_CHAN])
    for a in range(m):
        s[out + chan + a] = 0.0 if warm else e[a] / math.sqrt(smat[3 * a + a])
    return True


def detect_all(p: Any, s: Any, chan: int, x: float, bits: Any, bit: int) -> None:
    """Update channel ``chan``'s detector of every configuration with ``x``; set ``bit``
    of ``bits[c]`` where configuration ``c`` alarms.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    chan
        Residual channel.
    x
        Its normalised residual.
    bits
        Alarm bits of the block, per configuration (updated).
    bit
        The channel's group bit.
    """
    window = int(p[H_WINDOW])
    stride = 2 + window
    for c in range(int(p[H_NCFG])):
        cfg = int(p[H_OCFG]) + c * C_STRIDE
        at = int(p[H_SDET]) + (c * N_RESIDUALS + chan) * stride
        d = s[at: at + stride]
        if p[cfg + C_METHOD] == 0.0:
            hit = cusum_update(d, x, p[H_NU], p[cfg + C_H])
        else:
            hit = glr_update(d, x, window, p[cfg + C_H])
        if hit:
            bits[c] = float(int(bits[c]) | (1 << bit))


def fired_bits(bits: int) -> int:
    """The isolation-signature bits of a block's alarm ``bits``: the isolation groups'
    (``no-y``, ``no-psi``, ``no-r``), then the adaptive law's residual's at ``F_ADAPT``.

    Parameters
    ----------
    bits
        Alarm bits of a block (one per group, per stuck test, then the adaptive residual).
    """
    return ((bits >> 1) & ((1 << N_ISOLATION) - 1)) | (((bits >> B_ADAPT) & 1) << F_ADAPT)


def adaptive_test(p: Any, s: Any, j: int, offset: float, warm: bool, bits: Any) -> None:
    """The adaptive law's residual on block ``j`` for every configuration: keep the
    compensated ``offset`` [rad] in the ring, alarm where ``|offset - offset[j - n]| / scale``
    exceeds the configuration's threshold, ``n`` its blocks since its restart (at most the
    window); :func:`~ohmdrive.diagnosis.monitor.adaptive_alarms` (its NumPy oracle).

    Parameters
    ----------
    p, s
        Packed parameters and state.
    j
        Block index (from 1).
    offset
        ``h^ / theta^`` at the block's availability step [rad].
    warm
        Whether the block is in the warm-up (not tested; the window restarts after it).
    bits
        Alarm bits of the block, per configuration (updated).
    """
    w = int(p[H_AWIN])
    ring = int(p[H_SADAPT])
    s[ring + j % (w + 1)] = offset
    if warm:
        return
    count = ring + w + 1
    for c in range(int(p[H_NCFG])):
        n = int(s[count + c])
        x = (offset - s[ring + (j - n) % (w + 1)]) / p[H_ASCALE] if n > 0 else 0.0
        if abs(x) > p[int(p[H_OCFG]) + c * C_STRIDE + C_HA]:
            bits[c] = float(int(bits[c]) | (1 << B_ADAPT))
            n = 0  # restart: the next block is compared with this one
        s[count + c] = min(n + 1, w)


def label_code(p: Any, fired: int, stuck: int) -> int:
    """The isolation code (:data:`~ohmdrive.diagnosis.packing.LABELS`) of a signature:
    :func:`~ohmdrive.diagnosis.isolation.classify`'s table, packed.

    Parameters
    ----------
    p
        Packed parameters.
    fired, stuck
        Signature bits (:func:`fired_bits`) and bits of the stuck tests that fired.
    """
    return int(p[int(p[H_OLAB]) + fired * (1 << N_SIGNALS) + stuck])


def label_signal(p: Any, code: int) -> int:
    """The sensor signal (0 ``y``, 1 ``psi``, 2 ``r``) an isolation code names, else -1.

    Parameters
    ----------
    p
        Packed parameters.
    code
        Isolation code.
    """
    return int(p[int(p[H_OLAB]) + (1 << (N_ISOLATION + 1 + N_SIGNALS)) + code])


def decide(p: Any, s: Any, code: int, final: bool) -> None:
    """Switch to (or back from) the virtual sensor on the isolation ``code``: tentatively
    while the window is open (a complete sensor signature so far), for good when it has
    closed (:meth:`~ohmdrive.diagnosis.online.OnlineMonitor` docs).

    Parameters
    ----------
    p, s
        Packed parameters and state.
    code
        Isolation code of the signature so far.
    final
        Whether the isolation window has closed.
    """
    if final:
        s[S_DECIDED] = 1.0
        s[S_LABEL] = code
    if p[H_RECONF] == 0.0:
        return
    signal = label_signal(p, code)
    if signal < 0 and not final:
        return
    if signal != int(s[S_VIRTUAL]):
        s[S_VIRTUAL] = signal


def virtual_value(p: Any, s: Any) -> float:
    """The estimator's value of the isolated signal: ``psi`` or ``r`` from the filter that
    leaves it out, ``y`` dead-reckoned from the anchor block.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    """
    v = int(s[S_VIRTUAL])
    if v == 0:
        return float(s[S_ANCY] + s[S_YDR] - s[S_ANCDR])
    g = 1 + v  # the group no-psi (2) or no-r (3)
    row = int(p[H_OGRP]) + g * G_STRIDE
    state = _PSI if v == 1 else _R
    return float(s[int(p[H_SX]) + 4 * g + int(p[row + G_STATES + state])])


def count_block(p: Any, s: Any, entry: int) -> None:
    """Count a pending block in every configuration's report: a false alarm before the
    onset, the detection at or after it, the isolation signature in the window after it.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    entry
        Offset of the pending block ``[j, t, bits per configuration]`` in ``s``.
    """
    t = s[entry + 1]
    onset = p[H_ONSET]
    for c in range(int(p[H_NCFG])):
        rep = int(p[H_SREP]) + c * R_STRIDE
        bits = int(s[entry + 2 + c])
        if bits != 0:
            if math.isnan(onset) or t < onset - _TOL:
                s[rep + R_FALSE] += 1.0
                if math.isnan(onset) and math.isnan(s[rep + R_TDET]):
                    s[rep + R_TDET] = t
            elif math.isnan(s[rep + R_TDET]):
                s[rep + R_TDET] = t
        t_det = s[rep + R_TDET]
        if not math.isnan(t_det) and t_det - _TOL <= t <= t_det + p[H_ISO] + _TOL:
            s[rep + R_FIRED] = float(int(s[rep + R_FIRED]) | fired_bits(bits))
            s[rep + R_STUCK] = float(int(s[rep + R_STUCK]) | ((bits >> B_STUCK) & 7))
    s[S_COMMITTED] += 1.0


def count_ready(p: Any, s: Any, n_ok: int) -> None:
    """Count the pending blocks that are whole blocks of a run of ``n_ok`` finite steps.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    n_ok
        Steps known finite.
    """
    size = 2 + int(p[H_NCFG])
    base = int(p[H_SPEND])
    b, lag = int(p[H_BLOCK]), int(p[H_LAG])
    while s[S_NPEND] > 0:
        j = int(s[base])
        if (j + 1) * b + lag > n_ok:
            return
        count_block(p, s, base)
        for i in range(size * (PENDING - 1)):  # shift the queue
            s[base + i] = s[base + size + i]
        s[S_NPEND] -= 1.0


def monitor_block(p: Any, s: Any, j: int, k: int, offset: float) -> None:
    """Filter, test and decide on block ``j``, due at step ``k``.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    j
        Block index (from 1).
    k
        Step.
    offset
        The adaptive law's compensated offset ``h^ / theta^`` at step ``k`` [rad] (NaN
        without the adaptive estimates).
    """
    b, nring = int(p[H_BLOCK]), int(p[H_NRING])
    t = k * p[H_DT]
    warm = t < p[H_WARMUP]
    raw = int(p[H_SRAW])
    lo = k - b + 1
    # the block's mean and summed squared deviations of y, psi, r (N_SIGNALS = 3), as
    # scalars and tuples: a list would be allocated at every block
    z0 = z1 = z2 = 0.0
    for i in range(b):
        row = raw + ((lo + i) % b) * N_SIGNALS
        z0, z1, z2 = z0 + s[row], z1 + s[row + 1], z2 + s[row + 2]
    z = (z0 / b, z1 / b, z2 / b)
    v0 = v1 = v2 = 0.0
    for i in range(b):
        row = raw + ((lo + i) % b) * N_SIGNALS
        d0, d1, d2 = s[row] - z[0], s[row + 1] - z[1], s[row + 2] - z[2]
        v0, v1, v2 = v0 + d0 * d0, v1 + d1 * d1, v2 + d2 * d2
    var = (v0, v1, v2)
    vx = s[int(p[H_SVX]) + j % nring]
    vx_prev = s[int(p[H_SVX]) + (j - 1) % nring]
    u_prev = pairwise_sum(s, int(p[H_SANG]) + ((j - 1) % nring) * b, b) / b
    n_cfg = int(p[H_NCFG])
    size = 2 + n_cfg
    entry = int(p[H_SPEND]) + int(s[S_NPEND]) * size
    bits = s[entry + 2: entry + 2 + n_cfg]
    for c in range(n_cfg):
        bits[c] = 0.0
    out = int(p[H_SBLK])
    s[out + O_TIME] = t
    ekf = p[H_EKF] != 0.0
    for g in range(N_GROUPS):
        if j == 1:
            kf_start(p, s, g, z)
        elif ekf:
            ekf_predict(p, s, g, u_prev, vx_prev)
        else:
            kf_predict(p, s, g, u_prev)
        if ekf:
            ok = ekf_correct(p, s, g, z, vx, j == 1, warm, out + O_RES)
        else:
            ok = kf_correct(p, s, g, z, vx, warm, out + O_RES)
        if not ok:
            s[S_STOPPED] = 1.0  # outside the packed speed grid: stop the monitor
            s[S_NOK] = -1.0
            return
        row = int(p[H_OGRP]) + g * G_STRIDE
        chan = int(p[row + G_CHAN])
        for i in range(int(p[row + G_M])):
            detect_all(p, s, chan + i, s[out + O_RES + chan + i], bits, g)
    for c in range(N_SIGNALS):
        if p[H_TESTED + c] != 0.0:
            std = p[H_STD + c]
            stat = (b - 1) * (var[c] / (b - 1)) / (std * std)
            s[out + O_STAT + c] = stat
            for n in range(n_cfg):
                if stat < p[int(p[H_OCFG]) + n * C_STRIDE + C_Q] and not warm:
                    bits[n] = float(int(bits[n]) | (1 << (B_STUCK + c)))
    if p[H_ADAPT] != 0.0:
        adaptive_test(p, s, j, offset, warm, bits)
    s[out + O_OFFSET] = offset
    s[out + O_BITS] = bits[0]
    s[entry] = j
    s[entry + 1] = t
    s[S_NPEND] += 1.0
    s[S_BLOCKS] = j
    dead_reckon(p, s, j, vx_prev)
    online_decision(p, s, j, t, int(bits[0]))


def dead_reckon(p: Any, s: Any, j: int, vx_prev: float) -> None:
    """Advance the dead-reckoned ``Y`` over the last block (``Y' = vx psi + vy`` with the
    ``no-y`` filter's previous estimates) and keep the ``all`` filter's ``Y``.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    j
        Block index (from 1).
    vx_prev
        Speed [m/s] at the previous block's first step.
    """
    if j == 1:
        s[S_YDR] = 0.0
    else:
        s[S_YDR] = s[S_YDR] + p[H_TD] * (vx_prev * s[S_PPSI] + s[S_PVY])
    row = int(p[H_OGRP]) + 1 * G_STRIDE  # no-y
    x = int(p[H_SX]) + 4
    s[S_PVY] = s[x + int(p[row + G_STATES + _VY])]
    s[S_PPSI] = s[x + int(p[row + G_STATES + _PSI])]
    hist = int(p[H_SHIST]) + 2 * ((j - 1) % int(p[H_HIST]))
    s[hist] = s[int(p[H_SX]) + int(p[int(p[H_OGRP]) + G_STATES + _Y])]  # the all filter's Y
    s[hist + 1] = s[S_YDR]


def online_decision(p: Any, s: Any, j: int, t: float, bits: int) -> None:
    """Configuration 0's online detection, isolation signature and virtual sensor.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    j
        Block index (from 1).
    t
        Block time [s].
    bits
        Configuration 0's alarm bits of the block.
    """
    if bits != 0 and math.isnan(s[S_TDET]):
        s[S_TDET] = t
        s[S_DETB] = j - 1
        anchor = max(0, j - 1 - int(p[H_ANCHOR]))
        hist = int(p[H_SHIST]) + 2 * (anchor % int(p[H_HIST]))
        s[S_ANCY], s[S_ANCDR] = s[hist], s[hist + 1]
    if s[S_DECIDED] == 0.0 and not math.isnan(s[S_TDET]):
        if t > s[S_TDET] + p[H_ISO] + _TOL:
            decide(p, s, label_code(p, int(s[S_FIRED]), int(s[S_STUCK])), True)
        else:
            s[S_FIRED] = float(int(s[S_FIRED]) | fired_bits(bits))
            s[S_STUCK] = float(int(s[S_STUCK]) | ((bits >> B_STUCK) & 7))
            decide(p, s, label_code(p, int(s[S_FIRED]), int(s[S_STUCK])), False)
    if int(s[S_VIRTUAL]) >= 0:
        s[S_VALUE] = virtual_value(p, s)


def monitor_step(ms: Any, cmd: float, theta: float, h: float, p: Any, s: Any) -> int:
    """One step of the monitor: the sensed measurement ``ms`` (a measurement array), the
    previous step's command ``cmd`` [rad] (NaN at the first step) and the adaptive
    estimates at the step's start (NaN without them). Returns 1 when a block was processed
    (its outputs are in the state's block outputs).

    Parameters
    ----------
    ms
        Sensed measurement (:data:`~ohmdrive.vehicle.base.MEASUREMENT_LAYOUT`).
    cmd
        Previous step's steering command [rad].
    theta, h
        The adaptive law's ``theta^`` [m/(s^2 rad)] and ``h^`` [m/s^2] (rbf-ftc; else NaN).
    p, s
        Packed parameters and state.
    """
    k = int(s[S_STEP])
    s[S_STEP] = k + 1
    z0, z1, z2 = ms[M_POS], ms[M_YAW], ms[M_R]
    if s[S_STOPPED] == 0.0:
        if k > 0 and not math.isfinite(cmd):
            s[S_STOPPED], s[S_NOK] = 1.0, k - 1
        elif not (math.isfinite(z0) and math.isfinite(z1) and math.isfinite(z2)):
            s[S_STOPPED], s[S_NOK] = 1.0, k
    if s[S_STOPPED] != 0.0:
        return 0
    b, nring = int(p[H_BLOCK]), int(p[H_NRING])
    raw = int(p[H_SRAW]) + (k % b) * N_SIGNALS
    s[raw], s[raw + 1], s[raw + 2] = z0, z1, z2
    if k % b == 0:
        s[int(p[H_SVX]) + (k // b) % nring] = ms[M_VX]
    if p[H_LIMITS] == 0.0:  # the angle of a step is its own command
        i, angle = k - 1, cmd
    else:
        i = k
        angle = 0.0 if k == 0 else nominal_angle_step(s[S_ANGLE], cmd, p[H_SMAX], p[H_BW],
                                                      p[H_RMAX], p[H_DT])
        s[S_ANGLE] = angle
    if i >= 0:
        s[int(p[H_SANG]) + ((i // b) % nring) * b + i % b] = angle
    due = b - int(p[H_HALF]) - 1 + int(p[H_LAG])
    j, rest = (k - due) // b, (k - due) % b
    done = 0
    if rest == 0 and j >= 1:
        offset = h / theta if p[H_ADAPT] != 0.0 else math.nan  # compensated_offset
        monitor_block(p, s, j, k, offset)
        done = 1
    if s[S_STOPPED] == 0.0:
        count_ready(p, s, k)
    return done


def read_virtual(ms: Any, p: Any, s: Any) -> None:
    """Replace the isolated signal in the measurement ``ms`` by the virtual sensor's value
    (nothing before a sensor fault is isolated).

    Parameters
    ----------
    ms
        Measurement array (updated).
    p, s
        Packed parameters and state.
    """
    v = int(s[S_VIRTUAL])
    if v == 0:
        ms[M_POS] = s[S_VALUE]
    elif v == 1:
        ms[M_YAW] = s[S_VALUE]
    elif v == 2:
        ms[M_R] = s[S_VALUE]


def monitor_stage(t: float, ms: Any, cmd: float, theta: float, h: float, first: bool,
                  p: Any, s: Any) -> None:
    """The monitor in an RK4 stage of the batch kernel: at the step's first stage one
    :func:`monitor_step` and, with ``reconfigure``, the controller's reading with the
    virtual sensor, held over the step's stages (as ``simulate`` holds the monitor's
    output).

    Parameters
    ----------
    t
        Stage time [s] (unused: the monitor counts steps).
    ms
        Sensed measurement (updated with ``reconfigure``).
    cmd
        Previous step's steering command [rad].
    theta, h
        The adaptive estimates of the stage's state (NaN without them).
    first
        Whether this is the step's first stage.
    p, s
        Packed parameters and state.
    """
    held = int(p[H_SHELD])
    if first:
        monitor_step(ms, cmd, theta, h, p, s)
        if p[H_RECONF] != 0.0:
            read_virtual(ms, p, s)
            for i in range(N_MEASUREMENT):
                s[held + i] = ms[i]
    elif p[H_RECONF] != 0.0:
        for i in range(N_MEASUREMENT):
            ms[i] = s[held + i]


def monitor_finish(p: Any, s: Any) -> None:
    """Count the blocks still pending at the end of the run (its finite steps known).

    Parameters
    ----------
    p, s
        Packed parameters and state.
    """
    n_ok = int(s[S_NOK]) if s[S_STOPPED] != 0.0 else int(s[S_STEP])
    if n_ok >= 0:
        count_ready(p, s, n_ok)


def monitor_report(p: Any, s: Any, c: int, out: Any) -> None:
    """Configuration ``c``'s report after :func:`monitor_finish`: ``out = [detected_at,
    isolation code, false_alarms, detection_delay]`` (NaN where none; all NaN for a run
    shorter than two blocks or outside the packed speed grid).

    Parameters
    ----------
    p, s
        Packed parameters and state.
    c
        Configuration.
    out
        Output (4,).
    """
    if s[S_COMMITTED] < 2 or (s[S_STOPPED] != 0.0 and s[S_NOK] < 0):
        for i in range(4):
            out[i] = math.nan
        return
    rep = int(p[H_SREP]) + c * R_STRIDE
    t_det = s[rep + R_TDET]
    out[0] = t_det
    out[1] = 0.0 if math.isnan(t_det) else label_code(p, int(s[rep + R_FIRED]),
                                                       int(s[rep + R_STUCK]))
    out[2] = s[rep + R_FALSE]
    out[3] = t_det - p[H_ONSET]  # NaN without an onset or a detection


def no_monitor(t: float, ms: Any, cmd: float, theta: float, h: float, first: bool, p: Any,
               s: Any) -> None:
    """The monitor leaf of a structure without diagnosis: nothing.

    Parameters
    ----------
    t, ms, cmd, theta, h, first, p, s
        As :func:`monitor_stage` (unused).
    """


def no_monitor_end(p: Any, s: Any, out: Any) -> None:
    """The end-of-run leaf of a structure without diagnosis: nothing (the metrics stay NaN).

    Parameters
    ----------
    p, s, out
        Unused.
    """


def monitor_end(p: Any, s: Any, out: Any) -> None:
    """At the end of the run: :func:`monitor_finish`, then configuration 0's
    :func:`monitor_report` into ``out``.

    Parameters
    ----------
    p, s
        Packed parameters and state.
    out
        The four diagnosis metrics (updated).
    """
    monitor_finish(p, s)
    monitor_report(p, s, 0, out)
