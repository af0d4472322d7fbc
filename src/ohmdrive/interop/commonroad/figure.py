"""The figure of a CommonRoad plan or run: map, obstacles at a few instants, plan, driven
path; for a run also the cross-track error and the clearance over time."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

from ohmdrive.interop.commonroad.planner import CRPlan
from ohmdrive.interop.commonroad.reader import Task

if TYPE_CHECKING:
    from ohmdrive.interop.commonroad.run import CRRun

_INSTANTS = 3


def figure(task: Task, plan: CRPlan, run: CRRun | None = None) -> Figure:
    """Map with obstacles at ``_INSTANTS`` instants, the plan and (for a run) the driven path,
    the cross-track error and the clearance.

    Parameters
    ----------
    task
        The CommonRoad task (scenario and planning problem).
    plan
        The plan.
    run
        The driven run (None: the plan only).
    """
    fig = Figure(figsize=(12, 6.5), layout="constrained")
    if run is None:
        ax = fig.add_subplot(1, 1, 1)
    else:
        grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1))
        ax = fig.add_subplot(grid[:, 0])
    for ll in task.lanelets.values():
        ax.add_patch(PolygonPatch(np.concatenate([ll.left, ll.right[::-1]]), closed=True,
                                  facecolor="0.9", edgecolor="0.6", lw=0.5))
    last = plan.horizon if run is None else run.trajectory.steps[-1] * task.dt
    steps = np.linspace(task.start.step, task.start.step + last / task.dt, _INSTANTS)
    colors = ("tab:red", "tab:orange", "tab:purple")
    for k, c in zip(steps.round().astype(int), colors, strict=True):
        for tr in task.obstacles:
            poly = tr.footprint(int(k))
            if poly is not None:
                ax.add_patch(PolygonPatch(poly, closed=True, facecolor=c, alpha=0.35,
                                          edgecolor=c, lw=0.6))
        ax.plot([], [], color=c, lw=6, alpha=0.35, label=f"obstacles, step {k}")
    ax.plot(plan.x, plan.y, color="tab:blue", lw=1.2, label="plan")
    if run is not None:
        driven = run.trajectory
        ax.plot(driven.x, driven.y, "--", color="k", lw=1.0, label="driven (solution)")
    pad = 15.0
    xs = np.concatenate([plan.x, [task.start.x]])
    ys = np.concatenate([plan.y, [task.start.y]])
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(ys.min() - pad, ys.max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{task.scenario_id}, planning problem {task.problem_id}")
    if run is not None:
        from ohmdrive.interop.commonroad.run import _cross_track

        err_ax = fig.add_subplot(grid[0, 1])
        t_end = (run.trajectory.steps[-1] - task.start.step) * task.dt
        shown = run.result.t <= t_end + 1e-9  # up to the solution's last step
        err_ax.plot(run.result.t[shown], _cross_track(run)[shown], color="tab:blue")
        err_ax.set_ylabel("cross-track error [m]")
        err_ax.set_xlabel("t [s]")
        gap_ax = fig.add_subplot(grid[1, 1])
        gap_ax.plot((run.trajectory.steps - task.start.step) * task.dt, run.clearance,
                    color="k")
        gap_ax.set_ylabel("clearance to nearest obstacle [m]")
        gap_ax.set_xlabel("t [s]")
    return fig
