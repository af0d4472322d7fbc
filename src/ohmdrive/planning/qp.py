"""Piecewise-jerk path optimization inside the network's corridor (``smoothing = "qp"``).

The network picks the homotopy: on which side of each obstacle the path passes, and where
it changes lanes. This module finds the smooth lateral offset ``l(x)`` inside that
collision-free corridor, as production planners do (Apollo's piecewise-jerk path
optimizer). Unknowns at the stations ``x_i`` (step ``d``): offset ``l_i``, slope ``l'_i``,
second derivative ``l''_i``; between stations the third derivative is constant,
``(l''_{i+1} - l''_i) / d``, so

* ``l'_{i+1} = l'_i + d (l''_i + l''_{i+1}) / 2``,
* ``l_{i+1} = l_i + d l'_i + d^2 l''_i / 3 + d^2 l''_{i+1} / 6``

are equality constraints (the path is then exactly a C2 piecewise cubic). Bounds: the
corridor on ``l_i``, ``|l''_i| <= max_curvature`` (``|kappa| <= |l''|``), ``|l''_{i+1} -
l''_i| <= d j`` with ``j`` the curvature-rate bound less ``3 tan(0.3) max_curvature^2``,
``|l'_i| <= tan(0.3)`` (so the exact curvature rate meets the bound), the sign of ``l'``
within each manoeuvre (monotone: no overshoot to undo), the start state
``(start_y, 0, 0)``, zero slope and ``l''`` at the end and the end inside the target lane.
Cost: ``w_l sum (l_i - r_i)^2 + w_dl sum l'^2 + w_ddl sum l''^2 + w_dddl sum
((l''_{i+1} - l''_i) / d)^2``, ``r_i`` the centre of the lane the network's path is in.

Solved by OSQP (ADMM to 1e-4 on scaled unknowns; no polishing: it fails on the degenerate
monotone rows). The QP's curvature and jerk bounds are 99 % of the exact ones, every solution
is checked exactly, and a bound is tightened by the excess if the tolerance still overshoots
it. The matrices depend only on the station count and step,
so one solver is
set up per shape (cached) and each plan updates the bounds and the linear cost and warm
starts. The corridor is first built for the footprint at heading 0; the oriented
footprint at the solution's heading then narrows it where needed and the QP is solved
again (at most :data:`MAX_ROUNDS` times) until the conservative oriented test of
:mod:`ohmdrive.planning.footprint` clears the path.
"""

from __future__ import annotations

import functools
import itertools
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ohmdrive.errors import NoPathError
from ohmdrive.planning.bounds import DriveBounds, curvature_and_rate
from ohmdrive.planning.footprint import max_half_extents, oriented_hits
from ohmdrive.planning.network import Plan, PlannerConfig
from ohmdrive.planning.path import Path, evaluate_spline
from ohmdrive.planning.road import COLLISION_TOL, Ego, Obstacle, Road

FloatArray = NDArray[np.float64]

#: Obstacles whose side the fallback may change (2^6 = 64 homotopies at most).
MAX_FLIPPED = 6
#: Scales of the slope [-] and second-derivative [1/m] unknowns inside the solver.
SLOPE_SCALE = 0.1
CURVATURE_SCALE = 0.01
#: Largest heading the optimizer allows [rad] (slope ``tan`` of it).
MAX_HEADING = 0.3
#: The QP's own curvature and curvature-rate bounds are this fraction of the bounds (after
#: the slope term below): the ADMM tolerance stays inside them.
BOUND_SHARE = 0.99
#: Rounds of "solve, narrow the corridor for the heading found" before giving up.
MAX_ROUNDS = 5
#: Heading added to each station's when the corridor is narrowed [rad]: room for the next
#: solution to turn a little more without another round.
HEADING_PAD = 0.02
#: The corridor and the end band are narrowed by this much [m] on each side: the ADMM
#: solution meets a bound to ~1e-5 and the integrated offsets drift by ~1e-4 m.
TOLERANCE_PAD = 1e-3


@dataclass(frozen=True)
class QPWeights:
    """Cost weights of the piecewise-jerk QP (per station).

    Parameters
    ----------
    offset
        On ``(l - r)^2`` [1/m^2], ``r`` the lane centre of the network's path.
    slope
        On ``l'^2`` [-].
    curvature
        On ``l''^2`` [m^2].
    jerk
        On ``l'''^2`` [m^4].
    """

    offset: float = 1.0
    slope: float = 10.0
    curvature: float = 1e3
    jerk: float = 1e5


