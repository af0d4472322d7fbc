"""The monitor on a simulated scenario: its metrics entry and trace columns, and the online
monitor of a scenario that reconfigures."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ohmdrive.diagnosis.monitor import (
    DiagnosisConfig,
    DiagnosisReport,
    Plant,
    block_count,
    block_layout,
)
from ohmdrive.diagnosis.online import OnlineMonitor
from ohmdrive.sim.result import SimulationResult
from ohmdrive.sim.simulate import ClosedLoop
from ohmdrive.vehicle.base import Measurement

if TYPE_CHECKING:
    from ohmdrive.scenario import Scenario


def plant_of(s: Scenario) -> Plant:
    """What the monitor knows of the scenario's car: its nominal models.

    Parameters
    ----------
    s
        The scenario.
    """
    return Plant(s.model, s.params, s.tyres, s.limits, s.sensors, s.dt,
                 adaptive=s.controller == "rbf-ftc")


def speed_range(s: Scenario) -> tuple[float, float]:
    """Lowest and highest longitudinal speed [m/s] of the scenario's speed profile.

    Parameters
    ----------
    s
        The scenario.
    """
    return min(s.speed.speeds), max(s.speed.speeds)


def tested_seconds(s: Scenario, config: DiagnosisConfig) -> float:
    """Seconds of a whole fault-free run of ``s`` that the monitor tests: its blocks after
    the warm-up.

    Parameters
    ----------
    s
        The scenario.
    config
        Monitor options (block length and warm-up).
    """
    plant = plant_of(s)
    block, half, lag = block_layout(plant, config.sample_time)
    n = block_count(round(s.duration / s.dt) + 1, plant, config.sample_time)
    times = (np.arange(1, n + 1) * block - half + block - 1 + lag) * s.dt
    return float(np.count_nonzero(times >= config.warmup)) * config.sample_time


def with_monitor(s: Scenario, loop: ClosedLoop) -> ClosedLoop:
    """``loop`` with an :class:`OnlineMonitor` if ``s`` reconfigures (``[diagnosis]
    reconfigure = true``), else unchanged.

    Parameters
    ----------
    s
        The scenario.
    loop
        Its closed loop.
    """
    if s.diagnosis is None or not s.diagnosis.reconfigure:
        return loop
    return replace(loop, monitor=OnlineMonitor(plant_of(s), s.diagnosis, speed_range(s)))


def diagnose_scenario(s: Scenario, result: SimulationResult,
                      config: DiagnosisConfig | None = None) -> DiagnosisReport:
    """Run the monitor (``config``, default the scenario's) over a simulation of ``s``.

    The compiled monitor (:class:`~ohmdrive.diagnosis.online.OnlineMonitor`, the leaves the
    batch kernel runs) reads the trace step by step as it would have read the closed loop:
    the sensed signals of each step and the previous step's command. On a reconfigured run
    this is the online monitor's report: the monitor reads the raw sensed signals, which
    the trace records. The onset is the first injected fault's instant (``[fault]`` or
    ``[[faults]]``), None without a fault.

    Parameters
    ----------
    s
        The scenario.
    result
        Its simulation.
    config
        Monitor options (default: the scenario's).
    """
    cfg = config if config is not None else (s.diagnosis or DiagnosisConfig())
    monitor = OnlineMonitor(plant_of(s), cfg, speed_range(s))
    t = result.t
    last = t.size if result.diverged_at is None else int(np.searchsorted(
        t, result.diverged_at + 1e-12))
    nan = math.nan
    command = result["delta_cmd"]
    y, psi, r, vx = (result[c] for c in ("y_meas", "psi_meas", "r_meas", "vx"))
    unknown = np.full(t.size, nan)  # no adaptive estimates
    theta, h = result.get("theta_hat", unknown), result.get("h_hat", unknown)
    for k in range(last):  # what the monitor read at each step's first stage
        sensed = Measurement(pos=float(y[k]), vel=nan, yaw=float(psi[k]),
                             yaw_rate=float(r[k]), vy=nan, station=nan, station_rate=nan,
                             vx=float(vx[k]), ax=nan)
        monitor(float(t[k]), sensed, float(command[k - 1]) if k else nan, float(theta[k]),
                float(h[k]))
    return monitor.report(result.fault_onset)


def with_diagnosis(s: Scenario, result: SimulationResult, metrics: dict[str, object]
                   ) -> SimulationResult:
    """If ``s`` enables diagnosis: add ``metrics["diagnosis"]`` and return ``result`` with
    the residuals and alarm flags as extra signals; else return ``result`` unchanged.

    Parameters
    ----------
    s
        The scenario.
    result
        Its simulation.
    metrics
        Its metrics, completed in place.
    """
    if s.diagnosis is None:
        return result
    report = diagnose_scenario(s, result)
    metrics["diagnosis"] = report.metrics()
    return replace(result, signals={**result.signals, **report.trace_columns(result.t)})
