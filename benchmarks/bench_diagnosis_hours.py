"""False alarms per hour of fault-free driving on the realistic setup (issue 13 target:
at most 1 per hour at the default threshold, measured over at least 10 hours).

Setup: ``scenarios/diagnosis-realistic.toml`` (nonlinear tyres, 50 ms steering lag with rate
and angle limits, sensor noise as in ``compare`` and a 10 ms delay, rbf-ftc), 10 s per run,
no fault; run ``i`` drives the planned lane change (even ``i``) or the winding road of
``sweeps/diagnosis-realistic.toml`` (odd ``i``), at a speed drawn uniformly in [10, 25] m/s.
Two disjoint seed sets: ``calib`` (sensor seeds 100000 + i) fits the thresholds' tail model
(``ohmdrive.diagnosis.calibration``), ``eval`` (200000 + i) counts the false alarms.

Phases (each run's monitor input, its 10 ms blocks, is cached in .bench-cache/diagnosis-hours)::

    python benchmarks/bench_diagnosis_hours.py simulate --set calib --runs 150 --threads 2
    python benchmarks/bench_diagnosis_hours.py calibrate      # prints the tail fits
    python benchmarks/bench_diagnosis_hours.py simulate --set eval --runs 3600 --threads 2
    python benchmarks/bench_diagnosis_hours.py evaluate       # false alarms per hour

``simulate`` runs them through the batch runner (``simulate_results``, whose
SimulationResult equals ``simulate``'s); it can be stopped and rerun: finished runs are
kept.

The held-out measurement through the batch runner (the compiled monitor in the kernel,
CUSUM and GLR at the default 3600 s; nothing cached)::

    python benchmarks/bench_diagnosis_hours.py batch --runs 3600 --threads 2 --out fa.json
    python benchmarks/bench_diagnosis_hours.py batch --runs 1000 --estimator ekf  # the EKF

The adaptive law's residual (rbf-ftc's ``h^ / theta^``): its normalisation and tail fit
(``ohmdrive.diagnosis.calibration.ADAPTIVE``) on the ``calib`` runs through the batch
runner, from the traced estimates (nothing cached)::

    python benchmarks/bench_diagnosis_hours.py adaptive --runs 150 --threads 2

Which tests raised the held-out false alarms (the given ``eval`` runs, the
offline monitor per method and estimator, the alarm flags that fired and when)::

    python benchmarks/bench_diagnosis_hours.py explain --runs 43,711,1097
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import chi2

from ohmdrive.diagnosis.calibration import CALIBRATION, adaptive_threshold, threshold
from ohmdrive.diagnosis.detection import METHODS, detect
from ohmdrive.diagnosis.monitor import (
    Blocks,
    DiagnosisConfig,
    adaptive_alarms,
    adaptive_window_blocks,
    bank_detect,
    bank_residuals,
    block_count,
    block_layout,
    compensated_offset,
    conclude,
    diagnose,
    make_blocks,
    n_channels,
    n_residual_channels,
)
from ohmdrive.diagnosis.run import plant_of, tested_seconds
from ohmdrive.scenario import (
    Scenario,
    apply_overrides,
    parse_scenario,
    read_toml,
)
from ohmdrive.sim import SimulationResult
from ohmdrive.sim.batch import simulate_batch, simulate_results

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "scenarios" / "diagnosis-realistic.toml"
CACHE = Path(".bench-cache/diagnosis-hours")
SEEDS = {"calib": 100_000, "eval": 200_000}
CURVES = {"kind": "sine", "amplitude": 3.5, "omega": 0.756}  # as the campaign's


def _data(kind: str, i: int) -> dict[str, Any]:
    """The scenario table of fault-free run ``i`` of seed set ``kind`` (no monitor)."""
    seed = SEEDS[kind] + i
    vx = float(np.random.default_rng(seed).uniform(10.0, 25.0))
    over: dict[str, Any] = {"vehicle.vx": vx, "sensors.seed": seed}
    if i % 2:
        over["reference"] = dict(CURVES)
    data = apply_overrides(read_toml(BASE), over)
    data.pop("diagnosis", None)
    return data


def scenario(kind: str, i: int) -> Scenario:
    """Fault-free run ``i`` of seed set ``kind``."""
    return parse_scenario(_data(kind, i), source=str(BASE))


def save_blocks(kind: str, i: int, s: Scenario, res: SimulationResult) -> None:
    """Cache the monitor input (10 ms blocks) of run ``i``, atomically."""
    b = make_blocks(res, plant_of(s), DiagnosisConfig().sample_time)
    path = CACHE / f"{kind}-{i}.npz"
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, u=b.u, z=b.z, vx=b.vx, times=b.times, raw_var=b.raw_var, block=b.block,
             max_error=np.nanmax(np.abs(res["error"])), diverged=res.diverged_at is not None,
             theta_hat=res["theta_hat"][:: b.block], h_hat=res["h_hat"][:: b.block])
    os.replace(tmp, path)


def done(kind: str) -> list[int]:
    return sorted(int(p.stem.rsplit("-", 1)[1]) for p in CACHE.glob(f"{kind}-*.npz")
                  if not p.stem.endswith(".tmp"))


def load(kind: str, i: int) -> tuple[Blocks, Scenario]:
    d = np.load(CACHE / f"{kind}-{i}.npz")
    blocks = Blocks(u=d["u"], z=d["z"], vx=d["vx"], times=d["times"], raw_var=d["raw_var"],
                    block=int(d["block"]))
    return blocks, scenario(kind, i)


def cmd_simulate(args: argparse.Namespace) -> None:
    """The runs not cached yet, through the batch runner (``simulate_results``: each run's
    SimulationResult, equal to ``simulate``'s), ``--chunk`` at a time."""
    CACHE.mkdir(parents=True, exist_ok=True)
    have = set(done(args.set))
    todo = [i for i in range(args.runs) if i not in have]
    t0 = time.perf_counter()
    for k in range(0, len(todo), args.chunk):
        part = todo[k:k + args.chunk]
        runs = [scenario(args.set, i) for i in part]
        for i, s, res in zip(part, runs, simulate_results(runs, threads=args.threads),
                             strict=True):
            save_blocks(args.set, i, s, res)
        print(f"{k + len(part)}/{len(todo)} runs, {time.perf_counter() - t0:.0f} s, load "
              f"{os.getloadavg()[0]:.1f}", flush=True)
    print(f"{len(todo)} runs in {time.perf_counter() - t0:.0f} s wall, load average "
          f"{os.getloadavg()[0]:.1f}")


def residual_matrix(kind: str, i: int, config: DiagnosisConfig) -> np.ndarray:
    """The bank's normalised residual channels (n, 9) of a cached run."""
    blocks, s = load(kind, i)
    res = bank_residuals(blocks, plant_of(s), config)
    return np.column_stack([v for k, v in res.items() if not k.startswith("res_stuck_")])


def cmd_calibrate(args: argparse.Namespace) -> None:
    config = DiagnosisConfig()
    seeds = done("calib")
    chans = [residual_matrix("calib", i, config) for i in seeds]
    seconds = sum(float(np.count_nonzero(np.any(c != 0.0, axis=1))) for c in chans) \
        * config.sample_time
    out: dict[str, Any] = {"runs": len(seeds), "hours": seconds / 3600.0}
    for method in METHODS:
        grid = np.arange(2.0, 30.0, 1.0)
        counts = []
        for h in grid:
            n = sum(detect(c[:, j], method, float(h), config.nu, config.window).alarms.size
                    for c in chans for j in range(c.shape[1]))
            counts.append(n)
            if n == 0:
                break
        counts_a = np.array(counts, dtype=float)
        g = grid[: len(counts_a)]
        rate = counts_a / (seconds * n_residual_channels())
        ok = counts_a >= 5
        use = ok & (g >= np.median(g[ok]))  # the tail: upper half of the levels with >= 5
        b, a = np.polyfit(g[use], np.log(rate[use]), 1)
        out[method] = {"a": float(a), "b": float(-b), "levels": g.tolist(),
                       "alarms": counts_a.tolist(), "fitted_levels": g[use].tolist()}
        print(f"{method}: rate(h) = exp({a:.3f} - {-b:.3f} h) per channel-second; alarms by "
              f"level {dict(zip(g.tolist(), counts, strict=True))}")
    print(json.dumps(out))


def evaluate_one(job: tuple[int, str, float]) -> dict[str, Any]:
    """One cached eval run at the thresholds of ``interval`` (the library's tail fits).

    The cached blocks carry no adaptive estimates at the blocks' availability steps, so this
    is the 12-test monitor without the adaptive law's residual (``batch`` has it)."""
    i, method, interval = job
    blocks, s = load("eval", i)
    plant = replace(plant_of(s), adaptive=False)
    cfg = DiagnosisConfig(method=method, false_alarm_interval=interval)  # type: ignore[arg-type]
    res = bank_residuals(blocks, plant, cfg)
    alarms = bank_detect(res, blocks.times, plant, cfg, blocks.block)
    rep = conclude(blocks.times, res, alarms, cfg)
    tested = float(np.count_nonzero(blocks.times >= cfg.warmup)) * cfg.sample_time
    by_group = {k: int(np.count_nonzero(v)) for k, v in alarms.items() if v.any()}
    return {"run": i, "alarms": rep.false_alarms, "seconds": tested, "by_group": by_group,
            "road": "curves" if i % 2 else "lane-change"}


def cmd_evaluate(args: argparse.Namespace) -> None:
    seeds = done("eval")
    out: dict[str, Any] = {"runs": len(seeds), "interval": args.interval}
    for method in METHODS:
        jobs = [(i, method, args.interval) for i in seeds]
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            got = list(pool.map(evaluate_one, jobs, chunksize=8))
        alarms = sum(g["alarms"] for g in got)
        hours = sum(g["seconds"] for g in got) / 3600.0
        out[method] = {"threshold": threshold(method, args.interval, n_channels(False)),
                       "false_alarms": alarms, "hours": hours, "per_hour": alarms / hours,
                       "runs_with_alarms": [g for g in got if g["alarms"]],
                       "fit": CALIBRATION[method].__dict__}
        print(f"{method}: {alarms} false alarms in {hours:.2f} h = {alarms / hours:.2f} per "
              f"hour (threshold {out[method]['threshold']:.2f}, {len(seeds)} runs)")
    out["load_average"] = os.getloadavg()[0]
    text = json.dumps(out, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n")


def cmd_batch(args: argparse.Namespace) -> None:
    """The eval set through the batch runner: CUSUM (the scenario's monitor) and GLR (an
    extra detector configuration) at ``--interval``, no onset: every alarm is false."""
    config = DiagnosisConfig(false_alarm_interval=args.interval)
    t0 = time.perf_counter()
    loads = [os.getloadavg()[0]]
    alarms = {m: 0 for m in METHODS}
    seconds = 0.0
    flagged: list[dict[str, Any]] = []
    diverged = left = 0
    max_error = 0.0
    for a in range(0, args.runs, args.chunk):
        runs = []
        for i in range(a, min(a + args.chunk, args.runs)):
            s = scenario("eval", i)
            runs.append(parse_scenario(apply_overrides(
                _data("eval", i), {"diagnosis": {"method": "cusum",
                                                 "false_alarm_interval": args.interval,
                                                 "estimator": args.estimator}}),
                source=str(BASE)))
            seconds += tested_seconds(s, config)
        res = simulate_batch(runs, threads=args.threads, detectors=[("glr", args.interval)])
        assert res.outcomes is not None
        counts = {"cusum": res.metrics["false_alarms"], "glr": res.outcomes[:, 0, 2]}
        for m in METHODS:
            assert np.isfinite(counts[m]).all(), "a run without the monitor's report"
            alarms[m] += int(counts[m].sum())
        for k in range(len(runs)):
            if counts["cusum"][k] or counts["glr"][k]:
                flagged.append({"run": a + k, "cusum": int(counts["cusum"][k]),
                                "glr": int(counts["glr"][k]),
                                "road": "curves" if (a + k) % 2 else "lane-change"})
        diverged += int(np.count_nonzero(res.status & 1))
        left += int(np.count_nonzero(res.status & 2))
        max_error = max(max_error, float(np.nanmax(res.metrics["max_error"])))
        loads.append(os.getloadavg()[0])
        print(f"{a + len(runs)}/{args.runs} runs, {seconds / 3600:.2f} h tested, "
              f"{time.perf_counter() - t0:.0f} s, load {loads[-1]:.1f}, alarms {alarms}",
              flush=True)
    wall = time.perf_counter() - t0
    hours = seconds / 3600.0
    out: dict[str, Any] = {"runs": args.runs, "interval": args.interval, "hours": hours,
                           "estimator": args.estimator,
                           "wall_s": wall, "load_average": loads, "diverged": diverged,
                           "left_lane": left, "max_error": max_error,
                           "runs_with_alarms": flagged}
    for m in METHODS:
        # one-sided 95 % upper confidence bound of a Poisson rate from k events (chi-square)
        upper = float(chi2.ppf(0.95, 2 * (alarms[m] + 1))) / 2.0 / hours
        tests = n_channels(plant_of(scenario("eval", 0)).adaptive)  # rbf-ftc: 13
        out[m] = {"threshold": threshold(m, args.interval, tests),
                  "adaptive_threshold": adaptive_threshold(args.interval, tests),
                  "false_alarms": alarms[m], "per_hour": alarms[m] / hours,
                  "per_hour_upper_95": upper}
        print(f"{m}: {alarms[m]} false alarms in {hours:.2f} h = {alarms[m] / hours:.3f} per "
              f"hour, one-sided 95 % upper bound {upper:.2f} per hour (threshold "
              f"{out[m]['threshold']:.2f}, adaptive residual {out[m]['adaptive_threshold']:.2f}, "
              f"{args.runs} runs)")
    print(f"{wall:.0f} s wall, load average {min(loads):.1f}-{max(loads):.1f}")
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


def adaptive_offsets(runs: list[Scenario], threads: int, config: DiagnosisConfig
                     ) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(times, h^ / theta^)`` per block of each run, from the batch runner's traces of the
    estimates at each block's availability step (as the monitor samples them)."""
    res = simulate_batch(runs, traces=range(len(runs)), threads=threads)
    assert not (res.status & 1).any(), "a calibration run diverged"
    out = []
    for i, s in enumerate(runs):
        plant = plant_of(s)
        block, half, lag = block_layout(plant, config.sample_time)
        n = block_count(round(s.duration / s.dt) + 1, plant, config.sample_time)
        due = np.arange(1, n + 1) * block - half + block - 1 + lag
        tr = res.traces[i]
        out.append((due * s.dt, compensated_offset(tr["state.theta_hat"].to_numpy()[due],
                                                   tr["state.h_hat"].to_numpy()[due])))
    return out


def cmd_adaptive(args: argparse.Namespace) -> None:
    """Fit the adaptive residual's scale (fault-free RMS of the change of ``h^ / theta^``
    over the window) and the tail of its test on the ``calib`` runs."""
    config = DiagnosisConfig()
    w = adaptive_window_blocks(config)
    t0 = time.perf_counter()
    loads = [os.getloadavg()[0]]
    data: list[tuple[np.ndarray, np.ndarray]] = []
    for a in range(0, args.runs, args.chunk):
        runs = [scenario("calib", i) for i in range(a, min(a + args.chunk, args.runs))]
        data += adaptive_offsets(runs, args.threads, config)
        loads.append(os.getloadavg()[0])
    changes = []
    seconds = 0.0
    for times, c in data:
        ok = times >= config.warmup
        cc = c[ok]
        changes.append(cc[w:] - cc[:-w])
        seconds += float(np.count_nonzero(ok)) * config.sample_time
    scale = float(np.sqrt(np.mean(np.concatenate(changes) ** 2)))
    grid = np.arange(1.0, 20.0, 0.5)
    counts = []
    for level in grid:
        n = sum(int(adaptive_alarms(c, times, float(level), w, config.warmup, scale).sum())
                for times, c in data)
        counts.append(n)
        if n == 0:
            break
    counts_a = np.array(counts, dtype=float)
    g = grid[: len(counts_a)]
    rate = counts_a / seconds
    ok_ = counts_a >= 5
    use = ok_ & (g >= np.median(g[ok_]))  # the tail: upper half of the levels with >= 5
    b, a_ = np.polyfit(g[use], np.log(rate[use]), 1)
    out = {"runs": len(data), "hours": seconds / 3600.0, "window_blocks": w, "scale": scale,
           "a": float(a_), "b": float(-b), "levels": g.tolist(), "alarms": counts,
           "fitted_levels": g[use].tolist(), "wall_s": time.perf_counter() - t0,
           "load_average": loads}
    print(f"scale {scale:.6g} rad; rate(h) = exp({a_:.3f} - {-b:.3f} h) per second; alarms by "
          f"level {dict(zip(g.tolist(), counts, strict=True))}")
    print(f"{len(data)} runs, {seconds / 3600:.2f} h tested, {out['wall_s']:.0f} s wall, "
          f"load {min(loads):.1f}-{max(loads):.1f}")
    print(json.dumps(out))


def cmd_explain(args: argparse.Namespace) -> None:
    """The alarm flags of the offline monitor (equal to the compiled one's,
    ``tests/diagnosis/test_online.py``) on the given ``eval`` runs."""
    for i in (int(x) for x in args.runs.split(",")):
        s = scenario("eval", i)
        (res,) = simulate_results([s], threads=1)
        for est in ("kf", "ekf"):
            for method in METHODS:
                cfg = DiagnosisConfig(method=method, estimator=est,  # type: ignore[arg-type]
                                      false_alarm_interval=args.interval)
                rep = diagnose(res, plant_of(s), cfg)
                fired = {k: np.round(rep.times[v], 3).tolist()
                         for k, v in rep.alarms.items() if v.any()}
                print(f"run {i} ({'curves' if i % 2 else 'lane-change'}) {est} {method}: "
                      f"{rep.false_alarms} alarms {fired}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("simulate")
    s.add_argument("--set", choices=tuple(SEEDS), required=True)
    s.add_argument("--runs", type=int, required=True)
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--chunk", type=int, default=50, help="runs per batch")
    sub.add_parser("calibrate")
    e = sub.add_parser("evaluate")
    e.add_argument("--interval", type=float, default=3600.0)
    e.add_argument("--workers", type=int, default=2)
    e.add_argument("--out", default="")
    b = sub.add_parser("batch")
    b.add_argument("--runs", type=int, default=3600)
    b.add_argument("--threads", type=int, default=2)
    b.add_argument("--chunk", type=int, default=200)
    b.add_argument("--interval", type=float, default=3600.0)
    b.add_argument("--out", default="")
    b.add_argument("--estimator", choices=("kf", "ekf"), default="kf",
                   help="the residual bank's filters (the thresholds are calibrated for kf)")
    ex = sub.add_parser("explain")
    ex.add_argument("--runs", required=True, help="comma-separated eval run numbers")
    ex.add_argument("--interval", type=float, default=3600.0)
    ad = sub.add_parser("adaptive")
    ad.add_argument("--runs", type=int, default=150)
    ad.add_argument("--threads", type=int, default=2)
    ad.add_argument("--chunk", type=int, default=10)
    args = ap.parse_args()
    {"simulate": cmd_simulate, "calibrate": cmd_calibrate, "evaluate": cmd_evaluate,
     "batch": cmd_batch, "adaptive": cmd_adaptive, "explain": cmd_explain}[args.cmd](args)


if __name__ == "__main__":
    main()
