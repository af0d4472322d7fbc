"""Drivable-plan benchmarks (issue 10): speed of plan + path optimizer, and the table of
peak lateral acceleration, jerk, clearance and resistance over random layouts.

Run: ``python benchmarks/bench_drivable.py`` (speed, table, oracle), ``... speed``,
``... table [N]`` or ``... oracle``. The million-node case is
``python benchmarks/bench_planner.py --big`` (fresh processes: ``bench_planner.py`` reports
the median of 5).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys
import time
from dataclasses import replace

import numpy as np

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan
from ohmdrive.planning.drivable import path_metrics, plan_path

EGO = Ego(length=4.8, width=1.9, speed=10.0, margin=0.3)  # the DYNA footprint


def _median_time(fn: object, repeats: int) -> float:
    call = fn  # type: ignore[assignment]
    call()  # type: ignore[operator]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def kilometre_case() -> tuple[Road, list[Obstacle], PlannerConfig]:
    """1 km, 2 lanes, 10 obstacles (stopped and moving) that the plan must respect."""
    road = Road(2, 3.5, 1000.0)
    obs = [
        Obstacle(float(x), 1.75 if i % 2 else 5.25, 4.5, 1.8, vx=float((-4.0, 0.0, 3.0)[i % 3]))
        for i, x in enumerate(np.linspace(60.0, 940.0, 10))
    ]
    return road, obs, PlannerConfig(start_y=1.75, target_lane=1)


def speed(repeats: int = 300) -> None:
    road = Road(2, 3.5, 100.0)
    obs = [Obstacle(50.0, 1.75, 4.5, 1.8)]
    print("case                                                   median")
    for smoothing in ("qp", "g2"):
        cfg = PlannerConfig(start_y=1.75, target_lane=1, smoothing=smoothing)
        t = _median_time(lambda cfg=cfg: plan_path(road, obs, cfg, EGO), repeats)
        print(f"paper scale, plan + {smoothing} + checks (plan_path)       {t * 1e3:8.3f} ms")
    cfg = PlannerConfig(start_y=1.75, target_lane=1)
    t = _median_time(lambda: plan(road, obs, cfg, EGO), repeats)
    print(f"paper scale, network plan only                        {t * 1e3:8.3f} ms")
    _qp_starts(road, obs, PlannerConfig(start_y=1.75, target_lane=1), "paper scale", repeats)
    road_k, obs_k, cfg_k = kilometre_case()
    for smoothing in ("qp", "g2"):
        c = PlannerConfig(**{**cfg_k.__dict__, "smoothing": smoothing})
        t = _median_time(lambda c=c: plan_path(road_k, obs_k, c, EGO), max(repeats // 10, 9))
        print(f"1 km, 10 obstacles, plan + {smoothing} + checks              {t * 1e3:8.3f} ms")
    _qp_starts(road_k, obs_k, cfg_k, "1 km", max(repeats // 10, 9))
    print(f"(load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores)")


def _qp_starts(road: Road, obs: list[Obstacle], cfg: PlannerConfig, name: str,
               repeats: int) -> None:
    """``qp`` plans that cannot reuse the last solution: a cold start (the warm start
    dropped before each plan), and a replanning loop whose scene moves between plans (every
    obstacle 0.2 m further and the moving ones ``vx`` x 0.1 s, cycling over 10 steps)."""
    from ohmdrive.planning.qp import QPWeights, knots, qp_solver

    x = knots(road.length, cfg.station_step)
    solver = qp_solver(x.size, float(x[1] - x[0]), QPWeights(), 0.5 * EGO.length)
    times, iters = [], []
    for _ in range(repeats):
        plan_path(road, obs, cfg, EGO)
        solver.forget()
        t0 = time.perf_counter()
        plan_path(road, obs, cfg, EGO)
        times.append(time.perf_counter() - t0)
        iters.append(solver.iterations)
    print(f"{name}, qp, cold start (no warm start)              {np.median(times) * 1e3:8.3f} ms"
          f" ({np.median(iters):.0f} ADMM iterations, {x.size} knots)")
    scenes = [[replace(o, x=o.x + 0.2 * k + o.vx * 0.1 * k) for o in obs] for k in range(10)]
    times, iters = [], []
    for k in range(repeats + 1):
        t0 = time.perf_counter()
        plan_path(road, scenes[k % 10], cfg, EGO)
        if k:
            times.append(time.perf_counter() - t0)
            iters.append(solver.iterations)
    print(f"{name}, qp, replanning a moving scene (warm)       {np.median(times) * 1e3:8.3f} ms"
          f" ({np.median(iters):.0f} ADMM iterations)")


def random_layout(rng: np.random.Generator) -> tuple[Road, list[Obstacle], float, int]:
    lanes = int(rng.integers(2, 4))
    road = Road(lanes, 3.5, 100.0)
    obs = [
        Obstacle(float(rng.uniform(15, 95)), road.lane_center(int(rng.integers(0, lanes))),
                 float(rng.uniform(3.5, 5.0)), 1.8,
                 vx=float(rng.choice([0.0, 0.0, 4.0, -6.0])))
        for _ in range(int(rng.integers(0, 4)))
    ]
    start_lane = int(rng.integers(0, lanes))
    target = int(np.clip(start_lane + rng.choice([-1, 1]), 0, lanes - 1))
    return road, obs, road.lane_center(start_lane), target


COMBOS = [(p, m, s) for p in ("paper", "timed") for m in ("current", "min-resistance")
          for s in ("paper", "g2", "qp")]


def table(n_layouts: int = 200, seed: int = 10) -> None:
    """Over the same random layouts, every potential x method x smoothing with
    ``allow_over_limit`` (so over-limit paths are returned and counted)."""
    rng = np.random.default_rng(seed)
    layouts = [random_layout(rng) for _ in range(n_layouts)]
    rows = []
    for potential, method, smoothing in COMBOS:
        acc, jerk, clear, res = [], [], [], []
        over_a = over_j = failed = 0
        for road, obs, start, target in layouts:
            cfg = PlannerConfig(start_y=start, target_lane=target, method=method,
                                smoothing=smoothing, potential=potential, allow_over_limit=True)
            try:
                planned = plan_path(road, obs, cfg, EGO)
            except ScenarioError:
                continue
            except NoPathError:
                failed += 1
                continue
            m = path_metrics(planned, road, obs, EGO)
            acc.append(m["peak_lateral_accel"])
            jerk.append(m["peak_lateral_jerk"])
            clear.append(min((c["distance"] for c in m["clearance"]), default=np.inf))
            res.append(m["resistance"])
            over_a += m["peak_lateral_accel"] > cfg.max_lateral_accel * (1 + 1e-6)
            over_j += m["peak_lateral_jerk"] > cfg.max_lateral_jerk * (1 + 1e-6)
        n = len(acc)
        finite = [c for c in clear if np.isfinite(c)]
        rows.append((potential, method, smoothing, n, failed, np.median(acc), np.max(acc),
                     over_a / max(n, 1), np.median(jerk), over_j / max(n, 1),
                     np.min(finite) if finite else np.nan, np.median(res)))
    print(f"{n_layouts} random layouts (seed {seed}): 100 m, 2-3 lanes, 0-3 cars (stopped or "
          f"moving), one lane change left or right; ego 4.8 x 1.9 m at 10 m/s, margin 0.3 m; "
          f"bounds 2 m/s^2, 3 m/s^3")
    print("| potential | method | smoothing | paths | NoPathError | lat. accel median / max "
          "[m/s^2] | > 2 m/s^2 | lat. jerk median [m/s^3] | > 3 m/s^3 | min clearance [m] | "
          "resistance median |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]:.2f} / {r[6]:.2f} | "
              f"{r[7] * 100:.0f} % | {r[8]:.2f} | {r[9] * 100:.0f} % | {r[10]:.2f} | "
              f"{r[11]:.4g} |")


def oracle(n_layouts: int = 200, seed: int = 10) -> None:
    """plan_path (defaults: timed, current, qp) against the exhaustive homotopy search of
    ``tests/planning/drive_oracle.py`` (HiGHS LP per side assignment, heading-0 footprint,
    a relaxation) on the table's layouts."""
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "planning"))
    from drive_oracle import drivable_path_exists

    from ohmdrive.planning.network import drive_bounds

    rng = np.random.default_rng(seed)
    counts = {"both a path": 0, "both none": 0, "NoPathError, oracle finds one": 0,
              "path, oracle finds none": 0}
    for road, obs, start, target in (random_layout(rng) for _ in range(n_layouts)):
        cfg = PlannerConfig(start_y=start, target_lane=target)
        b = drive_bounds(cfg, EGO)
        try:
            plan_path(road, obs, cfg, EGO)
            found = True
        except ScenarioError:
            continue
        except NoPathError:
            found = False
        exists = drivable_path_exists(road, obs, target, start, EGO, b)
        key = (("both a path" if exists else "path, oracle finds none") if found
               else ("NoPathError, oracle finds one" if exists else "both none"))
        counts[key] += 1
    print(f"{n_layouts} layouts (seed {seed}) against the exhaustive homotopy search: {counts}")


def main() -> None:
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what in ("all", "speed"):
        speed()
    if what in ("all", "table"):
        table(int(sys.argv[2]) if len(sys.argv) > 2 else 200)
    if what in ("all", "oracle"):
        oracle()


if __name__ == "__main__":
    main()
