"""Batched simulator throughput: scenario-steps per second against the single-scenario runner.

One scenario-step is one RK4 step (dt = 1e-3) of one scenario. The closed loop is the
paper's fault scenario (``paper`` plant, adaptive RBF controller with 49 neurons, no
limits). Measured in one run:

* the batched simulator for N = 1, 100, 1000, 10000 (all CPUs; N = 1 runs on one thread);
* the single-scenario simulator (``ohmdrive.sim.simulate``);
* python-control's ``input_output_response`` on the same closed loop (the augmented
  right-hand side of ``simulate`` as a ``NonlinearIOSystem``, outputs every 1e-3 s);
* the kernel's cold compile time (empty cache in a subprocess) and warm start time (a new
  process: import and first call from Numba's cache).

Usage: ``python benchmarks/bench_batch.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ohmdrive.report import scenario_path
from ohmdrive.scenario import Scenario, build_closed_loop, load_scenario
from ohmdrive.sim import simulate
from ohmdrive.sim.batch import default_threads, simulate_batch, warm_up

START_SNIPPET = (
    "import time; t0 = time.perf_counter(); from ohmdrive.sim.batch import warm_up; "
    "t1 = time.perf_counter(); warm_up('paper', 'rbf-ftc', False, 7); "
    "print(t1 - t0, time.perf_counter() - t1)"
)


def scenario(duration: float) -> Scenario:
    """The paper's fault scenario, fault and settle time moved inside short runs."""
    return load_scenario(scenario_path("paper-sine-fault"), {
        "simulation.duration": duration, "fault.t": min(3.0, duration / 2),
        "simulation.settle_time": min(2.0, duration / 4)})


def rate_batch(n: int, duration: float, repeat: int = 2) -> float:
    """Best scenario-steps/s of ``n`` copies (slightly different faults) over ``repeat``."""
    base = scenario(duration)
    rng = np.random.default_rng(0)
    from dataclasses import replace

    assert base.fault is not None
    runs = [replace(base, fault=replace(base.fault, p=float(p)))
            for p in rng.uniform(0.5, 1.0, n)]
    threads = 1 if n == 1 else default_threads()
    steps = round(duration / base.dt) * n
    best = 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate_batch(runs, threads=threads)
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def rate_single(duration: float) -> float:
    """Scenario-steps/s of the object simulator."""
    s = scenario(duration)
    loop = build_closed_loop(s)
    t0 = time.perf_counter()
    simulate(loop, s.duration, s.dt)
    return round(duration / s.dt) / (time.perf_counter() - t0)


def rate_iosys(duration: float) -> float:
    """Output steps/s of python-control's ``input_output_response`` on the same loop."""
    import control

    from ohmdrive.sim.simulate import _Dynamics  # the closed loop's augmented RHS

    s = scenario(duration)
    loop = build_closed_loop(s)
    steps = round(duration / s.dt)
    f = _Dynamics(loop, steps, s.dt)
    z0 = loop.initial_state()
    sys_ = control.nlsys(lambda t, x, u, params: f(t, x).dz, None, inputs=0,
                         states=len(z0), outputs=len(z0), name="closed_loop")
    t = np.arange(steps + 1) * s.dt
    t0 = time.perf_counter()
    control.input_output_response(sys_, t, 0, z0)
    return steps / (time.perf_counter() - t0)


def _python(code: str, env: dict[str, str]) -> list[float]:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True).stdout.split()
    return [float(v) for v in out]


def compile_and_start() -> tuple[float, float, float]:
    """(cold compile [s], warm import [s], warm first call [s]) in fresh processes."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        _imp, cold = _python(START_SNIPPET, env)
        imp, warm = _python(START_SNIPPET, env)
    return cold, imp, warm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    args = parser.parse_args()
    q = 0.25 if args.quick else 1.0
    print(f"CPUs: {default_threads()}; paper plant, rbf-ftc (49 neurons), RK4 dt = 1e-3")
    cold, imp, warm = compile_and_start()
    print(f"kernel compile (cold cache, new process): {cold:.2f} s; warm start: import "
          f"{imp:.2f} s + first call {warm:.3f} s")
    warm_up()
    single = rate_single(2.0 * q)
    iosys = rate_iosys(2.0 * q)
    rows = [("single-scenario simulate", single), ("control.input_output_response", iosys)]
    for n, duration in ((1, 20.0), (100, 20.0), (1000, 5.0), (10000, 1.0)):
        rows.append((f"batch N = {n}", rate_batch(n, duration * q)))
    print(f"\n{'runner':32s} {'scenario-steps/s':>16s} {'x single':>9s} {'x iosys':>9s}")
    for name, r in rows:
        print(f"{name:32s} {r:16.4g} {r / single:9.1f} {r / iosys:9.1f}")
    target = dict(rows)["batch N = 1000"]
    print(f"\ntarget: >= 4e6 scenario-steps/s at N = 1000: "
          f"{'met' if target >= 4e6 else 'MISSED'} ({target:.3g})")


if __name__ == "__main__":
    main()
