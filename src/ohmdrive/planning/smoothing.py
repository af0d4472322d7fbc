"""Post-optimization of the raw lattice path (the paper's Section II-C, eq. 7).

Lane changes, not lattice steps, become transitions. The raw path is cut into *plateaus*
(maximal runs of stations at one ``y``); a plateau is *settled* if it is held for at least
``settle_length`` [m] or contains the first or last station. Between two consecutive
settled plateaus the raw path is one manoeuvre, replaced by one monotone blend from the end
of the first to the start of the second, unless it makes an *excursion* beyond both levels
by more than ``overshoot`` [m] (default two lattice steps): then it is split at the most
extreme plateau of the excursion (recursively), so that a double lane change that returns
to its lane keeps its two transitions. Each transition from ``(x1, y1)`` to ``(x2, y2)`` is
``y1 + (y2 - y1) b(s)`` with ``s = (x - x1) / (x2 - x1)``: ``b`` is eq. (7) in its corrected
general form (``"paper"``) or the quintic blend (``"g2"``, curvature-continuous).

Length rule: the peak of ``|y''|`` (an upper bound of the curvature) is
``c |y2 - y1| / (x2 - x1)^2`` with ``c = 10 / sqrt(3)`` (quintic) or ``pi^2 / 2``
(half-sine), so a transition is at least ``sqrt(c |y2 - y1| / max_curvature)`` long: it is
grown symmetrically about the raw manoeuvre, shifted where a neighbouring transition or the
path's end is in the way, and snapped outwards to stations; where the free stretch between
its neighbours is shorter, it takes the whole stretch.

Collision rule: a blend deviates from the raw path (it lags behind it at first, then leads),
so it can clip an obstacle that the raw path cleared. Each transition, in order, is checked
against the inflated obstacles; if it clips one, the candidates (whole-station start and end
positions that contain the raw manoeuvre and stay between the neighbouring transitions) are
tried: first those at least the minimum length, nearest the preferred placement first (ties:
the most balanced), then the shorter ones, longest first. If none clears, the manoeuvre falls
back to its raw monotone runs, each placed the same way; if one of those cannot be placed,
:class:`ohmdrive.errors.NoPathError` is raised.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning._kernels import blend_clear, path_samples, polyline_clear
from ohmdrive.planning.bounds import QUINTIC_PEAK_D3
from ohmdrive.planning.footprint import max_half_extents, oriented_hits
from ohmdrive.planning.network import Plan
from ohmdrive.planning.path import Blend, Path, blend
from ohmdrive.planning.road import Ego, InflatedBoxes, Obstacle, Road, inflate, polyline_hits

FloatArray = NDArray[np.float64]


#: Peak ``|b''(s)|`` of the unit blends: quintic ``10 / sqrt(3)``, half-sine ``pi^2 / 2``.
PEAK_SECOND_DERIVATIVE: dict[str, float] = {"g2": 10.0 / math.sqrt(3.0), "paper": math.pi**2 / 2}
#: Peak slope of the unit blends: quintic ``15/8``, half-sine ``pi/2``.
PEAK_SLOPE: dict[str, float] = {"g2": 1.875, "paper": math.pi / 2}
_FLAT = 1e-9  # [m] lateral changes up to this count as flat


@dataclass(frozen=True)
class _Transition:
    a: int  # station index where it starts
    b: int  # station index where it ends
    y_a: float  # level before [m]
    y_b: float  # level after [m]


@dataclass(frozen=True)
class _Context:
    x: FloatArray
    y: FloatArray
    method: Blend
    grid: FloatArray
    boxes: InflatedBoxes
    max_curvature: float
    max_curvature_rate: float
    ego: Ego


def min_transition_length(
    method: Blend, rise: float, max_curvature: float, max_curvature_rate: float = math.inf
) -> float:
    """Shortest blend [m] whose peak ``|y''|`` for a lateral ``rise`` [m] is ``max_curvature``.

    Parameters
    ----------
    method
        ``"g2"`` (peak ``|y''| = 10/sqrt(3) |rise| / L^2``) or ``"paper"`` (``pi^2/2``).
    rise
        Lateral displacement of the transition [m].
    max_curvature
        Curvature bound [1/m] (``inf``: no bound, length 0).
    max_curvature_rate
        Bound of the third derivative of ``y`` [1/m^2] (``"g2"``: peak ``60 |rise| / L^3``;
        ``inf``: none). The half-sine's curvature steps at its ends at any length: unused.

    Returns
    -------
    float
        ``sqrt(c |rise| / max_curvature)`` [m], or the jerk length if longer.
    """
    length = math.sqrt(PEAK_SECOND_DERIVATIVE[method] * abs(rise) / max_curvature)
    if method == "g2" and math.isfinite(max_curvature_rate):
        length = max(length, (QUINTIC_PEAK_D3 * abs(rise) / max_curvature_rate) ** (1 / 3))
    return length


def transitions(y: FloatArray, tol: float = 1e-9) -> list[tuple[int, int]]:
    """Station index pairs ``(start, end)`` of the monotone lateral runs of ``y``.

    These are the raw runs (every lattice step); :func:`lane_changes` merges them into
    manoeuvres.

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
    moving = np.flatnonzero(sign)
    if moving.size == 0:
        return []
    # a run breaks where the sign changes or a flat step intervenes
    breaks = np.flatnonzero((np.diff(moving) > 1) | (np.diff(sign[moving]) != 0))
    first = moving[np.r_[0, breaks + 1]]
    last = moving[np.r_[breaks, moving.size - 1]]
    return [(int(a), int(b) + 1) for a, b in zip(first, last, strict=True)]