class PiecewiseJerkQP:
    """An OSQP solver for one station count and step; bounds and cost updated per solve.

    Parameters
    ----------
    n
        Number of stations (>= 3).
    step
        Station spacing [m].
    weights
        Cost weights.
    """

    def __init__(self, n: int, step: float, weights: QPWeights) -> None:
        import osqp  # type: ignore[import-untyped,unused-ignore]

        self.n = n
        self.step = step
        self.weights = weights
        self._lock = threading.Lock()
        d = step
        eye = sp.identity(n, format="csc")
        diff = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
        zero = sp.csc_matrix((n - 1, n))
        p_l = 2.0 * weights.offset * eye
        p_p = 2.0 * weights.slope * eye
        p_c = 2.0 * weights.curvature * eye + (2.0 * weights.jerk / d**2) * (diff.T @ diff)
        self._p = sp.block_diag([p_l, p_p, p_c], format="csc")
        # rows: l bounds, l' bounds, l'' bounds, l'' steps, l' continuity, l continuity
        avg = sp.diags([np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
        first = sp.diags([np.ones(n - 1)], [0], shape=(n - 1, n))
        second = sp.diags([np.ones(n - 1)], [1], shape=(n - 1, n))
        a = sp.vstack([
            sp.hstack([eye, sp.csc_matrix((n, n)), sp.csc_matrix((n, n))]),
            sp.hstack([sp.csc_matrix((n, n)), eye, sp.csc_matrix((n, n))]),
            sp.hstack([sp.csc_matrix((n, n)), sp.csc_matrix((n, n)), eye]),
            sp.hstack([zero, zero, diff]),
            sp.hstack([zero, diff, -0.5 * d * avg]),
            sp.hstack([diff, -d * first, -(d * d / 3.0) * first - (d * d / 6.0) * second]),
        ], format="csc")
        self._a = a
        self.rows = a.shape[0]
        # variables scaled to like magnitudes (l [m], l' / 0.1, l'' / 0.01 1/m) and the
        # bound rows of l', l'' and the l'' steps to the scaled units: ADMM needs 5-10x
        # fewer iterations on the long integration chain than unscaled
        scale = np.r_[np.ones(n), np.full(n, SLOPE_SCALE), np.full(n, CURVATURE_SCALE)]
        self._col = scale
        self._row = np.r_[np.ones(n), np.full(n, 1.0 / SLOPE_SCALE),
                          np.full(2 * n - 1, 1.0 / CURVATURE_SCALE), np.ones(2 * (n - 1))]
        col, row = sp.diags(scale), sp.diags(self._row)
        self._solver: Any = osqp.OSQP()
        lo = np.full(self.rows, -np.inf)
        hi = np.full(self.rows, np.inf)
        self._solver.setup((col @ self._p @ col).tocsc(), np.zeros(3 * n),
                           (row @ a @ col).tocsc(), lo, hi, warm_starting=True,
                           polishing=False, eps_abs=1e-4, eps_rel=1e-4, max_iter=20000,
                           check_termination=5, verbose=False)

    def solve(self, q: FloatArray, lo: FloatArray, hi: FloatArray) -> tuple[str, FloatArray]:
        """Solve with linear cost ``q`` and bounds ``lo <= A z <= hi``; returns OSQP's status
        and ``z = [l, l', l'']``."""
        if not bool(np.all(lo <= hi)):
            raise ValueError("lower bounds above upper bounds")
        with self._lock:
            if self._solver.update(q=q * self._col, l=lo * self._row,
                                   u=hi * self._row) not in (0, None):
                raise ValueError("OSQP rejected the bounds")
            result = self._solver.solve(raise_error=False)
            status = str(result.info.status)
            z = (np.array(result.x, dtype=np.float64) * self._col if result.x is not None
                 else np.zeros(0))
        return status, z


@functools.lru_cache(maxsize=8)
def qp_solver(n: int, step: float, weights: QPWeights) -> PiecewiseJerkQP:
    """The cached :class:`PiecewiseJerkQP` of one shape (set up once; thread-safe solves)."""
    return PiecewiseJerkQP(n, step, weights)


def _sides(raw: Plan, obstacles: Sequence[Obstacle], ego: Ego) -> list[tuple[float, int]]:
    """Per obstacle: the ``x`` [m] where the ego passes it and the side (+1: the path is to
    its left) the network's path takes (constant along the overlap: the path is clear)."""
    out: list[tuple[float, int]] = []
    for o in obstacles:
        rate = 1.0 - o.vx / ego.speed
        if abs(rate) < 1e-12:
            centre = 0.0 if abs(o.x) <= 0.5 * o.length + 0.5 * ego.length else -1.0
        else:
            centre = o.x / rate
        k = int(np.argmin(np.abs(raw.x - centre)))
        out.append((centre, 1 if raw.y[k] > o.y else -1))
    return out


def corridor(
    raw: Plan,
    road: Road,
    obstacles: Sequence[Obstacle],
    ego: Ego,
    psi: FloatArray,
    sides: Sequence[int] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds [m] of the ego centre at the stations for headings up to
    ``psi`` [rad] per station: the road, and each obstacle on the side the network's path
    passes it (or ``sides[i]``: +1 left, -1 right), inflated by the footprint's half-extents
    at that heading and the margin, over the stations within one station of where it
    overlaps the ego along the road."""
    x = raw.x
    hx, hy = max_half_extents(ego.length, ego.width, psi)
    lo = hy.copy()
    hi = road.width - hy
    hx_max = float(hx.max())
    x_prev = np.r_[x[0], x[:-1]]
    x_next = np.r_[x[1:], x[-1]]
    if sides is None:
        sides = [side for _, side in _sides(raw, obstacles, ego)]
    for o, side in zip(obstacles, sides, strict=True):
        rate = 1.0 - o.vx / ego.speed
        half = 0.5 * o.length + ego.margin + hx_max + COLLISION_TOL
        # station i is constrained if the obstacle overlaps the ego anywhere between its
        # neighbours x[i-1] and x[i+1] (on the road): the cubic between two stations is
        # then bounded at both
        if abs(rate) < 1e-12:
            near = np.full(x.size, abs(o.x) <= half)
        else:
            a, b = sorted(((o.x - half) / rate, (o.x + half) / rate))
            near = (a <= x_next) & (b >= x_prev)
        if not near.any():
            continue
        reach = 0.5 * o.width + ego.margin + hy[near] + COLLISION_TOL
        if side > 0:
            lo[near] = np.maximum(lo[near], o.y + reach)
        else:
            hi[near] = np.minimum(hi[near], o.y - reach)
    return lo, hi


def _reference(raw: Plan, road: Road) -> FloatArray:
    """Lane centre of the lane the network's path is in at each station [m]."""
    lane = np.clip(np.floor(raw.y / road.lane_width), 0, road.lanes - 1)
    result: FloatArray = (lane + 0.5) * road.lane_width
    return result


def _directions(ref: FloatArray) -> FloatArray:
    """Allowed sign of the slope at each station: that of the reference's previous and next
    changes where they agree (or only one exists), 0 (either) between opposite changes.
    A manoeuvre is then monotone: no overshoot or dip that the path has to undo."""
    n = ref.size
    step = np.sign(np.diff(ref))
    idx = np.flatnonzero(step)
    out = np.zeros(n)
    if idx.size == 0:
        return out
    # the change at or after each station, and the one before it
    nxt = np.searchsorted(idx, np.arange(n), side="left")
    after = step[idx[np.minimum(nxt, idx.size - 1)]]
    before = step[idx[np.maximum(nxt - 1, 0)]]
    after = np.where(nxt < idx.size, after, before)
    before = np.where(nxt > 0, before, after)
    out[after == before] = after[after == before]
    return out


def _levels(ref: FloatArray) -> FloatArray:
    """The lane centre each station's manoeuvre moves to: the reference after the change at
    or after the station (the last reference past the last change)."""
    idx = np.flatnonzero(np.diff(ref))
    if idx.size == 0:
        return ref.copy()
    nxt = np.searchsorted(idx, np.arange(ref.size), side="left")
    after = ref[idx[np.minimum(nxt, idx.size - 1)] + 1]
    result: FloatArray = np.where(nxt < idx.size, after, ref[-1])
    return result


def _no_overshoot(lo_l: FloatArray, hi_l: FloatArray, ref: FloatArray, direction: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
    """A monotone manoeuvre stops at the lane centre it moves to: the corridor is capped
    there (never closed by the cap: an obstacle that pushes the path past the centre wins).
    Without it the monotone rows would hold an overshoot the cost pulls against to the end."""
    level = _levels(ref)
    hi = np.where(direction > 0, np.maximum(lo_l, np.minimum(hi_l, level)), hi_l)
    lo = np.where(direction < 0, np.minimum(hi, np.maximum(lo_l, level)), lo_l)
    return lo, hi


def _bounds_vector(
    n: int, lo_l: FloatArray, hi_l: FloatArray, start_y: float, end: tuple[float, float],
    max_curvature: float, jerk_step: float, direction: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    slope = math.tan(MAX_HEADING)
    lo_p = np.where(direction > 0, 0.0, -slope)
    hi_p = np.where(direction < 0, 0.0, slope)
    lo = np.concatenate((lo_l, lo_p, np.full(n, -max_curvature),
                         np.full(n - 1, -jerk_step), np.zeros(2 * (n - 1))))
    hi = np.concatenate((hi_l, hi_p, np.full(n, max_curvature),
                         np.full(n - 1, jerk_step), np.zeros(2 * (n - 1))))
    lo[0] = hi[0] = start_y  # start state (start_y, 0, 0)
    for row in (n, 2 * n, 2 * n - 1, 3 * n - 1):  # l'_0, l''_0, l'_end, l''_end = 0
        lo[row] = hi[row] = 0.0
    lo[n - 1] = max(lo[n - 1], end[0])
    hi[n - 1] = min(hi[n - 1], end[1])
    return lo, hi


def _integrate(x: FloatArray, z: FloatArray, start_y: float) -> FloatArray:
    """Knots ``[x, l, l', l'']``: ``l''`` from the solution, ``l'`` and ``l`` integrated from
    the start state by the continuity equations (exact C2 up to rounding, whatever the
    solver's tolerance on its equality rows)."""
    n = x.size
    c = z[2 * n:].copy()
    c[0] = c[-1] = 0.0
    d = np.diff(x)
    p = np.concatenate(([0.0], np.cumsum(0.5 * d * (c[:-1] + c[1:]))))
    inc = d * p[:-1] + d * d * (c[:-1] / 3.0 + c[1:] / 6.0)
    l_ = start_y + np.concatenate(([0.0], np.cumsum(inc)))
    return np.column_stack((x, l_, p, c))


def _transitions(spline: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Runs of stations where the path moves (``|l'|`` or ``|l''|`` non-zero): start and end
    ``x`` and ``y`` of each, for reporting."""
    moving = (np.abs(spline[:, 2]) > 1e-7) | (np.abs(spline[:, 3]) > 1e-9)
    idx = np.flatnonzero(moving)
    if idx.size == 0:
        empty = np.zeros(0)
        return empty, empty, empty, empty
    breaks = np.flatnonzero(np.diff(idx) > 1)
    a = idx[np.r_[0, breaks + 1]] - 1
    b = idx[np.r_[breaks, idx.size - 1]] + 1
    a = np.clip(a, 0, spline.shape[0] - 1)
    b = np.clip(b, 0, spline.shape[0] - 1)
    return spline[a, 0], spline[b, 0], spline[a, 1], spline[b, 1]


def _path(spline: FloatArray, sample_step: float) -> Path:
    x0, x1 = float(spline[0, 0]), float(spline[-1, 0])
    xs = np.append(np.arange(x0, x1, sample_step), x1)
    y, dy, d2y, _ = evaluate_spline(spline, xs)
    xa, xb, ya, yb = _transitions(spline)
    return Path(x=xs, y=y, psi=np.arctan(dy), kappa=d2y / (1.0 + dy * dy) ** 1.5,
                method="qp", y0=float(spline[0, 1]), x_start=xa, x_end=xb, y_start=ya,
                y_end=yb, spline=spline)


def optimize_path(
    raw: Plan,
    road: Road,
    obstacles: Sequence[Obstacle],
    config: PlannerConfig,
    ego: Ego,
    bounds: DriveBounds,
    *,
    weights: QPWeights | None = None,
    sample_step: float = 0.25,
) -> Path:
    """The piecewise-jerk path in the network path's corridor (see the module docstring).

    Parameters
    ----------
    raw
        The network's plan (its stations and homotopy).
    road, obstacles, config, ego
        The planning problem (``config.target_lane`` sets the end).
    bounds
        Curvature and curvature-rate bounds.
    weights
        Cost weights (default :class:`QPWeights`).
    sample_step
        Spacing of the returned samples [m].

    Returns
    -------
    Path
        A ``"qp"`` path: C2, within the curvature and jerk bounds, clear of the obstacles
        by the oriented-footprint test.

    Raises
    ------
    NoPathError
        If the corridor closes, the QP is infeasible (naming the constraint that makes it
        so) or fails to converge, or no round clears the oriented footprint.
    """
    solver = qp_solver(raw.x.size, float(raw.x[1] - raw.x[0]), weights or QPWeights())
    ref = _reference(raw, road)
    try:
        return _optimize(solver, raw, road, obstacles, config, ego, bounds, sample_step,
                         None, ref, _directions(ref))
    except NoPathError as first:
        # the network's homotopy has no drivable path: try its sides without the monotone
        # rows, then the other sides of the obstacles the road meets (fewest changes
        # first), pulled to the target lane
        centre = road.lane_center(config.target_lane)
        base = [side for _, side in _sides(raw, obstacles, ego)]
        flips = [i for i, (at, _) in enumerate(_sides(raw, obstacles, ego))
                 if -10.0 <= at <= road.length + 10.0][:MAX_FLIPPED]
        for count in range(len(flips) + 1):  # 0: the network's sides, not monotone
            for chosen in itertools.combinations(flips, count):
                sides = [-v if i in chosen else v for i, v in enumerate(base)]
                try:
                    return _optimize(solver, raw, road, obstacles, config, ego, bounds,
                                     sample_step, sides, np.full(raw.x.size, centre),
                                     np.zeros(raw.x.size))
                except NoPathError:
                    continue
        raise first from None


def _optimize(
    solver: PiecewiseJerkQP,
    raw: Plan,
    road: Road,
    obstacles: Sequence[Obstacle],
    config: PlannerConfig,
    ego: Ego,
    bounds: DriveBounds,
    sample_step: float,
    sides: Sequence[int] | None,
    ref: FloatArray,
    direction: FloatArray,
) -> Path:
    """:func:`optimize_path` in one homotopy (``sides``: None for the network's)."""
    x = raw.x
    n = x.size
    step = float(x[1] - x[0])
    q = np.concatenate((-2.0 * solver.weights.offset * ref, np.zeros(2 * n)))
    centre = road.lane_center(config.target_lane)
    band = 0.5 * (road.lane_width - ego.width)
    end = (centre - band + TOLERANCE_PAD, centre + band - TOLERANCE_PAD)
    start_y = float(raw.y[0])
    psi = np.zeros(n)
    # |dkappa/ds| <= |y3| + 3 |l'| l''^2 (y3 the third derivative; bounds.py): with |l'| <=
    # tan(MAX_HEADING) the QP's bounds below keep the exact ones a priori
    curv = BOUND_SHARE * bounds.max_curvature
    jerk = BOUND_SHARE * (bounds.max_curvature_rate
                          - 3.0 * math.tan(MAX_HEADING) * curv * curv)
    if jerk <= 0.0:
        raise NoPathError(
            f"max_lateral_jerk = {bounds.max_lateral_jerk:g} m/s^3 at {bounds.speed:g} m/s "
            "leaves no curvature rate for a path at the curvature bound",
            key="planner.max_lateral_jerk")
    problem = "its bounds"
    for _ in range(MAX_ROUNDS):
        lo_l, hi_l = corridor(raw, road, obstacles, ego, psi, sides)
        lo_l, hi_l = lo_l + TOLERANCE_PAD, hi_l - TOLERANCE_PAD
        lo_l, hi_l = _no_overshoot(lo_l, hi_l, ref, direction)
        lo_l[0], hi_l[0] = min(lo_l[0], start_y), max(hi_l[0], start_y)
        closed = np.flatnonzero(lo_l > hi_l + 1e-12)
        if closed.size:
            raise NoPathError(
                f"the corridor of the network's path closes at x={x[closed[0]]:.4g} m for "
                f"the ego footprint at heading {psi[closed[0]]:.3g} rad with margin "
                f"{ego.margin:g} m", key="obstacles")
        lo, hi = _bounds_vector(n, lo_l, hi_l, start_y, end, curv, jerk * step, direction)
        if lo[n - 1] > hi[n - 1]:
            raise NoPathError(
                f"the target lane is not free at the road end x={x[-1]:.4g} m for the ego "
                f"footprint with margin {ego.margin:g} m", key="obstacles")
        status, z = solver.solve(q, lo, hi)
        if status not in ("solved", "solved inaccurate"):  # the checks below decide
            raise _infeasible(solver, q, lo, hi, status, x, n, step, bounds)
        spline = _integrate(x, z, start_y)
        path = _path(spline, sample_step)
        # the curvature rate where the drivability check evaluates it (samples, knots, mids)
        _, dy, d2y, d3y = path.check_derivatives()
        _, rate = curvature_and_rate(dy, d2y, d3y)
        peak_rate = float(np.max(np.abs(rate)))
        peak_d2y = float(np.max(np.abs(spline[:, 3])))  # |kappa| <= |l''|, linear: at knots
        touched = np.zeros(path.x.size - 1, dtype=np.bool_)
        hits = oriented_hits(path.x, path.y, path.psi, obstacles, ego, max_d2y=peak_d2y + 1e-12,
                             touched=touched)
        rate_ok = peak_rate <= bounds.max_curvature_rate * (1.0 + 1e-6)
        curv_ok = peak_d2y <= bounds.max_curvature * (1.0 + 1e-9)
        if not hits and rate_ok and curv_ok:
            return path
        # (not expected: the bounds above hold a priori) the solver overshot: tighten
        if not rate_ok:
            jerk *= 0.999 * bounds.max_curvature_rate / peak_rate
        if not curv_ok:
            curv *= 0.999 * bounds.max_curvature / peak_d2y
        if hits:
            # narrow for the heading found, at the stations next to the segments that touch
            heading = np.abs(np.arctan(spline[:, 2]))
            wide = np.maximum(heading, np.maximum(np.r_[heading[1:], 0.0],
                                                  np.r_[0.0, heading[:-1]]))
            seg_x = path.x[:-1][touched], path.x[1:][touched]
            at = np.zeros(n, dtype=np.bool_)
            for a, b in zip(*seg_x, strict=True):
                at |= (x >= a - step) & (x <= b + step)
            psi = np.where(at, np.maximum(psi, wide + HEADING_PAD), psi)
            problem = "an oriented footprint clear of obstacle(s) " + ", ".join(map(str, hits))
        else:
            problem = "its curvature and jerk bounds"
    raise NoPathError(f"the path optimizer found no path with {problem} within {MAX_ROUNDS} "
                      "rounds", key="obstacles" if hits else "planner.max_lateral_jerk")


def _infeasible(
    solver: PiecewiseJerkQP, q: FloatArray, lo: FloatArray, hi: FloatArray, status: str,
    x: FloatArray, n: int, step: float, bounds: DriveBounds,
) -> NoPathError:
    """Name the constraint that makes the QP infeasible: re-solve with the jerk bound, then
    also the curvature bound, lifted; the first lift that makes it feasible names it."""
    if "infeasible" not in status:
        return NoPathError(f"the path optimizer (OSQP) did not converge: status {status!r}",
                           key="planner.smoothing")
    relaxed_lo, relaxed_hi = lo.copy(), hi.copy()
    jerk_rows = slice(3 * n, 4 * n - 1)
    relaxed_lo[jerk_rows], relaxed_hi[jerk_rows] = -np.inf, np.inf
    if solver.solve(q, relaxed_lo, relaxed_hi)[0] == "solved":
        return NoPathError(
            f"no path in the network's corridor meets max_lateral_jerk at "
            f"{bounds.speed:g} m/s (curvature rate {bounds.max_curvature_rate:.3g} 1/m^2 "
            f"over x={x[0]:.4g}-{x[-1]:.4g} m); with it lifted one exists",
            key="planner.max_lateral_jerk")
    curv_rows = slice(2 * n + 1, 3 * n - 1)
    relaxed_lo[curv_rows], relaxed_hi[curv_rows] = -np.inf, np.inf
    if solver.solve(q, relaxed_lo, relaxed_hi)[0] == "solved":
        key = bounds.curvature_binding
        return NoPathError(
            f"no path in the network's corridor meets the curvature bound "
            f"{bounds.max_curvature:.4g} 1/m ({key.split('.')[-1]}) together with "
            "max_lateral_jerk", key=key)
    return NoPathError("no smooth path fits the network's corridor (the obstacles and the "
                       "end lane leave no room for zero slope and curvature at the ends)",
                       key="obstacles")
