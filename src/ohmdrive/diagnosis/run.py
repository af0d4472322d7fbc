"""The monitor on a simulated scenario: its metrics entry and trace columns."""

from __future__ import annotations

from dataclasses import replace

from ohmdrive.diagnosis.monitor import DiagnosisConfig, DiagnosisReport, Plant, diagnose
from ohmdrive.scenario import Scenario
from ohmdrive.sim.result import SimulationResult


def plant_of(s: Scenario) -> Plant:
    """What the monitor knows of the scenario's car: its nominal models."""
    return Plant(s.model, s.params, s.tyres, s.limits, s.sensors, s.dt)


def diagnose_scenario(s: Scenario, result: SimulationResult,
                      config: DiagnosisConfig | None = None) -> DiagnosisReport:
    """Run the monitor (``config``, default the scenario's) over a simulation of ``s``.

    The onset is the injected fault's instant (``[fault] t``), None without a fault.
    """
    cfg = config if config is not None else (s.diagnosis or DiagnosisConfig())
    onset = None if result.fault is None else result.fault.t
    return diagnose(result, plant_of(s), cfg, onset=onset)


def with_diagnosis(s: Scenario, result: SimulationResult, metrics: dict[str, object]
                   ) -> SimulationResult:
    """If ``s`` enables diagnosis: add ``metrics["diagnosis"]`` and return ``result`` with
    the residuals and alarm flags as extra signals; else return ``result`` unchanged."""
    if s.diagnosis is None:
        return result
    report = diagnose_scenario(s, result)
    metrics["diagnosis"] = report.metrics()
    return replace(result, signals={**result.signals, **report.trace_columns(result.t)})
