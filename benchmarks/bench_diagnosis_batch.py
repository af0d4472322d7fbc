"""Scenario-steps per second of the diagnosis campaign in the batch runner, with the fault
monitor on and off (issue 13: "the campaign runs in the batch runner; state its
scenario-steps per second with diagnosis on and off").

The runs are those of ``ohmdrive diagnose sweeps/diagnosis-realistic.toml`` (240 runs of
10 s at 1 ms: nonlinear tyres, 50 ms steering lag, noisy delayed sensors, rbf-ftc, lane
changes and winding roads, eight fault cases), each with its own sensor seed. Three
timings of the same runs, after one untimed warm-up call per structure (kernel compile or
cache load):

- ``off``: no ``[diagnosis]`` (the kernel without the monitor leaf);
- ``on``: the monitor at the scenario's configuration (CUSUM, 3600 s);
- ``campaign``: the monitor with the campaign's detector configurations (both methods at
  the 12 ROC targets: :func:`ohmdrive.diagnosis.campaign.detectors`), as
  ``ohmdrive diagnose`` runs it;
- ``ekf``: the monitor of ``on`` with the extended Kalman filters (``estimator = "ekf"``)
  in place of the steady-state ones.

The three are timed in interleaved rounds, each figure the fastest of its rounds. Wall time
includes packing (planning each lane change, the filter gains). Usage::

    python benchmarks/bench_diagnosis_batch.py --threads 2
    python benchmarks/bench_diagnosis_batch.py --threads 2 --cases on,ekf   # kf against ekf

``off`` is always timed (the reference of the ratios).
"""

from __future__ import annotations

import argparse
import copy
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from ohmdrive.diagnosis.campaign import detectors
from ohmdrive.scenario import Scenario, apply_overrides, parse_scenario
from ohmdrive.sim.batch import simulate_batch
from ohmdrive.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "sweeps" / "diagnosis-realistic.toml"
#: Draws per road and fault: the 240-run version of the campaign its figures in
#: docs/diagnosis.md were measured on (the shipped sweep draws 150: 2400 runs)
SAMPLES = 15
REPEATS = 3  # rounds; each figure is the fastest (the machine is shared)


def scenarios(diagnosis: bool, estimator: str = "kf") -> list[Scenario]:
    """The campaign's runs (seed = run number), with or without the monitor (its filters:
    ``estimator``)."""
    spec = replace(load_sweep(SWEEP), samples=SAMPLES)
    draws = spec.random_values() if spec.random_axes else None
    out = []
    for i in range(spec.n_scenarios):
        for c in spec.controllers:
            values = copy.deepcopy(spec.axis_values(i, draws))
            data: dict[str, Any] = apply_overrides(spec.scenario_data(values, c),
                                                   {"sensors.seed": i})
            if diagnosis:
                data["diagnosis"] = {"method": "cusum", "false_alarm_interval": 3600.0,
                                     "estimator": estimator}
            else:
                data.pop("diagnosis", None)
            out.append(parse_scenario(data, source=spec.base_source))
    return out


def warm_up(runs: list[Scenario], threads: int, extra: list[tuple[str, float]]) -> None:
    """One untimed call on one run of each reference kind (one per kernel structure)."""
    warm = {}
    for s in runs:
        warm.setdefault(type(s.reference).__name__ if s.reference else "", s)
    simulate_batch(list(warm.values()), threads=threads, detectors=extra)


def timed(runs: list[Scenario], threads: int, extra: list[tuple[str, float]]) -> float:
    """Wall time [s] of one batch call."""
    t0 = time.perf_counter()
    simulate_batch(runs, threads=threads, detectors=extra)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=REPEATS)
    ap.add_argument("--cases", default="on,campaign,ekf",
                    help="comma-separated cases besides off: on, campaign, ekf")
    args = ap.parse_args()
    print(f"load average at the start: {os.getloadavg()}")
    off, on = scenarios(False), scenarios(True)
    every = {"on": lambda: (on, []), "campaign": lambda: (on, detectors(3600.0)),
             "ekf": lambda: (scenarios(True, "ekf"), [])}
    cases = {"off": (off, []), **{k: every[k]() for k in args.cases.split(",")}}
    for runs, extra in cases.values():
        warm_up(runs, args.threads, extra)
    steps = sum(round(s.duration / s.dt) for s in off)
    walls: dict[str, list[float]] = {k: [] for k in cases}
    for r in range(args.rounds):  # interleaved rounds: the machine's load hits all alike
        for name, (runs, extra) in cases.items():
            walls[name].append(timed(runs, args.threads, extra))
        print(f"round {r + 1}: " + ", ".join(f"{k} {w[-1]:.1f} s" for k, w in walls.items())
              + f"; load {os.getloadavg()[0]:.2f}", flush=True)
    best = {k: steps / min(w) for k, w in walls.items()}
    for name, sps in best.items():
        print(f"{name:9s} {sps:,.0f} scenario-steps/s ({sps / best['off']:.2f} of off; "
              f"{len(off)} runs, {steps:,} steps, fastest of {args.rounds} rounds)")
    print(f"campaign: {len(detectors(3600.0))} extra detector configurations")
    print(f"load average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
