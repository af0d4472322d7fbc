"""Figures of docs/planner.md (issue 10): branch currents and paths of the two layouts of the
issue under the paper's and the timed potential, and the shipped avoidance scenario.

Run: ``python benchmarks/planner_figures.py [OUT_DIR]`` (default ``docs/figures``).
"""

from __future__ import annotations

import sys
from pathlib import Path as FsPath

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ohmdrive.errors import NoPathError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan
from ohmdrive.planning.drivable import plan_path
from ohmdrive.plots.planning import draw_obstacles, draw_road, plot_plan

EGO = Ego(4.8, 1.9, 10.0, 0.3)
ROAD = Road(2, 3.5, 100.0)
LAYOUTS = {
    "blocked": ("target lane blocked early (cars at x = 25 m, lane 1, and 80 m, lane 0)",
                [Obstacle(25.0, 5.25, 4.5, 1.8), Obstacle(80.0, 1.75, 4.5, 1.8)]),
    "oncoming": ("oncoming car in the target lane (x = 90 m, vx = -10 m/s)",
                 [Obstacle(90.0, 5.25, 4.5, 1.8, vx=-10.0)]),
}


def currents_figure(name: str) -> Figure:
    title, obs = LAYOUTS[name]
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, potential in zip(axes, ("paper", "timed"), strict=True):
        cfg = PlannerConfig(start_y=1.75, target_lane=1, potential=potential)
        raw = plan(ROAD, obs, cfg, EGO)
        if raw.edge_current is None:
            raise RuntimeError("the max-current plan has branch currents")
        current = np.abs(raw.edge_current)
        keep = current >= 0.02 * current.max()
        x0, y0, x1, y1 = raw.edge_endpoints()
        segs = np.stack([np.c_[x0[keep], y0[keep]], np.c_[x1[keep], y1[keep]]], axis=1)
        lines = LineCollection(list(segs), cmap="viridis", linewidths=0.4 + 2.0 * current[keep])
        lines.set_array(current[keep])
        ax.add_collection(lines)
        fig.colorbar(lines, ax=ax, label="branch current [A]", pad=0.01)
        draw_road(ax, ROAD)
        draw_obstacles(ax, obs, EGO)
        ax.plot(raw.x, raw.y, color="0.2", lw=1.0, ls="--", label="raw (max current)")
        try:
            planned = plan_path(ROAD, obs, PlannerConfig(**{**cfg.__dict__,
                                                           "allow_over_limit": True}), EGO)
            d = planned.drivability
            print(f"{name} {potential}: qp path {d.peak_lateral_accel:.2f} m/s^2, "
                  f"{d.peak_lateral_jerk:.2f} m/s^3, raw path from y=1.75 at "
                  f"x={float(raw.x[np.argmax(raw.y != raw.y[0])]):.0f} m")
            ax.plot(planned.path.x, planned.path.y, color="tab:red", lw=2.0,
                    label=f"qp path: {d.peak_lateral_accel:.2f} m/s^2, "
                          f"{d.peak_lateral_jerk:.2f} m/s^3")
        except NoPathError as err:
            ax.text(2.0, 6.5, f"no smooth path: {err.message[:90]}", fontsize=8)
        ax.set_ylim(-0.8, ROAD.width + 0.3)
        ax.set_xlim(0.0, ROAD.length)
        ax.set_ylabel("y [m]")
        ax.set_title(f"potential = {potential!r}")
        ax.legend(loc="lower right", fontsize=7, ncol=3)
    axes[1].set_xlabel("x [m]")
    fig.suptitle(title)
    return fig


def main() -> None:
    out = FsPath(sys.argv[1] if len(sys.argv) > 1 else "docs/figures")
    out.mkdir(parents=True, exist_ok=True)
    for name in LAYOUTS:
        currents_figure(name).savefig(out / f"planner-{name}.png", dpi=90)
    road = Road(2, 3.5, 150.0)
    obs = [Obstacle(80.0, 1.75, 4.5, 1.8)]
    cfg = PlannerConfig(start_y=1.75, target_lane=0)
    planned = plan_path(road, obs, cfg, EGO)
    plot_plan(planned.plan, planned.path, road, obs, EGO).savefig(
        out / "planner-avoid-stopped-car.png", dpi=90)
    print(f"wrote planner-blocked.png, planner-oncoming.png, planner-avoid-stopped-car.png "
          f"to {out}")


if __name__ == "__main__":
    main()
