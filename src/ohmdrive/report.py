"""``ohmdrive reproduce``: the paper's simulations, figures, metrics table and report.

A layer above the core (it imports :mod:`ohmdrive.plots`); the core never imports it.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ohmdrive.diagnosis.run import with_diagnosis
from ohmdrive.metrics import METRIC_NAMES, compute_metrics
from ohmdrive.outputs import ensure_writable_dir, write_bytes_atomic, write_text_atomic
from ohmdrive.plots.tracking import (
    error_figure,
    estimates_figure,
    lane_change_figure,
    png_bytes,
    tracking_figure,
)
from ohmdrive.scenario import Scenario, build_closed_loop, load_scenario
from ohmdrive.sim import ClosedLoop, SimulationResult, simulate

CONTROLLERS = ("backstepping", "rbf-ftc")
REPRODUCED = ("paper-sine", "paper-sine-fault", "paper-lane-change-fault", "lane-change-fault")
Progress = Callable[[int], None]


@dataclass(frozen=True)
class Run:
    """One simulated scenario-controller pair."""

    scenario: Scenario
    result: SimulationResult
    metrics: dict[str, float | None]


def scenario_path(name: str) -> Path:
    """Path of a scenario shipped with ohmdrive."""
    return Path(str(resources.files("ohmdrive") / "scenarios" / f"{name}.toml"))


def run_scenario(scenario: Scenario, progress: Progress | None = None,
                 loop: ClosedLoop | None = None) -> Run:
    """Simulate one scenario (``loop``: its closed loop, if already built) with metrics."""
    last = [0]

    def tick(step: int, steps: int) -> None:
        if progress is not None:
            progress(step - last[0])
            last[0] = step

    system = loop if loop is not None else build_closed_loop(scenario)
    result = simulate(system, scenario.duration, scenario.dt, tick)
    metrics: dict[str, Any] = dict(compute_metrics(result, scenario.settle_time))
    result = with_diagnosis(scenario, result, metrics)  # [diagnosis]: docs/diagnosis.md
    return Run(scenario, result, metrics)


def _run_pair(pair: tuple[str, str]) -> Run:
    """Simulate a shipped scenario with one controller (a process-pool task)."""
    name, controller = pair
    return run_scenario(load_scenario(scenario_path(name), {"controller.kind": controller}))


def reproduce(out: str | Path, progress_factory: Callable[[int], Progress] | None = None,
              workers: int = 2) -> dict[str, dict[str, Run]]:
    """Run the paper's scenarios with both controllers and write figures, metrics and report.

    Writes ``fig6_tracking.png`` ... ``fig9_error_fault.png``, ``fig_estimates.png``,
    ``metrics.json`` (``{"scenarios": {scenario: {controller: metrics}}}``) and ``report.md``
    into ``out``. Every file is written atomically, after all simulations have succeeded.
    The 8 simulations run on ``workers`` processes; the progress counts finished runs.
    """
    folder = ensure_writable_dir(out)
    pairs = [(n, c) for n in REPRODUCED for c in CONTROLLERS]
    for name in REPRODUCED:  # validate (and plan, compiling the planner once) up front
        build_closed_loop(load_scenario(scenario_path(name)))
    progress = progress_factory(len(pairs)) if progress_factory else None
    done: list[Run] = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for run in pool.map(_run_pair, pairs):
            done.append(run)
            if progress is not None:
                progress(1)
    runs: dict[str, dict[str, Run]] = {n: {} for n in REPRODUCED}
    for (name, controller), run in zip(pairs, done, strict=True):
        runs[name][controller] = run
    figures = _figures(runs)
    for fname, fig in figures.items():
        write_bytes_atomic(folder / fname, png_bytes(fig))
    metrics = {"scenarios": {n: {c: r.metrics for c, r in per.items()}
                             for n, per in runs.items()}}
    write_text_atomic(folder / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    write_text_atomic(folder / "report.md", _report(runs, list(figures)))
    return runs


def _results(per: dict[str, Run]) -> dict[str, SimulationResult]:
    return {c: r.result for c, r in per.items()}


def _figures(runs: dict[str, dict[str, Run]]) -> dict[str, Figure]:
    nf, wf = _results(runs["paper-sine"]), _results(runs["paper-sine-fault"])
    return {
        "fig6_tracking.png": tracking_figure(nf, "Fig. 6: tracking y_d = 4 sin t, no fault"),
        "fig7_error.png": error_figure(nf, "Fig. 7: tracking error, no fault"),
        "fig8_tracking_fault.png": tracking_figure(
            wf, "Fig. 8: tracking with fault p = 0.7, d = 1 rad at t = 3 s"),
        "fig9_error_fault.png": error_figure(wf, "Fig. 9: tracking error with fault"),
        "fig_estimates.png": estimates_figure(
            wf["rbf-ftc"], "Adaptive estimates of the RBF-FTC controller (not in the paper)"),
        "fig10_lane_change_fault.png": lane_change_figure(
            _results(runs["paper-lane-change-fault"]),
            "Fig. 10: planned lane change tracked through the fault (paper model, eq. 7)",
            runs["paper-lane-change-fault"]["rbf-ftc"].scenario.planning),
        "fig_lane_change_bicycle.png": lane_change_figure(
            _results(runs["lane-change-fault"]),
            "Lane change: bicycle model, G2 path, steering limits, d = 0.02 rad (not in paper)",
            runs["lane-change-fault"]["rbf-ftc"].scenario.planning),
    }


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.4g}"


def metrics_table(runs: dict[str, dict[str, Run]]) -> str:
    """Markdown table, one row per scenario and controller."""
    head = "| scenario | controller | " + " | ".join(METRIC_NAMES) + " |"
    rule = "|" + "---|" * (len(METRIC_NAMES) + 2)
    rows = [f"| {n} | {c} | " + " | ".join(_fmt(r.metrics[m]) for m in METRIC_NAMES) + " |"
            for n, per in runs.items() for c, r in per.items()]
    return "\n".join([head, rule, *rows])


def _report(runs: dict[str, dict[str, Run]], figures: Sequence[str]) -> str:
    lines = [
        "# ohmdrive reproduction of the paper's simulations",
        "",
        "Table I parameters, Vx = 10 m/s, RK4 at dt = 1 ms, control and adaptation laws as "
        "corrected in `docs/paper-errata.md`. The `paper-*` scenarios use the paper model "
        "(eqs. 1-6 as printed); `lane-change-fault` uses the bicycle model with global pose, "
        "steering limits and a 0.02 rad bias. Errors in metres, steering in rad; metrics "
        "exclude t < settle_time (2 s for the sines, 0 for the lane changes) except "
        "`rms_error_after_fault` (t >= 3 s). Definitions: `docs/metrics.md`. In `paper` mode "
        "the actuator has no rate limit, so `peak_steer_rate` there is the one-sample jump "
        "of the bias step at the fault instant (~d / dt), not a physical rate.",
        "",
        metrics_table(runs),
        "",
    ]
    lines += [f"![{f}]({f})\n" for f in figures]
    return "\n".join(lines)
