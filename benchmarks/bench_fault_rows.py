"""CPU time per core of the batch kernel on the paper fault scenario (rbf-ftc, 49 neurons):
300 runs of 2000 steps on one thread, best of 3 (CPU time, so a loaded machine matters less).

Usage: ``python benchmarks/bench_fault_rows.py LABEL``; run it with two checkouts' Pythons
alternately for an A/B comparison (docs/faults.md).
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np

from ohmdrive.report import scenario_path
from ohmdrive.scenario import load_scenario
from ohmdrive.sim.batch import simulate_batch

RUNS, STEPS = 300, 2000


def main(label: str) -> None:
    """Print ``label`` and the best scenario-steps per CPU second."""
    base = load_scenario(scenario_path("paper-sine-fault"), {
        "simulation.duration": STEPS * 1e-3, "fault.t": 1.0, "simulation.settle_time": 0.5})
    assert base.fault is not None
    rng = np.random.default_rng(0)
    runs = [replace(base, fault=replace(base.fault, p=float(p)))
            for p in rng.uniform(0.6, 0.9, RUNS)]
    simulate_batch(runs[:2], threads=1)  # compile or load the kernel
    best = 0.0
    for _ in range(3):
        t0 = time.process_time()
        simulate_batch(runs, threads=1)
        best = max(best, RUNS * STEPS / (time.process_time() - t0))
    print(label, f"{best:.3e} scenario-steps per CPU second")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "")
