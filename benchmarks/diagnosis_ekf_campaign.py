"""The diagnosis campaign with the extended Kalman filters (issue 13: kf against ekf).

The shipped campaign (``sweeps/diagnosis-realistic.toml``: the same 240 runs, draws and
sensor seeds as ``ohmdrive diagnose``) with ``diagnosis.estimator = "ekf"`` set on its base,
through the batch runner. The thresholds are the calibration's, fitted on the steady-state
KF's residuals (no EKF fit). Prints the campaign's tables (``ohmdrive diagnose``'s
markdown) and its wall time and load. Usage::

    python benchmarks/diagnosis_ekf_campaign.py --workers 2
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace
from pathlib import Path

from ohmdrive.diagnosis.campaign import markdown, run_campaign, summarise
from ohmdrive.scenario import apply_overrides
from ohmdrive.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "sweeps" / "diagnosis-realistic.toml"
#: Draws per road and fault: the 240-run version of the campaign its figures in
#: docs/diagnosis.md were measured on (the shipped sweep draws 150: 2400 runs)
SAMPLES = 15


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--estimator", choices=("kf", "ekf"), default="ekf")
    args = ap.parse_args()
    spec = replace(load_sweep(SWEEP), samples=SAMPLES)
    spec = replace(spec, base=apply_overrides(spec.base,
                                              {"diagnosis.estimator": args.estimator}))
    loads = [os.getloadavg()[0]]
    t0 = time.perf_counter()
    rows, timing = run_campaign(spec, workers=args.workers, interval=3600.0)
    wall = time.perf_counter() - t0
    loads.append(os.getloadavg()[0])
    print(f"estimator {args.estimator}")
    print(markdown(summarise(rows, 3600.0, timing)))
    print(f"{wall:.0f} s wall, load {min(loads):.1f}-{max(loads):.1f}")


if __name__ == "__main__":
    main()
