"""Tracking figures: the paper's Figs. 6-9 and the adaptive estimates it lacks."""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ohmdrive.plots.planning import draw_obstacles, draw_road
from ohmdrive.scenario import PlanningProblem
from ohmdrive.sim.result import SimulationResult

_STYLE: dict[str, dict[str, Any]] = {"backstepping": {"color": "tab:red", "ls": "-"},
          "rbf-ftc": {"color": "tab:blue", "ls": "--"}}
_LABEL = {"backstepping": "classic backstepping", "rbf-ftc": "RBF fault-tolerant"}


def _mark_fault(ax: Axes, results: Mapping[str, SimulationResult]) -> None:
    faults = {r.fault.t for r in results.values() if r.fault is not None}
    for i, tf in enumerate(sorted(faults)):
        ax.axvline(tf, color="0.3", ls=":", lw=1.2, label="fault onset" if i == 0 else None)


def _position_label(results: Mapping[str, SimulationResult]) -> str:
    model = next(iter(results.values())).model
    return "lateral position y [m] (paper model)" if model == "paper" else "lateral position Y [m]"


def tracking_figure(results: Mapping[str, SimulationResult], title: str) -> Figure:
    """Reference and actual lateral position of each controller (Figs. 6 and 8)."""
    fig = Figure(figsize=(8, 4.2), layout="constrained")
    ax = fig.add_subplot()
    first = next(iter(results.values()))
    ax.plot(first.t, first["y_ref"], color="k", lw=2.5, alpha=0.35, label="reference")
    for kind, res in results.items():
        ax.plot(res.t, res["y"], lw=1.3, label=_LABEL.get(kind, kind), **_STYLE.get(kind, {}))
    _mark_fault(ax, results)
    ax.set(xlabel="time t [s]", ylabel=_position_label(results), title=title)
    ax.grid(alpha=0.3)
    _legend_below(ax)
    return fig


def error_figure(results: Mapping[str, SimulationResult], title: str) -> Figure:
    """Tracking error ``y - y_ref`` of each controller (Figs. 7 and 9), with a zoomed panel."""
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax_full, ax_zoom = fig.subplots(2, 1, sharex=True)
    for kind, res in results.items():
        for ax in (ax_full, ax_zoom):
            ax.plot(res.t, res["error"], lw=1.2, label=_LABEL.get(kind, kind),
                    **_STYLE.get(kind, {}))
    for ax in (ax_full, ax_zoom):
        _mark_fault(ax, results)
        ax.grid(alpha=0.3)
        ax.set_ylabel("tracking error [m]")
    ax_zoom.set_ylim(-0.1, 0.1)
    ax_zoom.set_title("zoom: |error| <= 0.1 m", fontsize=9)
    ax_full.set_title(title)
    _legend_below(ax_zoom)
    ax_zoom.set_xlabel("time t [s]")
    return fig


def estimates_figure(result: SimulationResult, title: str) -> Figure:
    """Adaptive estimates ``theta^``, ``h^`` against the true ``theta_f = g1 p``, ``h_f = g1 d``."""
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax_th, ax_h = fig.subplots(2, 1, sharex=True)
    ax_th.plot(result.t, result["theta_f"], "k", lw=2, alpha=0.5, label="true theta_f = g1 p")
    ax_th.plot(result.t, result["theta_hat"], "tab:blue", lw=1.3, label="estimate theta^")
    ax_th.set_ylabel("input gain [m/(s^2 rad)]")
    ax_h.plot(result.t, result["h_f"], "k", lw=2, alpha=0.5, label="true h_f = g1 d")
    ax_h.plot(result.t, result["h_hat"], "tab:blue", lw=1.3, label="estimate h^")
    ax_h.set_ylabel("bias term [m/s^2]")
    ax_h.set_xlabel("time t [s]")
    for ax in (ax_th, ax_h):
        _mark_fault(ax, {"r": result})
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    ax_th.set_title(title)
    return fig


def png_bytes(fig: Figure, dpi: int = 120) -> bytes:
    """Render a figure to PNG bytes (written atomically by the caller)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def lane_change_figure(results: Mapping[str, SimulationResult], title: str,
                       planning: PlanningProblem | None = None) -> Figure:
    """Fig. 10: the planned, smoothed path and each controller's track, and the errors.

    With ``planning`` the road edges, lane lines and obstacles are drawn too.
    """
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    ax_path, ax_err = fig.subplots(2, 1)
    if planning is not None:
        draw_road(ax_path, planning.road)
        draw_obstacles(ax_path, planning.obstacles, planning.ego)
    first = next(iter(results.values()))
    station = first["X"] if "X" in first else first["vx"] * first.t
    ax_path.plot(station, first["y_ref"], color="k", lw=2.5, alpha=0.35, label="planned path")
    for kind, res in results.items():
        x = res["X"] if "X" in res else res["vx"] * res.t
        ax_path.plot(x, res["y"], lw=1.3, label=_LABEL.get(kind, kind), **_STYLE.get(kind, {}))
        ax_err.plot(res.t, res["error"], lw=1.2, label=_LABEL.get(kind, kind),
                    **_STYLE.get(kind, {}))
    ax_path.set(xlabel="station X along the road [m]", ylabel=_position_label(results),
                title=title)
    _mark_fault(ax_err, results)
    ax_err.set(xlabel="time t [s]", ylabel="tracking error [m]")
    for ax in (ax_path, ax_err):
        ax.grid(alpha=0.3)
        _legend_below(ax)
    return fig


def _legend_below(ax: Axes) -> None:
    """A legend under the axes, where it cannot hide the data."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=4, fontsize=8)
