"""MPC solve time per step (OSQP) for ``mpc`` and ``mpc-offset-free``.

Each variant runs the ``ohmdrive compare`` base case (``lane-change-nonlinear``: nonlinear
tyres, 50 ms steering lag, 0.6 rad / 0.4 rad/s limits, noisy delayed sensors) without a
fault and with the ``both`` fault (p = 0.5, d = 0.03 rad at t = 1.6 s; plain MPC then
leaves its 0.5 m soft bound and the slack is active), 6 s at 10 and 25 m/s: 301 QPs of
N = 75 stages per run (horizon 1.5 s, Ts = 20 ms; 530 variables, 755 constraints). The
wall time of every ``OSQP.solve`` call is recorded (the ``update`` of q, l, u and the warm
start are outside it, as are the Python assembly of the vectors); the whole MPC step (the
controller's ``sample``: horizon, observer, update, solve) is timed too. Reports the median
and p99 of both, and the slack and fallback counts.

Usage: ``python benchmarks/bench_mpc.py``.
"""

from __future__ import annotations

import os
import time

import numpy as np

from ohmdrive.compare import FAULTS, Case, overrides
from ohmdrive.control.mpc import MPCController
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario, read_toml
from ohmdrive.sim import simulate


def run(kind: str, fault: str, vx: float) -> tuple[list[float], list[float], dict[str, float]]:
    """OSQP solve times and whole-step times [s] of one compare case, and its counters."""
    path = scenario_path("lane-change-nonlinear")
    case = Case("matrix", kind, fault, "nonlinear", vx, *FAULTS[fault])
    scenario = load_scenario(path, overrides(case, read_toml(path)))
    loop = build_closed_loop(scenario)
    ctrl = loop.controller
    if not isinstance(ctrl, MPCController):
        raise TypeError(kind)
    steps: list[float] = []
    inner = ctrl.sample

    def timed(t: float, m: object, ref: object) -> None:
        start = time.perf_counter()
        due = t >= ctrl.next_sample - 1e-9
        inner(t, m, ref)  # type: ignore[arg-type]
        if due:
            steps.append(time.perf_counter() - start)

    ctrl.sample = timed  # type: ignore[method-assign]
    res = simulate(loop, scenario.duration, scenario.dt)
    return list(ctrl.stats.times), steps, res.diagnostics


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print("| variant | fault | solves | OSQP solve median [ms] | p99 [ms] | MPC step median [ms] "
          "| p99 [ms] | slack steps | fallbacks |")
    print("|---|---|---|---|---|---|---|---|---|")
    for kind, fault in [(k, f) for k in ("mpc", "mpc-offset-free") for f in ("none", "both")]:
        solve: list[float] = []
        step: list[float] = []
        slack = fallbacks = 0.0
        for vx in (10.0, 25.0):
            s, w, diag = run(kind, fault, vx)
            solve += s
            step += w
            slack += diag["mpc_slack_steps"]
            fallbacks += diag["mpc_fallbacks"]
        ms = 1e3 * np.array(solve)
        mw = 1e3 * np.array(step)
        print(f"| {kind} | {fault} | {ms.size} | {np.median(ms):.3f} | "
              f"{np.percentile(ms, 99):.3f} | "
              f"{np.median(mw):.3f} | {np.percentile(mw, 99):.3f} | {slack:g} | "
              f"{fallbacks:g} |")


if __name__ == "__main__":
    main()
