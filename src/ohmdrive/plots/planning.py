"""Figure of a resistance-network plan: branch currents, obstacles, raw and smoothed path."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ohmdrive.planning import Ego, Obstacle, Path, Plan, Road
from ohmdrive.planning.road import inflate


def plot_plan(
    plan: Plan,
    path: Path,
    road: Road,
    obstacles: Sequence[Obstacle],
    ego: Ego,
    *,
    min_fraction: float = 0.02,
) -> Figure:
    """Draw the network by branch current, the inflated obstacles, and both paths.

    Parameters
    ----------
    plan
        The planner output (its branch currents are drawn if it has them).
    path
        The smoothed path.
    road
        The road (lane lines and edges).
    obstacles
        Obstacles; drawn inflated, at their position when the ego passes their centre.
    ego
        Ego footprint and margin (for the inflation).
    min_fraction
        Branches carrying less than this fraction of the largest current are not drawn.

    Returns
    -------
    matplotlib.figure.Figure
        Top: plan view; bottom: curvature of the smoothed path [1/m].
    """
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    ax, ax_k = fig.subplots(2, 1, sharex=True, height_ratios=[2.2, 1])
    _draw_currents(fig, ax, plan, min_fraction)
    draw_road(ax, road)
    draw_obstacles(ax, obstacles, ego)
    ax.plot(plan.x, plan.y, color="0.2", lw=1.0, ls="--", label=f"raw ({plan.method})")
    ax.plot(path.x, path.y, color="tab:red", lw=2.0, label=f"smoothed ({path.method})")
    ax.set_ylim(min(-0.3, ax.get_ylim()[0]), road.width + 0.3)
    ax.set_xlim(0.0, road.length)
    ax.set_ylabel("y [m] (from right road edge)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=6, fontsize=8)
    ax.set_title("Diamond resistance network: branch currents and planned path")
    ax_k.plot(path.x, path.kappa, color="tab:red", lw=1.5)
    ax_k.axhline(0.0, color="0.5", lw=0.5)
    ax_k.set_xlabel("x [m] (along the road)")
    ax_k.set_ylabel("curvature [1/m]")
    return fig


def _draw_currents(fig: Figure, ax: Axes, plan: Plan, min_fraction: float) -> None:
    if plan.edge_current is None:
        return
    current = np.abs(plan.edge_current)
    keep = current >= min_fraction * current.max()
    x0, y0, x1, y1 = plan.edge_endpoints()
    segs = np.stack([np.c_[x0[keep], y0[keep]], np.c_[x1[keep], y1[keep]]], axis=1)
    lines = LineCollection(list(segs), cmap="viridis", linewidths=0.4 + 2.0 * current[keep])
    lines.set_array(current[keep])
    lines.set_clim(0.0, float(current.max()))
    ax.add_collection(lines)
    fig.colorbar(lines, ax=ax, label="branch current [A] (unit source)", pad=0.01)


def draw_road(ax: Axes, road: Road) -> None:
    """Road edges (solid) and lane lines (dashed)."""
    for i, y in enumerate((0.0, road.width)):
        ax.axhline(y, color="k", lw=1.5, label="road edge" if i == 0 else None)
    for i, y in enumerate(road.lane_lines()):
        ax.axhline(float(y), color="0.4", lw=1.0, ls=(0, (6, 6)),
                   label="lane line" if i == 0 else None)


def draw_obstacles(ax: Axes, obstacles: Sequence[Obstacle], ego: Ego) -> None:
    """Each obstacle as it is (dark) and inflated by the ego footprint and margin (light),
    where it is when the ego passes it; numbered as in the scenario."""
    boxes = inflate(obstacles, ego)
    for i, o in enumerate(obstacles):
        span = boxes.x_interval(i)
        if span is None or not np.isfinite(span[0]) or not np.isfinite(span[1]):
            continue
        hw = float(boxes.half_width[i])
        ax.add_patch(Rectangle((span[0], o.y - hw), span[1] - span[0], 2 * hw,
                               facecolor="tab:gray", alpha=0.25, edgecolor="k", lw=0.8,
                               ls="--", label="obstacle + ego footprint + margin"
                               if i == 0 else None))
        centre = 0.5 * (span[0] + span[1])
        ax.add_patch(Rectangle((centre - 0.5 * o.length, o.y - 0.5 * o.width), o.length,
                               o.width, facecolor="0.25", edgecolor="k", lw=0.8,
                               label="obstacle" if i == 0 else None))
        ax.text(centre, o.y, str(i), ha="center", va="center", color="w")
