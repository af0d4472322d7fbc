"""``ohmdrive compare``: every controller on the lane change, under faults, plants and speeds.

A layer above the core (it imports :mod:`ohmdrive.plots`). The base scenario is
``lane-change-nonlinear`` (nonlinear tyres, 50 ms steering lag, rate and angle limits,
noisy delayed sensors). Each case changes only what its name says:

- fault during the lane change (t = 1.6 s, before the lane line is crossed at 2.1 s):
  ``none``; ``effectiveness`` (p = 0.5); ``bias`` (d = 0.03 rad); ``both``;
- plant: ``linear`` (the bicycle model, linear tyres) or ``nonlinear`` (magic formula);
  actuator and sensors are the same for both;
- speed 10 or 25 m/s, with the road (10 s of driving) and the obstacle (at 5 s) scaled.

Every controller runs with its own documented tuning (``docs/control.md``): the baselines
with their class defaults, rbf-ftc with the tuning in the scenario file. A sensitivity study
varies p from 1 to 0.3 and d from 0 to 0.05 rad on the nonlinear plant at 10 m/s.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ohmdrive.outputs import ensure_writable_dir, write_bytes_atomic, write_text_atomic
from ohmdrive.report import scenario_path
from ohmdrive.scenario import Scenario, build_closed_loop, load_scenario, read_toml
from ohmdrive.sim import simulate
from ohmdrive.sim.batch import simulate_batch

BASE = "lane-change-nonlinear"
COMPARED = ("rbf-ftc", "backstepping", "lqr", "smc", "stanley", "pure-pursuit", "lqi",
            "smc-integral", "mpc", "mpc-offset-free")
FAULTS = {"none": (1.0, 0.0), "effectiveness": (0.5, 0.0), "bias": (1.0, 0.03),
          "both": (0.5, 0.03)}
PLANTS = {"linear": "bicycle", "nonlinear": "nonlinear"}
SPEEDS = (10.0, 25.0)
SENSITIVITY_P = (1.0, 0.8, 0.6, 0.45, 0.3)
SENSITIVITY_D = (0.0, 0.0125, 0.025, 0.0375, 0.05)
FAULT_TIME = 1.6  # s, the middle of the lane change at both speeds
DURATION = 6.0  # s, the lane change and 2.8 s of recovery
LEFT_LANE = 1.0  # m of lateral error: the car has left its lane


@dataclass(frozen=True)
class Case:
    """One comparison run.

    Attributes
    ----------
    study : str
        ``"matrix"``, ``"sensitivity-p"`` or ``"sensitivity-d"``.
    controller : str
        Controller kind.
    fault : str
        Fault name (a key of ``FAULTS``).
    plant : str
        Plant name (a key of ``PLANTS``).
    vx : float
        Speed [m/s].
    p, d : float
        Fault effectiveness and bias [rad].
    """

    study: str
    controller: str
    fault: str
    plant: str
    vx: float
    p: float
    d: float


# smc-integral's class defaults (those of smc, no preview) are unstable on this plant at
# 25 m/s: tuned on a 10-point grid (benchmarks/tune_smc_integral.py) for the largest error
# after the fault, as rbf-ftc was (docs/control.md)
TUNINGS: dict[str, dict[str, float]] = {"smc-integral": {"preview_time": 0.1}}


def _controller_table(kind: str, base: dict[str, Any]) -> dict[str, Any]:
    """rbf-ftc keeps the scenario's tuning, a kind in TUNINGS its own; the rest their
    defaults."""
    if kind == "rbf-ftc":
        return dict(base["controller"], kind=kind)
    return {"kind": kind, **TUNINGS.get(kind, {})}


def overrides(case: Case, base: dict[str, Any]) -> dict[str, Any]:
    """Scenario overrides that realise ``case`` on the base scenario.

    Parameters
    ----------
    case
        The comparison case.
    base
        The base scenario (parsed TOML).
    """
    obstacle = dict(base["obstacles"][0], x=5.0 * case.vx)
    return {"vehicle.model": PLANTS[case.plant], "vehicle.vx": case.vx,
            "road.length": 10.0 * case.vx, "obstacles": [obstacle],
            "controller": _controller_table(case.controller, base),
            "fault": {"t": FAULT_TIME, "p": case.p, "d": case.d},
            "simulation.duration": DURATION}


def case_scenario(case: Case) -> Scenario:
    """The validated scenario of one case.

    Parameters
    ----------
    case
        The comparison case.
    """
    path = scenario_path(BASE)
    return load_scenario(path, overrides(case, read_toml(path)))


def run_case(case: Case) -> dict[str, Any]:
    """Simulate one case (:func:`ohmdrive.sim.simulate`); return its inputs and metrics as a
    flat row.

    Parameters
    ----------
    case
        The comparison case.
    """
    scenario = case_scenario(case)
    res = simulate(build_closed_loop(scenario), scenario.duration, scenario.dt)
    err = res["error"]
    after = res.t >= FAULT_TIME
    finite = bool(np.all(np.isfinite(err)))
    rate = np.abs(np.diff(res["delta"])) / scenario.dt
    max_err = float(np.max(np.abs(err))) if finite else float("inf")
    return {**case.__dict__,
            "rms_error": float(np.sqrt(np.mean(err**2))) if finite else float("inf"),
            "max_error": max_err,
            "max_error_after_fault": float(np.max(np.abs(err[after]))) if finite else
            float("inf"),
            "rms_error_after_fault": float(np.sqrt(np.mean(err[after] ** 2))) if finite else
            float("inf"),
            "peak_steer": float(np.max(np.abs(res["delta"]))),
            "peak_steer_rate": float(np.max(rate)),
            "left_lane": bool(max_err > LEFT_LANE),
            "mpc_slack_steps": int(res.diagnostics.get("mpc_slack_steps", 0)),
            "mpc_fallbacks": int(res.diagnostics.get("mpc_fallbacks", 0))}


def cases() -> list[Case]:
    """The comparison matrix and the sensitivity study."""
    out = [Case("matrix", c, f, plant, vx, *FAULTS[f]) for plant in PLANTS for vx in SPEEDS
           for f in FAULTS for c in COMPARED]
    out += [Case("sensitivity-p", c, "effectiveness", "nonlinear", 10.0, p, 0.0)
            for c in COMPARED for p in SENSITIVITY_P]
    out += [Case("sensitivity-d", c, "bias", "nonlinear", 10.0, 1.0, d)
            for c in COMPARED for d in SENSITIVITY_D]
    return out


def batch_rows(todo: Sequence[Case], threads: int | None = None) -> list[dict[str, Any]]:
    """The rows of :func:`run_case` for cases the batch runner runs, from one
    :func:`~ohmdrive.sim.batch.simulate_batch` call (equal to :func:`run_case` to 1e-9:
    ``tests/test_compare.py``).

    Parameters
    ----------
    todo
        Cases whose controller has a compiled law.
    threads
        Threads of the batch kernel (default: all CPUs).
    """
    res = simulate_batch([case_scenario(c) for c in todo], after_fault=FAULT_TIME,
                         threads=threads)
    rows = []
    for i, case in enumerate(todo):
        diverged = bool(res.status[i] & 1)

        def metric(name: str, i: int = i, diverged: bool = diverged) -> float:
            return float("inf") if diverged else float(res.metrics[name][i])

        rows.append({**case.__dict__, "rms_error": metric("rms_error"),
                     "max_error": metric("max_error"),
                     "max_error_after_fault": metric("max_error_after_fault"),
                     "rms_error_after_fault": metric("rms_error_after_fault"),
                     "peak_steer": float(res.metrics["peak_steer"][i]),
                     "peak_steer_rate": float(res.metrics["peak_steer_rate"][i]),
                     "left_lane": bool(metric("max_error") > LEFT_LANE),
                     "mpc_slack_steps": 0, "mpc_fallbacks": 0})
    return rows


def batchable(case: Case) -> bool:
    """Whether the batch runner runs ``case`` (its controller has a compiled law).

    Parameters
    ----------
    case
        The comparison case.
    """
    return not case.controller.startswith("mpc")


def run_all(todo: Sequence[Case], workers: int,
            progress: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """Run the cases, in order: those with a compiled controller law in one batch-runner
    call, the MPC cases (their QP is solved by OSQP at each sample) on ``workers``
    processes.

    Parameters
    ----------
    todo
        The cases.
    workers
        Processes.
    progress
        Called with 1 after each finished case.
    """
    fast = [c for c in todo if batchable(c)]
    slow = [c for c in todo if not batchable(c)]
    done: dict[int, dict[str, Any]] = {}
    for c, row in zip(fast, batch_rows(fast) if fast else [], strict=True):
        done[id(c)] = row
        if progress is not None:
            progress(1)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for c, row in zip(slow, pool.map(run_case, slow, chunksize=2), strict=True):
            done[id(c)] = row
            if progress is not None:
                progress(1)
    return [done[id(c)] for c in todo]


def compare(out: str | Path, workers: int = 2,
            progress_factory: Callable[[int], Callable[[int], None]] | None = None,
            command: str = "(library call)", todo: Sequence[Case] | None = None
            ) -> list[dict[str, Any]]:
    """Run the comparison and write ``compare.csv``, ``compare.json``, ``compare.md``,
    the figures ``compare_errors.png`` and ``compare_sensitivity.png`` and ``report.html``
    into ``out``; ``todo``: the cases to run (default: all of :func:`cases`), ``command``:
    the command line the report states.

    Parameters
    ----------
    out
        Output folder.
    workers
        Processes.
    progress_factory
        Makes the progress callback, given the number of cases.
    command
        The command line the report states.
    todo
        The cases to run (default: all of :func:`cases`).
    """
    import pandas as pd

    from ohmdrive.plots.compare import error_bars_figure, sensitivity_figure
    from ohmdrive.plots.tracking import png_bytes

    folder = ensure_writable_dir(out)
    todo = cases() if todo is None else todo
    rows = run_all(todo, workers, progress_factory(len(todo)) if progress_factory else None)
    table = pd.DataFrame(rows)
    write_text_atomic(folder / "compare.csv", table.to_csv(index=False, float_format="%.6g"))
    write_text_atomic(folder / "compare.json", json.dumps(rows, indent=1) + "\n")
    write_text_atomic(folder / "compare.md", markdown(rows))
    matrix = table[table.study == "matrix"]
    write_bytes_atomic(folder / "compare_errors.png", png_bytes(error_bars_figure(matrix)))
    write_bytes_atomic(folder / "compare_sensitivity.png",
                       png_bytes(sensitivity_figure(table[table.study != "matrix"])))
    from ohmdrive.webreport import write_compare_report

    write_compare_report(folder, rows, scenario_path(BASE), __doc__ or "", command)
    return rows


def _fmt(value: float) -> str:
    return "diverged" if not np.isfinite(value) or value > 1e3 else f"{value:.3f}"


def _qp(row: dict[str, Any]) -> str:
    """Slack and fallback steps of an MPC row, ``-`` for the other controllers."""
    if not str(row["controller"]).startswith("mpc"):
        return "-"
    return f"{row.get('mpc_slack_steps', 0)} / {row.get('mpc_fallbacks', 0)}"


def markdown(rows: Iterable[dict[str, Any]]) -> str:
    """The comparison matrix as a markdown table.

    Parameters
    ----------
    rows
        The rows of ``compare.json``.
    """
    head = ("| plant | vx [m/s] | fault | controller | RMS error [m] | max error [m] | "
            "max error after fault [m] | peak steer [rad] | peak rate [rad/s] | left lane | "
            "MPC slack / fallback steps |")
    lines = ["# ohmdrive compare: lane change, " + BASE, "", head, "|" + "---|" * 11]
    for r in rows:
        if r["study"] != "matrix":
            continue
        lines.append(f"| {r['plant']} | {r['vx']:g} | {r['fault']} | {r['controller']} | "
                     f"{_fmt(r['rms_error'])} | {_fmt(r['max_error'])} | "
                     f"{_fmt(r['max_error_after_fault'])} | {r['peak_steer']:.3f} | "
                     f"{r['peak_steer_rate']:.3f} | {'yes' if r['left_lane'] else 'no'} | "
                     f"{_qp(r)} |")
    return "\n".join(lines) + "\n"