def lane_changes(
    x: ArrayLike,
    y: ArrayLike,
    *,
    settle_length: float = 5.0,
    overshoot: float | None = None,
) -> list[tuple[int, int]]:
    """Station index pairs ``(start, end)`` of the manoeuvres of a raw path (see module doc).

    Parameters
    ----------
    x, y
        Raw path at the stations [m].
    settle_length
        A lateral position held at least this long [m] is settled.
    overshoot
        Excursions beyond both settled levels by at most this much [m] are merged into the
        manoeuvre (default: two lattice steps, the smallest non-zero raw step times 2).

    Returns
    -------
    list of (int, int)
        From the last station of a settled (or excursion) plateau to the first of the next;
        manoeuvres that return to their level are omitted.
    """
    xs = np.asarray(x, dtype=np.float64)
    ys = np.asarray(y, dtype=np.float64)
    return [(a, b) for a, b in _spans(xs, ys, settle_length, overshoot) if ys[a] != ys[b]]


def _spans(
    x: FloatArray, y: FloatArray, settle_length: float, overshoot: float | None
) -> list[tuple[int, int]]:
    """Manoeuvres between settled plateaus, including those that return to their level."""
    step = np.abs(np.diff(y))
    change = np.flatnonzero(step > _FLAT)
    if change.size == 0:
        return []
    tol = 2.0 * float(step[change].min()) if overshoot is None else overshoot
    starts = np.concatenate(([0], change + 1))
    ends = np.concatenate((change, [y.size - 1]))
    levels = y[starts]
    settled = x[ends] - x[starts] >= settle_length - 1e-9
    settled[[0, -1]] = True
    anchors = np.flatnonzero(settled).tolist()
    pairs: list[tuple[int, int]] = []
    for p, q in itertools.pairwise(anchors):
        pairs.extend(_split(p, q, levels, tol + _FLAT))
    return [(int(ends[p]), int(starts[q])) for p, q in pairs]


