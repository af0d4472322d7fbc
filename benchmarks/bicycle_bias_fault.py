"""The paper's fault (p = 0.7, d = 1 rad at 3 s) on `paper-sine-fault` in `bicycle` mode.

Prints the table of docs/paper-errata.md section 4: the true fault inverted from the fault
instant and later (the bound of what compensation can do through the rate-limited rack),
and rbf-ftc with the paper's gains and with the `lane-change-nonlinear` tuning. The
controllers and settings are those of ``tests/test_bicycle_bias.py`` (imported from it).

Usage: ``python benchmarks/bicycle_bias_fault.py`` (about 30 s on one core).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sim_cache import run
from test_bicycle_bias import BIKE, ROBUST, _known_fault


def _row(name: str, m: dict[str, float | bool | None]) -> str:
    return (f"| {name} | {m['rms_error_after_fault']:.4g} m | {m['peak_steer']:.4g} rad | "
            f"{m['peak_steer_cmd']:.4g} rad |")


def main() -> None:
    start = time.perf_counter()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print("| controller | RMS error after the fault | peak road wheel | peak command |")
    print("|---|---|---|---|")
    for delay in (0.0, 0.1, 0.2, 0.3, 0.5):
        m, _ = _known_fault(delay)
        print(_row(f"true fault inverted from {3.0 + delay:.1f} s", m))
    print(_row("rbf-ftc, paper gains", run("paper-sine-fault", **BIKE).metrics))
    print(_row("rbf-ftc, lane-change-nonlinear tuning, auxiliary",
               run("paper-sine-fault", **ROBUST).metrics))
    print(f"{time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
