"""The batch kernel's data layout: per-scenario scalars, metrics, failure bits, traces.

The columns of :class:`RunParams` and :class:`RunMetrics` are their fields' positions:
derived, not numbered by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.compiled import field_columns
from ohmdrive.sensors import N_CHANNELS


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
    preview_time
        The controller's preview time [s] (0: it tracks the centre of gravity): for the
        traced gain of its tracked output.
    """

    settle_time: float
    fault_t: float
    has_fault: float
    steer_max: float
    rate_max: float
    bandwidth: float
    lag: float
    preview_time: float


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
    detected_at, isolated, false_alarms, detection_delay
        The last fields, in the order of
        :func:`~ohmdrive.diagnosis.leaves.monitor_report`'s output: the fault monitor's
        report (``[diagnosis]``; NaN without it): first alarm at or
        after the first fault's onset [s], isolation code
        (:data:`~ohmdrive.diagnosis.packing.LABELS`), alarms before the onset, and the
        delay [s]; NaN where the report has None.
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
    detected_at: float
    isolated: float
    false_alarms: float
    detection_delay: float



RUN_COLUMNS = field_columns(RunParams)
METRIC_COLUMNS = field_columns(RunMetrics)
OUT_NAMES: tuple[str, ...] = tuple(METRIC_COLUMNS)
_P = RUN_COLUMNS
_O = METRIC_COLUMNS
P_SETTLE, P_FAULT_T, P_HAS_FAULT = _P["settle_time"], _P["fault_t"], _P["has_fault"]
P_SMAX, P_RMAX, P_BW, P_LAG = _P["steer_max"], _P["rate_max"], _P["bandwidth"], _P["lag"]
P_PREVIEW = _P["preview_time"]
O_RMS, O_MAX, O_RMSF, O_MAXF = (_O["rms_error"], _O["max_error"],
                                _O["rms_error_after_fault"], _O["max_error_after_fault"])
O_PS, O_PSC, O_PSR = _O["peak_steer"], _O["peak_steer_cmd"], _O["peak_steer_rate"]
O_TH, O_H, O_FAIL_T = _O["theta_hat_end"], _O["h_hat_end"], _O["fail_time"]
#: the diagnosis metrics: the last fields, in the order the monitor's report writes them
O_DIAG = _O["detected_at"]
O_DIAG_END = len(OUT_NAMES)
DIAGNOSIS_NAMES: tuple[str, ...] = OUT_NAMES[O_DIAG:]

# Failure bits and the bounds vector.
FAIL_DIVERGED = 1
FAIL_LEFT_LANE = 2
FAIL_ESTIMATES = 4
B_ERROR, B_LANE, B_ESTIMATE = range(3)

#: The signals of a step's first stage that both runners record (``simulate`` every step,
#: the batch kernel every ``every``-th): names as in :class:`~ohmdrive.sim.SimulationResult`
#: (``tracked_gain``: the nominal input gain ``g`` of the controller's tracked output, which
#: ``theta_f = g p`` and ``h_f = g d`` of eq. (12) multiply; ``y_meas`` ...: what the
#: sensors gave, before a reconfiguring monitor).
TRACE_NAMES: tuple[str, ...] = ("t", "y_ref", "y_ref_dot", "y_ref_ddot", "y", "y_dot",
                                "delta_cmd", "delta", "vx", "tracked_gain", "y_meas",
                                "psi_meas", "r_meas")
_T = {name: i for i, name in enumerate(TRACE_NAMES)}
T_T, T_REF, T_REF_DOT, T_REF_DDOT = _T["t"], _T["y_ref"], _T["y_ref_dot"], _T["y_ref_ddot"]
T_POS, T_VEL, T_CMD, T_DELTA = _T["y"], _T["y_dot"], _T["delta_cmd"], _T["delta"]
T_VX, T_GAIN = _T["vx"], _T["tracked_gain"]
T_POS_MEAS, T_YAW_MEAS, T_R_MEAS = _T["y_meas"], _T["psi_meas"], _T["r_meas"]
#: Then, in the batch kernel's traces, per sensor channel (:data:`ohmdrive.sensors.CHANNELS`)
#: the error the sensor faults add (faulted minus healthy reading) and the valid flag (NaN
#: without sensors), then the augmented state.
T_FAULT = len(TRACE_NAMES)
T_VALID = T_FAULT + N_CHANNELS
N_TRACE_FIXED = T_VALID + N_CHANNELS
