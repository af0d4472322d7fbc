"""Fault-monitor statistics on the straight-road setup of the first diagnosis session (issue 13).

Superseded for the targets by ``ohmdrive diagnose sweeps/diagnosis-realistic.toml``
(lane changes and curves, closed-loop sensor faults), ``bench_diagnosis_hours.py`` (the
calibration and the false alarms per hour) and ``bench_diagnosis_reconfig.py``; kept for
its open-loop sensor-fault injection into recorded measurements (docs/diagnosis.md).

Setup: ``lane-change-nonlinear`` (nonlinear tyres, 50 ms steering lag, rate and angle limits,
sensor noise and a 10 ms delay as in ``compare``), rbf-ftc in its recommended tuning, the
speed drawn uniformly in [10, 25] m/s with the road and obstacle scaled as in ``compare``,
10 s per run, sensor-noise seed = run index. Straight road: curves are not covered.

Phases (each reads the cache the previous wrote)::

    python benchmarks/bench_diagnosis.py simulate --runs 600 --workers 2
    python benchmarks/bench_diagnosis.py calibrate      # tail fits from the even runs
    python benchmarks/bench_diagnosis.py evaluate       # false alarms on the odd runs, faults

``simulate`` also runs the closed-loop actuator faults that exist today (``[fault]`` p, d at
an onset drawn in [2, 8] s). Sensor faults are added to the recorded measured signals of the
held-out fault-free runs after an onset drawn in [2, 8] s: the monitor sits downstream of the
sensors, so this is an exact open-loop test of it (the controller's reaction to the faulty
sensor is not simulated: that needs the fault interface of issue 11).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ohmdrive.diagnosis.calibration import CALIBRATION, threshold
from ohmdrive.diagnosis.detection import METHODS, detect
from ohmdrive.diagnosis.monitor import (
    MEASURED,
    DiagnosisConfig,
    Plant,
    diagnose,
    make_blocks,
    monitored,
    n_channels,
    n_residual_channels,
    residual_bank,
)
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, parse_scenario, read_toml
from ohmdrive.sim import simulate
from ohmdrive.sim.result import SimulationResult

CACHE = Path(".bench-cache/diagnosis")
DURATION = 10.0  # s per run
KEEP = ("t", "delta_cmd", "vx", *MEASURED)
ACTUATOR_CASES = {"steering-bias-0.01": (1.0, 0.01), "effectiveness-0.7": (0.7, 0.0)}
SENSOR_CASES = {"bias:y-0.2": ("y", "bias", 0.2), "bias:psi-0.01": ("psi", "bias", 0.01),
                "bias:r-0.005": ("r", "bias", 0.005), "stuck:r": ("r", "stuck", 0.0),
                "stuck:y": ("y", "stuck", 0.0), "stuck:psi": ("psi", "stuck", 0.0)}
EXPECTED = {"steering-bias-0.01": "actuator", "effectiveness-0.7": "actuator",
            "bias:y-0.2": "sensor-bias:y", "bias:psi-0.01": "sensor-bias:psi",
            "bias:r-0.005": "sensor-bias:r", "stuck:r": "sensor-stuck:r",
            "stuck:y": "sensor-stuck:y", "stuck:psi": "sensor-stuck:psi"}


def scenario_data(seed: int, fault: tuple[float, float, float] | None) -> dict[str, Any]:
    """The realistic scenario of run ``seed`` (speed from the seed), with ``fault`` (t, p, d)."""
    data = read_toml(scenario_path("lane-change-nonlinear"))
    vx = float(np.random.default_rng(10_000 + seed).uniform(10.0, 25.0))
    data["vehicle"]["vx"] = vx
    data["road"]["length"] = 10.0 * vx
    data["obstacles"] = [dict(data["obstacles"][0], x=5.0 * vx)]
    data["sensors"]["seed"] = seed
    data["simulation"]["duration"] = DURATION
    data.pop("fault")
    if fault is not None:
        data["fault"] = {"t": fault[0], "p": fault[1], "d": fault[2]}
    return data


def onset(seed: int) -> float:
    """Fault onset [s] of run ``seed``: uniform in [2, 8] s."""
    return float(np.random.default_rng(20_000 + seed).uniform(2.0, 8.0))


def run_one(job: tuple[str, int]) -> str:
    """Simulate one run; cache its command, speed and measured signals."""
    case, seed = job
    path = CACHE / f"{case}-{seed}.npz"
    if path.exists():
        return str(path)
    fault = None
    if case in ACTUATOR_CASES:
        p, d = ACTUATOR_CASES[case]
        fault = (onset(seed), p, d)
    scenario = parse_scenario(scenario_data(seed, fault))
    res = simulate(build_closed_loop(scenario), scenario.duration, scenario.dt)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **{k: res[k] for k in KEEP}, max_error=np.nanmax(np.abs(res["error"])),
             diverged=res.diverged_at is not None)
    os.replace(tmp, path)
    return str(path)


def plant_of(seed: int) -> Plant:
    s = parse_scenario(scenario_data(seed, None))
    return Plant(s.model, s.params, s.tyres, s.limits, s.sensors, s.dt)


def load(case: str, seed: int) -> SimulationResult:
    d = np.load(CACHE / f"{case}-{seed}.npz")
    sig = {k: d[k] for k in KEEP}
    return SimulationResult(signals=sig, model="nonlinear", controller="rbf-ftc", fault=None,
                            states=np.empty((0, 0)), state_names=())


def cmd_simulate(args: argparse.Namespace) -> None:
    CACHE.mkdir(parents=True, exist_ok=True)
    jobs = []
    for i in range(args.runs):  # interleaved: a run cut short still has every case
        jobs.append(("none", i))
        jobs += [(c, i) for c in ACTUATOR_CASES if i < args.fault_runs]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for k, _ in enumerate(pool.map(run_one, jobs, chunksize=4)):
            if (k + 1) % 50 == 0:
                print(f"{k + 1}/{len(jobs)} runs, {time.perf_counter() - t0:.0f} s", flush=True)
    print(f"simulated {len(jobs)} runs in {time.perf_counter() - t0:.0f} s wall, "
          f"load average {os.getloadavg()[0]:.1f}")


def done_seeds(case: str) -> list[int]:
    return sorted(int(p.stem.rsplit("-", 1)[1]) for p in CACHE.glob(f"{case}-*.npz")
                  if not p.stem.endswith(".tmp"))


def residuals(case: str, seed: int, config: DiagnosisConfig) -> np.ndarray:
    """Normalised residual channels (n, 9) of a cached run."""
    res = load(case, seed)
    plant = plant_of(seed)
    blocks = make_blocks(res, plant, config.sample_time)
    outs = residual_bank(blocks, plant, config)
    return np.column_stack([monitored(o.normalised[:, i], blocks.times, config)
                            for o in outs.values() for i in range(o.normalised.shape[1])])


def cmd_calibrate(args: argparse.Namespace) -> None:
    config = DiagnosisConfig(estimator=args.estimator)
    seeds = [s for s in done_seeds("none") if s % 2 == 0]
    chans = [residuals("none", s, config) for s in seeds]
    hours = sum(len(c) for c in chans) * config.sample_time / 3600.0
    out: dict[str, Any] = {"runs": len(seeds), "hours": hours}
    for method in METHODS:
        grid = np.arange(2.0, 30.0, 1.0)
        counts = []
        for h in grid:
            n = sum(detect(c[:, i], method, float(h), config.nu, config.window).alarms.size
                    for c in chans for i in range(c.shape[1]))
            counts.append(n)
            if n == 0:
                break
        counts_a = np.array(counts, dtype=float)
        g = grid[: len(counts_a)]
        rate = counts_a / (hours * 3600.0 * n_residual_channels())
        ok = counts_a >= 5
        # the tail: the upper half of the levels with >= 5 alarms
        use = ok & (g >= np.median(g[ok]))
        b, a = np.polyfit(g[use], np.log(rate[use]), 1)
        out[method] = {"a": float(a), "b": float(-b),
                       "levels": g.tolist(), "alarms": counts_a.tolist()}
        by_level = dict(zip(g.tolist(), counts, strict=True))
        print(f"{method}: rate(h) = exp({a:.3f} - {-b:.3f} h) per channel-second from "
              f"{len(seeds)} runs ({hours:.2f} h); alarms by level {by_level}")
    print(json.dumps({m: {"a": out[m]["a"], "b": out[m]["b"]} for m in METHODS}))


def evaluate_seed(job: tuple[str, int, str, str, float]) -> dict[str, Any]:
    """One cached run through the monitor: its false alarms, or each injected case."""
    case, seed, method, estimator, interval = job
    config = DiagnosisConfig(method=method, estimator=estimator,  # type: ignore[arg-type]
                             false_alarm_interval=interval)
    res = load(case, seed)
    plant = plant_of(seed)
    t_on = onset(seed)
    out: dict[str, Any] = {"cases": {}}
    if case != "none":
        r = diagnose(res, plant, config, onset=t_on)
        out["cases"][case] = (r.detection_delay, r.isolated)
        return out
    out["false_alarms"] = diagnose(res, plant, config).false_alarms
    out["seconds"] = float(res.t[-1])
    z = np.column_stack([res[c] for c in MEASURED])
    on = res.t >= t_on - 1e-12
    for name, (sig, kind, value) in SENSOR_CASES.items():
        zz = z.copy()
        col = ("y", "psi", "r").index(sig)
        zz[on, col] = zz[on, col] + value if kind == "bias" else z[np.argmax(on), col]
        r = diagnose(res, plant, config, onset=t_on, measured=zz)
        out["cases"][name] = (r.detection_delay, r.isolated)
    return out


def cmd_evaluate(args: argparse.Namespace) -> None:
    rows: dict[str, Any] = {}
    t0 = time.perf_counter()
    for method in METHODS:
        h = threshold(method, args.interval, n_channels())
        held = [s for s in done_seeds("none") if s % 2 == 1]
        jobs = [("none", s, method, args.estimator, args.interval) for s in held]
        jobs += [(c, s, method, args.estimator, args.interval) for c in ACTUATOR_CASES
                 for s in done_seeds(c)]
        alarms, seconds = 0, 0.0
        results: dict[str, list[tuple[float | None, str | None]]] = {}
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            for got in pool.map(evaluate_seed, jobs, chunksize=4):
                alarms += got.get("false_alarms", 0)
                seconds += got.get("seconds", 0.0)
                for case, value in got["cases"].items():
                    results.setdefault(case, []).append(value)
        table = {}
        for case, found in results.items():
            delays = [d for d, _ in found if d is not None]
            table[case] = {"runs": len(found), "missed": len(found) - len(delays),
                           "median_delay": float(np.median(delays)) if delays else None,
                           "p95_delay": float(np.percentile(delays, 95)) if delays else None,
                           "isolated_correctly": sum(1 for _, lab in found
                                                     if lab == EXPECTED[case]),
                           "labels": {k: sum(1 for _, lab in found if str(lab) == k)
                                      for k in sorted({str(lab) for _, lab in found})}}
        rows[method] = {"threshold": h, "fault_free_hours": seconds / 3600.0,
                        "false_alarms": alarms,
                        "false_alarms_per_hour": alarms / (seconds / 3600.0),
                        "held_out_runs": len(held), "cases": table}
    rows["false_alarm_interval"] = args.interval
    rows["estimator"] = args.estimator
    rows["calibration"] = {m: CALIBRATION[m].__dict__ for m in METHODS}
    rows["wall_s"] = time.perf_counter() - t0
    rows["load_average"] = os.getloadavg()[0]
    text = json.dumps(rows, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("simulate")
    s.add_argument("--runs", type=int, default=600)
    s.add_argument("--fault-runs", type=int, default=60)
    s.add_argument("--workers", type=int, default=2)
    for name in ("calibrate", "evaluate"):
        p = sub.add_parser(name)
        p.add_argument("--estimator", default="kf", choices=("kf", "ekf"))
        p.add_argument("--workers", type=int, default=2)
        p.add_argument("--interval", type=float, default=3600.0)
        p.add_argument("--out", default="")
    args = ap.parse_args()
    {"simulate": cmd_simulate, "calibrate": cmd_calibrate, "evaluate": cmd_evaluate}[args.cmd](
        args)


if __name__ == "__main__":
    main()
