"""Instructions executed per planned node vs road length, counted by valgrind (callgrind).

Wall-clock time per node rises with road length as the planner's arrays leave the caches
(``bench_planner.py``, docs/planner.md "Scaling"); an instruction count does not see the
memory hierarchy, so it shows how the *work* grows. For each road length (the scaling
layout of ``bench_planner.py``) one process plans it ``reps`` times under callgrind and a
baseline process does everything but those plans; the difference, per node planned, is
reported with the log-log exponent of instructions per plan vs road length.

Run: ``python benchmarks/planner_instructions.py`` (needs ``valgrind``; ~2 min a length,
plus ~7 min once per machine while numba compiles the kernels for valgrind's CPU model,
which has its own entry in the numba cache).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import numpy as np

#: road length [m] -> plans per process (about 2e6 nodes planned in each)
LENGTHS = {100.0: 1000, 300.0: 330, 1000.0: 100, 3000.0: 33, 10_000.0: 10}

_CHILD = f"""
import os, sys
os.environ["OPENBLAS_NUM_THREADS"] = "1"
sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r})
from bench_planner import EGO, scaling_case
from ohmdrive.planning import plan
length, reps = float(sys.argv[1]), int(sys.argv[2])
case = scaling_case(length)
p = plan(*scaling_case(100.0), EGO)  # loads the kernels in every process
for _ in range(reps):
    p = plan(*case, EGO)
print(p.stations.size * p.offsets.size)
"""


def count(length: float, reps: int) -> tuple[int, int]:
    """``(instructions, nodes of the last plan)`` of one child process under callgrind."""
    out = subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            "--callgrind-out-file=/dev/null",
            sys.executable,
            "-c",
            _CHILD,
            str(length),
            str(reps),
        ],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONHASHSEED": "0"},
    )
    found = re.search(r"Collected\s*:\s*(\d+)", out.stderr)
    if found is None:  # pragma: no cover - valgrind's output changed
        raise RuntimeError(f"no instruction count in valgrind's output:\n{out.stderr[-2000:]}")
    return int(found.group(1)), int(out.stdout.split()[-1])


def main() -> None:
    if shutil.which("valgrind") is None:
        sys.exit("planner_instructions: valgrind is not installed")
    print("warm-up (compiles the kernels for valgrind's CPU model once per machine) ...")
    count(100.0, 0)
    base, _ = count(100.0, 0)
    rows = []
    print("road length [m]   nodes    plans   instructions per node")
    for length, reps in LENGTHS.items():
        total, nodes = count(length, reps)
        per_node = (total - base) / (reps * nodes)
        rows.append((length, nodes, per_node))
        print(f"{length:12.0f} {nodes:9d} {reps:6d} {per_node:16.1f}", flush=True)
    lx = np.log([r[0] for r in rows])
    ly = np.log([r[1] * r[2] for r in rows])
    slope = float(np.polyfit(lx, ly, 1)[0])
    print(f"log-log exponent of instructions per plan vs road length: {slope:.4f}")


if __name__ == "__main__":
    main()
