"""Interactive Bokeh figures of the HTML reports (zoom, pan, hover values).

Long traces are decimated for the page (at most :data:`MAX_POINTS` points per line, every
k-th sample); the metrics are always computed on every sample.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd

    from ohmdrive.planning import Path as PlannedPath
    from ohmdrive.scenario import PlanningProblem

FloatArray = NDArray[np.float64]
MAX_POINTS = 1000
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
           "#7f7f7f")
TOOLS = "pan,wheel_zoom,box_zoom,reset,save"


@dataclass(frozen=True)
class Line:
    """One line of a figure.

    Attributes
    ----------
    label : str
        Legend entry.
    x, y : ndarray
        The data.
    color : str
        Line colour.
    dash : str
        ``"solid"``, ``"dashed"``, ...
    width : float
        Line width [px].
    """

    label: str
    x: FloatArray
    y: FloatArray
    color: str
    dash: str = "solid"
    width: float = 1.6


def stride(n: int, max_points: int = MAX_POINTS) -> int:
    """Keep one sample in ``stride(n)`` so that at most ``max_points`` remain.

    Parameters
    ----------
    n
        Number of samples.
    max_points
        Most points wanted.

    Returns
    -------
    int
        The decimation factor (1: keep all).
    """
    return max(1, -(-n // max_points))


def lines_figure(title: str, x_label: str, y_label: str, lines: Sequence[Line],
                 marks: Sequence[float] = (), height: int = 300,
                 x_axis_type: str = "linear") -> Any:
    """Lines over a shared x axis with hover values and vertical marks (fault onsets).

    Parameters
    ----------
    title, x_label, y_label
        Texts.
    lines
        The lines (decimated here).
    marks
        x positions of dotted vertical lines.
    height
        Figure height [px].
    x_axis_type
        ``"linear"`` or ``"log"``.

    Returns
    -------
    bokeh.plotting.figure
        The figure.
    """
    from bokeh.models import Span
    from bokeh.plotting import figure

    fig = figure(title=title, x_axis_label=x_label, y_axis_label=y_label, height=height,
                 sizing_mode="stretch_width", tools=TOOLS, x_axis_type=x_axis_type)
    _add_lines(fig, lines, x_label, y_label)
    for m in marks:
        fig.add_layout(Span(location=m, dimension="height", line_dash="dotted",
                            line_color="black", line_width=1.2))
    fig.legend.location = "top_left"
    fig.legend.click_policy = "hide"
    fig.legend.label_text_font_size = "8pt"
    return fig


def road_figure(title: str, planning: PlanningProblem, path: PlannedPath | None,
                tracks: Sequence[Line]) -> Any:
    """The plan over the road: edges, lane lines, obstacles, planned path, driven tracks.

    Parameters
    ----------
    title
        Figure title.
    planning
        Road, obstacles and ego of the scenario.
    path
        The smoothed path (None: not drawn).
    tracks
        The car's position per controller (station, lateral position).

    Returns
    -------
    bokeh.plotting.figure
        The figure.
    """
    from bokeh.plotting import figure

    road = planning.road
    fig = figure(title=title, x_axis_label="x along the road [m]",
                 y_axis_label="y from the right road edge [m]", height=320,
                 sizing_mode="stretch_width", tools=TOOLS,
                 y_range=(-0.8, road.width + 0.8))
    for y in (0.0, road.width):
        fig.line([0.0, road.length], [y, y], color="black", line_width=2)
    for y in road.lane_lines():
        fig.line([0.0, road.length], [float(y), float(y)], color="gray", line_dash="dashed",
                 legend_label="lane line")
    for o in planning.obstacles:  # where it is when the ego passes its centre
        when = o.x / max(planning.ego.speed - o.vx, 1e-9)
        fig.rect(o.x + o.vx * when, o.y, o.length, o.width, fill_color="firebrick",
                 fill_alpha=0.7, line_color="black", legend_label="obstacle (when passed)")
    lines = list(tracks)
    if path is not None:
        lines.insert(0, Line("planned path", np.asarray(path.x), np.asarray(path.y), "orange",
                             "solid", 3.0))
    _add_lines(fig, lines, "x [m]", "y [m]")
    fig.legend.location = "top_left"
    fig.legend.click_policy = "hide"
    fig.legend.label_text_font_size = "8pt"
    return fig


def _add_lines(fig: Any, lines: Sequence[Line], x_label: str, y_label: str) -> None:
    """Draw decimated lines on ``fig`` with one hover tool showing their values."""
    from bokeh.models import ColumnDataSource, HoverTool

    renderers = []
    for line in lines:
        k = stride(len(line.x))
        src = ColumnDataSource({"x": line.x[::k], "y": line.y[::k],
                                "name": [line.label] * len(line.x[::k])})
        renderers.append(fig.line("x", "y", source=src, color=line.color, line_dash=line.dash,
                                  line_width=line.width, legend_label=line.label))
    fig.add_tools(HoverTool(renderers=renderers, tooltips=[
        ("", "@name"), (x_label or "x", "@x{0.000}"), (y_label or "y", "@y{0.0000}")]))


def color_of(i: int) -> str:
    """The i-th colour of the report palette.

    Parameters
    ----------
    i
        Index (wraps around).

    Returns
    -------
    str
        A CSS colour.
    """
    return PALETTE[i % len(PALETTE)]


def heatmap_figure(cells: pd.DataFrame, title: str, x: str, y: str) -> Any:
    """Median RMS error per (x, y) cell with the run count and failure fraction on hover.

    Parameters
    ----------
    cells
        One row per cell: ``x``, ``y``, ``width``, ``height``, ``rms`` (median RMS error),
        ``failed`` (fraction of failed runs), ``runs``.
    title
        Figure title.
    x, y
        Axis names.

    Returns
    -------
    bokeh.plotting.figure
        The figure.
    """
    from bokeh.models import ColorBar, ColumnDataSource, HoverTool, LogColorMapper
    from bokeh.palettes import Viridis256
    from bokeh.plotting import figure

    data = cells.copy()
    finite = data["rms"][np.isfinite(data["rms"]) & (data["rms"] > 0)]
    lo, hi = (float(finite.min()), float(finite.max())) if len(finite) else (1e-3, 1.0)
    mapper = LogColorMapper(palette=Viridis256, low=lo, high=max(hi, lo * 1.0001),
                            nan_color="lightgray")
    data["edge"] = np.where(data["failed"] >= 0.5, "red", "white")
    data["rms"] = data["rms"].where(np.isfinite(data["rms"]), np.nan)
    src = ColumnDataSource({str(c): data[c].to_numpy() for c in data.columns})
    fig = figure(title=title, x_axis_label=x, y_axis_label=y, height=380,
                 sizing_mode="stretch_width", tools=TOOLS)
    r = fig.rect("x", "y", "width", "height", source=src,
                 fill_color={"field": "rms", "transform": mapper}, line_color="edge",
                 line_width=1.5)
    fig.add_tools(HoverTool(renderers=[r], tooltips=[
        (x, "@x{0.0000}"), (y, "@y{0.0000}"), ("median RMS error [m]", "@rms{0.0000}"),
        ("failed", "@failed{0%}"), ("runs in the cell", "@runs")]))
    fig.add_layout(ColorBar(color_mapper=mapper, title="median RMS error [m] (log)"), "right")
    return fig


def scatter_figure(runs: pd.DataFrame, title: str, x: str, columns: Sequence[str],
                   colors: Mapping[str, str]) -> Any:
    """Every run shown as a point (RMS error against ``x``), its parameters on hover.

    Parameters
    ----------
    runs
        One row per run: ``controller``, ``rms_error``, ``failed`` and ``columns``.
    title
        Figure title.
    x
        Column on the x axis.
    columns
        Columns shown on hover (the run's parameters).
    colors
        Colour per controller.

    Returns
    -------
    bokeh.plotting.figure
        The figure.
    """
    from bokeh.models import ColumnDataSource, HoverTool
    from bokeh.plotting import figure

    fig = figure(title=title, x_axis_label=x, y_axis_label="RMS error [m] (log)",
                 y_axis_type="log", height=380, sizing_mode="stretch_width", tools=TOOLS)
    renderers = []
    for ctrl, sub in runs.groupby("controller", sort=False):
        data = {c: sub[c].to_numpy() for c in ["scenario", *columns, "rms_error", "failed"]}
        data["rms_error"] = np.where(np.isfinite(data["rms_error"]) & (data["rms_error"] > 0),
                                     data["rms_error"], np.nan)
        src = ColumnDataSource(data)
        renderers.append(fig.scatter(x, "rms_error", source=src, size=4, alpha=0.5,
                                     color=colors[str(ctrl)], legend_label=str(ctrl)))
    tips = [("scenario", "@scenario"), *[(c, f"@{{{c}}}") for c in columns],
            ("RMS error [m]", "@rms_error{0.0000}"), ("failed", "@failed")]
    fig.add_tools(HoverTool(renderers=renderers, tooltips=tips))
    fig.legend.click_policy = "hide"
    return fig
