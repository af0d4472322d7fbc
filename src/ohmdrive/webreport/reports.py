"""The ``report.html`` of ``simulate``, ``reproduce``, ``compare`` and ``sweep``.

Each function returns the page as a string; the caller writes it atomically beside the
command's other outputs. Every sentence that states a value takes it from the runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ohmdrive.describe import fault_text, scenario_text
from ohmdrive.metrics import METRIC_NAMES
from ohmdrive.plots.animation import station
from ohmdrive.webreport.figures import (
    MAX_POINTS,
    Line,
    color_of,
    heatmap_figure,
    lines_figure,
    road_figure,
    scatter_figure,
    stride,
)
from ohmdrive.webreport.page import Cell, Page, key_cell

if TYPE_CHECKING:
    import pandas as pd

    from ohmdrive.plots.animation import Encoded
    from ohmdrive.report import Run
    from ohmdrive.sim import SimulationResult

_DASH = ("solid", "dashed", "dotdash", "dotted")


def _marks(per: Mapping[str, Run]) -> list[float]:
    return sorted({r.scenario.fault.t for r in per.values() if r.scenario.fault is not None})


def run_plots(page: Page, name: str, per: Mapping[str, Run]) -> None:
    """Tracking, error, steering, adaptive estimates and the plan over the road of one scenario.

    Parameters
    ----------
    page
        The page to add to.
    name
        Scenario name (identifies the plots).
    per
        The runs of the scenario, by controller.
    """
    first = next(iter(per.values()))
    marks = _marks(per)
    t = first.result.t
    ref = Line("reference", t, first.result["y_ref"], "black", "solid", 3.0)
    track = [ref] + [Line(c, r.result.t, r.result["y"], color_of(i), _DASH[i % 4])
                     for i, (c, r) in enumerate(per.items())]
    page.plot(f"{name}/tracking", lines_figure(f"{name}: tracking", "t [s]",
                                               "lateral position [m]", track, marks))
    err = [Line(c, r.result.t, r.result["error"], color_of(i), _DASH[i % 4])
           for i, (c, r) in enumerate(per.items())]
    page.plot(f"{name}/error", lines_figure(f"{name}: tracking error y - y_ref", "t [s]",
                                            "error [m]", err, marks))
    steer = []
    for i, (c, r) in enumerate(per.items()):
        steer.append(Line(f"{c}: applied delta", r.result.t, r.result["delta"], color_of(i)))
        steer.append(Line(f"{c}: command v", r.result.t, r.result["delta_cmd"], color_of(i),
                          "dashed", 1.0))
    page.plot(f"{name}/steering", lines_figure(f"{name}: steering", "t [s]",
                                               "road-wheel angle [rad]", steer, marks))
    for c, r in per.items():
        res = r.result
        if "theta_hat" in res and np.isfinite(res["theta_hat"]).any():
            est = [Line("true theta_f = g1 p", res.t, res["theta_f"], "black", "solid", 3.0),
                   Line("estimate theta^", res.t, res["theta_hat"], color_of(0)),
                   Line("true h_f = g1 d", res.t, res["h_f"], "gray", "solid", 3.0),
                   Line("estimate h^", res.t, res["h_hat"], color_of(1))]
            page.plot(f"{name}/estimates/{c}", lines_figure(
                f"{name}: adaptive estimates of {c}", "t [s]", "theta [m/(s^2 rad)], h [m/s^2]",
                est, marks))
    planning = first.scenario.planning
    if planning is not None:
        from ohmdrive.scenario import LaneChange, plan_scenario

        path = plan_scenario(first.scenario)[1] if isinstance(first.scenario.reference,
                                                              LaneChange) else None
        tracks = [Line(c, station(r.result), r.result["y"], color_of(i), _DASH[i % 4])
                  for i, (c, r) in enumerate(per.items())]
        page.plot(f"{name}/road", road_figure(f"{name}: the plan over the road", planning,
                                              path, tracks))


def _decimation_note(page: Page, results: Sequence[SimulationResult]) -> None:
    n = max(len(r.t) for r in results)
    k = stride(n, MAX_POINTS)
    if k > 1:
        page.note(f"The plots show one sample in {k} (at most {MAX_POINTS} points a line, "
                  f"of {n} samples); the metrics are computed on every sample.")


def animation_block(page: Page, name: str, anim: Encoded, caption: str) -> None:
    """Embed an animation as frames with a play button and a slider.

    Parameters
    ----------
    page
        The page.
    name
        Identifier of the player.
    anim
        The encoded animation.
    caption
        The line under it.
    """
    text = caption + (f" ({anim.note})" if anim.note else "")
    page.player(name, anim.pngs, anim.times.tolist(), anim.fps, text)


def _metrics_rows(per: Mapping[str, Run], prefix: str, metrics: Mapping[str, Any],
                  name: str | None) -> list[list[Cell]]:
    rows = []
    for c in per:
        lead = [Cell(name)] if name is not None else []
        rows.append([*lead, Cell(c), *[key_cell(metrics, f"{prefix}{c}/{m}".lstrip("/"))
                                       for m in METRIC_NAMES]])
    return rows


def simulate_report(run: Run, scenario_file_text: str, overrides: Mapping[str, Any],
                    metrics: Mapping[str, Any], command: str,
                    anim: Encoded | None) -> str:
    """The report of ``ohmdrive simulate``.

    Parameters
    ----------
    run
        The simulated run.
    scenario_file_text
        The scenario file as written.
    overrides
        The ``--set`` overrides applied to it.
    metrics
        The content of ``metrics.json``.
    command
        The command line.
    anim
        The drive's animation, if rendered.

    Returns
    -------
    str
        The HTML page.
    """
    s = run.scenario
    page = Page(f"ohmdrive simulate: {s.name}", command)
    page.prose(scenario_text(s))
    verdict = (f"The run diverged at t = {metrics['diverged_at']:g} s." if metrics["diverged"]
               else "The run did not diverge.")
    page.prose(verdict)
    page.heading("Metrics")
    page.table(["metric", "value"], [[Cell(m), key_cell(metrics, m)] for m in METRIC_NAMES],
               "metrics.json", "metrics")
    page.heading("Plots")
    _decimation_note(page, [run.result])
    run_plots(page, s.name, {s.controller: run})
    if anim is not None:
        page.heading("Animation")
        animation_block(page, s.name, anim, f"{s.name}, {s.controller}: {fault_text(s.fault)}")
    page.heading("Scenario as written")
    page.code(scenario_file_text, s.source)
    if overrides:
        page.code("\n".join(f"{k} = {v!r}" for k, v in overrides.items()),
                  "overrides (--set / --controller)")
    return page.render()


def reproduce_report(runs: Mapping[str, Mapping[str, Run]], metrics: Mapping[str, Any],
                     scenario_texts: Mapping[str, str], command: str,
                     animations: Mapping[str, Encoded]) -> str:
    """The report of ``ohmdrive reproduce``.

    Parameters
    ----------
    runs
        The runs, by scenario and controller.
    metrics
        The content of ``metrics.json``.
    scenario_texts
        The scenario files as written, by scenario name.
    command
        The command line.
    animations
        Animations by scenario name.

    Returns
    -------
    str
        The HTML page.
    """
    controllers = list(next(iter(runs.values())))
    page = Page("ohmdrive reproduction of the paper's simulations", command)
    page.prose(f"{len(runs)} scenarios, each with {' and '.join(controllers)}. Corrected laws: "
               "docs/paper-errata.md; metric definitions: docs/metrics.md.")
    for per in runs.values():
        page.prose(scenario_text(next(iter(per.values())).scenario, with_controller=False))
    page.heading("Metrics")
    rows = [r for n, per in runs.items() for r in _metrics_rows(per, f"scenarios/{n}/",
                                                                 metrics, n)]
    page.table(["scenario", "controller", *METRIC_NAMES], rows, "metrics.json", "metrics")
    _decimation_note(page, [r.result for per in runs.values() for r in per.values()])
    for name, per in runs.items():
        page.heading(f"{name}: {fault_text(next(iter(per.values())).scenario.fault)}")
        run_plots(page, name, per)
        if name in animations:
            scen = next(iter(per.values())).scenario
            animation_block(page, name, animations[name],
                            f"{name} driven by rbf-ftc: {fault_text(scen.fault)}")
    page.heading("Scenarios as written")
    for name, text in scenario_texts.items():
        page.code(text, f"{name}.toml (the controller set per run: "
                        f"{', '.join(controllers)})")
    return page.render()


def compare_report(rows: Sequence[Mapping[str, Any]], base_text: str, base_name: str,
                   description: str, command: str) -> str:
    """The report of ``ohmdrive compare``.

    Parameters
    ----------
    rows
        The rows of ``compare.json``, in order.
    base_text
        The base scenario file as written.
    base_name
        Its name.
    description
        How the cases vary the base (the module's documentation).
    command
        The command line.

    Returns
    -------
    str
        The HTML page.
    """
    import pandas as pd
    from bokeh.layouts import column
    from bokeh.models import ColumnDataSource, FactorRange, HoverTool
    from bokeh.plotting import figure

    from ohmdrive.webreport.figures import TOOLS

    table = pd.DataFrame(list(rows))
    page = Page(f"ohmdrive compare: {base_name}", command)
    controllers = list(dict.fromkeys(table.controller))
    matrix = table[table.study == "matrix"]
    page.prose(f"{len(table)} runs: {len(matrix)} in the matrix ({len(controllers)} "
               f"controllers: {', '.join(controllers)}), {len(table) - len(matrix)} in the "
               f"sensitivity studies. {int(matrix.left_lane.sum())} matrix runs left the lane.")
    page.heading("Errors")
    plots = []
    for (plant, vx), sub in matrix.groupby(["plant", "vx"], sort=False):
        factors = [(str(f), str(c)) for f in dict.fromkeys(sub.fault)
                   for c in dict.fromkeys(sub.controller)]
        rms = [float(sub[(sub.fault == f) & (sub.controller == c)].rms_error.iloc[0])
               for f, c in factors]
        shown = np.clip(np.nan_to_num(rms, nan=1e3, posinf=1e3), 1e-4, 1e3)
        src = ColumnDataSource({"x": factors, "rms": shown, "raw": [str(v) for v in rms],
                                "color": [color_of(controllers.index(c)) for _, c in factors]})
        fig = figure(x_range=FactorRange(*factors), y_axis_type="log", height=300,
                     sizing_mode="stretch_width", tools=TOOLS,
                     title=f"{plant} plant, {vx:g} m/s: RMS lateral error",
                     y_axis_label="RMS error [m] (log)")
        fig.vbar(x="x", top="rms", bottom=1e-4, width=0.9, source=src, color="color")
        fig.add_tools(HoverTool(tooltips=[("case", "@x"), ("RMS error [m]", "@raw")]))
        fig.xaxis.major_label_orientation = 1.0
        plots.append(fig)
    page.plot("compare/errors", column(*plots, sizing_mode="stretch_width"))
    sens = table[table.study != "matrix"]
    for study, var in (("sensitivity-p", "p"), ("sensitivity-d", "d")):
        sub = sens[sens.study == study]
        if sub.empty:
            continue
        lines = [Line(c, sub[sub.controller == c][var].to_numpy(dtype=float),
                      np.clip(sub[sub.controller == c].max_error_after_fault.to_numpy(
                          dtype=float), 1e-4, 1e3), color_of(i))
                 for i, c in enumerate(controllers) if (sub.controller == c).any()]
        page.plot(f"compare/{study}", lines_figure(
            f"largest error after the fault against {var}", var, "max error after fault [m]",
            lines))
    page.heading("The matrix")
    cols = ["rms_error", "max_error", "max_error_after_fault", "peak_steer", "peak_steer_rate",
            "left_lane"]
    data = [dict(r) for r in rows]
    cells = [[Cell(str(r["plant"])), Cell(f"{r['vx']:g}"), Cell(str(r["fault"])),
              Cell(str(r["controller"])), *[key_cell(data, f"{i}/{c}") for c in cols]]
             for i, r in enumerate(data) if r["study"] == "matrix"]
    page.table(["plant", "vx [m/s]", "fault", "controller", *cols], cells, "compare.json",
               "matrix")
    page.heading("Base scenario as written")
    page.prose(description)
    page.code(base_text, f"{base_name}.toml")
    return page.render()


def sweep_cells(df: pd.DataFrame, controller: str, x: str, y: str) -> pd.DataFrame:
    """The heat-map cells of one controller: median RMS error, failure fraction, run count.

    Parameters
    ----------
    df
        The sweep table.
    controller
        Which controller.
    x, y
        The plot axes.

    Returns
    -------
    pandas.DataFrame
        Columns ``x``, ``y``, ``width``, ``height``, ``rms``, ``failed``, ``runs``.
    """
    from ohmdrive.plots.sweep import heatmap_grid

    grid = heatmap_grid(df, controller, x, y)
    xe, ye = grid.x_edges, grid.y_edges
    out = []
    for j, yv in enumerate(grid.ys):
        for i, xv in enumerate(grid.xs):
            if grid.runs[j, i] == 0:
                continue
            out.append({"x": float(xv), "y": float(yv), "width": float(xe[i + 1] - xe[i]),
                        "height": float(ye[j + 1] - ye[j]), "rms": float(grid.rms[j, i]),
                        "failed": float(grid.failed[j, i]), "runs": int(grid.runs[j, i])})
    import pandas as pd

    return pd.DataFrame(out)


#: Most runs per controller drawn one by one in a sweep report; more are subsampled.
MAX_RUN_POINTS = 2500


def sweep_report(df: pd.DataFrame, spec_name: str, sweep_text: str, base_text: str | None,
                 controllers: Sequence[str], axes: Sequence[str], plot_axes: Sequence[str],
                 summary: Sequence[str], command: str) -> str:
    """The report of ``ohmdrive sweep``: heat maps, error distribution, runs on hover.

    Parameters
    ----------
    df
        The sweep table (``results.parquet``).
    spec_name
        The sweep's name.
    sweep_text
        The sweep file as written.
    base_text
        The base scenario file as written (None: inline in the sweep file).
    controllers
        The compared controllers.
    axes
        The swept axes (dotted keys).
    plot_axes
        The heat-map axes (x, y).
    summary
        The summary lines the command prints.
    command
        The command line.

    Returns
    -------
    str
        The HTML page.
    """
    page = Page(f"ohmdrive sweep: {spec_name}", command)
    n_scen = int(df["scenario"].nunique())
    page.prose(f"{n_scen} scenarios x {len(controllers)} controllers ({', '.join(controllers)}) "
               f"= {len(df)} runs over the axes {', '.join(axes)}.")
    for line in summary:
        page.prose(line)
    page.heading("Per controller")
    rows = []
    for c in controllers:
        sub = df[df["controller"] == c]
        rms = sub["rms_error"].to_numpy(dtype=float)
        med = float(np.nanmedian(rms)) if np.isfinite(rms).any() else None
        vals = {"runs": len(sub), "failed": int(sub["failed"].sum()),
                "median_rms_error": med}
        rows.append([Cell(c), *[Cell(f"{v:.4g}" if isinstance(v, float) else str(v),
                                     f"{c}/{k}", v) for k, v in vals.items()]])
    page.table(["controller", "runs", "failed", "median RMS error [m]"], rows,
               "results.parquet", "summary")
    x, y = plot_axes[0], plot_axes[1]
    page.heading("Heat maps")
    page.note("Aggregated: each cell is the median RMS error of the runs that share its "
              f"({x}, {y}) value (random axes binned into 20 bins; other axes pooled); a red "
              "border marks cells where at least half the runs failed. Hover for the cell's "
              "values and run count.")
    for c in controllers:
        page.plot(f"sweep/heatmap/{c}", heatmap_figure(sweep_cells(df, c, x, y),
                                                       f"{c}: median RMS error", x, y))
    page.heading("Error distribution")
    lines = []
    for i, c in enumerate(controllers):
        sub = df[df["controller"] == c]
        rms = np.sort(sub["rms_error"].to_numpy(dtype=float))
        rms = rms[np.isfinite(rms) & (rms > 0)]
        if rms.size == 0:
            continue
        frac = np.arange(1, rms.size + 1) / len(sub)
        lines.append(Line(f"{c} ({int(sub['failed'].sum())}/{len(sub)} failed)", rms, frac,
                          color_of(i)))
    if lines:
        fig = lines_figure("Empirical CDF of the RMS error (decimated to at most "
                           f"{MAX_POINTS} points a controller)", "RMS error [m] (log)",
                           "fraction of runs", lines, x_axis_type="log")
        page.plot("sweep/ecdf", fig)
    page.heading("Every run")
    per_ctrl = df.groupby("controller").size()
    if int(per_ctrl.max()) > MAX_RUN_POINTS:
        import pandas as pd

        sample = pd.concat([g.sample(min(len(g), MAX_RUN_POINTS), random_state=0)
                            for _, g in df.groupby("controller", sort=False)])
        page.note(f"Decimated: {MAX_RUN_POINTS} runs per controller drawn at random (seed 0) "
                  f"of {int(per_ctrl.max())}; the table and the heat maps use every run.")
    else:
        sample = df
    page.plot("sweep/runs", scatter_figure(sample, "RMS error of each run (hover: its "
                                                   "parameters)", x, list(axes),
                                           {c: color_of(i) for i, c in enumerate(controllers)}))
    page.heading("Sweep file as written")
    page.code(sweep_text, f"{spec_name} sweep file")
    if base_text is not None:
        page.code(base_text, "base scenario file")
    return page.render()

