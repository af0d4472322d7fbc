"""Batched simulator throughput: scenario-steps per second, against a plain NumPy batch.

One scenario-step is one RK4 step of one scenario. Measured in one run:

* the paper plant with rbf-ftc (49 neurons, dt = 1e-3, the paper's fault scenario with
  slightly different faults): the batch kernel at N = 1, 100, 1000 and 10000 (all CPUs;
  N = 1 on one thread), the ratio of N = 10000 to N = 1000 (same duration), the
  single-scenario simulator, and a plain NumPy batch of the same closed loop
  (:func:`numpy_batch`: the RK4 loop vectorised across scenarios) as the ratio's base;
* the realistic setup (``lane-change-nonlinear``: magic-formula tyres, 50 ms lag, rate and
  angle limits, noisy delayed sensors, anti-windup, preview point, a planned lane change)
  at N = 1000 with faults of every actuator kind;
* the first-call compile time of each structure (the kernels are compiled per process).

Usage: ``python benchmarks/bench_batch.py [--quick] [--ratio-rounds K]`` (``K``: also the
N = 10000 / N = 1000 ratio from ``K`` rounds of the two runs back to back).
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import numpy as np

from ohmdrive.rbf import RBFNetwork
from ohmdrive.report import scenario_path
from ohmdrive.scenario import (
    Scenario,
    apply_overrides,
    build_closed_loop,
    load_scenario,
    parse_scenario,
    read_toml,
)
from ohmdrive.sim import simulate
from ohmdrive.sim.batch import default_threads, simulate_batch
from ohmdrive.vehicle import lateral_coefficients


def scenario(duration: float) -> Scenario:
    """The paper's fault scenario, fault and settle time moved inside short runs."""
    return load_scenario(scenario_path("paper-sine-fault"), {
        "simulation.duration": duration, "fault.t": min(3.0, duration / 2),
        "simulation.settle_time": min(2.0, duration / 4)})


def paper_runs(n: int, duration: float) -> list[Scenario]:
    """``n`` copies of :func:`scenario` with effectiveness drawn in [0.5, 1]."""
    base = scenario(duration)
    rng = np.random.default_rng(0)
    fault = base.fault
    if fault is None:
        raise SystemExit("paper-sine-fault has no fault")
    return [replace(base, fault=replace(fault, p=float(p))) for p in rng.uniform(0.5, 1.0, n)]


def realistic_runs(n: int, duration: float) -> list[Scenario]:
    """``n`` lane changes on the realistic setup with a fault of each actuator kind in turn."""
    t = 0.4 * duration
    kinds = ({"kind": "actuator", "t": t, "p": 0.6, "d": 0.02},
             {"kind": "actuator-stuck", "t": t},
             {"kind": "actuator-drift", "t": t, "rate": 0.01},
             {"kind": "actuator-intermittent", "t": t, "period": 0.4, "duty": 0.5, "p": 0.5})
    rng = np.random.default_rng(1)
    runs = []
    for i in range(n):
        table = apply_overrides(read_toml(scenario_path("lane-change-nonlinear")), {
            "simulation.duration": duration, "sensors.seed": int(rng.integers(2**31)),
            "faults": [kinds[i % len(kinds)]]})
        table.pop("fault")
        runs.append(parse_scenario(table))
    return runs


def rate(runs: list[Scenario], threads: int, repeat: int = 2) -> float:
    """Best scenario-steps/s of ``simulate_batch(runs)`` over ``repeat`` (packing included)."""
    steps = sum(round(s.duration / s.dt) for s in runs)
    best = 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate_batch(runs, threads=threads)
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def paired_ratios(small: list[Scenario], large: list[Scenario], threads: int, rounds: int
                  ) -> list[float]:
    """The rate of ``large`` over that of ``small``, each run once per round, one right after
    the other: a ratio of two rates a minute apart moves with the machine's other jobs, one
    of two runs seconds apart less so."""
    return [rate(large, threads, repeat=1) / rate(small, threads, repeat=1)
            for _ in range(rounds)]


def first_call(runs: list[Scenario]) -> float:
    """Seconds of the first call of a structure in this process (compilation)."""
    t0 = time.perf_counter()
    simulate_batch(runs[:1], threads=1)
    return time.perf_counter() - t0


def rate_single(duration: float) -> float:
    """Scenario-steps/s of the object simulator."""
    s = scenario(duration)
    simulate(build_closed_loop(s), 10 * s.dt, s.dt)  # compile the controller's law first
    loop = build_closed_loop(s)
    t0 = time.perf_counter()
    simulate(loop, s.duration, s.dt)
    return round(duration / s.dt) / (time.perf_counter() - t0)


