"""Where a batch-kernel step goes: the cost of each compiled leaf against the whole step.

For the paper plant with rbf-ftc and for the realistic setup (the two structures of
``bench_batch.py``), each leaf the kernel's RK4 stage calls is timed alone, compiled, in a
loop of a million calls at the scenario's initial state, and the whole kernel is timed on
one thread over N scenarios. Times are CPU time of the calling thread (``time.thread_time``),
so a busy machine inflates them less than wall time; a step makes four stages, so four calls
of each leaf (the sensors once per step, the speed profile five times).

Usage: ``python benchmarks/bench_leaves.py [--n N] [--repeat R] [--kernel-only]``
(``--repeat``: the kernel's time is the best of R timings; ``--kernel-only``: no leaf
timings). To compare two commits, run this file of one commit against each commit's
sources (``PYTHONPATH=CHECKOUT/src``, each with its own ``OHMDRIVE_CACHE_DIR``), in
alternating processes: on a shared machine one process's figure can differ from the
next's by 30 %.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from bench_batch import paper_runs, realistic_runs
from ohmdrive.compiled import compiled
from ohmdrive.reference import N_REFERENCE
from ohmdrive.scenario import Scenario
from ohmdrive.sensors import N_CHANNELS, sensed_channels
from ohmdrive.sim import batch as B
from ohmdrive.sim import compose as C
from ohmdrive.sim import layout as L
from ohmdrive.vehicle.base import N_MEASUREMENT, N_NOMINAL
from ohmdrive.vehicle.speed import speed_values

CALLS = 1_000_000


def _timed(loop: Callable[..., float], *args: Any) -> float:
    """ns per call of a compiled ``loop(calls, *args)`` (best of 3, after a warm-up)."""
    loop(10, *args)
    best = np.inf
    for _ in range(3):
        t0 = time.thread_time()
        loop(CALLS, *args)
        best = min(best, time.thread_time() - t0)
    return float(best / CALLS * 1e9)


def leaf_costs(s: Scenario) -> dict[str, tuple[float, int]]:
    """ns per call and calls per step of each leaf of ``s``'s structure."""
    pk = B._pack(s)
    st, a = pk.structure, pk.arrays
    ic = st.n_plant + st.n_actuator
    z = np.ascontiguousarray(a["z0"], dtype=np.float64)
    dz = np.zeros_like(z)
    m = np.zeros(N_MEASUREMENT)
    ref = np.zeros(N_REFERENCE)
    nom = np.zeros(N_NOMINAL)
    work = np.zeros(max(st.work, 1))
    speed, measure, reference = (compiled(speed_values), compiled(st.model.measure),
                                 compiled(st.reference))
    nominal, law, rhs = (compiled(st.model.nominal), compiled(st.law),
                         compiled(st.model.rhs))
    vx = float(speed(0.0, a["speed"])[0])
    measure(z, vx, 0.0, 0.0, a["pm"], m)
    reference(0.0, m, a["pr"], a["path"], ref)
    nominal(m, a["pm"], nom)
    dt = s.dt

    @numba.njit
    def speed_loop(n: int, sp: Any) -> float:
        acc = 0.0
        for k in range(n):
            acc += speed(k * dt, sp)[0]
        return acc

    @numba.njit
    def measure_loop(n: int, z: Any, pm: Any, m: Any) -> float:
        acc = 0.0
        for k in range(n):
            z[0] = 1e-9 * k  # a changing state: no call is hoisted out of the loop
            measure(z, vx, 0.0, k * dt * vx, pm, m)
            acc += m[0]
        return acc

    @numba.njit
    def reference_loop(n: int, m: Any, pr: Any, path: Any, ref: Any) -> float:
        acc = 0.0
        for k in range(n):
            reference(k * dt, m, pr, path, ref)
            acc += ref[0]
        return acc

    @numba.njit
    def nominal_loop(n: int, m: Any, pm: Any, nom: Any) -> float:
        acc = 0.0
        for k in range(n):
            for i in range(m.shape[0]):
                m[i] = 1e-9 * (k + i)
            nominal(m, pm, nom)
            acc += nom[0]
        return acc

    @numba.njit
    def law_loop(n: int, z: Any, m: Any, ref: Any, nom: Any, pc: Any, path: Any, dz: Any,
                 work: Any) -> float:
        acc = 0.0
        for k in range(n):
            for i in range(m.shape[0]):
                m[i] = 1e-9 * (k + i)
            acc += law(k * dt, z, ic, m, ref, nom, pc, path, dz, work)
        return acc

    @numba.njit
    def rhs_loop(n: int, z: Any, pm: Any, dz: Any) -> float:
        acc = 0.0
        for k in range(n):
            for i in range(ic):
                z[i] = 1e-9 * (k + i)
            rhs(z, 1e-9 * k, vx, k * dt * vx, pm, dz)
            acc += dz[0]
        return acc

    costs = {
        "speed profile": (_timed(speed_loop, a["speed"]), 5),
        "vehicle measure": (_timed(measure_loop, z, a["pm"], m), 4 + int(st.sensing)),
        "reference": (_timed(reference_loop, m, a["pr"], a["path"], ref), 4),
        "nominal model": (_timed(nominal_loop, m, a["pm"], nom), 4),
        "controller law": (_timed(law_loop, z, m, ref, nom, a["pc"], a["path"], dz, work), 4),
        "vehicle rhs": (_timed(rhs_loop, z, a["pm"], dz), 4),
    }
    if st.sensing:
        sense = compiled(sensed_channels)
        base, read, valid = np.zeros(N_CHANNELS), np.zeros(N_CHANNELS), np.zeros(N_CHANNELS)
        mem = np.full(a["srows"].shape[0], np.nan)
        noise = np.ascontiguousarray(B._noise([pk.noise], pk.steps)[0, 0])

        @numba.njit
        def sense_loop(n: int, base: Any, bias: Any, noise: Any, srows: Any, mem: Any,
                       read: Any, valid: Any) -> float:
            acc = 0.0
            for k in range(n):
                base[0] = 1e-9 * k
                sense(base, bias, noise, k * dt, srows, mem, False, read, valid)
                acc += read[0]
            return acc

        costs["sensors"] = (_timed(sense_loop, base, a["bias"], noise, a["srows"], mem, read,
                                   valid), 4)
    return costs