def _split(p: int, q: int, levels: FloatArray, tol: float) -> list[tuple[int, int]]:
    """Split plateaus ``p -> q`` at the most extreme excursion beyond both levels (in order)."""
    out: list[tuple[int, int]] = []
    stack = [(p, q)]
    while stack:
        p, q = stack.pop()
        inner = levels[p + 1 : q]
        lo = min(levels[p], levels[q]) - tol
        hi = max(levels[p], levels[q]) + tol
        excess = np.maximum(inner - hi, lo - inner)
        if inner.size and float(excess.max()) > 0.0:
            v = p + 1 + int(np.argmax(excess))
            stack.extend(((v, q), (p, v)))
        else:
            out.append((p, q))
    return out


def smooth(
    plan_or_raw_xy: Plan | tuple[ArrayLike, ArrayLike],
    method: Blend,
    road: Road,
    obstacles: Sequence[Obstacle],
    ego: Ego,
    *,
    sample_step: float = 0.25,
    max_curvature: float = 0.02,
    max_curvature_rate: float = math.inf,
    settle_length: float = 5.0,
    overshoot: float | None = None,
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
    max_curvature
        Curvature bound [1/m] that sets the minimum transition length (``inf``: none). Met
        wherever the free stretch and the obstacles allow it; ``v^2 * max_curvature`` is the
        lateral acceleration at speed ``v`` (0.02 1/m: 2 m/s^2 at 10 m/s).
    max_curvature_rate
        Bound of the third derivative of ``y`` [1/m^2] that also sets the minimum ``"g2"``
        transition length (``v^3`` times it bounds the lateral jerk); default none.
    settle_length
        A lateral position held at least this long [m] ends a manoeuvre.
    overshoot
        Excursions beyond a manoeuvre's end levels up to this much [m] are merged into it
        (default: two lattice steps).

    Returns
    -------
    Path
        The smoothed path.

    Raises
    ------
    ScenarioError
        For an unknown ``method``, a non-positive ``sample_step``, ``max_curvature`` or
        ``settle_length``, a negative ``overshoot`` or a malformed raw path.
    NoPathError
        If a transition cannot be placed clear of the obstacles.
    """
    if method not in ("paper", "g2"):
        raise ScenarioError(f"unknown smoothing {method!r} (use 'paper' or 'g2')", key="smoothing")
    for key, value in (
        ("sample_step", sample_step),
        ("max_curvature", max_curvature),
        ("max_curvature_rate", max_curvature_rate),
        ("settle_length", settle_length),
    ):
        if not value > 0.0:
            raise ScenarioError(f"must be positive, got {value!r}", key=key)
    if overshoot is not None and not overshoot >= 0.0:
        raise ScenarioError(f"must be non-negative, got {overshoot!r}", key="overshoot")
    x, y = _raw_xy(plan_or_raw_xy)
    grid = np.arange(x[0], min(x[-1], road.length), sample_step)
    grid = np.append(grid, x[-1])
    ctx = _Context(x, y, method, grid, inflate(obstacles, ego), max_curvature,
                   max_curvature_rate, ego)
    spans = _spans(x, y, settle_length, overshoot)
    placed: list[_Transition] = []
    for n, (a, b) in enumerate(spans):
        lo = placed[-1].b if placed else 0
        hi = spans[n + 1][0] if n + 1 < len(spans) else x.size - 1
        placed.extend(_place_span(ctx, a, b, lo, hi))
    path = _build_path(x, y, placed, method, grid, ctx.boxes)
    check_oriented(path, obstacles, ego)
    return path


def check_oriented(path: Path, obstacles: Sequence[Obstacle], ego: Ego) -> None:
    """Raise :class:`NoPathError` unless the oriented ego footprint (heading ``psi`` at every
    sample, :func:`ohmdrive.planning.footprint.oriented_hits`) clears every obstacle.

    Parameters
    ----------
    path
        The smoothed path.
    obstacles
        The obstacles.
    ego
        The ego vehicle (footprint, speed, margin).
    """
    if not obstacles:
        return
    _, _, d2y = path.evaluate(path.check_points())
    hits = oriented_hits(path.x, path.y, path.psi, obstacles, ego,
                         max_d2y=1.05 * float(np.max(np.abs(d2y), initial=0.0)) + 1e-9)
    if hits:
        names = ", ".join(str(i) for i in hits)
        raise NoPathError(f"the {path.method} path's oriented footprint (heading up to "
                          f"{float(np.max(np.abs(path.psi))):.3g} rad) touches obstacle(s) "
                          f"{names} with the margin {ego.margin:g} m", key="obstacles")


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


def _clips(ctx: _Context, t: _Transition) -> list[int]:
    """Obstacles clipped by the blended transition ``t``."""
    xa, xb = ctx.x[t.a], ctx.x[t.b]
    grid = ctx.grid
    xs = np.concatenate(([xa], grid[(grid > xa) & (grid < xb)], [xb]))
    # the blend on [xa, xb], as evaluate_transitions computes it (b(0) = 0, b(1) = 1)
    b, _, _ = blend(ctx.method, (xs - xa) / (xb - xa))
    ys = t.y_a + (t.y_b - t.y_a) * b
    ys[-1] = t.y_b
    return polyline_hits(xs, ys, _grown(ctx, t))


def _grown(ctx: _Context, t: _Transition) -> InflatedBoxes:
    """The inflated boxes grown for the oriented footprint at blend ``t``'s peak heading
    (plus the heading change over one sample step) and by the most the blend can leave the
    chords of its samples (``step^2 max|y''| / 8``)."""
    boxes = ctx.boxes
    span = float(ctx.x[t.b] - ctx.x[t.a])
    rise = abs(float(t.y_b - t.y_a))
    if rise == 0.0 or not boxes.count:
        return boxes
    step = float(ctx.grid[1] - ctx.grid[0]) if ctx.grid.size > 1 else span
    d2y = PEAK_SECOND_DERIVATIVE[ctx.method] * rise / span**2
    psi = math.atan(PEAK_SLOPE[ctx.method] * rise / span) + step * d2y
    hx, hy = max_half_extents(ctx.ego.length, ctx.ego.width, np.asarray(psi))
    return InflatedBoxes(boxes.x0, boxes.y0,
                         boxes.half_length + (float(hx) - 0.5 * ctx.ego.length),
                         boxes.half_width + (float(hy) - 0.5 * ctx.ego.width)
                         + 0.125 * step**2 * d2y,
                         boxes.rate)


def _clear(ctx: _Context, t: _Transition) -> bool:
    """Whether the blended transition ``t`` clears every obstacle (compiled :func:`_clips`),
    the boxes grown for the oriented footprint at the blend's peak heading and by the most
    the blend can leave its sampled chords."""
    boxes = _grown(ctx, t)
    return blend_clear(
        float(ctx.x[t.a]),
        float(ctx.x[t.b]),
        float(t.y_a),
        float(t.y_b),
        ctx.grid,
        ctx.method == "g2",
        boxes.x0,
        boxes.y0,
        boxes.half_length,
        boxes.half_width,
        boxes.rate,
    )


def _place_span(ctx: _Context, a: int, b: int, lo: int, hi: int) -> list[_Transition]:
    """Place manoeuvre ``(a, b)`` within stations ``[lo, hi]``; fall back to its raw runs."""
    y_a, y_b = float(ctx.y[a]), float(ctx.y[b])
    if y_a == y_b:  # a wiggle that returns: flat if that clears, else the raw runs
        if _clear(ctx, _Transition(a, b, y_a, y_b)):
            return []
        return _fallback(ctx, a, b, lo, hi)
    placed = _place(ctx, a, b, lo, hi, y_a, y_b)
    return [placed] if placed is not None else _fallback(ctx, a, b, lo, hi)


def _fallback(ctx: _Context, a: int, b: int, lo: int, hi: int) -> list[_Transition]:
    """The raw monotone runs of stations ``[a, b]``, each placed by :func:`_place`."""
    runs = [(a + r0, a + r1) for r0, r1 in transitions(ctx.y[a : b + 1])]
    placed: list[_Transition] = []
    for n, (r0, r1) in enumerate(runs):
        w_lo = placed[-1].b if placed else lo
        w_hi = runs[n + 1][0] if n + 1 < len(runs) else hi
        t = _place(ctx, r0, r1, w_lo, w_hi, float(ctx.y[r0]), float(ctx.y[r1]))
        if t is None:
            hits = ", ".join(str(i) for i in _clips(ctx, _Transition(r0, r1, ctx.y[r0], ctx.y[r1])))
            raise NoPathError(
                f"smoothing cannot keep the lane change between x={ctx.x[r0]:.3g} m and "
                f"x={ctx.x[r1]:.3g} m clear of obstacle(s) {hits}; try a smaller "
                "station_step or the raw path",
                key="obstacles",
            )
        placed.append(t)
    return placed


def _place(
    ctx: _Context, a: int, b: int, lo: int, hi: int, y_a: float, y_b: float
) -> _Transition | None:
    """Place transition ``(a, b)`` within ``[lo, hi]``: the length rule, then the collision rule.

    Returns ``None`` if no candidate containing ``[a, b]`` clears the obstacles.
    """
    x = ctx.x
    need = min(min_transition_length(ctx.method, y_b - y_a, ctx.max_curvature,
                                     ctx.max_curvature_rate), x[hi] - x[lo])
    a0, b0 = _preferred(x, a, b, lo, hi, need)
    first = _Transition(a0, b0, y_a, y_b)
    if _clear(ctx, first):
        return first
    grid_a, grid_b = np.meshgrid(np.arange(lo, a + 1), np.arange(b, hi + 1), indexing="ij")
    starts, ends = grid_a.ravel(), grid_b.ravel()
    span = x[ends] - x[starts]
    short = span < need - 1e-9
    shift = np.abs(starts - a0) + np.abs(ends - b0)
    order = np.lexsort(
        (np.abs(np.abs(starts - a0) - np.abs(ends - b0)), np.where(short, -span, shift), short)
    )
    for k in order.tolist():
        t = _Transition(int(starts[k]), int(ends[k]), y_a, y_b)
        if _clear(ctx, t):
            return t
    return None


def _preferred(x: FloatArray, a: int, b: int, lo: int, hi: int, need: float) -> tuple[int, int]:
    """Stations of a transition at least ``need`` long, centred on ``[a, b]``, within window."""
    if x[b] - x[a] >= need - 1e-9:
        return a, b
    centre = 0.5 * (x[a] + x[b])
    xa = min(max(centre - 0.5 * need, x[lo]), x[hi] - need)
    xb = xa + need
    a0 = int(np.searchsorted(x, xa + 1e-9, side="right")) - 1
    b0 = int(np.searchsorted(x, xb - 1e-9, side="left"))
    return max(lo, min(a, a0)), min(hi, max(b, b0))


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
    y_start = np.asarray([t.y_a for t in placed], dtype=np.float64)
    y_end = np.asarray([t.y_b for t in placed], dtype=np.float64)
    xs, ys, _, psi, kappa = path_samples(
        grid, x_start, x_end, y_start, y_end, float(y[0]), method == "g2"
    )
    if not polyline_clear(
        xs, ys, boxes.x0, boxes.y0, boxes.half_length, boxes.half_width, boxes.rate
    ):  # pragma: no cover - guarded by _place
        raise NoPathError(
            f"smoothed path clips obstacle(s) {polyline_hits(xs, ys, boxes)}", key="obstacles"
        )
    return Path(
        x=xs,
        y=ys,
        psi=psi,
        kappa=kappa,
        method=method,
        y0=float(y[0]),
        x_start=x_start,
        x_end=x_end,
        y_start=y_start,
        y_end=y_end,
    )
