"""Scalar metrics of a simulation (defined in ``docs/metrics.md``).

All metrics are over the *evaluation window* ``t >= settle_time``, which excludes the
initial transient, except ``rms_error_after_fault`` (over ``t >= t_fault``, the fault
transient included). Errors are ``e = y - y_ref`` of the tracked lateral position.
Metrics that do not apply (tracking errors of an open-loop run, the after-fault RMS of a run
without fault) are ``None``.
"""

from __future__ import annotations

import math

import numpy as np

from ohmdrive.sim.result import FloatArray, SimulationResult

METRIC_NAMES = ("rms_error", "max_error", "rms_error_after_fault", "peak_steer",
                "peak_steer_cmd", "peak_steer_rate")


def _rms(x: FloatArray) -> float:
    """RMS, NaN (reported as None) for no samples (a run that diverged before the window)."""
    return float(np.sqrt(np.mean(x**2))) if x.size else math.nan


def _peak(x: FloatArray) -> float:
    """Largest magnitude, NaN (reported as None) for no samples."""
    return float(np.max(np.abs(x))) if x.size else math.nan


def _or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def compute_metrics(result: SimulationResult, settle_time: float
                    ) -> dict[str, float | bool | None]:
    """Metrics of ``result`` with the initial transient ``t < settle_time`` excluded.

    Parameters
    ----------
    result
        The simulation.
    settle_time
        Start of the evaluation window [s].

    Returns
    -------
    dict
        ``rms_error`` [m], ``max_error`` [m] (largest ``|e|``), ``rms_error_after_fault`` [m],
        ``peak_steer`` [rad] (largest applied road-wheel ``|delta|``), ``peak_steer_cmd``
        [rad] (largest commanded ``|v|``), ``peak_steer_rate`` [rad/s] (largest
        ``|d delta/dt|`` by forward differences between samples); ``diverged`` (bool) and
        ``diverged_at`` [s]. The metrics of a diverged run are taken over the samples before
        it stopped.
    """
    last = (len(result.t) if result.diverged_at is None
            else int(np.searchsorted(result.t, result.diverged_at)) + 1)
    t = result.t[:last]
    window = t >= settle_time - 1e-12
    err = result["error"][:last]
    closed_loop = bool(np.all(np.isfinite(result["y_ref"][:last])))
    delta = result["delta"][:last]
    rate = np.abs(np.diff(delta)) / np.diff(t)
    out: dict[str, float | None] = {
        "rms_error": _rms(err[window]) if closed_loop else None,
        "max_error": _peak(err[window]) if closed_loop else None,
        "rms_error_after_fault": None,
        "peak_steer": _peak(delta[window]),
        "peak_steer_cmd": _peak(result["delta_cmd"][:last][window]),
        "peak_steer_rate": _peak(rate[window[1:]]),
    }
    onset = result.fault_onset
    if onset is not None and closed_loop:
        out["rms_error_after_fault"] = _rms(err[t >= onset - 1e-12])
    metrics: dict[str, float | bool | None] = {
        k: (None if v is None else _or_none(v)) for k, v in out.items()}
    metrics["diverged"] = result.diverged_at is not None
    metrics["diverged_at"] = result.diverged_at
    metrics.update(result.diagnostics)  # controller counters (MPC: docs/metrics.md)
    return metrics
