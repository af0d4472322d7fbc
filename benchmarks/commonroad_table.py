"""The CommonRoad table of docs/commonroad.md: every public and every shipped scenario.

For each scenario: plan and drive with the defaults of ``ohmdrive simulate FILE.xml``
(``commonroad2`` preset, bicycle plant, rbf-ftc with the robust tuning), check with the
drivability checker, and report collision, road departure, goal reached, feasible, min
clearance, peak lateral acceleration (``|Vx r|`` of the run, and ``v^2 |kappa|`` of the
plan), the start offset, the max
cross-track error after 2 s, planning and simulation time, or why the task is refused.
Then every controller on both plants on the scenarios that plan (US101 excepted: its
closed loop runs at ~1 ms RK4 steps), to show which work on curved roads.

Usage: ``python benchmarks/commonroad_table.py [--shared DIR] [--out FILE.md]``
(the public scenarios are looked up beside the project, ``../shared/commonroad``).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path
from typing import Any

from ohmdrive.errors import OhmdriveError
from ohmdrive.interop.commonroad.run import run_summary, simulate_scenario, xml_scenario

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "src/ohmdrive/scenarios/commonroad"
#: Matrix columns: name -> overrides of the XML defaults (whose controller table holds the
#: robust rbf-ftc tuning, preview_time = 0.2 s included, which backstepping and smc read too)
VARIANTS: dict[str, dict[str, Any]] = {
    "rbf-ftc": {},
    "rbf-ftc-paper": {"controller": {"kind": "rbf-ftc"}},  # RBFFTCGains defaults, no preview
    "lqr": {"controller.kind": "lqr"},
    "stanley": {"controller.kind": "stanley"},
    "pure-pursuit": {"controller.kind": "pure-pursuit"},
    "backstepping (preview 0.2 s)": {"controller.kind": "backstepping"},
    "backstepping (CG)": {"controller": {"kind": "backstepping"}},
    "smc (preview 0.2 s)": {"controller.kind": "smc"},
    "smc (CG)": {"controller": {"kind": "smc"}},
    "lqi": {"controller": {"kind": "lqi"}},
    "smc-integral": {"controller": {"kind": "smc-integral"}},
    "mpc": {"controller": {"kind": "mpc"}},
    "mpc-offset-free": {"controller": {"kind": "mpc-offset-free"}},
}
#: Its closed loop runs at sub-millisecond RK4 steps (0.3 m/s): in the main table only
SLOW = {"USA_US101-4_1_T-1"}
#: The refused S-bend, planned again with higher lateral-acceleration limits (the
#: steering rate binds: the earliest entry into the goal stays the same)
STRETCH = ("DEU_Flensburg-15_1_T-1", (6.0, 12.0))
PLANTS = ("bicycle", "nonlinear")
TRACKED = 0.5  # m: "ok" needs every check and a cross-track error below this after 2 s


def _shared(arg: str | None) -> Path | None:
    cands = [Path(arg)] if arg else [ROOT / "../shared/commonroad",
                                     ROOT / "../../shared/commonroad"]
    return next((p.resolve() for p in cands if p.is_dir()), None)


def _row(path: Path, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    try:
        run = simulate_scenario(xml_scenario(path, None, overrides))
    except OhmdriveError as exc:
        return {"refused": exc.message}
    out = run_summary(run)
    out["plan_peak_lateral_accel_mps2"] = round(run.plan.peak_lateral_accel, 3)
    return out


def _yes(v: Any) -> str:
    return "yes" if v else "no"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shared", help="folder of the public CommonRoad scenarios")
    ap.add_argument("--out", type=Path, help="also write the tables to this markdown file")
    args = ap.parse_args()
    files = sorted(SHIPPED.glob("*.xml"))
    shared = _shared(args.shared)
    if shared is not None:
        files = sorted(shared.glob("*.xml")) + files
    began = time.perf_counter()
    lines = [f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load "
             f"average {os.getloadavg()[0]:.2f} at the start.", "",
             "| scenario | collision | road departure | goal reached | feasible | "
             "min clearance [m] | peak lat. acc. [m/s^2] | plan peak lat. acc. [m/s^2] | "
             "start offset [m] | "
             "max cross-track error after 2 s [m] | "
             "planning [s] | simulation [s] | RK4 step [ms] | speed profile |",
             "| --- | --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
             "| ---: | --- |"]
    refused: list[str] = []
    planned: list[Path] = []
    for f in files:
        r = _row(f)
        name = f.stem
        if "collision" not in r:
            lines.append(f"| {name} | refused | | | | | | | | | | | | |")
            refused.append(f"- **{name}**: {r['refused']}")
            continue
        planned.append(f)
        lines.append(
            f"| {name} | {_yes(r['collision'])} | {_yes(r['road_departure'])} | "
            f"{_yes(r['goal_reached'])} | {_yes(r['feasible'])} | {r['min_clearance_m']} | "
            f"{r['peak_lateral_accel_mps2']} | {r['plan_peak_lateral_accel_mps2']} | "
            f"{r['start_offset_m']} | "
            f"{r['max_cross_track_error_after_2s_m']} | "
            f"{r['planning_time_s']} | {r['simulation_time_s']} | "
            f"{1e3 * r['rk4_step_s']:.3g} | {r['speed_profile']} |")
        if r["refused"]:
            refused.append(f"- **{name}** (driven, then refused): {r['refused']}")
    lines += ["", "Refused (no solution written; the reason is the CLI's message):", "",
              *refused, "", "Controllers (each on both plants; `ok` = every check passes, "
              "with the max cross-track error after 2 s in m below 0.5 m):", "",
              "| scenario | plant | " + " | ".join(VARIANTS) + " |",
              "| --- | --- | " + " | ".join("---" for _ in VARIANTS) + " |"]
    for f in planned:
        if f.stem in SLOW:
            continue
        for plant in PLANTS:
            cells = []
            for over in VARIANTS.values():
                r = _row(f, {**over, "vehicle.model": plant})
                if "collision" not in r:
                    cells.append("refused")
                elif r["refused"] is None:
                    e = r["max_cross_track_error_after_2s_m"]
                    cells.append(f"{'ok' if e < TRACKED else 'checks pass, poor tracking'} {e}")
                else:
                    cells.append("fails: " + r["refused"].split(" (")[0])
            lines.append(f"| {f.stem} | {plant} | " + " | ".join(cells) + " |")
    if shared is not None and (shared / f"{STRETCH[0]}.xml").is_file():
        lines += ["", f"{STRETCH[0]} with a higher lateral-acceleration limit "
                  "(`--set planner.max_lateral_accel=A`):", "",
                  "| A [m/s^2] | outcome | peak lat. acc. of the run [m/s^2] |",
                  "| ---: | --- | ---: |"]
        for a_lat in STRETCH[1]:
            r = _row(shared / f"{STRETCH[0]}.xml", {"planner.max_lateral_accel": a_lat})
            outcome = r["refused"] or "solved"
            peak = r.get("peak_lateral_accel_mps2", "")
            lines.append(f"| {a_lat:g} | {outcome} | {peak} |")
    lines += ["", f"Total wall-clock time {time.perf_counter() - began:.0f} s."]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
