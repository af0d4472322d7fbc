"""Diagnosis campaigns: the monitor's statistics over the runs of a sweep file (issue 13).

A campaign is a sweep file (:mod:`ohmdrive.sweep.spec`, ``docs/sweep.md``): a base scenario
and axes; each fault case is a value of a ``faults`` axis. Every run is integrated by the
batch runner (:func:`ohmdrive.sim.batch.simulate_batch`) with its own sensor-noise seed (its
scenario number plus ``seed_offset``) and the compiled monitor in its kernel
(:mod:`ohmdrive.diagnosis.leaves`): the filters once, the detectors of every method at
every target mean time between false alarms of :data:`INTERVALS` (:func:`detectors`), each
with its own report. They equal the offline monitor over the run's trace
(``tests/diagnosis/test_batch_diagnosis.py``). A fault that changes nothing (``p = 1``,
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
from dataclasses import fields
from typing import Any

import numpy as np

from ohmdrive.diagnosis.detection import METHODS
from ohmdrive.diagnosis.monitor import DiagnosisConfig
from ohmdrive.diagnosis.packing import label_of
from ohmdrive.faults import Fault
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario
from ohmdrive.sim.batch import BatchResult, simulate_batch
from ohmdrive.sim.layout import FAIL_DIVERGED
from ohmdrive.sweep.spec import SweepSpec

# s: the targets of the ROC curves (the thresholds follow from the calibration)
INTERVALS = (3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3600.0, 1e4, 1e5, 1e6, 1e7)
FAULT_FREE = "fault-free"
MISSED = "missed"
NOT_ISOLATED = "not isolated"
Row = dict[str, Any]


def missed_upper_bound(missed: int, runs: int, level: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound of the missed-detection probability.

    ``missed`` of ``runs`` missed: the probability ``p`` at which seeing ``missed`` or fewer
    has probability ``1 - level`` (0 of 300 gives 1.0 %, the "rule of three").

    Parameters
    ----------
    missed
        Runs without a detection.
    runs
        Runs (> 0).
    level
        Confidence level.
    """
    from scipy.stats import beta

    return 1.0 if missed >= runs else float(beta.ppf(level, missed + 1, runs - missed))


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


def _scenario(spec: SweepSpec, draws: Any, i: int, controller: str, seed_offset: int,
              interval: float) -> tuple[Scenario, dict[str, Any]]:
    """Run ``i`` of the campaign with ``controller``: its own sensor-noise seed and the
    monitor at configuration 0 (CUSUM at ``interval``, no reconfiguration, the base
    scenario's ``estimator``)."""
    values = copy.deepcopy(spec.axis_values(i, draws))
    data = apply_overrides(spec.scenario_data(values, controller),
                           {"sensors.seed": seed_offset + i})
    estimator = dict(data.get("diagnosis") or {}).get("estimator", "kf")
    # the monitor observes: reconfiguration is measured elsewhere (bench_diagnosis_reconfig)
    data["diagnosis"] = {"method": "cusum", "false_alarm_interval": interval,
                         "reconfigure": False, "estimator": estimator}
    return parse_scenario(data, source=spec.base_source), values


def detectors(interval: float) -> list[tuple[str, float]]:
    """The detector configurations of a campaign: every method at every target of
    :data:`INTERVALS` and at the default ``interval`` [s].

    Parameters
    ----------
    interval
        The default target mean time between false alarms [s].
    """
    return [(m, target) for m in METHODS for target in sorted({*INTERVALS, interval})]


def _row(s: Scenario, values: dict[str, Any], i: int, controller: str, interval: float,
         res: BatchResult, k: int, configs: list[tuple[str, float]]) -> Row:
    """The campaign row of run ``k`` of a batch."""
    faults = [f for f in s.faults if not f.is_null]
    fault = min(faults, key=lambda f: f.t) if faults else None
    onset = fault.t if fault is not None else None
    outcomes: dict[str, dict[str, list[Any]]] = {m: {} for m in METHODS}
    if res.outcomes is None:  # simulate_batch gives them whenever detectors are asked for
        raise RuntimeError("the batch runner returned no detector outcomes")
    for c, (method, target) in enumerate(configs):
        det, code, false_alarms, delay = res.outcomes[k, c].tolist()
        outcomes[method][repr(target)] = [_opt(det), _opt(delay), label_of(code),
                                          int(false_alarms)]
    after = res.metrics["max_error_after_fault" if onset is not None else "max_error"][k]
    steps = round(s.duration / s.dt)
    ended = res.fail_time[k] if res.status[k] & FAIL_DIVERGED else s.duration  # stopped
    return {"scenario": i, "controller": controller,
            "road": str(values.get("reference", {}).get("kind", "base"))
            if isinstance(values.get("reference"), Mapping) else "base",
            "vx": float(s.speed.speeds[0]), "case": case_name(fault),
            "expected": expected_label(fault), "onset": onset,
            "duration": float(ended), "warmup": DiagnosisConfig().warmup,
            "max_error_after_onset": _opt(float(after)), "failure": res.reasons()[k],
            "steps": steps, "outcomes": outcomes}


