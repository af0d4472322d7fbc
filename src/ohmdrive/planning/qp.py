"""Piecewise-jerk path optimization inside the network's corridor (``smoothing = "qp"``).

The network picks the homotopy: on which side of each obstacle the path passes, and where
it changes lanes. This module finds the smooth lateral offset ``l(x)`` inside that
collision-free corridor, as production planners do (Apollo's piecewise-jerk path
optimizer). Unknowns at the stations ``x_i`` (step ``d``): offset ``l_i``, slope ``l'_i``,
second derivative ``l''_i``; between stations the third derivative is constant,
``(l''_{i+1} - l''_i) / d``, so

* ``l'_{i+1} = l'_i + d (l''_i + l''_{i+1}) / 2``,
* ``l_{i+1} = l_i + d l'_i + d^2 l''_i / 3 + d^2 l''_{i+1} / 6``

are equality constraints (the path is then exactly a C2 piecewise cubic). Bounds: the road
on ``l_i``, ``|l''_i| <= max_curvature`` (``|kappa| <= |l''|``), ``|l''_{i+1} - l''_i| <= d
j`` with ``j`` the curvature-rate bound less ``3 tan(0.3) max_curvature^2``, ``|l'_i| <=
tan(0.3)`` (so the exact curvature rate meets the bound), the sign of ``l'`` within each
manoeuvre (monotone: no overshoot to undo; dropped in the fallback), the start state
``(start_y, 0, 0)``, zero slope and ``l''`` at the end and the end inside the target lane.
Cost: ``w_l sum (l_i - r_i)^2 + w_dl sum l'^2 + w_ddl sum l''^2 + w_dddl sum
((l''_{i+1} - l''_i) / d)^2``, ``r_i`` the centre of the lane the network's path is in.

**Oriented footprint, linear and exact in the model** (:func:`corridor`): the rotated
``L x W`` rectangle at heading ``psi`` reaches ``hy = (L sin psi + W cos psi) / 2 <= W/2 +
(L/2) |tan psi|`` sideways, and ``tan psi = l'``. So "the footprint passes left of an
obstacle" is the pair of linear rows ``l_i - (L/2) l'_i >= c`` and ``l_i + (L/2) l'_i >= c``
(``c`` the obstacle's edge plus the margin and ``W/2``); right of it, ``<=``. Both rows are
cubics in ``x`` between stations with second derivative at most ``kappa + (L/2) j``, so
bounding them at the stations, ``d^2 (kappa + (L/2) j) / 8`` inside the edge, bounds them
everywhere. Longitudinally the rotated rectangle reaches at most ``hypot(L, W) / 2``: a
station is constrained if the obstacle overlaps that reach between its neighbours. One QP
per homotopy is then provably clear of every obstacle (no heading rounds), and the same
rows define the exhaustive search of the tests (``tests/planning/drive_oracle.py``).

Solved by OSQP (ADMM on scaled unknowns; no polishing: it fails on the degenerate
monotone rows). The QP's curvature and jerk bounds are 99 % of the exact ones and its
corridor is 1 mm inside the model's, and every solution is checked exactly against the
model (re-solved more accurately if the tolerance still overshoots it). The matrices depend
only on the station count, the step and the ego length, so one solver is set up per shape
(cached) and each plan updates the bounds and the linear cost and warm starts.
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
from ohmdrive.planning.network import Plan, PlannerConfig
from ohmdrive.planning.path import Path, evaluate_spline
from ohmdrive.planning.road import COLLISION_TOL, Ego, Obstacle, Road

FloatArray = NDArray[np.float64]

#: Obstacles whose side the fallback may change (2^6 = 64 homotopies at most); the search
#: is exhaustive when at most this many obstacles meet the road.
MAX_FLIPPED = 6
#: Scales of the slope [-] and second-derivative [1/m] unknowns inside the solver.
SLOPE_SCALE = 0.1
CURVATURE_SCALE = 0.01
#: Largest heading the optimizer allows [rad] (slope ``tan`` of it).
MAX_HEADING = 0.3
#: The QP's own curvature and curvature-rate bounds are this fraction of the bounds (after
#: the slope term below): the ADMM tolerance stays inside them.
BOUND_SHARE = 0.99
#: The corridor and the end band are narrowed by this much [m] on each side: the ADMM
#: solution meets a bound to ~1e-5 and the integrated offsets drift by ~1e-4 m.
TOLERANCE_PAD = 1e-3
#: At most this many knot intervals up to :data:`MAX_KNOT_SPACING` (longer roads: coarser
#: knots than the network's stations, see :func:`knots`).
MAX_KNOTS = 256
#: Largest knot spacing [m] the size cap may choose.
MAX_KNOT_SPACING = 4.0
#: OSQP's initial ADMM step (default 0.1): fewer cold-start iterations on these QPs (paper
#: scale 160 -> 130, 1 km 400 -> 125; benchmarks/bench_drivable.py speed).
RHO = 0.3
#: OSQP's tolerances: the default solve, and the re-solve when the exact check fails.
EPS = 1e-4
EPS_ACCURATE = 1e-7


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


@dataclass(frozen=True)
class QPModel:
    """The numbers of the QP's feasible set (the planner's and the exhaustive search's).

    Parameters
    ----------
    step
        Station spacing ``d`` [m].
    curvature
        Bound of ``|l''|`` [1/m]: ``0.99 kappa_max``.
    jerk
        Bound of ``|l'''|`` [1/m^2]: ``0.99 (rate_max - 3 tan(0.3) curvature^2)``.
    slope
        Bound of ``|l'|``: ``tan(0.3)``.
    edge_pad
        ``d^2 curvature / 8`` [m]: how far the centre can bulge between two stations.
    footprint_pad
        ``d^2 (curvature + (L/2) jerk) / 8`` [m]: the same for ``l +- (L/2) l'``.
    reach
        Longitudinal half-reach of the rotated footprint, ``hypot(L, W) / 2`` [m].
    """

    step: float
    curvature: float
    jerk: float
    slope: float
    edge_pad: float
    footprint_pad: float
    reach: float


def qp_model(bounds: DriveBounds, ego: Ego, step: float) -> QPModel:
    """The :class:`QPModel` for ``bounds``, the ego footprint and the station ``step``.

    Parameters
    ----------
    bounds
        The drivability bounds.
    ego
        The ego vehicle (footprint, speed, margin).
    step
        Station step of the QP's knots [m].

    Raises
    ------
    NoPathError
        If the jerk bound leaves no curvature rate at the curvature bound.
    """
    # |dkappa/ds| <= |y3| + 3 |l'| l''^2 (y3 the third derivative; bounds.py): with |l'| <=
    # tan(MAX_HEADING) the QP's bounds keep the exact ones a priori
    slope = math.tan(MAX_HEADING)
    curv = BOUND_SHARE * bounds.max_curvature
    jerk = BOUND_SHARE * (bounds.max_curvature_rate - 3.0 * slope * curv * curv)
    if jerk <= 0.0:
        raise NoPathError(
            f"max_lateral_jerk = {bounds.max_lateral_jerk:g} m/s^3 at {bounds.speed:g} m/s "
            "leaves no curvature rate for a path at the curvature bound",
            key="planner.max_lateral_jerk")
    return QPModel(step=step, curvature=curv, jerk=jerk, slope=slope,
                   edge_pad=step * step * curv / 8.0,
                   footprint_pad=step * step * (curv + 0.5 * ego.length * jerk) / 8.0,
                   reach=0.5 * math.hypot(ego.length, ego.width))


def knots(length: float, station_step: float) -> FloatArray:
    """The QP's knots [m] on a road of ``length`` [m] with network stations ``station_step``
    [m] apart: spacing ``max(station_step, min(4 m, length / 256))``, as
    ``linspace(0, length, ceil(length / spacing) + 1)``: the network's stations up to 256 of
    them, coarser on longer roads (so the QP stays small: ADMM needs ~35 iterations on 257
    knots from a cold start, ~250-350 on 1,001), never coarser than 4 m.

    Parameters
    ----------
    length
        Length of the road [m].
    station_step
        Spacing of the network's stations [m].
    """
    spacing = max(station_step, min(MAX_KNOT_SPACING, length / MAX_KNOTS))
    result: FloatArray = np.linspace(0.0, length, math.ceil(length / spacing) + 1)
    return result


class PiecewiseJerkQP:
    """An OSQP solver for one station count and step; bounds and cost updated per solve.

    Rows: ``l``, ``l'``, ``l''``, the ``l''`` steps, ``l'`` continuity, ``l`` continuity,
    ``l - (L/2) l'``, ``l + (L/2) l'`` (``L = half_length * 2``).

    Parameters
    ----------
    n
        Number of stations (>= 3).
    step
        Station spacing [m].
    weights
        Cost weights.
    half_length
        Half the ego length [m] (the oriented-footprint rows).
    """

    def __init__(self, n: int, step: float, weights: QPWeights, half_length: float = 2.4
                 ) -> None:
        import osqp  # type: ignore[import-untyped,unused-ignore]

        self.n = n
        self.step = step
        self.weights = weights
        self._lock = threading.Lock()
        #: ADMM iterations of the last solve (for the benchmarks).
        self.iterations = 0
        d = step
        eye = sp.identity(n, format="csc")
        diff = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
        zero = sp.csc_matrix((n - 1, n))
        none = sp.csc_matrix((n, n))
        p_l = 2.0 * weights.offset * eye
        p_p = 2.0 * weights.slope * eye
        p_c = 2.0 * weights.curvature * eye + (2.0 * weights.jerk / d**2) * (diff.T @ diff)
        self._p = sp.block_diag([p_l, p_p, p_c], format="csc")
        avg = sp.diags([np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
        first = sp.diags([np.ones(n - 1)], [0], shape=(n - 1, n))
        second = sp.diags([np.ones(n - 1)], [1], shape=(n - 1, n))
        a = sp.vstack([
            sp.hstack([eye, none, none]),
            sp.hstack([none, eye, none]),
            sp.hstack([none, none, eye]),
            sp.hstack([zero, zero, diff]),
            sp.hstack([zero, diff, -0.5 * d * avg]),
            sp.hstack([diff, -d * first, -(d * d / 3.0) * first - (d * d / 6.0) * second]),
            sp.hstack([eye, -half_length * eye, none]),
            sp.hstack([eye, half_length * eye, none]),
        ], format="csc")
        self._a = a
        self.rows = a.shape[0]
        # variables scaled to like magnitudes (l [m], l' / 0.1, l'' / 0.01 1/m) and the
        # bound rows of l', l'' and the l'' steps to the scaled units: ADMM needs 5-10x
        # fewer iterations on the long integration chain than unscaled
        scale = np.r_[np.ones(n), np.full(n, SLOPE_SCALE), np.full(n, CURVATURE_SCALE)]
        self._col = scale
        self._row = np.r_[np.ones(n), np.full(n, 1.0 / SLOPE_SCALE),
                          np.full(2 * n - 1, 1.0 / CURVATURE_SCALE), np.ones(2 * (n - 1)),
                          np.ones(2 * n)]
        col, row = sp.diags(scale), sp.diags(self._row)
        self._solver: Any = osqp.OSQP()
        lo = np.full(self.rows, -np.inf)
        hi = np.full(self.rows, np.inf)
        self._solver.setup((col @ self._p @ col).tocsc(), np.zeros(3 * n),
                           (row @ a @ col).tocsc(), lo, hi, warm_starting=True,
                           polishing=False, eps_abs=EPS, eps_rel=EPS, max_iter=20000,
                           check_termination=5, rho=RHO, verbose=False)

    def forget(self) -> None:
        """Drop the warm start: the next solve starts from zero (a first plan's cost)."""
        with self._lock:
            self._solver.warm_start(x=np.zeros(3 * self.n), y=np.zeros(self.rows))

    def solve(self, q: FloatArray, lo: FloatArray, hi: FloatArray, *, accurate: bool = False
              ) -> tuple[str, FloatArray]:
        """Solve with linear cost ``q`` and bounds ``lo <= A z <= hi``; returns OSQP's status
        and ``z = [l, l', l'']`` (``accurate``: to :data:`EPS_ACCURATE`).

        Parameters
        ----------
        q
            Linear cost.
        lo
            Lower bounds of ``A z``.
        hi
            Upper bounds of ``A z``.
        accurate
            Solve to the tighter tolerance :data:`EPS_ACCURATE`.
        """
        if not bool(np.all(lo <= hi)):
            raise ValueError("lower bounds above upper bounds")
        with self._lock:
            if self._solver.update(q=q * self._col, l=lo * self._row,
                                   u=hi * self._row) not in (0, None):
                raise ValueError("OSQP rejected the bounds")
            if accurate:
                self._solver.update_settings(eps_abs=EPS_ACCURATE, eps_rel=EPS_ACCURATE)
            try:
                result = self._solver.solve(raise_error=False)
            finally:
                if accurate:
                    self._solver.update_settings(eps_abs=EPS, eps_rel=EPS)
            status = str(result.info.status)
            self.iterations = int(result.info.iter)
            z = (np.array(result.x, dtype=np.float64) * self._col if result.x is not None
                 else np.zeros(0))
        return status, z


@functools.lru_cache(maxsize=8)
def qp_solver(n: int, step: float, weights: QPWeights, half_length: float = 2.4
              ) -> PiecewiseJerkQP:
    """The cached :class:`PiecewiseJerkQP` of one shape (set up once; thread-safe solves)."""
    return PiecewiseJerkQP(n, step, weights, half_length)


def near_stations(x: FloatArray, o: Obstacle, ego: Ego, model: QPModel) -> NDArray[np.bool_]:
    """Stations ``x`` [m] constrained by obstacle ``o``: those where the obstacle (inflated by
    the margin) overlaps the rotated footprint's longitudinal reach anywhere between the
    station's neighbours (moving obstacles where they are when the ego passes).

    Parameters
    ----------
    x
        Stations [m].
    o
        The obstacle.
    ego
        The ego vehicle (footprint, speed, margin).
    model
        The QP model (footprint reach and pads).
    """
    rate = 1.0 - o.vx / ego.speed
    half = 0.5 * o.length + ego.margin + model.reach + COLLISION_TOL
    if abs(rate) < 1e-12:
        return np.full(x.size, abs(o.x) <= half)
    a, b = sorted(((o.x - half) / rate, (o.x + half) / rate))
    result: NDArray[np.bool_] = (a <= np.r_[x[1:], x[-1]]) & (b >= np.r_[x[0], x[:-1]])
    return result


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
    x: FloatArray,
    road: Road,
    obstacles: Sequence[Obstacle],
    ego: Ego,
    model: QPModel,
    sides: Sequence[int],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The model's bounds at the stations ``x`` [m] (no solver tolerance pad).

    Returns ``lo, hi`` of the centre ``l`` (the road, less ``W/2`` and the bulge between
    stations) and ``c_lo, c_hi`` of both ``l -+ (L/2) l'`` (each obstacle on its side,
    ``sides[i]``: +1 left, -1 right, inflated by ``W/2``, the margin and the footprint pad, at
    its :func:`near_stations`; infinite where unconstrained).

    Parameters
    ----------
    x
        Stations [m].
    road
        The road.
    obstacles
        The obstacles.
    ego
        The ego vehicle (footprint, speed, margin).
    model
        The QP model (footprint reach and pads).
    sides
        Side on which the path passes each obstacle: +1 left, -1 right.
    """
    half_w = 0.5 * ego.width
    lo = np.full(x.size, half_w + model.edge_pad)
    hi = np.full(x.size, road.width - half_w - model.edge_pad)
    c_lo = np.full(x.size, -np.inf)
    c_hi = np.full(x.size, np.inf)
    for o, side in zip(obstacles, sides, strict=True):
        near = near_stations(x, o, ego, model)
        if not near.any():
            continue
        reach = 0.5 * o.width + ego.margin + half_w + model.footprint_pad + COLLISION_TOL
        if side > 0:
            c_lo[near] = np.maximum(c_lo[near], o.y + reach)
        else:
            c_hi[near] = np.minimum(c_hi[near], o.y - reach)
    return lo, hi, c_lo, c_hi


def _reference(raw: Plan, road: Road, x: FloatArray) -> FloatArray:
    """Lane centre of the lane the network's path is in at each knot ``x`` [m]."""
    centres = np.array([road.lane_center(i) for i in range(road.lanes)])
    result: FloatArray = centres[road.lane_of(np.interp(x, raw.x, raw.y))]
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
    n: int, box: tuple[FloatArray, FloatArray, FloatArray, FloatArray], start_y: float,
    end: tuple[float, float], model: QPModel, direction: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """OSQP's ``l, u`` (every row) for the padded corridor ``box`` (see :func:`corridor`)."""
    lo_l, hi_l, c_lo, c_hi = box
    lo_p = np.where(direction > 0, 0.0, -model.slope)
    hi_p = np.where(direction < 0, 0.0, model.slope)
    jerk_step = model.jerk * model.step
    lo = np.concatenate((lo_l, lo_p, np.full(n, -model.curvature),
                         np.full(n - 1, -jerk_step), np.zeros(2 * (n - 1)), c_lo, c_lo))
    hi = np.concatenate((hi_l, hi_p, np.full(n, model.curvature),
                         np.full(n - 1, jerk_step), np.zeros(2 * (n - 1)), c_hi, c_hi))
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

    The network's homotopy is tried first (monotone manoeuvres, then not); if it has no
    path, every side assignment of the obstacles that constrain a station (fewest changes
    first; all of them when at most :data:`MAX_FLIPPED` do) before a :class:`NoPathError`.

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
        A ``"qp"`` path: C2, within the curvature and jerk bounds, its oriented footprint
        clear of the obstacles by the margin.

    Raises
    ------
    NoPathError
        If no homotopy has a path (naming the constraint that closes the network's) or the
        QP fails to converge.
    """
    x = knots(road.length, config.station_step)
    step = float(x[1] - x[0])
    model = qp_model(bounds, ego, step)
    solver = qp_solver(x.size, step, weights or QPWeights(), 0.5 * ego.length)
    ref = _reference(raw, road, x)
    base = [side for _, side in _sides(raw, obstacles, ego)]
    problem = _Problem(solver, x, road, obstacles, config, ego, model, bounds,
                       float(raw.y[0]), sample_step)
    try:
        return problem.optimize(base, ref, _directions(ref), diagnose=True)
    except NoPathError as first:
        if first.key == "planner.smoothing":  # did not converge: never silent
            raise
        # the network's homotopy has no drivable path: try its sides without the monotone
        # rows, then the other sides of the obstacles that constrain a station (fewest
        # changes first), pulled to the target lane
        centre = np.full(x.size, road.lane_center(config.target_lane))
        free = np.zeros(x.size)
        flips = [i for i, o in enumerate(obstacles)
                 if near_stations(x, o, ego, model).any()][:MAX_FLIPPED]
        for count in range(len(flips) + 1):  # 0: the network's sides, not monotone
            for chosen in itertools.combinations(flips, count):
                sides = [-v if i in chosen else v for i, v in enumerate(base)]
                try:
                    return problem.optimize(sides, centre, free, diagnose=False)
                except NoPathError as err:
                    if err.key == "planner.smoothing":  # did not converge: never silent
                        raise
                    continue
        raise first from None


@dataclass(frozen=True)
class _Problem:
    """One planning problem's QP data: :meth:`optimize` solves it in one homotopy."""

    solver: PiecewiseJerkQP
    x: FloatArray
    road: Road
    obstacles: Sequence[Obstacle]
    config: PlannerConfig
    ego: Ego
    model: QPModel
    bounds: DriveBounds
    start_y: float
    sample_step: float

    def optimize(self, sides: Sequence[int], ref: FloatArray, direction: FloatArray, *,
                 diagnose: bool) -> Path:
        """The QP's path with the obstacles on ``sides`` (``diagnose``: name the binding
        constraint if it is infeasible, with extra solves)."""
        x, n, model = self.x, self.x.size, self.model
        q = np.concatenate((-2.0 * self.solver.weights.offset * ref, np.zeros(2 * n)))
        centre = self.road.lane_center(self.config.target_lane)
        band = 0.5 * (self.road.lane_width - self.ego.width)
        end = (centre - band + TOLERANCE_PAD, centre + band - TOLERANCE_PAD)
        exact = corridor(x, self.road, self.obstacles, self.ego, model, sides)
        lo_l, hi_l, c_lo, c_hi = exact
        lo_c, hi_c = _no_overshoot(lo_l + TOLERANCE_PAD, hi_l - TOLERANCE_PAD, ref, direction)
        box = (lo_c, hi_c, c_lo + TOLERANCE_PAD, c_hi - TOLERANCE_PAD)
        # the start is given (the road rows do not apply to it; the obstacle rows do)
        box[0][0], box[1][0] = min(box[0][0], self.start_y), max(box[1][0], self.start_y)
        closed = np.flatnonzero(np.maximum(box[0], box[2]) > np.minimum(box[1], box[3]))
        if closed.size:
            raise NoPathError(
                f"the corridor of the network's path closes at x={x[closed[0]]:.4g} m for "
                f"the oriented ego footprint with margin {self.ego.margin:g} m",
                key="obstacles")
        lo, hi = _bounds_vector(n, box, self.start_y, end, model, direction)
        if lo[n - 1] > hi[n - 1]:
            raise NoPathError(
                f"the target lane is not free at the road end x={x[-1]:.4g} m for the ego "
                f"footprint with margin {self.ego.margin:g} m", key="obstacles")
        if not bool(np.all(lo <= hi)):  # the start outside the corridor
            raise NoPathError(
                f"the start y={self.start_y:g} m is outside the corridor of the oriented "
                f"ego footprint with margin {self.ego.margin:g} m", key="obstacles")
        for accurate in (False, True):
            status, z = (self.solver.solve(q, lo, hi, accurate=True) if accurate
                         else self.solver.solve(q, lo, hi))
            if status not in ("solved", "solved inaccurate"):  # the checks below decide
                if diagnose or "infeasible" not in status:
                    raise _infeasible(self.solver, q, lo, hi, status, x, n, self.bounds)
                raise NoPathError(f"the QP is {status}", key="obstacles")
            spline = _integrate(x, z, self.start_y)
            path = _path(spline, self.sample_step)
            if self._meets_model(spline, path, exact, end):
                return path
        raise NoPathError("the path optimizer's solution breaks its bounds even to OSQP "
                          f"tolerance {EPS_ACCURATE:g}", key="planner.smoothing")

    def _meets_model(self, spline: FloatArray, path: Path,
                     exact: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                     end: tuple[float, float]) -> bool:
        """The exact checks of the integrated spline: curvature and its rate (at the
        drivability check's points), the corridor rows at the knots, the end band."""
        _, dy, d2y, d3y = path.check_derivatives()
        _, rate = curvature_and_rate(dy, d2y, d3y)
        if float(np.max(np.abs(rate))) > self.bounds.max_curvature_rate * (1.0 + 1e-6):
            return False
        # |kappa| <= |l''|, linear between knots: at the knots
        if float(np.max(np.abs(spline[:, 3]))) > self.bounds.max_curvature * (1.0 + 1e-9):
            return False
        # the model's pads for the bulge between knots, recomputed for the solution's own
        # peak |l''| and |l'''|
        lo_l, hi_l, c_lo, c_hi = exact
        h = 0.5 * self.ego.length
        d = self.model.step
        peak2 = float(np.max(np.abs(spline[:, 3])))
        peak3 = float(np.max(np.abs(np.diff(spline[:, 3])))) / d
        edge = d * d * peak2 / 8.0 - self.model.edge_pad
        foot = d * d * (peak2 + h * peak3) / 8.0 - self.model.footprint_pad
        l_, p = spline[:, 1], spline[:, 2]
        tol = 1e-9
        road = (l_[1:] >= lo_l[1:] + edge - tol) & (l_[1:] <= hi_l[1:] - edge + tol)  # start: given
        inside = ((l_ - h * np.abs(p) >= c_lo + foot - tol)
                  & (l_ + h * np.abs(p) <= c_hi - foot + tol))
        band = end[0] - TOLERANCE_PAD - tol <= spline[-1, 1] <= end[1] + TOLERANCE_PAD + tol
        return bool(inside.all()) and bool(road.all()) and band


def _infeasible(
    solver: PiecewiseJerkQP, q: FloatArray, lo: FloatArray, hi: FloatArray, status: str,
    x: FloatArray, n: int, bounds: DriveBounds,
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
