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

from ohmdrive.describe import fault_text, reference_text, scenario_text
from ohmdrive.diagnosis.run import with_diagnosis
from ohmdrive.metrics import METRIC_NAMES, compute_metrics
from ohmdrive.outputs import ensure_writable_dir, write_bytes_atomic, write_text_atomic
from ohmdrive.plots.animation import Encoded
from ohmdrive.plots.tracking import (
    error_figure,
    estimates_figure,
    lane_change_figure,
    png_bytes,
    tracking_figure,
)
from ohmdrive.scenario import Scenario, build_closed_loop, load_scenario
from ohmdrive.sim import ClosedLoop, SimulationResult, simulate
from ohmdrive.sim.batch import simulate_results

CONTROLLERS = ("backstepping", "rbf-ftc")
REPRODUCED = ("paper-sine", "paper-sine-fault", "paper-lane-change-fault", "lane-change-fault")
Progress = Callable[[int], None]
#: The lane changes ``reproduce`` animates (rbf-ftc runs), and their file names.
ANIMATED = {"paper-lane-change-fault": "anim_fig10_lane_change.gif",
            "lane-change-fault": "anim_lane_change_bicycle.gif"}


@dataclass(frozen=True)
class Run:
    """One simulated scenario-controller pair.

    Attributes
    ----------
    scenario : Scenario
        The scenario simulated.
    result : SimulationResult
        Its signals.
    metrics : dict
        Its metrics (``docs/metrics.md``).
    """

    scenario: Scenario
    result: SimulationResult
    metrics: dict[str, float | None]


def scenario_path(name: str) -> Path:
    """Path of a scenario shipped with ohmdrive.

    Parameters
    ----------
    name
        Scenario name (file stem).
    """
    return Path(str(resources.files("ohmdrive") / "scenarios" / f"{name}.toml"))


def run_scenario(scenario: Scenario, progress: Progress | None = None,
                 loop: ClosedLoop | None = None) -> Run:
    """Simulate one scenario (``loop``: its closed loop, if already built) with metrics.

    Parameters
    ----------
    scenario
        The scenario.
    progress
        Called with the number of steps done since the last call.
    loop
        Its closed loop, if already built.
    """
    last = [0]

    def tick(step: int, steps: int) -> None:
        if progress is not None:
            progress(step - last[0])
            last[0] = step

    system = loop if loop is not None else build_closed_loop(scenario)
    return finished_run(scenario, simulate(system, scenario.duration, scenario.dt, tick))


def finished_run(scenario: Scenario, result: SimulationResult) -> Run:
    """The :class:`Run` of a simulated scenario: its metrics, and its diagnosis with
    ``[diagnosis]`` (``docs/diagnosis.md``).

    Parameters
    ----------
    scenario
        The scenario.
    result
        Its simulation (:func:`~ohmdrive.sim.simulate`, or
        :func:`~ohmdrive.sim.batch.simulate_results`).
    """
    metrics: dict[str, Any] = dict(compute_metrics(result, scenario.settle_time))
    result = with_diagnosis(scenario, result, metrics)
    return Run(scenario, result, metrics)


def _encode(run: Run) -> Encoded:
    """The animation of a lane change (a process-pool task)."""
    from ohmdrive.plots.animation import encode
    from ohmdrive.webreport import drive_animation

    return encode(drive_animation(run))


