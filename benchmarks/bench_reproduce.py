"""Wall time of ``ohmdrive reproduce`` (the figure quoted in README.md and docs/metrics.md).

Runs the installed ``ohmdrive reproduce`` in a fresh process ``--runs`` times into a
temporary folder (or ``--out``) and prints each wall time and CPU time (user + system, the
process and its workers), the medians and the load average before the runs. On a shared
machine the wall time follows the load; the CPU time much less. The first run in a new
checkout also compiles the planner kernels and the batch runner's closed-loop kernels into
Numba's caches (README: "the very first run"); later runs load them. ``--cold`` gives each
run an empty kernel cache (``OHMDRIVE_CACHE_DIR``), so that every run compiles the 6
closed-loop kernels of its 8 simulations (the planner's cache stays warm).

Usage: ``python benchmarks/bench_reproduce.py [--runs 3] [--out DIR] [--cold]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def time_reproduce(out: Path, cache: Path | None = None) -> tuple[float, float]:
    """Wall and CPU seconds of one ``ohmdrive reproduce --out out`` in a new process
    (``cache``: its kernel cache folder, else the default)."""
    env = dict(os.environ)
    if cache is not None:
        env["OHMDRIVE_CACHE_DIR"] = str(cache)
    cpu, start = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "ohmdrive.cli", "reproduce", "--out", str(out)],
                   check=True, capture_output=True, env=env)
    return time.perf_counter() - start, _children_cpu() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None, help="keep the last run's outputs")
    parser.add_argument("--cold", action="store_true",
                        help="an empty closed-loop kernel cache for every run")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    folder = Path(tempfile.mkdtemp(prefix="ohmdrive-reproduce-"))
    try:
        walls, cpus = [], []
        for i in range(args.runs):
            out = args.out if (args.out is not None and i == args.runs - 1) else folder / str(i)
            wall, cpu = time_reproduce(out, folder / f"cache-{i}" if args.cold else None)
            walls.append(wall)
            cpus.append(cpu)
            print(f"run {i + 1}{' (cold kernel cache)' if args.cold else ''}: {wall:.1f} s "
                  f"wall, {cpu:.1f} s CPU", flush=True)
        print(f"median {statistics.median(walls):.1f} s wall, {statistics.median(cpus):.1f} s "
              f"CPU over {len(walls)} runs; load average now {os.getloadavg()[0]:.2f}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
