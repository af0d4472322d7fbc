"""Planner benchmarks: paper scale, a million-node network, scaling with road length, and
max-current vs min-resistance path resistance over random layouts.

Run: ``python benchmarks/bench_planner.py`` (set OPENBLAS_NUM_THREADS=1 or install
threadpoolctl; the banded solve gains nothing from BLAS threads).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan, smooth

EGO = Ego(length=4.5, width=1.8, speed=10.0, margin=0.3)
BIG_RUNS = 5


def paper_scale(repeats: int = 300) -> tuple[float, float]:
    road = Road(2, 3.5, 100.0)
    obs = [Obstacle(50.0, 1.75, 4.5, 1.8)]
    cfg = PlannerConfig(start_y=1.75, target_lane=1)
    times, plan_times = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        p = plan(road, obs, cfg, EGO)
        t1 = time.perf_counter()
        smooth(p, "g2", road, obs, EGO)
        t2 = time.perf_counter()
        times.append(t2 - t0)
        plan_times.append(t1 - t0)
    return float(np.median(times)), float(np.median(plan_times))


_STARTUP = """
import json, time
t0 = time.perf_counter()
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan, smooth
t1 = time.perf_counter()
road, obs = Road(2, 3.5, 100.0), [Obstacle(50.0, 1.75, 4.5, 1.8)]
ego = Ego(length=4.5, width=1.8, speed=10.0, margin=0.3)
for method in ("current", "min-resistance"):
    p = plan(road, obs, PlannerConfig(start_y=1.75, target_lane=1, method=method), ego)
    smooth(p, "g2", road, obs, ego)
t2 = time.perf_counter()
p = plan(road, obs, PlannerConfig(start_y=1.75, target_lane=1), ego)
smooth(p, "g2", road, obs, ego)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_s": t2 - t1, "second_s": t3 - t2}))
"""


def startup() -> tuple[dict[str, float], dict[str, float]]:
    """First plan + smooth of a fresh process with an empty numba cache (compiles the
    kernels) and of a second process that loads them from that cache (warm start)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [
            json.loads(
                subprocess.run(
                    [sys.executable, "-c", _STARTUP],
                    capture_output=True,
                    text=True,
                    check=True,
                    env=env,
                ).stdout
            )
            for _ in range(2)
        ]
    return runs[0], runs[1]


def big_case() -> dict[str, float]:
    """~1e6 nodes: 12,500 stations x 80 offsets (6 lanes of 3.5 m, 0.25 m lateral step)."""
    road = Road(6, 3.5, 12_499.0)
    rng = np.random.default_rng(1)
    obs = [
        Obstacle(float(x), float(road.lane_center(int(rng.integers(0, 6)))), 4.5, 1.8)
        for x in np.arange(200.0, 12_400.0, 400.0)
    ]
    cfg = PlannerConfig(start_y=road.lane_center(0), target_lane=3)
    # load the compiled smoothing kernels from the numba cache first (reported on its own:
    # the same once-per-process cost as the paper-scale warm start)
    tw = time.perf_counter()
    smooth((np.array([0.0, 50.0, 100.0]), np.array([1.75, 1.75, 5.25])), "g2", road, [], EGO)
    t0 = time.perf_counter()
    p = plan(road, obs, cfg, EGO)
    t1 = time.perf_counter()
    path = smooth(p, "g2", road, obs, EGO)
    t2 = time.perf_counter()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB -> MiB on Linux
    return {
        "nodes": float(p.stations.size * p.offsets.size),
        "stations": float(p.stations.size),
        "offsets": float(p.offsets.size),
        "kernel_load_s": t0 - tw,
        "plan_s": t1 - t0,
        "smooth_s": t2 - t1,
        "peak_rss_mib": rss,
        "samples": float(path.x.size),
    }


def scaling_case(length: float) -> tuple[Road, list[Obstacle], PlannerConfig]:
    """The scaling layout: 2 lanes, an obstacle every 120 m in alternate lanes."""
    road = Road(2, 3.5, length)
    obs = [
        Obstacle(x, 1.75 if i % 2 else 5.25, 4.5, 1.8)
        for i, x in enumerate(np.arange(60.0, length - 40.0, 120.0))
    ]
    return road, obs, PlannerConfig(start_y=1.75, target_lane=0)


def scaling(
    lengths: list[float], rounds: int = 9, passes: int = 3, interleave: bool = False
) -> list[tuple[float, float, float]]:
    """Steady-state plan time per road length: ``(length, nodes, seconds)``.

    Each length is planned twice first, untimed (the first call at a new size grows the
    heap and pays its page faults), then timed ``rounds`` times, each new plan made while
    the previous one is still held, as in a replanning loop. ``interleave=False``: the
    repetitions of one length run back to back (its data warm in the caches, as when one
    road is replanned in a tight loop); ``True``: rounds of every length in turn (each
    call starts with caches holding another length's data, as when planning shares the
    machine with other work). The whole is done ``passes`` times and the smallest of the
    per-pass medians is reported (a slow spell of the VM spoils one pass, not all).
    """
    cases = [scaling_case(length) for length in lengths]
    for _ in range(2):  # untimed: the heap grows to each size
        held = [plan(*case, EGO) for case in cases]
    best = [np.inf] * len(cases)
    for _ in range(passes):
        times: list[list[float]] = [[] for _ in lengths]
        order = [i for _ in range(rounds) for i in range(len(cases))]
        if not interleave:
            order.sort()
        for i in order:
            t0 = time.perf_counter()
            held[i] = plan(*cases[i], EGO)
            times[i].append(time.perf_counter() - t0)
        best = [min(b, float(np.median(ts))) for b, ts in zip(best, times, strict=True)]
    return [
        (length, float(p.stations.size * p.offsets.size), t)
        for length, p, t in zip(lengths, held, best, strict=True)
    ]