def reproduce(out: str | Path, progress_factory: Callable[[int], Progress] | None = None,
              workers: int = 2, command: str = "(library call)") -> dict[str, dict[str, Run]]:
    """Run the paper's scenarios with both controllers and write figures, metrics and reports.

    Writes ``fig6_tracking.png`` ... ``fig9_error_fault.png``, ``fig_estimates.png``,
    the animations of the two lane changes (``ANIMATED``), ``metrics.json``
    (``{"scenarios": {scenario: {controller: metrics}}}``), ``report.md`` and the
    self-contained ``report.html`` into ``out``. Every file is written atomically, after
    all simulations have succeeded. The 8 simulations run together in the batch runner
    (:func:`~ohmdrive.sim.batch.simulate_results`: what :func:`~ohmdrive.sim.simulate`
    gives, to 1e-9) on ``workers`` threads; the animations and the HTML report are built on
    ``workers`` processes. The progress counts finished runs.

    Parameters
    ----------
    out
        Output folder.
    progress_factory
        Makes the progress callback, given the number of runs.
    workers
        Threads of the simulations and processes of the animations and report.
    command
        The command line, stated in the HTML report.

    Returns
    -------
    dict
        The runs, by scenario and controller.
    """
    from ohmdrive.webreport import REPORT
    from ohmdrive.webreport.reports import reproduce_report

    folder = ensure_writable_dir(out)
    pairs = [(n, c) for n in REPRODUCED for c in CONTROLLERS]
    scenarios = [load_scenario(scenario_path(n), {"controller.kind": c}) for n, c in pairs]
    progress = progress_factory(len(pairs)) if progress_factory else None
    runs: dict[str, dict[str, Run]] = {n: {} for n in REPRODUCED}
    # the progress counts each group of runs as it ends
    results = simulate_results(scenarios, threads=workers, progress=progress)
    for (name, controller), scenario, result in zip(pairs, scenarios, results, strict=True):
        runs[name][controller] = finished_run(scenario, result)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        encoding = {name: pool.submit(_encode, runs[name]["rbf-ftc"]) for name in ANIMATED}
        animations = {name: job.result() for name, job in encoding.items()}
        metrics: dict[str, Any] = {"scenarios": {n: {c: r.metrics for c, r in per.items()}
                                                 for n, per in runs.items()}}
        texts = {n: scenario_path(n).read_text(encoding="utf-8") for n in runs}
        # the HTML report builds on a worker while this process draws the PNG figures
        html = pool.submit(reproduce_report, runs, metrics, texts, command, animations)
        figures = {fname: png_bytes(fig) for fname, fig in _figures(runs).items()}
        page = html.result()
    for fname, png in figures.items():
        write_bytes_atomic(folder / fname, png)
    write_text_atomic(folder / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    write_text_atomic(folder / "report.md", _report(runs, list(figures)))
    for name, fname in ANIMATED.items():
        write_bytes_atomic(folder / fname, animations[name].gif)
    write_text_atomic(folder / REPORT, page)
    return runs


def _results(per: dict[str, Run]) -> dict[str, SimulationResult]:
    return {c: r.result for c, r in per.items()}


def _scenario(runs: dict[str, dict[str, Run]], name: str) -> Scenario:
    return next(iter(runs[name].values())).scenario


def _figures(runs: dict[str, dict[str, Run]]) -> dict[str, Figure]:
    nf, wf = _results(runs["paper-sine"]), _results(runs["paper-sine-fault"])
    sine = _scenario(runs, "paper-sine")
    wfs = _scenario(runs, "paper-sine-fault")
    lc = _scenario(runs, "lane-change-fault")
    fig10 = _scenario(runs, "paper-lane-change-fault")
    bicycle = "G2 path" if lc.planning and lc.planning.config.smoothing == "g2" else "path"
    limits = "steering limits" if lc.limits is not None else "no steering limits"
    return {
        "fig6_tracking.png": tracking_figure(nf, f"Fig. 6: tracking {reference_text(sine)}, "
                                                f"{fault_text(sine.fault)}"),
        "fig7_error.png": error_figure(nf, f"Fig. 7: tracking error, {fault_text(sine.fault)}"),
        "fig8_tracking_fault.png": tracking_figure(
            wf, f"Fig. 8: tracking with {fault_text(wfs.fault)}"),
        "fig9_error_fault.png": error_figure(
            wf, f"Fig. 9: tracking error with {fault_text(wfs.fault)}"),
        "fig_estimates.png": estimates_figure(
            wf["rbf-ftc"], "Adaptive estimates of the RBF-FTC controller (not in the paper)"),
        "fig10_lane_change_fault.png": lane_change_figure(
            _results(runs["paper-lane-change-fault"]),
            f"Fig. 10: planned lane change tracked through the {fault_text(fig10.fault)} "
            f"({fig10.model} model, {_smoothing(fig10)} smoothing)",
            runs["paper-lane-change-fault"]["rbf-ftc"].scenario.planning),
        "fig_lane_change_bicycle.png": lane_change_figure(
            _results(runs["lane-change-fault"]),
            f"Lane change: {lc.model} model, {bicycle}, {limits}, {fault_text(lc.fault)} "
            "(not in paper)",
            runs["lane-change-fault"]["rbf-ftc"].scenario.planning),
    }


def _smoothing(s: Scenario) -> str:
    return s.planning.config.smoothing if s.planning is not None else "no"


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.4g}"


def metrics_table(runs: dict[str, dict[str, Run]]) -> str:
    """Markdown table, one row per scenario and controller.

    Parameters
    ----------
    runs
        The runs, by scenario and controller.
    """
    head = "| scenario | controller | " + " | ".join(METRIC_NAMES) + " |"
    rule = "|" + "---|" * (len(METRIC_NAMES) + 2)
    rows = [f"| {n} | {c} | " + " | ".join(_fmt(r.metrics[m]) for m in METRIC_NAMES) + " |"
            for n, per in runs.items() for c, r in per.items()]
    return "\n".join([head, rule, *rows])


def _report(runs: dict[str, dict[str, Run]], figures: Sequence[str]) -> str:
    scenarios = [_scenario(runs, n) for n in runs]
    lines = [
        "# ohmdrive reproduction of the paper's simulations",
        "",
        "Control and adaptation laws as corrected in `docs/paper-errata.md`; metric "
        "definitions in `docs/metrics.md`. The scenarios, from their files:",
        "",
        *[f"- {scenario_text(s, with_controller=False)}" for s in scenarios],
        "",
        "Errors in metres, steering in rad. In `paper` mode the actuator has no rate limit, "
        "so `peak_steer_rate` there is the one-sample jump of the bias step at the fault "
        "instant (~d / dt), not a physical rate.",
        "",
        metrics_table(runs),
        "",
    ]
    lines += [f"![{f}]({f})\n" for f in figures]
    return "\n".join(lines)