def _opt(x: float) -> float | None:
    return None if math.isnan(x) else x


def run_campaign(spec: SweepSpec, *, workers: int = 2, seed_offset: int = 0,
                 interval: float = 3600.0,
                 progress: Callable[[int, int], None] | None = None,
                 chunk: int = 64) -> tuple[list[Row], dict[str, float]]:
    """Every run of ``spec`` with every controller, through the batch runner.

    Each run carries the compiled monitor in its kernel
    (:func:`~ohmdrive.sim.batch.simulate_batch` with the :func:`detectors` of ``interval``),
    so one integration gives the residuals and every threshold's report.

    Parameters
    ----------
    spec
        The campaign.
    workers
        Threads of the batch runner.
    seed_offset
        Added to the scenario number to give each run's sensor-noise seed.
    interval
        The default target mean time between false alarms [s].
    progress
        Called as ``progress(done, total)`` after each chunk of runs.
    chunk
        Runs per call of the batch runner.

    Returns
    -------
    rows, timing
        One row per run; ``timing``: ``steps`` (scenario-steps), ``seconds`` (wall time of
        the batch runner, packing included) and ``steps_per_second``.
    """
    draws = spec.random_values() if spec.random_axes else None
    jobs = [(i, c) for i in range(spec.n_scenarios) for c in spec.controllers]
    configs = detectors(interval)
    rows: list[Row] = []
    steps, seconds = 0, 0.0
    for a in range(0, len(jobs), chunk):
        part = jobs[a: a + chunk]
        built = [_scenario(spec, draws, i, c, seed_offset, interval) for i, c in part]
        t0 = time.perf_counter()
        res = simulate_batch([s for s, _ in built], threads=workers, detectors=configs)
        seconds += time.perf_counter() - t0
        for k, ((i, c), (s, values)) in enumerate(zip(part, built, strict=True)):
            rows.append(_row(s, values, i, c, interval, res, k, configs))
            steps += rows[-1]["steps"]
        if progress is not None:
            progress(len(rows), len(jobs))
    return rows, {"steps": float(steps), "seconds": seconds,
                  "steps_per_second": steps / seconds if seconds else math.nan}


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
        missed = len(mine) - len(delays)
        out[case] = {"runs": len(mine), "missed": missed,
                     "missed_rate": missed / len(mine),
                     "missed_upper": missed_upper_bound(missed, len(mine)),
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


def summarise(rows: Sequence[Row], interval: float, timing: Mapping[str, float]
              ) -> dict[str, Any]:
    """Every statistic of a campaign at the default ``interval`` [s], and the ROC curves.

    Parameters
    ----------
    rows
        The campaign's runs.
    interval
        The default target mean time between false alarms [s].
    timing
        :func:`run_campaign`'s timing (scenario-steps, seconds, steps per second).
    """
    out: dict[str, Any] = {"runs": len(rows), "interval": interval,
                           "throughput": dict(timing)}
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
    tp = summary["throughput"]
    lines += [f"Throughput (batch runner, the monitor with "
              f"{len(detectors(summary['interval']))} extra detector configurations compiled "
              f"in): {tp['steps_per_second']:,.0f} scenario-steps/s ({tp['steps']:,.0f} steps "
              f"in {tp['seconds']:.1f} s wall).", ""]
    for method in METHODS:
        m = summary[method]
        fa = m["false_alarms"]
        lines += [f"### {method}", "",
                  f"False alarms: {fa['false_alarms']} in {fa['hours']:.2f} h of fault-free "
                  f"driving = {fa['per_hour']:.2f} per hour. Isolation accuracy over the "
                  f"faulted runs (a miss counts as wrong): {m['isolation_accuracy']:.1%}.", "",
                  "| fault | runs | missed (one-sided 95 % upper bound) | delay median / p95 / "
                  "max (s) | isolated |",
                  "|---|---|---|---|---|"]
        for case, c in m["cases"].items():
            lines.append(f"| {case} | {c['runs']} | {c['missed']} ({c['missed_rate']:.1%}; "
                         f"<= {c['missed_upper']:.1%}) | "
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
