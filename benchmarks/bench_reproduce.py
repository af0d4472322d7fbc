"""Wall time of ``ohmdrive reproduce`` (the figure quoted in README.md and docs/metrics.md).

Runs the installed ``ohmdrive reproduce`` in a fresh process ``--runs`` times into a
temporary folder (or ``--out``) and prints each wall time, the median and the load average
before the runs. The first run in a new checkout also compiles the planner kernels into
Numba's cache (README: "the very first run"); later runs load them.

Usage: ``python benchmarks/bench_reproduce.py [--runs 3] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def time_reproduce(out: Path) -> float:
    """Seconds of one ``ohmdrive reproduce --out out`` in a new process."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ohmdrive.cli", "reproduce", "--out", str(out)],
                   check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None, help="keep the last run's outputs")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    folder = Path(tempfile.mkdtemp(prefix="ohmdrive-reproduce-"))
    try:
        times = []
        for i in range(args.runs):
            out = args.out if (args.out is not None and i == args.runs - 1) else folder / str(i)
            times.append(time_reproduce(out))
            print(f"run {i + 1}: {times[-1]:.1f} s", flush=True)
        print(f"median {statistics.median(times):.1f} s over {len(times)} runs")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
