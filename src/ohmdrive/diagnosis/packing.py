"""The fault monitor as data: the packed parameters and state its compiled leaves read.

The monitor's per-sample computation (:mod:`ohmdrive.diagnosis.leaves`) is plain scalar
Python on two float arrays, run compiled by both runners: the parameters ``p`` (the header
:class:`MonitorParams`, then the detector configurations, the residual groups and the
steady-state Kalman tables on the speed grid) and the state ``s`` (the scalars
:class:`MonitorScalars`, then the filters, detectors, rings and report accumulators, at the
offsets the header names). Their columns are the dataclasses' field positions, derived, not
numbered by hand. :func:`pack_monitor` builds ``p`` from the same objects the object
monitor uses (:func:`~ohmdrive.diagnosis.monitor.make_filter`,
:func:`~ohmdrive.diagnosis.calibration.threshold`,
:func:`~ohmdrive.diagnosis.monitor.stuck_level`,
:func:`~ohmdrive.diagnosis.isolation.classify`), :func:`initial_state` the state.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import astuple, dataclass, replace
from typing import cast

import numpy as np

from ohmdrive.compiled import field_columns
from ohmdrive.diagnosis.calibration import ADAPTIVE, adaptive_threshold, threshold
from ohmdrive.diagnosis.detection import METHODS
from ohmdrive.diagnosis.estimators import (
    SIGNALS,
    SPEED_GRID,
    STATE_NAMES,
    FloatArray,
    LinearKalman,
    filter_states,
)
from ohmdrive.diagnosis.isolation import (
    ADAPTIVE_GROUP,
    GROUPS,
    ISOLATION_GROUPS,
    STUCK_PREFIX,
    classify,
)
from ohmdrive.diagnosis.monitor import (
    DiagnosisConfig,
    Plant,
    adaptive_window_blocks,
    block_layout,
    make_filter,
    n_channels,
    raw_std,
    stuck_level,
    stuck_tested,
)
from ohmdrive.params import GRAVITY
from ohmdrive.vehicle.base import N_MEASUREMENT

ANCHOR_LOOKBACK = 0.5  # s: the dead-reckoned virtual y starts this long before the alarm


@dataclass(frozen=True)
class MonitorParams:
    """Header of the packed parameters (one float per field; offsets are indices into ``p``
    or ``s``).

    Attributes
    ----------
    block, half, lag
        Steps per block, the block's shift back and the sensor delay [steps]
        (:func:`~ohmdrive.diagnosis.monitor.block_layout`).
    dt, td
        Simulation step and block length [s].
    warmup, isolation_window
        :class:`~ohmdrive.diagnosis.monitor.DiagnosisConfig`'s [s].
    nu, window
        CUSUM design change, GLR window [samples].
    n_configs
        Detector configurations (0: the scenario's, which reconfigures; then the extra
        thresholds of a campaign's ROC).
    reconfigure
        1: the controller reads the virtual sensor of an isolated sensor fault.
    anchor, hist
        Blocks the dead-reckoned ``y`` starts before the detection, and its ring's length.
    nring
        Length of the rings of nominal angles and speeds [blocks].
    has_limits, steer_max, bandwidth, rate_max
        The nominal actuator (0: ideal) [rad, rad/s, rad/s].
    onset
        First fault's onset for the report [s] (NaN: fault-free).
    grid_min, n_grid
        First speed-grid index (``vx = index SPEED_GRID``) and number of grid points.
    std_y, std_psi, std_r
        Raw noise standard deviations of the stuck tests.
    tested_y, tested_psi, tested_r
        1 where the signal has a stuck test.
    adaptive, adaptive_window, adaptive_scale
        1 with the adaptive law's residual (rbf-ftc), its window [blocks] and
        normalisation [rad] (:func:`~ohmdrive.diagnosis.monitor.adaptive_alarms`).
    ekf, ekf_tyres
        1 for the extended Kalman filters (``estimator = "ekf"``), and 1 if their model has
        the magic-formula tyres (else the linear ones).
    m, iz, cf, cr, lf, lr, fzf, fzr, mu, shape, curvature
        The EKF's vehicle and tyre parameters [kg, kg m^2, N/rad, N/rad, m, m, N, N, -, -,
        -] (:func:`~ohmdrive.vehicle.nonlinear.nonlinear_rhs`).
    o_configs, o_groups, o_labels, o_kalman, o_ekf
        Offsets in ``p`` of the configurations, groups, isolation table, Kalman tables and
        the EKF's noise covariances.
    s_filters, s_grid, s_detectors, s_raw, s_angles, s_speeds, s_hist, s_reports,
    s_pending, s_block, s_held, s_adaptive, s_cov, n_state
        Offsets in ``s`` of its blocks, and its length.
    """

    block: float
    half: float
    lag: float
    dt: float
    td: float
    warmup: float
    isolation_window: float
    nu: float
    window: float
    n_configs: float
    reconfigure: float
    anchor: float
    hist: float
    nring: float
    has_limits: float
    steer_max: float
    bandwidth: float
    rate_max: float
    onset: float
    grid_min: float
    n_grid: float
    std_y: float
    std_psi: float
    std_r: float
    tested_y: float
    tested_psi: float
    tested_r: float
    adaptive: float
    adaptive_window: float
    adaptive_scale: float
    ekf: float
    ekf_tyres: float
    m: float
    iz: float
    cf: float
    cr: float
    lf: float
    lr: float
    fzf: float
    fzr: float
    mu: float
    shape: float
    curvature: float
    o_configs: float
    o_groups: float
    o_labels: float
    o_kalman: float
    o_ekf: float
    s_filters: float
    s_grid: float
    s_detectors: float
    s_raw: float
    s_angles: float
    s_speeds: float
    s_hist: float
    s_reports: float
    s_pending: float
    s_block: float
    s_held: float
    s_adaptive: float
    s_cov: float
    n_state: float


@dataclass(frozen=True)
class MonitorScalars:
    """Leading scalars of the state.

    Attributes
    ----------
    step
        Steps taken.
    stopped, n_ok
        1 once a measurement or command was not finite, and the number of finite steps.
    angle
        The nominal actuator's angle [rad].
    t_det, det_block
        First alarm of configuration 0 [s] (NaN: none) and its block index (from 0).
    decided, label
        1 once the isolation window closed, and the online isolation code.
    virtual, value
        The signal read from the estimator (-1: none; 0 ``y``, 1 ``psi``, 2 ``r``) and its
        value.
    y_dr, prev_vy, prev_psi
        Dead-reckoned ``Y`` [m]; the ``no-y`` filter's ``vy`` and ``psi`` at the last block.
    anchor_y, anchor_dr
        The ``all`` filter's ``Y`` and the dead-reckoned ``Y`` at the anchor block [m].
    fired, stuck
        Bits of the online signature since the detection.
    blocks, committed, n_pending
        Blocks processed, blocks counted by the report, blocks waiting to be counted.
    """

    step: float
    stopped: float
    n_ok: float
    angle: float
    t_det: float
    det_block: float
    decided: float
    label: float
    virtual: float
    value: float
    y_dr: float
    prev_vy: float
    prev_psi: float
    anchor_y: float
    anchor_dr: float
    fired: float
    stuck: float
    blocks: float
    committed: float
    n_pending: float



_H = field_columns(MonitorParams)
_S = field_columns(MonitorScalars)
H_BLOCK, H_HALF, H_LAG, H_DT, H_TD = (_H[k] for k in ("block", "half", "lag", "dt", "td"))
H_WARMUP, H_ISO, H_NU, H_WINDOW = (_H[k] for k in ("warmup", "isolation_window", "nu",
                                                   "window"))
H_NCFG, H_RECONF, H_ANCHOR, H_HIST, H_NRING = (_H[k] for k in (
    "n_configs", "reconfigure", "anchor", "hist", "nring"))
H_LIMITS, H_SMAX, H_BW, H_RMAX = (_H[k] for k in ("has_limits", "steer_max", "bandwidth",
                                                  "rate_max"))
H_ONSET, H_GMIN, H_NGRID = _H["onset"], _H["grid_min"], _H["n_grid"]
H_STD, H_TESTED = _H["std_y"], _H["tested_y"]  # then psi, r
H_ADAPT, H_AWIN, H_ASCALE = _H["adaptive"], _H["adaptive_window"], _H["adaptive_scale"]
H_OCFG, H_OGRP, H_OLAB, H_OKF = (_H[k] for k in ("o_configs", "o_groups", "o_labels",
                                                 "o_kalman"))
H_SX, H_SGRID, H_SDET, H_SRAW, H_SANG, H_SVX, H_SHIST, H_SREP, H_SPEND, H_SBLK, H_SHELD = (
    _H[k] for k in ("s_filters", "s_grid", "s_detectors", "s_raw", "s_angles", "s_speeds",
                    "s_hist", "s_reports", "s_pending", "s_block", "s_held"))
H_SADAPT, H_NSTATE = _H["s_adaptive"], _H["n_state"]
H_EKF, H_TYRES, H_OEKF, H_SCOV = _H["ekf"], _H["ekf_tyres"], _H["o_ekf"], _H["s_cov"]
H_VEH = _H["m"]  # then iz, cf, cr, lf, lr, fzf, fzr, mu, shape, curvature
N_HEADER = len(_H)
S_STEP, S_STOPPED, S_NOK, S_ANGLE = (_S[k] for k in ("step", "stopped", "n_ok", "angle"))
S_TDET, S_DETB, S_DECIDED, S_LABEL = (_S[k] for k in ("t_det", "det_block", "decided",
                                                      "label"))
S_VIRTUAL, S_VALUE, S_YDR, S_PVY, S_PPSI = (_S[k] for k in ("virtual", "value", "y_dr",
                                                            "prev_vy", "prev_psi"))
S_ANCY, S_ANCDR, S_FIRED, S_STUCK = (_S[k] for k in ("anchor_y", "anchor_dr", "fired",
                                                     "stuck"))
S_BLOCKS, S_COMMITTED, S_NPEND = _S["blocks"], _S["committed"], _S["n_pending"]
N_SCALARS = len(_S)

N_GROUPS = len(GROUPS)
N_RESIDUALS = sum(len(s) for s in GROUPS.values())  # the scalar residual channels
N_SIGNALS = len(SIGNALS)
#: per group in ``p``: n states, n measured, measured columns (3), their states (3),
#: the states Y, vy, psi, r (-1: absent), channel of its first residual
G_NS, G_M, G_COLS, G_HIDX, G_STATES, G_CHAN, G_STRIDE = 0, 1, 2, 5, 8, 12, 13
#: per grid point and group in ``p``: Ad (4 x 4), Bd (4), K (4 x 3), sqrt(diag S) (3), the
#: a priori covariance P (4 x 4: the EKF's start)
K_AD, K_BD, K_GAIN, K_SSTD, K_P, K_STRIDE = 0, 16, 20, 32, 35, 51
#: per group in ``p`` (EKF): the process noise Q (4 x 4), the measurement noise R (3 x 3)
E_Q, E_R, E_STRIDE = 0, 16, 25
#: per configuration in ``p``: method (0 cusum, 1 glr), threshold, stuck level, threshold
#: of the adaptive law's residual
C_METHOD, C_H, C_Q, C_HA, C_STRIDE = 0, 1, 2, 3, 4
#: per configuration in the state's report block: false alarms, detection time, bits
R_FALSE, R_TDET, R_FIRED, R_STUCK, R_STRIDE = 0, 1, 2, 3, 4
#: alarm bits of a block: one per group (GROUPS order), one per stuck test, the adaptive
#: law's residual
B_STUCK = N_GROUPS
B_ADAPT = B_STUCK + N_SIGNALS
#: bits of an isolation signature: the isolation groups (ISOLATION_GROUPS order), then the
#: adaptive law's residual
N_ISOLATION = len(ISOLATION_GROUPS)
F_ADAPT = N_ISOLATION
#: the per-block outputs in the state: time, residuals, stuck statistics, config-0 bits,
#: the compensated offset of the adaptive law
O_TIME, O_RES, O_STAT, O_BITS = 0, 1, 1 + N_RESIDUALS, 1 + N_RESIDUALS + N_SIGNALS
O_OFFSET = O_BITS + 1
N_BLOCK_OUT = O_OFFSET + 1
PENDING = 2  # blocks waiting to be counted by the report (two at once when block <= 2)

#: isolation codes: 0 none, then the labels :func:`classify` can give
LABELS: tuple[str | None, ...] = (None, "actuator",
                                  *(f"sensor-bias:{s}" for s in SIGNALS),
                                  *(f"sensor-stuck:{s}" for s in SIGNALS))


def label_of(code: float) -> str | None:
    """The isolation label of a code (NaN or 0: None).

    Parameters
    ----------
    code
        Isolation code of the monitor (:data:`LABELS` index).
    """
    if not math.isfinite(code):
        return None
    return LABELS[int(code)]


def _label_table() -> list[float]:
    """``code[fired * 2**N_SIGNALS + stuck]`` and the isolated sensor signal of each code:
    :func:`classify` on every signature (``fired``: the isolation groups' bits, then the
    adaptive law's residual's, :data:`F_ADAPT`)."""
    table = []
    for fired, stuck in itertools.product(range(2 ** (N_ISOLATION + 1)),
                                          range(2 ** N_SIGNALS)):
        bits = tuple((fired >> n) & 1 for n in range(N_ISOLATION))
        label = classify(bits,  # type: ignore[arg-type]
                         tuple(s for n, s in enumerate(SIGNALS) if (stuck >> n) & 1),
                         bool((fired >> F_ADAPT) & 1))
        table.append(float(LABELS.index(label)))
    signal = [float(SIGNALS.index(lab.split(":")[1])) if lab and lab.startswith("sensor-")
              else -1.0 for lab in LABELS]
    return table + signal


def _groups() -> list[float]:
    out: list[float] = []
    chan = 0
    for signals in GROUPS.values():
        states = filter_states(signals)
        row = [-1.0] * G_STRIDE
        row[G_NS], row[G_M], row[G_CHAN] = len(states), len(signals), chan
        for i, sig in enumerate(signals):
            row[G_COLS + i] = SIGNALS.index(sig)
            row[G_HIDX + i] = states.index({"y": "Y", "psi": "psi", "r": "r"}[sig])
        for i, name in enumerate(STATE_NAMES):
            row[G_STATES + i] = states.index(name) if name in states else -1
        out += row
        chan += len(signals)
    return out


def grid_index(vx: float) -> int:
    """The speed-grid index of ``vx`` the linear filter's gain is scheduled on.

    Parameters
    ----------
    vx
        Longitudinal speed [m/s].
    """
    return max(1, round(vx / SPEED_GRID))


def _kalman(plant: Plant, config: DiagnosisConfig, block: int, g_min: int, n_grid: int
            ) -> list[float]:
    """The steady-state ``Ad, Bd, K, sqrt(diag S)`` of every group at every grid speed
    (:meth:`~ohmdrive.diagnosis.estimators.LinearKalman.matrices`)."""
    out = np.zeros((n_grid, N_GROUPS, K_STRIDE))
    for g, signals in enumerate(GROUPS.values()):
        f = cast(LinearKalman, make_filter(plant, config, signals, block))  # config: "kf"
        ns, m = len(f.states), len(signals)
        for i in range(n_grid):
            vx = max(SPEED_GRID, (g_min + i) * SPEED_GRID)
            ad, bd, p, k = f.matrices(vx)
            s_std = np.sqrt(np.diag(f.h @ p @ f.h.T) + np.diag(f.r_cov))
            row = out[i, g]
            for r in range(ns):
                row[K_AD + 4 * r: K_AD + 4 * r + ns] = ad[r]
                row[K_GAIN + 3 * r: K_GAIN + 3 * r + m] = k[r]
            row[K_BD: K_BD + ns] = bd[:, 0]
            row[K_SSTD: K_SSTD + m] = s_std
            for r in range(ns):
                row[K_P + 4 * r: K_P + 4 * r + ns] = p[r]
    return out.ravel().tolist()


def _ekf_noise(plant: Plant, config: DiagnosisConfig, block: int) -> list[float]:
    """Each group's ``Q`` and ``R`` (:class:`~ohmdrive.diagnosis.estimators.NoiseModel`,
    as :func:`~ohmdrive.diagnosis.monitor.make_filter` gives the filters)."""
    out = np.zeros((N_GROUPS, E_STRIDE))
    for g, signals in enumerate(GROUPS.values()):
        f = make_filter(plant, replace(config, estimator="kf"), signals, block)
        ns, m = len(f.states), len(signals)
        for r in range(ns):
            out[g, E_Q + 4 * r: E_Q + 4 * r + ns] = f.q_cov[r]
        for r in range(m):
            out[g, E_R + 3 * r: E_R + 3 * r + m] = f.r_cov[r]
    return out.ravel().tolist()


def pack_monitor(plant: Plant, config: DiagnosisConfig, speed_range: tuple[float, float],
                 onset: float | None = None,
                 detectors: Sequence[tuple[str, float]] = ()) -> FloatArray:
    """The monitor's packed parameters.

    Parameters
    ----------
    plant
        The nominal models.
    config
        Monitor options (configuration 0: its method and ``false_alarm_interval``; its
        ``estimator``, the steady-state ``kf`` or the ``ekf``).
    speed_range
        Lowest and highest longitudinal speed [m/s] of the run (the grid of gains).
    onset
        First fault's onset [s] for the report (None: fault-free).
    detectors
        Extra ``(method, false_alarm_interval)`` configurations run on the same residuals
        (a campaign's ROC).
    """
    block, half, lag = block_layout(plant, config.sample_time)
    td = block * plant.dt
    configs = [(config.method, config.false_alarm_interval), *detectors]
    cfg_rows: list[float] = []
    for method, interval in configs:
        cfg = replace(config, method=method,  # type: ignore[arg-type]
                      false_alarm_interval=interval)
        cfg_rows += [float(METHODS.index(cfg.method)),
                     threshold(cfg.method, interval, n_channels(plant.adaptive)),
                     stuck_level(cfg, plant, block) if block >= 2 else -math.inf,
                     adaptive_threshold(interval, n_channels(True)) if plant.adaptive
                     else math.inf]
    g_lo, g_hi = grid_index(min(speed_range)), grid_index(max(speed_range))
    n_grid = g_hi - g_lo + 1
    anchor = round(ANCHOR_LOOKBACK / td)
    hist = anchor + 2
    nring = (2 * block + lag) // block + 2
    n_cfg = len(configs)
    window = config.window
    lim = plant.limits
    std = raw_std(plant)
    tested = stuck_tested(plant, block)
    groups, labels = _groups(), _label_table()
    kalman = _kalman(plant, replace(config, estimator="kf"), block, g_lo, n_grid)
    ekf_noise = _ekf_noise(plant, config, block)
    o_cfg = N_HEADER
    o_grp = o_cfg + len(cfg_rows)
    o_lab = o_grp + len(groups)
    o_kf = o_lab + len(labels)
    o_ekf = o_kf + len(kalman)
    sizes = {"filters": 4 * N_GROUPS, "grid": N_GROUPS,
             "detectors": n_cfg * N_RESIDUALS * (2 + window), "raw": block * N_SIGNALS,
             "angles": nring * block, "speeds": nring, "hist": 2 * hist,
             "reports": n_cfg * R_STRIDE, "pending": PENDING * (2 + n_cfg),
             "block": N_BLOCK_OUT, "held": N_MEASUREMENT,
             "adaptive": (adaptive_window_blocks(config) + 1 + n_cfg) if plant.adaptive
             else 0, "cov": 16 * N_GROUPS}
    offsets, at = {}, N_SCALARS
    for name, size in sizes.items():
        offsets[f"s_{name}"] = float(at)
        at += size
    header = MonitorParams(
        block=block, half=half, lag=lag, dt=plant.dt, td=td, warmup=config.warmup,
        isolation_window=config.isolation_window, nu=config.nu, window=window,
        n_configs=n_cfg, reconfigure=float(config.reconfigure), anchor=anchor, hist=hist,
        nring=nring, has_limits=float(lim is not None),
        steer_max=lim.steer_max if lim else math.inf,
        bandwidth=lim.bandwidth if lim else 0.0, rate_max=lim.rate_max if lim else math.inf,
        onset=math.nan if onset is None else onset, grid_min=g_lo, n_grid=n_grid,
        std_y=std[0], std_psi=std[1], std_r=std[2], tested_y=float(tested[0]),
        tested_psi=float(tested[1]), tested_r=float(tested[2]),
        adaptive=float(plant.adaptive), adaptive_window=adaptive_window_blocks(config),
        adaptive_scale=ADAPTIVE.scale, ekf=float(config.estimator == "ekf"),
        ekf_tyres=float(plant.tyres is not None), **_vehicle(plant), o_configs=o_cfg,
        o_groups=o_grp, o_labels=o_lab, o_kalman=o_kf, o_ekf=o_ekf, n_state=at, **offsets)
    return np.array([*astuple(header), *cfg_rows, *groups, *labels, *kalman, *ekf_noise],
                    dtype=np.float64)


def _vehicle(plant: Plant) -> dict[str, float]:
    """The EKF model's parameters (:class:`MonitorParams` ``m`` ... ``curvature``): the
    vehicle's, the axle loads of :class:`~ohmdrive.diagnosis.estimators.ExtendedKalman`'s
    model, the tyres' (NaN without magic-formula tyres)."""
    v, tyres = plant.params, plant.tyres
    load = v.m * GRAVITY / v.wheelbase
    return {"m": v.m, "iz": v.iz, "cf": v.cf, "cr": v.cr, "lf": v.lf, "lr": v.lr,
            "fzf": load * v.lr, "fzr": load * v.lf,
            "mu": tyres.mu if tyres else math.nan, "shape": tyres.shape if tyres else math.nan,
            "curvature": tyres.curvature if tyres else math.nan}


def initial_state(p: FloatArray) -> FloatArray:
    """The monitor's state before its first step.

    Parameters
    ----------
    p
        Packed parameters (:func:`pack_monitor`).
    """
    s = np.zeros(int(p[H_NSTATE]))
    s[S_TDET] = s[S_VALUE] = math.nan
    s[S_VIRTUAL] = -1.0
    s[int(p[H_SGRID]): int(p[H_SGRID]) + N_GROUPS] = -1.0
    rep = int(p[H_SREP])
    for c in range(int(p[H_NCFG])):
        s[rep + c * R_STRIDE + R_TDET] = math.nan
    return s


def residual_names(tested: Sequence[bool], adaptive: bool = False
                   ) -> tuple[list[str], list[str]]:
    """Names of the per-block residuals and alarm flags, in the state's output order
    (``res_GROUP_SIGNAL``, ``res_stuck_SIGNAL`` of the tested signals, ``res_adaptive``;
    ``alarm_GROUP``, ``alarm_stuck-SIGNAL``, ``alarm_adaptive``).

    Parameters
    ----------
    tested
        Which signals have a stuck test (:func:`~ohmdrive.diagnosis.monitor.stuck_tested`).
    adaptive
        Whether the adaptive law's residual is there (``Plant.adaptive``).
    """
    res = [f"res_{g}_{s}" for g, sig in GROUPS.items() for s in sig]
    res += [f"res_stuck_{s}" for s, on in zip(SIGNALS, tested, strict=True) if on]
    alarms = [f"alarm_{g}" for g in GROUPS]
    alarms += [f"alarm_{STUCK_PREFIX}{s}" for s, on in zip(SIGNALS, tested, strict=True) if on]
    if adaptive:
        res.append(f"res_{ADAPTIVE_GROUP}")
        alarms.append(f"alarm_{ADAPTIVE_GROUP}")
    return res, alarms
