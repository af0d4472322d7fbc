"""Lane error with and without reconfiguration, for each sensor fault of issue 13.

Setup: ``scenarios/diagnosis-realistic.toml`` (nonlinear tyres, 50 ms steering lag, sensor
noise and 10 ms delay, rbf-ftc), on the planned lane change and on the winding road of
``sweeps/diagnosis-realistic.toml``; per road ``--runs`` draws of the speed (uniform in
[10, 25] m/s) and of the onset (uniform in [2, 8] s), sensor seed = 300000 + draw. Each
sensor fault (``[[faults]]``: y bias 0.2 m, psi bias 0.01 rad, r bias 0.005 rad/s, r stuck)
runs twice on the same draw: ``[diagnosis] reconfigure = false`` and ``true``. The lane
error is ``max |y - y_ref|`` from the onset to the end of the 10 s run (the target: below
0.5 m with reconfiguration).

    python benchmarks/bench_diagnosis_reconfig.py --runs 10 --workers 2 [--out FILE.json]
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

from ohmdrive.report import run_scenario
from ohmdrive.scenario import apply_overrides, parse_scenario, read_toml

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "scenarios" / "diagnosis-realistic.toml"
CURVES = {"kind": "sine", "amplitude": 3.5, "omega": 0.756}  # as the campaign's
FAULTS = {
    "y bias 0.2 m": {"kind": "sensor-bias", "signal": "y", "value": 0.2},
    "psi bias 0.01 rad": {"kind": "sensor-bias", "signal": "psi", "value": 0.01},
    "r bias 0.005 rad/s": {"kind": "sensor-bias", "signal": "r", "value": 0.005},
    "r stuck": {"kind": "sensor-stuck", "signal": "r"},
}


def run_one(job: tuple[str, str, int, bool]) -> dict[str, Any]:
    """One run: fault ``name`` on ``road``, draw ``k``, with or without reconfiguration."""
    name, road, k, reconfigure = job
    seed = 300_000 + k + (1000 if road == "curves" else 0)
    rng = np.random.default_rng(seed)
    vx, onset = float(rng.uniform(10.0, 25.0)), float(rng.uniform(2.0, 8.0))
    over: dict[str, Any] = {"vehicle.vx": vx, "sensors.seed": seed,
                            "diagnosis.reconfigure": reconfigure,
                            "faults": [dict(FAULTS[name], t=onset)]}
    if road == "curves":
        over["reference"] = dict(CURVES)
    s = parse_scenario(apply_overrides(read_toml(BASE), over), source=str(BASE))
    t0 = time.perf_counter()
    run = run_scenario(s)
    res = run.result
    after = res.t >= onset
    diag = run.metrics["diagnosis"]
    return {"fault": name, "road": road, "draw": k, "reconfigure": reconfigure, "vx": vx,
            "onset": onset, "lane_error": float(np.nanmax(np.abs(res["error"][after]))),
            "diverged": res.diverged_at is not None, "isolated": diag["isolated"],
            "detection_delay": diag["detection_delay"], "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=10, help="draws per road")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="")
    args = ap.parse_args()
    jobs = [(f, road, k, rec) for f in FAULTS for road in ("lane-change", "curves")
            for k in range(args.runs) for rec in (False, True)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run_one, jobs, chunksize=1))
    table: dict[str, Any] = {}
    print("| sensor fault | road | runs | lane error without: median / max (m) | "
          "with: median / max (m) | with < 0.5 m | isolated as |")
    print("|---|---|---|---|---|---|---|")
    for f in FAULTS:
        for road in ("lane-change", "curves", "both"):
            mine = [r for r in rows if r["fault"] == f and road in (r["road"], "both")]
            off = np.array([r["lane_error"] for r in mine if not r["reconfigure"]])
            on = np.array([r["lane_error"] for r in mine if r["reconfigure"]])
            labels: dict[str, int] = {}
            for r in mine:
                if r["reconfigure"]:
                    labels[str(r["isolated"])] = labels.get(str(r["isolated"]), 0) + 1
            ok = int(np.count_nonzero(on < 0.5))
            table[f"{f} / {road}"] = {"runs": len(on), "without_median": float(np.median(off)),
                                      "without_max": float(np.max(off)),
                                      "with_median": float(np.median(on)),
                                      "with_max": float(np.max(on)), "with_below_0.5": ok,
                                      "isolated": labels}
            print(f"| {f} | {road} | {len(on)} | {np.median(off):.3f} / {np.max(off):.3f} | "
                  f"{np.median(on):.3f} / {np.max(on):.3f} | {ok}/{len(on)} | "
                  + ", ".join(f"{k} {v}" for k, v in sorted(labels.items())) + " |")
    wall = time.perf_counter() - t0
    print(f"{len(rows)} runs in {wall:.0f} s wall on {args.workers} workers, load average "
          f"{os.getloadavg()[0]:.1f}")
    if args.out:
        Path(args.out).write_text(json.dumps({"table": table, "runs": rows, "wall_s": wall,
                                              "load_average": os.getloadavg()[0]},
                                             indent=1) + "\n")


if __name__ == "__main__":
    main()
