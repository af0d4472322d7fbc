"""Diagnosis campaigns: the monitor's statistics over the runs of a sweep file (issue 13).

A campaign is a sweep file (:mod:`ohmdrive.sweep.spec`, ``docs/sweep.md``): a base scenario
and axes; each fault case is a value of a ``faults`` axis. Every run is simulated with
:func:`ohmdrive.sim.simulate` (in a process pool) with its own sensor-noise seed (its
scenario number plus ``seed_offset``), then the offline monitor runs over its trace once
per method and per target mean time between false alarms of :data:`INTERVALS` (the
filters once, the detectors at every threshold). A fault that changes nothing (``p = 1``,
``value = 0``, ...) makes a fault-free run: no onset, every alarm a false one.

The statistics (:func:`summarise`): per fault case, the detection delay distribution,
missed detections (no alarm from the onset to the end of the run) and isolation; false
alarms per hour of fault-free driving (the fault-free runs after the warm-up, and the
faulted runs before their onset); the isolation confusion matrix; ROC curves (detection
probability against the measured false-alarm rate as the threshold moves).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields, replace
from typing import Any

import numpy as np

from ohmdrive.diagnosis.detection import METHODS
from ohmdrive.diagnosis.monitor import (
    DiagnosisConfig,
    bank_detect,
    bank_residuals,
    conclude,
    diagnose,
    make_blocks,
)
from ohmdrive.diagnosis.run import plant_of
from ohmdrive.faults import Fault
from ohmdrive.scenario import apply_overrides, build_closed_loop, parse_scenario
from ohmdrive.sim import simulate
from ohmdrive.sweep.spec import SweepSpec, spec_from_payload

# s: the targets of the ROC curves (the thresholds follow from the calibration)
INTERVALS = (3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3600.0, 1e4, 1e5, 1e6, 1e7)
FAULT_FREE = "fault-free"
MISSED = "missed"
NOT_ISOLATED = "not isolated"
Row = dict[str, Any]


def expected_label(fault: Fault | None) -> str | None:
    """The label a perfect monitor gives ``fault`` (None: fault-free).

    Parameters
    ----------
    fault
        The run's first fault, None without one.
    """
    if fault is None:
        return None
    if fault.path == "actuator":
        return "actuator"
    kind = "stuck" if fault.kind in ("sensor-stuck", "sensor-dropout") else "bias"
    return f"sensor-{kind}:{fault.signal}"  # type: ignore[attr-defined]


def case_name(fault: Fault | None) -> str:
    """``KIND key=value ...`` of a fault's own keys (not its times); ``fault-free``.

    Parameters
    ----------
    fault
        The run's first fault, None without one.
    """
    if fault is None:
        return FAULT_FREE
    keys = [f"{f.name}={getattr(fault, f.name):g}" if isinstance(getattr(fault, f.name), float)
            else f"{f.name}={getattr(fault, f.name)}"
            for f in fields(fault) if f.name not in ("t", "t_end")
            and getattr(fault, f.name) != f.default]
    return " ".join([fault.kind, *keys])


def run_one(job: tuple[dict[str, Any], int, str, int, float]) -> Row:
    """Simulate and diagnose one run of a campaign (a process-pool task).

    Parameters
    ----------
    job
        ``(sweep payload, scenario number, controller, seed offset, default interval)``.
    """
    payload, i, controller, seed_offset, interval = job
    spec = spec_from_payload(payload)
    draws = spec.random_values() if spec.random_axes else None
    values = copy.deepcopy(spec.axis_values(i, draws))
    data = apply_overrides(spec.scenario_data(values, controller),
                           {"sensors.seed": seed_offset + i})
    data.pop("diagnosis", None)  # offline here: reconfiguration is measured elsewhere
    s = parse_scenario(data, source=spec.base_source)
    t0 = time.perf_counter()
    result = simulate(build_closed_loop(s), s.duration, s.dt)
    t1 = time.perf_counter()
    plant = plant_of(s)
    fault = min(result.faults, key=lambda f: f.t) if result.faults else None
    onset = result.fault_onset
    base = DiagnosisConfig(false_alarm_interval=interval)
    diagnose(result, plant, base, onset=onset)  # timed: one monitor at the default
    t2 = time.perf_counter()
    blocks = make_blocks(result, plant, base.sample_time)
    residuals = bank_residuals(blocks, plant, base)
    outcomes: dict[str, dict[str, list[Any]]] = {}
    for method in METHODS:
        outcomes[method] = {}
        for target in sorted({*INTERVALS, interval}):
            cfg = replace(base, method=method, false_alarm_interval=target)
            alarms = bank_detect(residuals, blocks.times, plant, cfg, blocks.block)
            rep = conclude(blocks.times, residuals, alarms, cfg, onset)
            outcomes[method][repr(target)] = [rep.detected_at, rep.detection_delay,
                                              rep.isolated, rep.false_alarms]
    error = np.abs(result["error"])
    after = result.t >= (onset if onset is not None else 0.0)
    return {"scenario": i, "controller": controller,
            "road": str(values.get("reference", {}).get("kind", "base"))
            if isinstance(values.get("reference"), Mapping) else "base",
            "vx": float(s.speed.speeds[0]), "case": case_name(fault),
            "expected": expected_label(fault), "onset": onset,
            "duration": float(result.t[-1]), "warmup": base.warmup,
            "max_error_after_onset": float(np.nanmax(error[after])),
            "steps": len(result.t) - 1, "simulate_s": t1 - t0, "diagnose_s": t2 - t1,
            "outcomes": outcomes}


def run_campaign(spec: SweepSpec, *, workers: int = 2, seed_offset: int = 0,
                 interval: float = 3600.0,
                 progress: Callable[[int, int], None] | None = None) -> list[Row]:
    """Every run of ``spec`` with every controller, in ``workers`` processes.

    Parameters
    ----------
    spec
        The campaign.
    workers
        Processes (1: in this process).
    seed_offset
        Added to the scenario number to give each run's sensor-noise seed.
    interval
        The default target mean time between false alarms [s].
    progress
        Called as ``progress(done, total)`` after each run.
    """
    payload = spec.payload()
    jobs = [(payload, i, c, seed_offset, interval) for i in range(spec.n_scenarios)
            for c in spec.controllers]
    rows: list[Row] = []
    if workers <= 1:
        for job in jobs:
            rows.append(run_one(job))
            if progress is not None:
                progress(len(rows), len(jobs))
        return rows
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for row in pool.map(run_one, jobs, chunksize=1):
            rows.append(row)
            if progress is not None:
                progress(len(rows), len(jobs))
    return rows


def _outcome(row: Row, method: str, target: float) -> tuple[float | None, str | None, int]:
    det, delay, label, false_alarms = row["outcomes"][method][repr(target)]
    del det
    return delay, label, int(false_alarms)


def false_alarm_rate(rows: Sequence[Row], method: str, target: float) -> dict[str, float]:
    """False alarms and hours of fault-free driving (after the warm-up): the fault-free runs,
    and the faulted runs before their onset.

    Parameters
    ----------
    rows
        The campaign's runs.
    method
        Detector.
    target
        Target mean time between false alarms [s].
    """
    alarms, seconds = 0, 0.0
    for row in rows:
        end = row["duration"] if row["onset"] is None else row["onset"]
        seconds += max(0.0, end - row["warmup"])
        alarms += _outcome(row, method, target)[2]
    hours = seconds / 3600.0
    return {"false_alarms": alarms, "hours": hours,
            "per_hour": alarms / hours if hours > 0 else math.nan}


def case_stats(rows: Sequence[Row], method: str, target: float) -> dict[str, Row]:
    """Per fault case: runs, missed, delay median / p95 / max [s], isolated correctly.

    Parameters
    ----------
    rows
        The campaign's runs.
    method
        Detector.
    target
        Target mean time between false alarms [s].
    """
    out: dict[str, Row] = {}
    for case in sorted({r["case"] for r in rows if r["expected"] is not None}):
        mine = [r for r in rows if r["case"] == case]
        got = [_outcome(r, method, target) for r in mine]
        delays = [d for d, _, _ in got if d is not None]
        out[case] = {"runs": len(mine), "missed": len(mine) - len(delays),
                     "missed_rate": (len(mine) - len(delays)) / len(mine),
                     "delay_median": float(np.median(delays)) if delays else None,
                     "delay_p95": float(np.percentile(delays, 95)) if delays else None,
                     "delay_max": float(np.max(delays)) if delays else None,
                     "delays": delays, "expected": mine[0]["expected"],
                     "isolated_correctly": sum(1 for (_, lab, _), r in zip(got, mine,
                                                                            strict=True)
                                               if lab == r["expected"])}
    return out


def confusion(rows: Sequence[Row], method: str, target: float) -> dict[str, dict[str, int]]:
    """``{expected label: {reported label, "missed" or "not isolated": count}}`` over the
    faulted runs.

    Parameters
    ----------
    rows
        The campaign's runs.
    method
        Detector.
    target
        Target mean time between false alarms [s].
    """
    out: dict[str, dict[str, int]] = {}
    for row in rows:
        if row["expected"] is None:
            continue
        delay, label, _ = _outcome(row, method, target)
        got = MISSED if delay is None else (label or NOT_ISOLATED)
        cell = out.setdefault(row["expected"], {})
        cell[got] = cell.get(got, 0) + 1
    return out


def roc(rows: Sequence[Row], method: str) -> dict[str, list[float]]:
    """ROC points per threshold (:data:`INTERVALS`): measured false alarms per hour and the
    detection probability of each fault case (``"all"``: every faulted run).

    Parameters
    ----------
    rows
        The campaign's runs.
    method
        Detector.
    """
    out: dict[str, list[float]] = {"interval": [], "false_alarms_per_hour": []}
    cases = sorted({r["case"] for r in rows if r["expected"] is not None})
    for target in INTERVALS:
        out["interval"].append(target)
        out["false_alarms_per_hour"].append(false_alarm_rate(rows, method, target)["per_hour"])
        for case in [*cases, "all"]:
            mine = [r for r in rows if r["expected"] is not None
                    and (case == "all" or r["case"] == case)]
            hit = sum(1 for r in mine if _outcome(r, method, target)[0] is not None)
            out.setdefault(case, []).append(hit / len(mine) if mine else math.nan)
    return out


def summarise(rows: Sequence[Row], interval: float) -> dict[str, Any]:
    """Every statistic of a campaign at the default ``interval`` [s], and the ROC curves.

    Parameters
    ----------
    rows
        The campaign's runs.
    interval
        The default target mean time between false alarms [s].
    """
    steps = sum(r["steps"] for r in rows)
    sim = sum(r["simulate_s"] for r in rows)
    diag = sum(r["diagnose_s"] for r in rows)
    out: dict[str, Any] = {
        "runs": len(rows), "interval": interval,
        "steps_per_second": {"diagnosis_off": steps / sim if sim else math.nan,
                             "diagnosis_on": steps / (sim + diag) if sim + diag else math.nan},
    }
    for method in METHODS:
        cases = case_stats(rows, method, interval)
        faulted = [r for r in rows if r["expected"] is not None]
        correct = sum(c["isolated_correctly"] for c in cases.values())
        out[method] = {"false_alarms": false_alarm_rate(rows, method, interval),
                       "cases": cases, "confusion": confusion(rows, method, interval),
                       "isolation_accuracy": correct / len(faulted) if faulted else math.nan,
                       "roc": roc(rows, method)}
    return out


def _s(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def markdown(summary: Mapping[str, Any]) -> str:
    """The campaign's tables (per case, false alarms, confusion, throughput) in Markdown.

    Parameters
    ----------
    summary
        :func:`summarise`'s output.
    """
    lines = [f"Runs: {summary['runs']}; default false_alarm_interval = "
             f"{summary['interval']:g} s.", ""]
    sps = summary["steps_per_second"]
    lines += [f"Throughput (simulate, one process): {sps['diagnosis_off']:,.0f} scenario-steps/s "
              f"without the monitor, {sps['diagnosis_on']:,.0f} with one offline monitor.", ""]
    for method in METHODS:
        m = summary[method]
        fa = m["false_alarms"]
        lines += [f"### {method}", "",
                  f"False alarms: {fa['false_alarms']} in {fa['hours']:.2f} h of fault-free "
                  f"driving = {fa['per_hour']:.2f} per hour. Isolation accuracy over the "
                  f"faulted runs (a miss counts as wrong): {m['isolation_accuracy']:.1%}.", "",
                  "| fault | runs | missed | delay median / p95 / max (s) | isolated |",
                  "|---|---|---|---|---|"]
        for case, c in m["cases"].items():
            lines.append(f"| {case} | {c['runs']} | {c['missed']} ({c['missed_rate']:.1%}) | "
                         f"{_s(c['delay_median'])} / {_s(c['delay_p95'])} / "
                         f"{_s(c['delay_max'])} | {c['isolated_correctly']} "
                         f"({c['isolated_correctly'] / c['runs']:.0%}) |")
        conf = m["confusion"]
        cols = sorted({k for row in conf.values() for k in row})
        lines += ["", "Confusion (rows: the injected fault's label; columns: reported):", "",
                  "| injected | " + " | ".join(cols) + " |",
                  "|---|" + "---|" * len(cols)]
        for exp in sorted(conf):
            lines.append(f"| {exp} | " + " | ".join(str(conf[exp].get(c, 0)) for c in cols)
                         + " |")
        lines.append("")
    return "\n".join(lines)
