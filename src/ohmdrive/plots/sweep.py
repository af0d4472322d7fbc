"""Sweep figures: RMS-error heat maps with the failure region outlined, error distributions."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    import pandas as pd


@dataclass(frozen=True)
class HeatmapGrid:
    """One controller's sweep runs reduced to (x, y) cells (rows: y, columns: x).

    Attributes
    ----------
    xs, ys : ndarray
        Cell values (centres of the bins on a random axis).
    x_edges, y_edges : ndarray
        Cell edges.
    rms : ndarray
        Median RMS error of the runs in each cell (NaN: none finite).
    failed : ndarray
        Fraction of the runs in each cell that failed.
    runs : ndarray
        Number of runs in each cell.
    """

    xs: np.ndarray
    ys: np.ndarray
    x_edges: np.ndarray
    y_edges: np.ndarray
    rms: np.ndarray
    failed: np.ndarray
    runs: np.ndarray


def heatmap_grid(df: pd.DataFrame, controller: str, x: str, y: str) -> HeatmapGrid:
    """Reduce one controller's runs to cells over the axes ``x`` and ``y``.

    Random axes are binned (20 bins). Runs that share an (x, y) cell (other axes) are
    reduced to their median RMS error and their failure fraction. Diverged runs have no RMS
    error and count as failures only.

    Parameters
    ----------
    df
        The sweep table.
    controller
        Which controller's rows.
    x, y
        Column names of the axes.

    Returns
    -------
    HeatmapGrid
        The cells.
    """
    d = df[df["controller"] == controller].copy()
    d[x], xs = _cells(d[x].to_numpy(dtype=float))
    d[y], ys = _cells(d[y].to_numpy(dtype=float))
    g = d.groupby([y, x])
    rms = g["rms_error"].median().unstack().reindex(index=ys, columns=xs)
    fail = g["failed"].mean().unstack().reindex(index=ys, columns=xs)
    runs = g.size().unstack().reindex(index=ys, columns=xs).fillna(0)
    return HeatmapGrid(xs, ys, _edges(xs.astype(float)), _edges(ys.astype(float)),
                       rms.to_numpy(dtype=float), fail.to_numpy(dtype=float),
                       runs.to_numpy(dtype=int))


def heatmap_figure(df: pd.DataFrame, controller: str, x: str, y: str) -> Figure:
    """Median RMS error over the axes ``x`` and ``y`` for one controller (log colour scale).

    The cells are those of :func:`heatmap_grid`; the failure region (cells where at least
    half the runs failed) is hatched and outlined in red along the cell edges. A cell of only
    diverged runs has no RMS error and is blank.
    """
    from matplotlib.colors import LogNorm

    grid = heatmap_grid(df, controller, x, y)
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    vals = grid.rms
    finite = vals[np.isfinite(vals) & (vals > 0)]
    norm = LogNorm(vmin=float(finite.min()), vmax=float(finite.max())) if finite.size else None
    xe, ye = grid.x_edges, grid.y_edges
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(vals), norm=norm, cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="median RMS error [m]")
    f = grid.failed >= 0.5
    segments = _outline(f, xe, ye)
    if segments:
        from matplotlib.collections import LineCollection
        from matplotlib.patches import Rectangle

        # The region is hatched, not only outlined: an outline alone cannot say which side
        # is inside, and its edges on the plot border lie under the frame (half clipped),
        # so when most cells fail the only visible closed curves were those around the
        # healthy cells. The outline is drawn unclipped, above the frame.
        for j, i in zip(*np.nonzero(f), strict=True):
            ax.add_patch(Rectangle((float(xe[i]), float(ye[j])), float(xe[i + 1] - xe[i]),
                                   float(ye[j + 1] - ye[j]), fill=False, hatch="//",
                                   edgecolor="red", linewidth=0.0, gid="failed-cell"))
        ax.add_collection(LineCollection(segments, colors="red", linewidths=2.0,
                                         clip_on=False, zorder=3,
                                         label="failure region (>= 50 % of runs failed)"))
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    n = int((df["controller"] == controller).sum())
    ax.set_title(f"{controller}: RMS error over {x} and {y} ({n} runs)")
    return fig


def _cells(v: np.ndarray, max_cells: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Cell of each value and the sorted cell values: the values themselves on a grid axis,
    the centres of ``max_cells // 2`` equal bins on a random axis (many distinct values)."""
    u = np.unique(v)
    if u.size <= max_cells:
        return v, u
    n = max_cells // 2
    edges = np.linspace(u[0], u[-1], n + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    return centres[np.clip(np.searchsorted(edges, v, side="right") - 1, 0, n - 1)], centres


def _outline(mask: np.ndarray, xe: np.ndarray, ye: np.ndarray
             ) -> list[list[tuple[float, float]]]:
    """Cell edges between ``mask`` cells (rows: y, columns: x) and the others or the border."""
    segs: list[list[tuple[float, float]]] = []
    ny, nx = mask.shape
    for j in range(ny):
        for i in range(nx):
            if not mask[j, i]:
                continue
            x0, x1, y0, y1 = float(xe[i]), float(xe[i + 1]), float(ye[j]), float(ye[j + 1])
            if i == 0 or not mask[j, i - 1]:
                segs.append([(x0, y0), (x0, y1)])
            if i == nx - 1 or not mask[j, i + 1]:
                segs.append([(x1, y0), (x1, y1)])
            if j == 0 or not mask[j - 1, i]:
                segs.append([(x0, y0), (x1, y0)])
            if j == ny - 1 or not mask[j + 1, i]:
                segs.append([(x0, y1), (x1, y1)])
    return segs


def _edges(v: np.ndarray) -> np.ndarray:
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def error_distribution_figure(df: pd.DataFrame) -> Figure:
    """Empirical CDF of the RMS error of every controller (log x), failures in the legend."""
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for ctrl in df["controller"].unique():
        d = df[df["controller"] == ctrl]
        rms = np.sort(d["rms_error"].to_numpy(dtype=float))
        rms = rms[np.isfinite(rms) & (rms > 0)]
        if rms.size == 0:
            continue
        frac = np.arange(1, rms.size + 1) / len(d)
        ax.step(rms, frac, where="post",
                label=f"{ctrl} ({int(d['failed'].sum())}/{len(d)} failed)")
    ax.set_xscale("log")
    ax.set_xlabel("RMS error [m]")
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Distribution of the RMS tracking error")
    return fig
