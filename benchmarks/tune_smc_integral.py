"""The tuning grid of ``smc-integral`` in ``ohmdrive compare`` (``compare.TUNINGS``).

Ten tunings of the integral sliding surface on the compare base case (nonlinear plant, 50 ms
lag, limits, noisy sensors) with no fault, a 0.03 rad bias and both faults (p = 0.5,
d = 0.03 rad) at 10 and 25 m/s; prints the RMS and largest lateral error of each run. The
class defaults (those of ``smc``) leave the loop unstable at 25 m/s; the selected tuning
(``preview_time = 0.1 s``, the other gains at their defaults) is the one whose largest
error over all six cases was lowest when it was chosen (docs/control.md gives the current
grid's figures).

Usage: ``python benchmarks/tune_smc_integral.py`` (60 runs on 2 processes, ~1 min).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from ohmdrive.compare import BASE, FAULTS, Case, overrides
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario, read_toml
from ohmdrive.sim import simulate

GRID: tuple[dict[str, float], ...] = (
    {}, {"lam": 2.0}, {"preview_time": 0.1}, {"preview_time": 0.2},
    {"preview_time": 0.2, "lam": 2.0}, {"preview_time": 0.2, "lam": 3.0},
    {"preview_time": 0.2, "phi": 1.0}, {"preview_time": 0.2, "eta": 20.0},
    {"preview_time": 0.1, "eta": 20.0}, {"preview_time": 0.2, "eta": 40.0},
)


def one(job: tuple[dict[str, float], str, float]) -> tuple[float, float]:
    """RMS and largest lateral error [m] of one tuning, fault and speed (inf: diverged)."""
    table, fault, vx = job
    case = Case("matrix", "smc-integral", fault, "nonlinear", vx, *FAULTS[fault])
    path = scenario_path(BASE)
    ov: dict[str, Any] = overrides(case, read_toml(path))
    ov["controller"] = {"kind": "smc-integral", **table}
    s = load_scenario(path, ov)
    err = simulate(build_closed_loop(s), s.duration, s.dt)["error"]
    if not np.all(np.isfinite(err)):
        return float("inf"), float("inf")
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))


def main() -> None:
    jobs = [(t, f, vx) for t in GRID for f in ("none", "bias", "both") for vx in (10.0, 25.0)]
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(one, jobs))
    print("| tuning | " + " | ".join(f"{f} {vx:g}" for _, f, vx in jobs[:6]) +
          " | worst max |")
    print("|---" * 8 + "|")
    for i, table in enumerate(GRID):
        rows = results[6 * i:6 * i + 6]
        cells = " | ".join(f"{rms:.3f} / {mx:.3f}" for rms, mx in rows)
        print(f"| {table or 'defaults'} | {cells} | {max(mx for _, mx in rows):.3f} |")


if __name__ == "__main__":
    main()
