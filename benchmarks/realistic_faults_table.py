"""The realistic fault campaign: run ``sweeps/realistic-faults.toml`` through the batch
runner and print its table for docs/sweep.md.

Per controller and fault kind: the failure rate (left the lane, diverged or estimates out
of bounds), the median and 95th percentile of the RMS lateral error, and the 95th percentile
of the peak steering rate. Also the sweep's wall time and scenario-steps per second.

Usage: ``python benchmarks/realistic_faults_table.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

SWEEP = Path(__file__).resolve().parent.parent / "sweeps" / "realistic-faults.toml"


def fault_name(faults: str) -> str:
    """The fault kind (and its size) of a row's ``faults`` axis value."""
    items = json.loads(faults)
    if not items:
        return "none"
    f = items[0]
    kind = f["kind"]
    if kind == "actuator":
        size = f"p = {f['p']:g}" if f.get("p", 1.0) != 1.0 else f"d = {f.get('d', 0.0):g} rad"
    elif kind == "actuator-stuck":
        size = f"{f.get('t_end', float('inf')) - f['t']:g} s"
    elif kind == "actuator-drift":
        size = f"{f.get('rate', 0.0):g} rad/s"
    else:
        size = f"p = {f.get('p', 1.0):g}, on {f['duty']:g} of {f['period']:g} s"
    return f"{kind} ({size})"


def table(df: pd.DataFrame) -> str:
    """The markdown table of a finished sweep's results."""
    df = df.assign(fault=df["faults"].map(fault_name))
    lines = ["| controller | fault | runs | failed | median RMS error [m] | "
             "p95 RMS error [m] | p95 peak steering rate [rad/s] |", "|" + "---|" * 7]
    for (ctrl, fault), g in df.groupby(["controller", "fault"], sort=False):
        err = g["rms_error"].dropna()
        rate = g["peak_steer_rate"].dropna()
        lines.append(f"| {ctrl} | {fault} | {len(g)} | {g['failed'].mean():.0%} | "
                     f"{err.median():.3g} | {err.quantile(0.95):.3g} | "
                     f"{rate.quantile(0.95):.3g} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="sweep folder (default: a temporary one)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="realistic-faults-"))
    t0 = time.perf_counter()
    cli = Path(sys.executable).with_name("ohmdrive")
    subprocess.run([str(cli), "sweep", str(SWEEP), "--out", str(out), "--quiet"], check=True)
    wall = time.perf_counter() - t0
    df = pd.read_parquet(out / "results.parquet")
    steps = len(df) * 16.0 / 1e-3
    print(f"{len(df)} runs in {wall:.1f} s wall ({steps / wall:.3g} scenario-steps/s, "
          f"compilation included), load {os.getloadavg()[0]:.1f}\n")
    print(table(df))


if __name__ == "__main__":
    main()