def kernel_ns_per_step(runs: list[Scenario]) -> float:
    """CPU ns per scenario-step of the batch kernel on one thread (packing excluded)."""
    packed = [B._pack(s) for s in runs]
    st, steps, dt = packed[0].structure, packed[0].steps, packed[0].dt
    if any(p.structure != st for p in packed):
        raise SystemExit("the runs do not share one structure")
    kernel = C.kernel(st)
    stacked = B._stack_group(packed, list(range(len(packed))), steps)
    args = [stacked[k] for k in B._ARGUMENTS]
    n = len(runs)
    out = np.full((n, len(L.OUT_NAMES)), np.nan)
    status = np.zeros(n, np.int64)
    slots = np.full(n, -1, np.int64)
    traces = np.full((1, 1, 1), np.nan)
    bounds = B.FailureBounds().as_array()
    kernel(steps, dt, *(x[:1] for x in args), bounds, slots[:1], 1, traces, out[:1],
           status[:1])
    t0 = time.thread_time()
    kernel(steps, dt, *args, bounds, slots, 1, traces, out, status)
    return (time.thread_time() - t0) / (n * steps) * 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200, help="scenarios for the kernel timing")
    parser.add_argument("--repeat", type=int, default=1, help="best of this many kernel timings")
    parser.add_argument("--kernel-only", action="store_true", help="no leaf timings")
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.1f}; CPU ns of the calling thread")
    for name, runs in (("paper plant, rbf-ftc", paper_runs(args.n, 2.0)),
                       ("realistic setup", realistic_runs(args.n, 2.0))):
        step = min(kernel_ns_per_step(runs) for _ in range(max(args.repeat, 1)))
        print(f"\n{name}: kernel {step:.0f} ns/step ({1e9 / step:.3g} steps/s per thread)")
        if args.kernel_only:
            continue
        costs = leaf_costs(runs[0])
        total = sum(ns * calls for ns, calls in costs.values())
        print(f"{'leaf':18s} {'ns/call':>8s} {'calls':>6s} {'ns/step':>8s} {'share':>6s}")
        for leaf, (ns, calls) in costs.items():
            print(f"{leaf:18s} {ns:8.1f} {calls:6d} {ns * calls:8.0f} {ns * calls / step:6.0%}")
        print(f"{'leaves together':18s} {'':8s} {'':6s} {total:8.0f} {total / step:6.0%}")


if __name__ == "__main__":
    main()