def numpy_batch(runs: list[Scenario]) -> float:
    """Scenario-steps/s of a plain NumPy batch of the paper loop (rbf-ftc, corrected laws):
    eqs. (3)-(6), (10) and (15)-(18) vectorised across scenarios, RK4 as ``simulate``."""
    s0 = runs[0]
    p = s0.params
    g = s0.gains
    vx = s0.speed.speeds[0]
    c = lateral_coefficients(p, vx)
    net = RBFNetwork.grid(g.rbf_lower, g.rbf_upper, g.rbf_points, g.rbf_width)
    pf = np.array([r.fault.p if r.fault else 1.0 for r in runs])
    df = np.array([r.fault.d if r.fault else 0.0 for r in runs])
    tf = np.array([r.fault.t if r.fault else np.inf for r in runs])
    n, nw = len(runs), net.size
    amp, om = s0.reference.amplitude, s0.reference.omega
    tmin, tmax = g.theta_min_ratio * c.g1, g.theta_max_ratio * c.g1

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        y, vy, r, th, hh, w = z[0], z[1], z[3], z[4], z[5], z[6:]
        xd, xdd, xddd = amp * np.sin(om * t), amp * om * np.cos(om * t), \
            -amp * om * om * np.sin(om * t)
        e1, e1d = y - xd, vy - xdd
        e2 = vy - (-g.k1 * e1 + xdd)
        nu = -g.k2 * e2 - e1 - g.k1 * e1d + xddd
        h = net.activations(np.stack([vy, r], axis=1))  # (n, nw)
        wh = np.einsum("ij,ji->i", h, w)
        thc = np.clip(th, tmin, tmax)
        v = (nu - wh - hh) / thc
        dth = e2 * v / g.r1
        dth = np.where(((thc <= tmin) & (dth < 0)) | ((thc >= tmax) & (dth > 0)), 0.0, dth)
        on = t >= tf
        delta = np.where(on, pf * v + df, v)
        dz = np.empty_like(z)
        dz[0] = vy
        dz[1] = c.a22 * vy + c.a24 * r + c.g1 * delta
        dz[2] = r
        dz[3] = c.a42 * vy + c.a44 * r + c.g2 * delta
        dz[4], dz[5] = dth, e2 / g.r2
        dz[6:] = (e2 / g.r3) * h.T
        return dz

    z = np.zeros((6 + nw, n))
    z[4] = g.theta0_ratio * c.g1
    dt = s0.dt
    steps = round(s0.duration / dt)
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * dt
        k1 = rhs(t, z)
        k2 = rhs(t + dt / 2, z + dt / 2 * k1)
        k3 = rhs(t + dt / 2, z + dt / 2 * k2)
        k4 = rhs(t + dt, z + dt * k3)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return n * steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    parser.add_argument("--ratio-rounds", type=int, default=0, metavar="K",
                        help="also measure N = 10000 / N = 1000 in K paired rounds")
    args = parser.parse_args()
    q = 0.25 if args.quick else 1.0
    cpus = default_threads()
    print(f"CPUs: {cpus}; load {os.getloadavg()[0]:.1f}")
    paper, real = paper_runs(1, 1.0), realistic_runs(1, 1.0)
    print(f"first call (compile) paper/rbf-ftc: {first_call(paper):.1f} s; realistic: "
          f"{first_call(real):.1f} s")
    single = rate_single(2.0 * q)
    base = numpy_batch(paper_runs(1000, 1.0 * q))
    rows = [("single-scenario simulate", single), ("NumPy batch N = 1000", base)]
    for n, duration in ((1, 20.0), (100, 20.0), (1000, 2.0), (10000, 2.0)):
        rows.append((f"batch N = {n}", rate(paper_runs(n, duration * q), 1 if n == 1 else cpus,
                                            repeat=1 if n == 10000 else 2)))
    rows.append(("realistic batch N = 1000", rate(realistic_runs(1000, 2.0 * q), cpus,
                                                   repeat=1)))
    print(f"\n{'runner':32s} {'scenario-steps/s':>16s} {'x single':>9s} {'x NumPy':>9s}")
    for name, r in rows:
        print(f"{name:32s} {r:16.4g} {r / single:9.1f} {r / base:9.1f}")
    table = dict(rows)
    print(f"\nN = 10000 / N = 1000: {table['batch N = 10000'] / table['batch N = 1000']:.2f} "
          "(target >= 0.90)")
    if args.ratio_rounds:
        ratios = paired_ratios(paper_runs(1000, 2.0 * q), paper_runs(10000, 2.0 * q), cpus,
                               args.ratio_rounds)
        print(f"  in {len(ratios)} paired rounds (N = 1000 then N = 10000, once each): "
              f"{', '.join(f'{x:.2f}' for x in ratios)}; median {np.median(ratios):.2f}")
    print(f"paper rbf-ftc N = 1000: {table['batch N = 1000']:.3g} (target >= 6e6)")
    print(f"realistic N = 1000: {table['realistic batch N = 1000']:.3g} (target >= 2.5e6)")


if __name__ == "__main__":
    main()
