"""Post-optimization of the raw lattice path (the paper's Section II-C, eq. 7).

The raw path is split into lateral *transitions*: maximal runs of stations over which ``y``
moves monotonically (a double lane change has several; a reversal starts a new one). Each
transition from ``(x1, y1)`` to ``(x2, y2)`` is replaced by ``y1 + (y2 - y1) b(s)`` with
``s = (x - x1) / (x2 - x1)``: ``b`` is eq. (7) in its corrected general form (``"paper"``) or
the quintic blend (``"g2"``, curvature-continuous).

Collision rule: a blended transition deviates from the raw path (it lags behind it at first,
then leads), so it can clip an obstacle that the raw path cleared. Each transition, in order,
is checked against the inflated obstacles; if it clips one, it is lengthened by whole stations
backwards (earlier start) and/or forwards (later end), never into the neighbouring
transitions, trying the smallest total extension first (ties: the most balanced). If no
extension clears it, :class:`ohmdrive.errors.NoPathError` is raised.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning.network import Plan
from ohmdrive.planning.path import Blend, Path, evaluate_transitions
from ohmdrive.planning.road import Ego, InflatedBoxes, Obstacle, Road, inflate, polyline_hits

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _Transition:
    a: int  # station index where it starts
    b: int  # station index where it ends


def transitions(y: FloatArray, tol: float = 1e-9) -> list[tuple[int, int]]:
    """Station index pairs ``(start, end)`` of the monotone lateral runs of ``y``.

    Parameters
    ----------
    y
        Raw lateral positions at the stations [m].
    tol
        Changes smaller than this [m] count as flat.

    Returns
    -------
    list of (int, int)
        Maximal runs over which ``y`` changes with one sign.
    """
    step = np.diff(y)
    sign = np.where(step > tol, 1, np.where(step < -tol, -1, 0))
    runs: list[tuple[int, int]] = []
    k = 0
    n = sign.size
    while k < n:
        if sign[k] == 0:
            k += 1
            continue
        end = k
        while end + 1 < n and sign[end + 1] == sign[k]:
            end += 1
        runs.append((k, end + 1))
        k = end + 1
    return runs


def smooth(
    plan_or_raw_xy: Plan | tuple[ArrayLike, ArrayLike],
    method: Blend,
    road: Road,
    obstacles: Sequence[Obstacle],
    ego: Ego,
    *,
    sample_step: float = 0.25,
) -> Path:
    """Smooth a raw lattice path into a collision-free :class:`Path`.

    Parameters
    ----------
    plan_or_raw_xy
        A :class:`Plan`, or the raw path as ``(x, y)`` arrays [m] (x increasing).
    method
        ``"g2"`` (quintic, curvature-continuous) or ``"paper"`` (eq. 7, corrected).
    road
        The road (the samples cover ``[x[0], min(x[-1], road.length)]``).
    obstacles
        The obstacles the path must clear.
    ego
        Ego footprint and margin (obstacles are inflated by it).
    sample_step
        Spacing of the ``x, y, psi, kappa`` samples [m] (transition ends are always samples).

    Returns
    -------
    Path
        The smoothed path.

    Raises
    ------
    ScenarioError
        For an unknown ``method``, a non-positive ``sample_step`` or a malformed raw path.
    NoPathError
        If a transition cannot be lengthened clear of the obstacles.
    """
    if method not in ("paper", "g2"):
        raise ScenarioError(f"unknown smoothing {method!r} (use 'paper' or 'g2')", key="smoothing")
    if not sample_step > 0.0:
        raise ScenarioError(f"must be positive, got {sample_step!r}", key="sample_step")
    x, y = _raw_xy(plan_or_raw_xy)
    boxes = inflate(obstacles, ego)
    grid = np.arange(x[0], min(x[-1], road.length), sample_step)
    grid = np.append(grid, x[-1])
    runs = transitions(y)
    placed: list[_Transition] = []
    for n, (a, b) in enumerate(runs):
        lo = placed[-1].b if placed else 0
        hi = runs[n + 1][0] if n + 1 < len(runs) else x.size - 1
        placed.append(_place(x, y, a, b, lo, hi, method, grid, boxes))
    return _build_path(x, y, placed, method, grid, boxes)


def _raw_xy(raw: Plan | tuple[ArrayLike, ArrayLike]) -> tuple[FloatArray, FloatArray]:
    if isinstance(raw, Plan):
        return raw.x, raw.y
    x = np.asarray(raw[0], dtype=np.float64)
    y = np.asarray(raw[1], dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape or x.size < 2 or not np.all(np.diff(x) > 0):
        raise ScenarioError(
            "raw path must be two equal-length 1-D arrays, x increasing", key="path"
        )
    return x, y


def _clips(
    x: FloatArray,
    y: FloatArray,
    a: int,
    b: int,
    method: Blend,
    grid: FloatArray,
    boxes: InflatedBoxes,
) -> list[int]:
    """Obstacles clipped by the blended transition between stations ``a`` and ``b``."""
    xa, xb = x[a], x[b]
    xs = np.concatenate(([xa], grid[(grid > xa) & (grid < xb)], [xb]))
    ys, _, _ = evaluate_transitions(
        xs, method, float(y[a]), x[a : a + 1], x[b : b + 1], y[a : a + 1], y[b : b + 1]
    )
    return polyline_hits(xs, ys, boxes)


def _place(
    x: FloatArray,
    y: FloatArray,
    a: int,
    b: int,
    lo: int,
    hi: int,
    method: Blend,
    grid: FloatArray,
    boxes: InflatedBoxes,
) -> _Transition:
    """Lengthen transition ``(a, b)`` within stations ``[lo, hi]`` until it clears obstacles."""
    first = _clips(x, y, a, b, method, grid, boxes)
    if not first:
        return _Transition(a, b)
    candidates = sorted(
        ((n_back, n_fwd) for n_back in range(a - lo + 1) for n_fwd in range(hi - b + 1)),
        key=lambda c: (c[0] + c[1], abs(c[0] - c[1])),
    )
    for n_back, n_fwd in candidates[1:]:
        if not _clips(x, y, a - n_back, b + n_fwd, method, grid, boxes):
            return _Transition(a - n_back, b + n_fwd)
    names = ", ".join(str(i) for i in first)
    raise NoPathError(
        f"smoothing cannot keep the lane change between x={x[a]:.3g} m and x={x[b]:.3g} m "
        f"clear of obstacle(s) {names}; try a smaller station_step or the raw path",
        key="obstacles",
    )


def _build_path(
    x: FloatArray,
    y: FloatArray,
    placed: list[_Transition],
    method: Blend,
    grid: FloatArray,
    boxes: InflatedBoxes,
) -> Path:
    idx_a = np.asarray([t.a for t in placed], dtype=np.int64)
    idx_b = np.asarray([t.b for t in placed], dtype=np.int64)
    x_start, x_end = x[idx_a], x[idx_b]
    y_start, y_end = y[idx_a], y[idx_b]
    xs = np.union1d(grid, np.concatenate((x_start, x_end)))
    ys, dy, d2y = evaluate_transitions(xs, method, float(y[0]), x_start, x_end, y_start, y_end)
    hits = polyline_hits(xs, ys, boxes)
    if hits:  # pragma: no cover - guarded by _place
        raise NoPathError(f"smoothed path clips obstacle(s) {hits}", key="obstacles")
    return Path(
        x=xs,
        y=ys,
        psi=np.arctan(dy),
        kappa=d2y / (1.0 + dy * dy) ** 1.5,
        method=method,
        y0=float(y[0]),
        x_start=x_start,
        x_end=x_end,
        y_start=y_start,
        y_end=y_end,
    )
