"""``ohmdrive plan|simulate`` on a CommonRoad file or a TOML scenario that points at one."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pandas as pd

from ohmdrive.errors import OhmdriveError
from ohmdrive.outputs import (
    check_output_target,
    ensure_writable_dir,
    write_bytes_atomic,
    write_text_atomic,
)
from ohmdrive.scenario import Scenario


def is_xml(path: Path) -> bool:
    """Whether the CLI treats ``path`` as a CommonRoad file (not TOML).

    Parameters
    ----------
    path
        The scenario file.
    """
    return path.suffix.lower() in (".xml", ".pb")


def names_commonroad(path: Path, overrides: dict[str, Any]) -> bool:
    """Whether ``path`` is a CommonRoad file or a TOML file whose ``[road]`` points at one.

    Parameters
    ----------
    path
        The scenario file.
    overrides
        The ``--set`` overrides (dotted keys).
    """
    from ohmdrive.scenario import apply_overrides, read_toml

    if is_xml(path):
        return True
    road = apply_overrides(read_toml(path), overrides).get("road")
    return isinstance(road, dict) and "commonroad" in road


def scenario_of(args: argparse.Namespace, overrides: dict[str, Any]) -> Scenario:
    """The scenario given on the command line: an XML file (with the documented defaults)
    or a TOML file; ``--planning-problem`` sets ``road.planning_problem`` of the latter.

    Parameters
    ----------
    args
        The parsed command line.
    overrides
        The ``--set`` overrides (dotted keys).
    """
    from ohmdrive.interop.commonroad.run import xml_scenario
    from ohmdrive.scenario import load_scenario

    if is_xml(args.scenario):
        return xml_scenario(args.scenario, args.planning_problem, overrides)
    if args.planning_problem is not None:
        overrides = {**overrides, "road.planning_problem": args.planning_problem}
    return load_scenario(args.scenario, overrides)


def _png(task: Any, plan: Any, run: Any = None) -> bytes:
    from ohmdrive.interop.commonroad.figure import figure
    from ohmdrive.plots.tracking import png_bytes

    return png_bytes(figure(task, plan, run))


def plan_command(scenario: Scenario, out: Path) -> int:
    """Plan; write ``path.csv``, ``plan.json`` and ``plan.png``.

    Parameters
    ----------
    scenario
        The scenario (with a CommonRoad road).
    out
        Output folder.
    """
    from ohmdrive.interop.commonroad.run import plan_scenario, plan_summary

    try:
        task, plan = plan_scenario(scenario)
    except OhmdriveError as exc:
        raise exc.in_file(scenario.source) from None
    check_output_target(out)
    png = _png(task, plan)
    table = pd.DataFrame({"s": plan.s, "d": plan.d, "x": plan.x, "y": plan.y, "psi": plan.psi,
                          "kappa": plan.kappa, "v": plan.v, "t": plan.t})
    summary = plan_summary(task, plan)
    target = ensure_writable_dir(out)
    write_text_atomic(target / "path.csv", table.to_csv(index=False, float_format="%.9g"))
    write_text_atomic(target / "plan.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
    write_bytes_atomic(target / "plan.png", png)
    print(f"{task.scenario_id} (planning problem {task.problem_id}): route "
          f"{list(plan.corridor.route)}, {'constant' if plan.constant_speed else 'profiled'} "
          f"speed {plan.v.min():.3g}-{plan.v.max():.3g} m/s, peak lateral acceleration "
          f"{plan.peak_lateral_accel:.3g} m/s^2")
    print(f"wrote {target / 'path.csv'}, {target / 'plan.json'} and {target / 'plan.png'}")
    return 0


def simulate_command(scenario: Scenario, out: Path) -> int:
    """Plan, drive and check; refuse (exit 2, nothing written) unless every check passes;
    write ``trace.csv``, ``solution.xml``, ``check.json`` and ``run.png``.

    Parameters
    ----------
    scenario
        The scenario (with a CommonRoad road).
    out
        Output folder.
    """
    from ohmdrive.interop.commonroad.run import (
        check_json,
        refuse,
        simulate_scenario,
        solution_text,
        trace_frame,
    )

    try:
        run = simulate_scenario(scenario)
    except OhmdriveError as exc:
        raise exc.in_file(scenario.source) from None
    check_output_target(out)
    refuse(run)
    xml, checks, png = solution_text(run), check_json(run), _png(run.task, run.plan, run)
    trace = trace_frame(run).to_csv(index=False, float_format="%.9g")
    target = ensure_writable_dir(out)
    write_text_atomic(target / "trace.csv", trace)
    write_text_atomic(target / "solution.xml", xml)
    write_text_atomic(target / "check.json", checks)
    write_bytes_atomic(target / "run.png", png)
    c = run.checks
    print(f"{run.task.scenario_id}: goal reached at step {c['steps'][1]}, no collision, on "
          f"the road, feasible ({c['vehicle_model']}, {c['vehicle_type']}), min clearance "
          f"{c['min_clearance_m']} m")
    print(f"wrote {target / 'trace.csv'}, solution.xml, check.json and run.png")
    return 0
