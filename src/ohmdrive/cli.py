"""Command-line interface: parse arguments, call the library, map errors to exit status 2."""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ohmdrive import __version__
from ohmdrive.animate import add_animate_parser
from ohmdrive.errors import OhmdriveError, ScenarioError
from ohmdrive.outputs import check_output_target, ensure_writable_dir, write_text_atomic
from ohmdrive.progress import ProgressBars
from ohmdrive.provenance import command_line
from ohmdrive.report import CONTROLLERS, reproduce, run_scenario
from ohmdrive.scenario import CONTROLLER_KINDS, build_closed_loop
from ohmdrive.sim.simulate import DIVERGENCE_BOUND
from ohmdrive.sweep.cli import add_sweep_parser

EXIT_USAGE = 2


def _parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs; VALUE is read as a TOML value, else as a plain string."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set takes KEY=VALUE, got {item!r}", key="--set")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        out[key.strip()] = value
    return out


def _progress(desc: str, args: argparse.Namespace | None = None) -> ProgressBars:
    """Progress bars with rate and ETA on a TTY; none with ``--quiet`` or off a TTY."""
    return ProgressBars(desc, quiet=bool(getattr(args, "quiet", False)))


def cmd_simulate(args: argparse.Namespace) -> int:
    from ohmdrive.interop.commonroad import cli as cr

    overrides = _parse_set(args.set)
    if args.controller:
        overrides["controller.kind"] = args.controller
    scenario = cr.scenario_of(args, overrides)
    if scenario.commonroad is not None:
        return cr.simulate_command(scenario, args.out)
    try:
        loop = build_closed_loop(scenario)  # plans a lane change: may raise NoPathError
    except OhmdriveError as exc:
        raise exc.in_file(str(args.scenario)) from None
    check_output_target(args.out)
    total = round(scenario.duration / scenario.dt)
    try:
        with _progress(scenario.name, args) as bars:
            run = run_scenario(scenario, bars(total), loop)
    except OhmdriveError as exc:
        raise exc.in_file(str(args.scenario)) from None
    out = ensure_writable_dir(args.out)
    run.result.to_csv(out / "trace.csv")
    write_text_atomic(out / "metrics.json", json.dumps(run.metrics, indent=2) + "\n")
    print(f"{scenario.name} ({scenario.model}, {scenario.controller}): "
          + ", ".join(f"{k}={v:.4g}" for k, v in run.metrics.items()
                      if isinstance(v, float)))
    if run.metrics["diverged"]:
        print(f"DIVERGED: |error| passed {DIVERGENCE_BOUND:g} m or the state overflowed at "
              f"t = {run.metrics['diverged_at']:.3f} s; the rest of the trace is NaN")
    from ohmdrive.webreport import write_simulate_report

    with _progress("animate", args) as bars:
        write_simulate_report(out, run, args.scenario, overrides, command_line(args.argv), bars)
    print(f"wrote {out / 'trace.csv'}, {out / 'metrics.json'} and {out / 'report.html'}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    with _progress("reproduce", args) as bars:
        runs = reproduce(args.out, bars, command=command_line(args.argv))
    for name, per in runs.items():
        for ctrl, run in per.items():
            m = run.metrics
            after = m["rms_error_after_fault"]
            print(f"{name:18s} {ctrl:13s} rms_error={m['rms_error']:.4g} m"
                  + (f"  rms_error_after_fault={after:.4g} m" if after is not None else ""))
    print(f"wrote figures, animations, metrics.json, report.md and report.html to "
          f"{Path(args.out)}")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    import numpy as np
    import pandas as pd

    from ohmdrive.interop.commonroad import cli as cr
    from ohmdrive.outputs import write_bytes_atomic
    from ohmdrive.planning.drivable import path_metrics
    from ohmdrive.plots.planning import plot_plan
    from ohmdrive.plots.tracking import png_bytes
    from ohmdrive.scenario import load_planning, plan_problem_checked

    overrides = _parse_set(args.set)
    if cr.names_commonroad(args.scenario, overrides):
        return cr.plan_command(cr.scenario_of(args, overrides), args.out)
    if args.planning_problem is not None:
        overrides["road.planning_problem"] = args.planning_problem  # refused: not CommonRoad
    name, pb = load_planning(args.scenario, overrides)  # no [simulation] needed
    try:
        planned = plan_problem_checked(pb)
    except OhmdriveError as exc:
        raise exc.in_file(str(args.scenario)) from None
    raw, path = planned.plan, planned.path
    out = ensure_writable_dir(args.out)
    metrics = path_metrics(planned, pb.road, pb.obstacles, pb.ego)
    fig = plot_plan(raw, path, pb.road, pb.obstacles, pb.ego)
    path_csv = pd.DataFrame({"x": path.x, "y": path.y, "psi": path.psi, "kappa": path.kappa})
    raw_csv = pd.DataFrame({"x": raw.x, "y": raw.y})
    write_text_atomic(out / "path.csv", path_csv.to_csv(index=False, float_format="%.9g"))
    write_text_atomic(out / "raw_path.csv", raw_csv.to_csv(index=False, float_format="%.9g"))
    write_bytes_atomic(out / "plan.png", png_bytes(fig))
    write_text_atomic(out / "plan.json", json.dumps(metrics, indent=2) + "\n")
    print(f"{name}: {pb.config.method} path, {path.method} smoothing, resistance "
          f"{raw.resistance:.4g}, {metrics['lane_changes']} lane change(s), length "
          f"{metrics['length']:.5g} m, peak curvature {float(np.max(np.abs(path.kappa))):.4g} 1/m")
    print(f"  peak lateral acceleration {metrics['peak_lateral_accel']:.3g} m/s^2 "
          f"(bound {pb.config.max_lateral_accel:g}), peak lateral jerk "
          f"{metrics['peak_lateral_jerk']:.3g} m/s^3 (bound {pb.config.max_lateral_jerk:g})"
          + ("  OVER LIMIT: " + metrics["violation"]["message"] if planned.over_limit else ""))
    for c in metrics["clearance"]:
        print(f"  obstacle {c['obstacle']}: clearance {c['distance']:.3g} m at x={c['x']:.4g} m "
              f"(oriented footprint; margin {pb.ego.margin:g} m)")
    print(f"wrote {out / 'path.csv'}, {out / 'raw_path.csv'}, {out / 'plan.png'} and "
          f"{out / 'plan.json'}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from ohmdrive.compare import compare

    if args.workers < 1:
        raise ScenarioError(f"must be >= 1, got {args.workers}", key="--workers")
    with _progress("compare", args) as bars:
        rows = compare(args.out, args.workers, bars, command=command_line(args.argv))
    matrix = [r for r in rows if r["study"] == "matrix"]
    left = sum(r["left_lane"] for r in matrix)
    print(f"{len(rows)} runs ({len(matrix)} in the matrix, {left} left the lane); "
          f"wrote compare.csv, compare.json, compare.md, figures and report.html to "
          f"{Path(args.out)}")
    return 0


def cmd_diagnose(args: argparse.Namespace) -> int:
    from ohmdrive.diagnosis.campaign import markdown, run_campaign, summarise
    from ohmdrive.diagnosis.detection import METHODS
    from ohmdrive.diagnosis.monitor import check_supported
    from ohmdrive.outputs import write_bytes_atomic
    from ohmdrive.plots.diagnosis import delay_figure, roc_figure
    from ohmdrive.plots.tracking import png_bytes
    from ohmdrive.sweep.runner import validate_runs
    from ohmdrive.sweep.spec import load_sweep

    if args.workers < 1:
        raise ScenarioError(f"must be >= 1, got {args.workers}", key="--workers")
    spec = load_sweep(args.sweep)
    first = spec.build(spec.axis_values(0), spec.controllers[0])
    try:
        check_supported(first.model)
    except ScenarioError as exc:
        raise exc.in_file(str(args.sweep)) from None
    interval = first.diagnosis.false_alarm_interval if first.diagnosis else 3600.0
    validate_runs(spec)  # every run, before anything is written (the batch runner runs them)
    check_output_target(args.out)
    total = spec.n_scenarios * len(spec.controllers)
    with ProgressBars(spec.name, unit="run", quiet=args.quiet) as bars:
        tick = bars(total)
        done = [0]

        def advance(n_done: int, n: int) -> None:
            tick(n_done - done[0])
            done[0] = n_done

        rows, timing = run_campaign(spec, workers=args.workers, seed_offset=args.seed_offset,
                                    interval=interval, progress=advance)
    summary = summarise(rows, interval, timing)
    out = ensure_writable_dir(args.out)
    write_text_atomic(out / "diagnosis.json", json.dumps({"summary": summary, "runs": rows},
                                                         indent=1) + "\n")
    text = markdown(summary)
    write_text_atomic(out / "diagnosis.md", text + "\n")
    write_bytes_atomic(out / "roc.png", png_bytes(roc_figure(summary, METHODS)))
    write_bytes_atomic(out / "delays.png", png_bytes(delay_figure(summary, METHODS)))
    print(text)
    print(f"wrote diagnosis.json, diagnosis.md, roc.png and delays.png to {out}")
    return 0


def _planning_problem_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planning-problem", type=int, metavar="ID",
                   help="CommonRoad: the planning problem to solve (default: the first; in a "
                        "TOML scenario it sets road.planning_problem); docs/commonroad.md "
                        "lists the defaults of an XML file (bicycle plant, rbf-ftc)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ohmdrive",
        description="Resistance-network lane-change planning and fault-tolerant lateral control.")
    parser.add_argument("--version", action="version", version=f"ohmdrive {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="simulate one scenario file",
                       description="Simulate a scenario; write DIR/trace.csv, "
                                   "DIR/metrics.json, DIR/scenario.toml, DIR/run.json and "
                                   "DIR/report.html (a CommonRoad file: DIR/trace.csv, "
                                   "DIR/solution.xml, DIR/check.json and DIR/run.png).")
    p.add_argument("scenario", type=Path, help="scenario TOML file or CommonRoad XML file")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    _planning_problem_option(p)
    p.add_argument("--controller", choices=CONTROLLER_KINDS,
                   help="override the scenario's controller.kind")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any scenario value, e.g. --set fault.p=0.5 "
                        "--set vehicle.model=bicycle (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("plan", help="plan and smooth a scenario's lane change",
                       description="Plan on the resistance network and smooth; write "
                                   "DIR/path.csv, DIR/raw_path.csv, DIR/plan.png and "
                                   "DIR/plan.json.")
    p.add_argument("scenario", type=Path, help="scenario TOML file with [road] and [planner], "
                                                "or a CommonRoad XML file")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    _planning_problem_option(p)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any scenario value, e.g. --set planner.method=min-resistance")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("compare", help="compare every controller on the lane change",
                       description="Every controller x {no fault, effectiveness loss, bias, "
                                   "both} x {linear, nonlinear plant} x {10, 25 m/s} on the "
                                   "lane change, and the error against p and d.")
    p.add_argument("--out", type=Path, default=Path("results/compare"),
                   help="output folder (default: results/compare/)")
    p.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("reproduce", help="reproduce the paper's figures and metrics",
                       description="Run the paper's scenarios with "
                                   f"{' and '.join(CONTROLLERS)}; write the figures, "
                                   "animations, metrics.json, report.md and report.html.")
    p.add_argument("--out", type=Path, default=Path("results"),
                   help="output folder (default: results/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_reproduce)
    add_sweep_parser(sub)

    p = sub.add_parser("diagnose", help="fault-monitor statistics over a campaign",
                       description="Simulate every run of a sweep file with the fault "
                                   "monitor compiled into the batch runner; write "
                                   "DIR/diagnosis.json, "
                                   "DIR/diagnosis.md (delays, misses, false alarms per "
                                   "hour, confusion), DIR/roc.png and DIR/delays.png "
                                   "(docs/diagnosis.md).")
    p.add_argument("sweep", type=Path, help="sweep TOML file (docs/sweep.md)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--workers", type=int, default=2,
                   help="threads of the batch runner (default: 2)")
    p.add_argument("--seed-offset", type=int, default=0, metavar="N",
                   help="run i gets the sensor-noise seed N + i (default: 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_diagnose)
    add_animate_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ohmdrive`` command."""
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        code: int = args.func(args)
    except OhmdriveError as exc:
        print(f"ohmdrive: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("ohmdrive: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
