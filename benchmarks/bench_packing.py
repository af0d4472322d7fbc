"""Cost of the batch runner's packing: CPU microseconds per scenario.

Packing is what :func:`ohmdrive.sim.batch.simulate_batch` does before its kernels run: each
scenario's closed loop built and turned into rows of the kernel's arguments
(``batch._pack``), then each group's rows stacked (``batch._stack``). Measured as the CPU
time of this thread (``time.thread_time``), best of 3, for the runs of
``benchmarks/bench_batch.py`` (paper rbf-ftc and the realistic setup, 2 s) at N = 1000.

``--share`` also times ``simulate_batch`` of the same runs (wall clock, all CPUs, the kernel
compiled or loaded first, best of 3) and prints packing's wall time (best of 3) as a share
of it.

Usage: ``python benchmarks/bench_packing.py [--n N] [--share]``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

from bench_batch import paper_runs, realistic_runs
from ohmdrive.scenario import Scenario
from ohmdrive.sim import batch


def pack(runs: list[Scenario]) -> None:
    """The packing of ``simulate_batch(runs)``: every scenario packed, each group stacked."""
    packed = [batch._pack(s) for s in runs]
    groups: dict[tuple[object, int, float], list[int]] = {}
    for i, pk in enumerate(packed):
        groups.setdefault((pk.structure, pk.steps, pk.dt), []).append(i)
    stack_group = getattr(batch, "_stack_group", None)
    for (_, steps, _), idx in groups.items():
        if stack_group is not None:
            stack_group(packed, idx, steps)
        else:  # the code before _stack_group (07388b7), for a before/after comparison
            for name in batch._ARGUMENTS:
                batch._stack([packed[i].arrays[name] for i in idx], batch._PADS.get(name, 0.0))


def best_of(runs: list[Scenario], repeat: int = 3,
            clock: Callable[[], float] = time.thread_time) -> float:
    """Best seconds of :func:`pack` over ``repeat``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = clock()
        pack(runs)
        best = min(best, clock() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="scenarios per set")
    parser.add_argument("--share", action="store_true",
                        help="also packing's share of simulate_batch's wall time")
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.2f}; N = {args.n}, 2 s runs")
    for name, make in (("paper rbf-ftc", paper_runs), ("realistic", realistic_runs)):
        runs = make(args.n, 2.0)
        pack(runs[:1])  # warm: imports, the planner's caches
        cpu = best_of(runs)
        line = f"{name:14s} packing {cpu / args.n * 1e6:8.1f} us/scenario (CPU, best of 3)"
        if args.share:
            batch.simulate_batch(runs[:2])  # compile or load the kernel
            total = float("inf")
            for _ in range(3):
                t0 = time.perf_counter()
                batch.simulate_batch(runs)
                total = min(total, time.perf_counter() - t0)
            wall = best_of(runs, 3, time.perf_counter)
            line += (f"; simulate_batch {total:.3f} s wall, packing {wall:.3f} s wall "
                     f"= {100 * wall / total:.0f} %")
        print(line)


if __name__ == "__main__":
    main()
