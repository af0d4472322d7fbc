"""What the adaptive law's residual changes in the diagnosis campaign (issue 13).

Runs the shipped campaign (``sweeps/diagnosis-realistic.toml``, the batch runner, as
``ohmdrive diagnose``) twice on the same runs and seeds: as shipped, and with the adaptive
law's residual silenced (its threshold infinite) while the other 12 tests keep their
thresholds of the 13-test budget. So the difference is the residual's own alarms, not the
budget split. Prints, per method at the default 3600 s target, every run whose report
(detection delay, label) differs, and the per-case table of both. Usage::

    python benchmarks/diagnosis_adaptive_ablation.py --workers 2
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any
from unittest import mock

from ohmdrive.diagnosis.campaign import case_stats, run_campaign
from ohmdrive.diagnosis.detection import METHODS
from ohmdrive.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "sweeps" / "diagnosis-realistic.toml"
#: Draws per road and fault: the 240-run version of the campaign its figures in
#: docs/diagnosis.md were measured on (the shipped sweep draws 150: 2400 runs)
SAMPLES = 15
TARGET = 3600.0


def campaign(workers: int, silenced: bool) -> list[dict[str, Any]]:
    """The campaign's rows, with the adaptive residual silenced or not."""
    spec = replace(load_sweep(SWEEP), samples=SAMPLES)
    if not silenced:
        return run_campaign(spec, workers=workers, interval=TARGET)[0]
    with mock.patch("ohmdrive.diagnosis.packing.adaptive_threshold",
                    return_value=math.inf):
        return run_campaign(spec, workers=workers, interval=TARGET)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    t0 = time.perf_counter()
    loads = [os.getloadavg()[0]]
    on = campaign(args.workers, False)
    loads.append(os.getloadavg()[0])
    off = campaign(args.workers, True)
    loads.append(os.getloadavg()[0])
    for method in METHODS:
        changed = []
        for a, b in zip(on, off, strict=True):
            got_a = a["outcomes"][method][repr(TARGET)]
            got_b = b["outcomes"][method][repr(TARGET)]
            if got_a != got_b:
                changed.append((a["scenario"], a["case"], a["road"], got_b, got_a))
        print(f"{method}: {len(changed)} of {len(on)} runs' reports differ "
              "(scenario, case, road, [detected, delay, label, false alarms] silenced -> on)")
        for row in changed:
            print("   ", row)
        for name, rows in (("with the adaptive residual", on), ("silenced", off)):
            print(f"  {name}:")
            for case, st in case_stats(rows, method, TARGET).items():
                med = st["delay_median"]
                print(f"    {case}: missed {st['missed']}/{st['runs']}, median delay "
                      f"{'-' if med is None else f'{med:.3f}'} s, isolated "
                      f"{st['isolated_correctly']}")
    print(f"{time.perf_counter() - t0:.0f} s wall, load {min(loads):.1f}-{max(loads):.1f}")


if __name__ == "__main__":
    main()