def current_vs_min(n_layouts: int = 400, seed: int = 7) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    by_count: dict[int, list[float]] = {}
    for _ in range(n_layouts):
        lanes = int(rng.integers(2, 4))
        road = Road(lanes, 3.5, 100.0)
        n = int(rng.integers(0, 7))
        obs = [
            Obstacle(
                float(rng.uniform(10, 95)),
                float(rng.uniform(0.5, road.width - 0.5)),
                float(rng.uniform(3, 6)),
                float(rng.uniform(1.5, 2.2)),
            )
            for _ in range(n)
        ]
        start = road.lane_center(int(rng.integers(0, lanes)))
        target = int(rng.integers(0, lanes))
        try:
            rc = plan(road, obs, PlannerConfig(start_y=start, target_lane=target), EGO).resistance
            rm = plan(
                road,
                obs,
                PlannerConfig(start_y=start, target_lane=target, method="min-resistance"),
                EGO,
            ).resistance
        except (NoPathError, ScenarioError):
            continue
        by_count.setdefault(n, []).append(rc / rm - 1.0)
    return {str(k): v for k, v in sorted(by_count.items())}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--big":
        print(json.dumps(big_case()))
        return
    cold, warm = startup()
    total, plan_only = paper_scale()
    print("case                                   value")
    print(
        f"paper scale plan+smooth (median)  {total * 1e3:8.3f} ms"
        f"  (plan {plan_only * 1e3:.3f} ms)"
    )
    for name, run in (("cold numba cache (compile)", cold), ("warm start (cached)", warm)):
        print(
            f"first plan+smooth, {name}: {run['first_s']:.3f} s"
            f" (import {run['import_s']:.3f} s; next call {run['second_s'] * 1e3:.2f} ms)"
        )
    # fresh subprocesses: first-touch page faults are part of the cost, and on a VM they vary
    # with the host (the same run took 0.9-1.8 s): report the median of BIG_RUNS runs
    runs = []
    for _ in range(BIG_RUNS):
        out = subprocess.run(
            [sys.executable, __file__, "--big"],
            capture_output=True,
            text=True,
            check=True,
            env=os.environ.copy(),
        )
        runs.append(json.loads(out.stdout))
    big = runs[0]
    plan_s = sorted(r["plan_s"] for r in runs)
    smooth_s = sorted(r["smooth_s"] for r in runs)
    print(
        f"million-node case: {big['stations']:.0f} x {big['offsets']:.0f}"
        f" = {big['nodes']:.3g} nodes ({BIG_RUNS} fresh processes)"
    )
    print(
        f"  plan (median)                        {plan_s[BIG_RUNS // 2]:8.3f} s"
        f"  (min {plan_s[0]:.3f}, max {plan_s[-1]:.3f})"
    )
    print(f"  smooth (median)                      {smooth_s[BIG_RUNS // 2]:8.3f} s")
    load = sorted(r["kernel_load_s"] for r in runs)[BIG_RUNS // 2]
    print(f"  smoothing kernels from cache (median) {load:8.3f} s  (before the timed plan)")
    rss = max(r["peak_rss_mib"] for r in runs)
    print(f"  peak RSS (subprocess, max)           {rss:8.0f} MiB")
    lengths = [100.0, 300.0, 1000.0, 3000.0, 10_000.0]
    for interleave in (False, True):
        rows = scaling(lengths, interleave=interleave)
        print(
            "plan time vs road length, "
            + ("rounds interleaved (caches cold)" if interleave else "back to back (caches warm)")
        )
        print("road length [m]   nodes      plan time [ms]   per node [ns]")
        for length, nodes, t in rows:
            print(f"{length:12.0f} {nodes:10.0f} {t * 1e3:14.3f} {t / nodes * 1e9:15.1f}")
        lx = np.log([r[0] for r in rows])
        ly = np.log([r[2] for r in rows])
        slope = float(np.polyfit(lx, ly, 1)[0])
        slope_hi = float(np.polyfit(lx[2:], ly[2:], 1)[0])
        print(f"log-log exponent (100 m-10 km) {slope:.3f}; (>= 1000 m) {slope_hi:.3f}")
    stats = current_vs_min()
    print("obstacles  layouts  max-current excess resistance over min-resistance")
    for k, v in stats.items():
        a = np.asarray(v) * 100
        print(
            f"{k:>9} {a.size:8d}  median {np.median(a):6.2f} %  p90 {np.percentile(a, 90):6.2f} %"
            f"  max {a.max():6.2f} %  equal(<0.01%) {np.mean(a < 0.01) * 100:5.1f} %"
        )


if __name__ == "__main__":
    main()
