"""Route of lanelets from the initial state to the goal, and the road built along it.

The route is a shortest path (Dijkstra, by length) over successor links and same-direction
adjacency. The *spine* is the chain of lanelets, linked by successors, that ends in the goal
lanelet and runs parallel to the route; the reference path is the spine's centre line,
smoothed (a cubic smoothing spline, about 5 cm rms) and resampled every ``REF_STEP`` m; or,
for the minimum-time speed profile, the *in-lane minimum-curvature line*
(:func:`min_curvature_line`): the smoothed centre line shifted along its normals by
``a(s)``, the shifts minimising the squared second differences of the points (the squared
curvature) within the spine lanelet's bounds less the ego's half width and margin.
The lanes beside the spine are its same-direction neighbours; lane widths come from the
lanelet bounds. A lane that does not exist along a stretch (a lane that ends or begins) is
closed there by a blocking box, so the planner sees one multi-lane road of constant width.
CommonRoad's route planner would need commonroad-clcs, which pins ``osqp~=0.6.5``
(docs/commonroad.md).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.path import Path as MplPath
from numpy.typing import NDArray
from scipy.interpolate import splev, splprep
from scipy.sparse import diags, identity

from ohmdrive.errors import NoPathError
from ohmdrive.interop.commonroad.frame import Frame
from ohmdrive.interop.commonroad.reader import Lanelet, Task
from ohmdrive.planning.road import Road

FloatArray = NDArray[np.float64]
REF_STEP = 0.5  # m, vertex spacing of the reference path
LANE_CHANGE_COST = 10.0  # m, cost of one lateral step in the route search
EXTEND = 60.0  # m of road beyond the goal (or beyond the distance of a time-only goal)
#: Weight of the squared shift against the squared second differences of the
#: minimum-curvature line [relative, per h^2]: keeps the line on the centre where the
#: curvature does not care (straights)
SHIFT_WEIGHT = 1e-6
PIN_FUNNEL = 0.01  # 1/m, the funnel d_start +- PIN_FUNNEL (s - s_start)^2 of the line
CENTRE_LINE = "centre line"
MIN_CURVATURE = "in-lane minimum-curvature line"
MIN_CURVATURE_ACROSS = "minimum-curvature line across the oncoming lane"


@dataclass(frozen=True, eq=False)
class Corridor:
    """The road along the route, in the frame of the reference path.

    Attributes
    ----------
    frame : Frame
        Curvilinear frame along the smoothed spine centre line.
    route : tuple of int
        Lanelets of the route, start to goal.
    spine : tuple of int
        Lanelets of the reference path.
    lanes : int
        Lanes of the road (same-direction lanes beside the spine, and the spine).
    spine_lane : int
        Index of the spine's lane (0 = rightmost).
    lane_width : float
        The planner's lane width [m]: the median of the route's lanelet widths (each the
        median distance between its bounds). Where the real road is narrower, the planner
        gets edge boxes (``edge_right``, ``edge_left``).
    lane_offsets : tuple of float
        Measured median offset [m] of each lane's centre line from the reference.
    closed : tuple of (int, float, float)
        ``(lane, s_from, s_to)`` stretches where a lane does not exist.
    goal_lane : int or None
        Lane of the goal lanelet (None for a goal in time only).
    oncoming : tuple of int
        Opposite-direction lanelets made part of the road (to overtake through them).
    edge_s : ndarray
        Stations [m] (1 m apart, from 0) of ``edge_right`` and ``edge_left``.
    edge_right, edge_left : ndarray
        The real road edges [m] in planner coordinates ``y`` (``y_of_d`` of the outer
        bounds of the outermost lanes' lanelets; the outermost where lanelets overlap;
        NaN where that lane is absent).
    width_range : tuple of float
        Narrowest and widest width of the spine lane along the reference [m] (its bounds'
        ``d`` at each vertex).
    reference : str
        What the reference path is: ``"centre line"`` (the spine's, smoothed) or
        ``"in-lane minimum-curvature line"``.
    reference_shift : float
        Largest distance of the reference from the spine's smoothed centre line [m].
    """

    frame: Frame
    route: tuple[int, ...]
    spine: tuple[int, ...]
    lanes: int
    spine_lane: int
    lane_width: float
    lane_offsets: tuple[float, ...]
    closed: tuple[tuple[int, float, float], ...]
    goal_lane: int | None
    oncoming: tuple[int, ...] = ()
    edge_s: FloatArray = dataclasses.field(default_factory=lambda: np.zeros(0))
    edge_right: FloatArray = dataclasses.field(default_factory=lambda: np.zeros(0))
    edge_left: FloatArray = dataclasses.field(default_factory=lambda: np.zeros(0))
    width_range: tuple[float, float] = (math.nan, math.nan)
    reference: str = CENTRE_LINE
    reference_shift: float = 0.0

    def y_of_d(self, d: FloatArray | float) -> FloatArray:
        """Planner lateral position (from the right road edge) of frame offset ``d`` [m].

        Parameters
        ----------
        d
            Frame offset [m].
        """
        return np.asarray(d, dtype=np.float64) + (self.spine_lane + 0.5) * self.lane_width

    def lane_centres(self) -> tuple[float, ...]:
        """Planner lateral positions [m] of the lanes' centre lines, lane 0 first.

        The spine's lane is centred on the reference path; every other lane on the
        measured median offset of its lanelets' centre lines (``lane_offsets``), which on a
        real map need not be one ``lane_width`` from its neighbour (a lane without a
        measured offset: one width from the spine's per lane). The planner's road is
        ``lanes * lane_width`` wide, so a centre is kept within a quarter width of its
        lane's middle there (``(lane + 0.5) * lane_width``): the centres increase and lie on
        the planner's road, and a lane much wider than ``lane_width`` (whose part beyond
        the planner's road is not used) gets the centre of what is left of it.
        """
        out = []
        w = self.lane_width
        for lane, d in enumerate(self.lane_offsets):
            if lane == self.spine_lane or not math.isfinite(d):
                d = (lane - self.spine_lane) * w
            middle = (lane + 0.5) * w
            out.append(min(max(float(self.y_of_d(d)), middle - 0.25 * w), middle + 0.25 * w))
        return tuple(out)

    def planner_road(self, length: float) -> Road:
        """The planner's :class:`~ohmdrive.planning.road.Road` over ``length`` [m] of the
        corridor: its lanes, ``lane_width`` and measured :meth:`lane_centres`.

        Parameters
        ----------
        length
            Length of the planned stretch [m].
        """
        return Road(lanes=self.lanes, lane_width=self.lane_width, length=length,
                    centres=self.lane_centres())

    def d_of_y(self, y: FloatArray | float) -> FloatArray:
        """Frame offset ``d`` [m] of planner lateral position ``y``.

        Parameters
        ----------
        y
            Planner lateral position [m] (from the right road edge).
        """
        return np.asarray(y, dtype=np.float64) - (self.spine_lane + 0.5) * self.lane_width


def _polygon(ll: Lanelet) -> MplPath:
    return MplPath(np.concatenate([ll.left, ll.right[::-1]]))


def _heading_at(ll: Lanelet, x: float, y: float) -> float:
    c = ll.center
    k = int(np.argmin(np.hypot(c[:, 0] - x, c[:, 1] - y)))
    k = min(k, c.shape[0] - 2)
    return math.atan2(c[k + 1, 1] - c[k, 1], c[k + 1, 0] - c[k, 0])


def _angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def lanelets_at(task: Task, x: float, y: float, psi: float | None = None) -> list[int]:
    """Lanelets whose polygon contains ``(x, y)``, best heading match first (within 60 deg).

    Parameters
    ----------
    task
        The CommonRoad task (scenario and planning problem).
    x
        Global x [m].
    y
        Global y [m].
    psi
        Heading [rad] to match (None: no heading check).
    """
    hits = []
    for ll in task.lanelets.values():
        if _polygon(ll).contains_point((x, y), radius=1e-6):
            err = 0.0 if psi is None else abs(_angle(_heading_at(ll, x, y) - psi))
            if err < math.radians(60.0):
                hits.append((err, ll.id))
    return [i for _, i in sorted(hits)]


def _length(ll: Lanelet) -> float:
    return float(np.sum(np.hypot(*np.diff(ll.center, axis=0).T)))


def _neighbours(task: Task, lid: int) -> list[tuple[int, float]]:
    ll = task.lanelets[lid]
    out = [(n, _length(ll)) for n in ll.successors if n in task.lanelets]
    for adj, same in ((ll.adj_left, ll.adj_left_same), (ll.adj_right, ll.adj_right_same)):
        if adj is not None and same and adj in task.lanelets:
            out.append((adj, LANE_CHANGE_COST))
    return out


def search(task: Task, start: list[int], goals: set[int]) -> list[int] | None:
    """Shortest lanelet route from any of ``start`` to any of ``goals`` (Dijkstra).

    Parameters
    ----------
    task
        The CommonRoad task (scenario and planning problem).
    start
        Lanelets the route may start on.
    goals
        Lanelets the route may end on.
    """
    dist = {s: 0.0 for s in start}
    prev: dict[int, int] = {}
    heap = [(0.0, s) for s in start]
    while heap:
        d, u = heapq.heappop(heap)
        if u in goals:
            route = [u]
            while route[-1] in prev:
                route.append(prev[route[-1]])
            return route[::-1]
        if d > dist.get(u, math.inf):
            continue
        for v, w in _neighbours(task, u):
            if d + w < dist.get(v, math.inf):
                dist[v], prev[v] = d + w, u
                heapq.heappush(heap, (d + w, v))
    return None


def _lateral_group(task: Task, lid: int, oncoming: bool = False) -> list[int]:
    """Same-direction lanes from the rightmost to the leftmost, through ``lid``; with
    ``oncoming``, also the opposite-direction lane left of the leftmost."""
    right: list[int] = []
    ll = task.lanelets[lid]
    while ll.adj_right is not None and ll.adj_right_same and ll.adj_right in task.lanelets \
            and ll.adj_right not in right:
        right.append(ll.adj_right)
        ll = task.lanelets[ll.adj_right]
    left: list[int] = []
    ll = task.lanelets[lid]
    while ll.adj_left is not None and ll.adj_left_same and ll.adj_left in task.lanelets \
            and ll.adj_left not in left:
        left.append(ll.adj_left)
        ll = task.lanelets[ll.adj_left]
    if oncoming and ll.adj_left is not None and not ll.adj_left_same \
            and ll.adj_left in task.lanelets:
        left.append(ll.adj_left)
    return [*right[::-1], lid, *left]


def _straightest(task: Task, ll: Lanelet, options: tuple[int, ...], forward: bool) -> int:
    """The successor (or predecessor) that continues ``ll``'s heading best."""
    c = ll.center
    h = math.atan2(*(c[-1] - c[-2])[::-1]) if forward else math.atan2(*(c[1] - c[0])[::-1])

    def turn(n: int) -> float:
        cc = task.lanelets[n].center
        hn = math.atan2(*(cc[1] - cc[0])[::-1]) if forward else math.atan2(
            *(cc[-1] - cc[-2])[::-1])
        return abs(_angle(hn - h))

    return min(options, key=turn)


def _spine(task: Task, route: list[int]) -> list[int]:
    """Chain of successor-linked lanelets through the route's last lanelet, parallel to the
    route, extended back until it reaches beside the start."""
    spine = [route[-1]]
    group_of = {lid: set(_lateral_group(task, lid)) for lid in route}
    k = len(route) - 1
    while k > 0:
        k -= 1
        first = task.lanelets[spine[0]]
        if route[k] in first.predecessors:
            spine.insert(0, route[k])
            continue
        if route[k] in group_of[spine[0]]:
            continue  # a lateral step: the spine stays in its lane
        preds = [p for p in first.predecessors if p in task.lanelets]
        parallel = [p for p in preds if route[k] in set(_lateral_group(task, p))]
        if not parallel:
            break
        spine.insert(0, parallel[0])
    return spine


def _extend(task: Task, spine: list[int], ahead: float) -> None:
    total = 0.0
    while total < ahead:
        ll = task.lanelets[spine[-1]]
        succ = [n for n in ll.successors if n in task.lanelets and n not in spine]
        if not succ:
            return
        nxt = _straightest(task, ll, tuple(succ), forward=True)
        spine.append(nxt)
        total += _length(task.lanelets[nxt])


def _smooth_centre(task: Task, spine: list[int]) -> Frame:
    pts = [task.lanelets[spine[0]].center]
    pts += [task.lanelets[lid].center[1:] for lid in spine[1:]]
    xy = np.concatenate(pts)
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-6])
    xy = xy[keep]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    grid = np.linspace(0.0, s[-1], max(4, math.ceil(s[-1] / 1.0) + 1))
    gx, gy = np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])
    tck, _ = splprep([gx, gy], u=grid, s=grid.size * 0.05**2, k=3)
    fine = np.linspace(0.0, s[-1], max(3, math.ceil(s[-1] / REF_STEP) + 1))
    fx, fy = splev(fine, tck)
    return Frame.from_points(np.asarray(fx), np.asarray(fy))


def _densify(poly: FloatArray, step: float) -> FloatArray:
    """The polyline with vertices at most ``step`` [m] apart."""
    seg = np.hypot(*np.diff(poly, axis=0).T)
    out = [poly[:1]]
    for a, b, length in zip(poly[:-1], poly[1:], seg, strict=True):
        n = max(1, math.ceil(length / step))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


def spine_bounds(task: Task, frame: Frame, spine: tuple[int, ...] | list[int]
                 ) -> tuple[FloatArray, FloatArray]:
    """Offsets ``d`` [m] of the spine lanelets' right and left bounds at the frame's vertices.

    Parameters
    ----------
    task
        The CommonRoad task.
    frame
        The frame to measure in.
    spine
        The lanelets whose bounds to take.
    """
    out = []
    for side in ("right", "left"):
        pts = np.concatenate([_densify(getattr(task.lanelets[lid], side), REF_STEP)
                              for lid in spine])
        s, d = frame.to_frenet(pts[:, 0], pts[:, 1])
        order = np.argsort(s)
        out.append(np.interp(frame.s, s[order], d[order]).astype(np.float64))
    return out[0], out[1]


def min_curvature_line(frame: Frame, lo: FloatArray, hi: FloatArray, passes: int = 3
                       ) -> tuple[Frame, FloatArray]:
    """The minimum-curvature line within ``lo <= a <= hi`` of ``frame`` (at its vertices).

    The points ``Q_i = P_i + a_i n_i`` (``P_i``, ``n_i``: the frame's vertices and unit
    normals) minimise ``sum w_i |Q_{i-1} - 2 Q_i + Q_{i+1}|^2 + SHIFT_WEIGHT h^2 sum a_i^2``
    (``h``: the vertex spacing), a bounded linear least-squares problem. The second
    difference is ``l_i^2`` times the curvature vector of the points (``l_i``: the line's
    own spacing there), so with ``w_i = (h / l_i)^3`` the sum is ``h^3`` times the discrete
    integral of the squared curvature, ``sum kappa_i^2 l_i``: the line that cuts the bends
    within the bounds. The first pass takes ``w = 1`` (``l = h``); each further pass takes
    the spacing of the line before. Without the weights the points bunch up on the inside
    of a bend (``l_i = h (1 - kappa a_i)``), where the sum undercounts the curvature. The
    weights of a pass are frozen at the line before (a fixed-point iteration, not the
    minimum of the integral), so a pass is kept only if it lowers the integral of the
    squared curvature of the line's own points (:func:`bending_energy`); the first pass
    always counts. Each pass is solved exactly by :func:`_bounded_least_squares` (the
    normal equations are banded: a sparse solve per active-set step).

    Parameters
    ----------
    frame
        The centre line (vertices about evenly spaced).
    lo, hi
        Bounds of the shift ``a`` [m] at the vertices (``lo <= hi``; equal to pin it).
    passes
        Number of passes (1: the unweighted problem).

    Returns
    -------
    tuple of (Frame, ndarray)
        The line and the shifts ``a`` [m].
    """
    n = frame.s.size
    if n < 3:
        return frame, np.zeros(n)
    h = float(np.median(np.diff(frame.s)))
    d2 = diags([np.ones(n - 2), -2.0 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2],
               shape=(n - 2, n))
    mid = 0.5 * (lo + hi)
    lo_b, hi_b = np.minimum(lo, mid), np.maximum(hi, mid)
    weight = np.ones(n - 2)
    best, best_energy = np.zeros(n), math.inf
    for _ in range(max(1, passes)):
        wd2 = diags(np.sqrt(weight)) @ d2
        ax, ay = wd2 @ diags(frame.nx), wd2 @ diags(frame.ny)
        hess = (ax.T @ ax + ay.T @ ay + SHIFT_WEIGHT * h**2 * identity(n)).tocsc()
        grad0 = ax.T @ (wd2 @ frame.x) + ay.T @ (wd2 @ frame.y)
        shift = _bounded_least_squares(hess, np.asarray(grad0, dtype=np.float64), lo_b, hi_b)
        qx, qy = frame.x + shift * frame.nx, frame.y + shift * frame.ny
        energy = bending_energy(qx, qy)
        if energy >= best_energy:
            break
        best, best_energy = shift, energy
        seg = np.hypot(np.diff(qx), np.diff(qy))
        weight = (h / np.maximum(0.5 * (seg[:-1] + seg[1:]), 1e-3 * h)) ** 3
    line = Frame.from_points(frame.x + best * frame.nx, frame.y + best * frame.ny)
    return line, best


def bending_energy(x: FloatArray, y: FloatArray) -> float:
    """``integral kappa^2 ds`` of a polyline [1/m]: each interior vertex's curvature from the
    circle through it and its neighbours (Menger curvature ``4 area / (a b c)``), over the
    mean of its two segments.

    Parameters
    ----------
    x, y
        The vertices [m] (at least 3; distinct neighbours).
    """
    ax, ay, bx, by = x[1:-1] - x[:-2], y[1:-1] - y[:-2], x[2:] - x[1:-1], y[2:] - y[1:-1]
    a, b = np.hypot(ax, ay), np.hypot(bx, by)
    c = np.hypot(x[2:] - x[:-2], y[2:] - y[:-2])
    kappa = 2.0 * np.abs(ax * by - ay * bx) / np.maximum(a * b * c, 1e-300)
    return float(np.sum(kappa**2 * 0.5 * (a + b)))


def _bounded_least_squares(hess: Any, grad0: FloatArray, lo: FloatArray, hi: FloatArray,
                           iterations: int = 5000) -> FloatArray:
    """``argmin 1/2 a^T H a + g^T a`` over ``lo <= a <= hi`` (``H`` sparse positive
    definite): the primal active-set method (Nocedal and Wright, Numerical Optimization,
    2nd ed., Algorithm 16.3). From a feasible point, step towards the minimum over the
    free variables (the others held at their bounds), stopping at the first bound in the
    way, which joins the active set; at a free minimum, release the bound whose multiplier
    has the wrong sign by the most, or stop (the KKT conditions hold)."""
    from scipy.sparse.linalg import spsolve

    n = grad0.size
    a = np.clip(np.zeros(n), lo, hi)
    free = lo < hi
    scale = max(1.0, float(np.abs(grad0).max()))
    for _ in range(iterations):
        idx = np.flatnonzero(free)
        fixed = ~free
        if idx.size:
            rhs = -(grad0[idx] + hess[idx][:, fixed] @ a[fixed])
            target = np.atleast_1d(spsolve(hess[idx][:, idx].tocsc(), rhs))
            step = target - a[idx]
            with np.errstate(divide="ignore", invalid="ignore"):
                room = np.where(step > 0.0, (hi[idx] - a[idx]) / step,
                                np.where(step < 0.0, (lo[idx] - a[idx]) / step, np.inf))
            k = int(np.argmin(room))
            if room[k] < 1.0:  # a bound in the way: stop there, it becomes active
                a[idx] += max(room[k], 0.0) * step
                a[idx[k]] = hi[idx[k]] if step[k] > 0.0 else lo[idx[k]]
                free[idx[k]] = False
                continue
            a[idx] = target
        g = hess @ a + grad0  # the multipliers of the active bounds
        movable = fixed & (lo < hi)
        wrong = np.where(movable & (a <= lo), -g, 0.0) + np.where(movable & (a >= hi), g, 0.0)
        j = int(np.argmax(wrong))
        if wrong[j] <= 1e-12 * scale:
            break
        free[j] = True
    return a


def _width(ll: Lanelet) -> float:
    n = min(ll.left.shape[0], ll.right.shape[0])
    if ll.left.shape[0] == ll.right.shape[0]:
        return float(np.median(np.hypot(*(ll.left[:n] - ll.right[:n]).T)))
    return float(np.median([np.min(np.hypot(*(ll.right - p).T)) for p in ll.left]))


def build_corridor(task: Task, distance_hint: float, goal_lanelets: set[int] | None,
                   oncoming: bool = False, inset: float | None = None) -> Corridor:
    """Route, reference path and lane layout from the start to the goal.

    Parameters
    ----------
    task
        The scenario.
    distance_hint
        For a goal without lanelets (time only): the distance to cover [m].
    goal_lanelets
        Lanelets of the goal position (None: a goal in time only).
    oncoming
        Add the opposite-direction lane beside the leftmost lane to the road (to overtake
        through it); the route itself uses same-direction links only.
    inset
        None: the reference is the smoothed centre line. Otherwise the minimum-curvature
        line, kept this far [m] inside the spine lanelet's bounds (the ego's half width
        and margin) and through the initial state (pinned from the frame's start to it,
        then within a parabolic funnel ``PIN_FUNNEL``). With ``oncoming`` and an oncoming
        lane beside the spine's, its left bound is the oncoming lane's far edge instead:
        the line may cut across the oncoming lane (``Corridor.reference`` says which).

    Raises
    ------
    NoPathError
        If the start is on no lanelet or no route reaches the goal.
    """
    st = task.start
    start = lanelets_at(task, st.x, st.y, st.psi)
    if not start:
        raise NoPathError(f"the initial state ({st.x:g}, {st.y:g}) lies on no lanelet "
                          "driven in its direction", key="planning_problem", file=task.source)
    if goal_lanelets:
        route = search(task, start, goal_lanelets)
        if route is None:
            raise NoPathError(f"no route of successor and same-direction lanelets leads from "
                              f"lanelet {start[0]} to the goal lanelet(s) "
                              f"{sorted(goal_lanelets)}", key="goal", file=task.source)
        ahead = EXTEND
    else:
        route = [start[0]]
        ahead = distance_hint + EXTEND
    spine = _spine(task, route)
    _extend(task, spine, ahead)
    frame = _smooth_centre(task, spine)
    corridor = _layout(task, frame, route, spine, goal_lanelets, oncoming)
    if inset is None:
        return corridor
    right, left = spine_bounds(task, frame, spine)
    across = oncoming and bool(corridor.oncoming) and corridor.spine_lane == corridor.lanes - 2
    if across:  # the oncoming lane's far edge, where it exists beside the spine
        far = corridor.d_of_y(np.interp(frame.s, corridor.edge_s, corridor.edge_left))
        left = np.where(np.isfinite(far), np.maximum(left, far), left)
    lo, hi = right + inset, left - inset
    s_start, d_start = frame.to_frenet(st.x, st.y)
    # pinned up to the start, then a parabolic funnel: the line leaves the ego's offset
    # with a curvature of at most about 2 PIN_FUNNEL (no kink right after the pin)
    past = np.maximum(frame.s - float(s_start), 0.0)
    lo = np.maximum(lo, float(d_start) - PIN_FUNNEL * past**2)
    hi = np.minimum(hi, float(d_start) + PIN_FUNNEL * past**2)
    line, shift = min_curvature_line(frame, lo, hi)
    return dataclasses.replace(_layout(task, line, route, spine, goal_lanelets, oncoming),
                               reference=MIN_CURVATURE_ACROSS if across else MIN_CURVATURE,
                               reference_shift=float(np.max(np.abs(shift))))


def _layout(task: Task, frame: Frame, route: list[int], spine: list[int],
            goal_lanelets: set[int] | None, oncoming: bool) -> Corridor:
    groups = [_lateral_group(task, lid, oncoming) for lid in spine]
    n_right = max(g.index(lid) for g, lid in zip(groups, spine, strict=True))
    n_left = max(len(g) - 1 - g.index(lid) for g, lid in zip(groups, spine, strict=True))
    lanes = n_right + 1 + n_left
    grid = np.arange(0.0, frame.length + 1e-9, 1.0)
    covered = np.zeros((lanes, grid.size), dtype=bool)
    offsets: list[list[float]] = [[] for _ in range(lanes)]
    widths = []
    lane_of: dict[int, int] = {}
    right: list[FloatArray] = []  # (s, d) points of the right road edge, per lanelet
    left: list[FloatArray] = []
    for g, lid in zip(groups, spine, strict=True):
        base = n_right - g.index(lid)
        for j, member in enumerate(g):
            ll = task.lanelets[member]
            lane = base + j
            lane_of[member] = lane
            s, d = frame.to_frenet(ll.center[:, 0], ll.center[:, 1])
            covered[lane] |= (grid >= s.min() - 1.0) & (grid <= s.max() + 1.0)
            offsets[lane].extend(d.tolist())
            if member in route or member in spine:
                widths.append(_width(ll))
            if lane == 0:
                right.append(_bound_sd(frame, ll.right))
            if lane == lanes - 1:  # an oncoming lanelet's own right bound is our left
                same = j == 0 or _same_direction(task, g[j - 1], member)
                left.append(_bound_sd(frame, ll.left if same else ll.right))
    w = float(np.median(widths))
    shift = (n_right + 0.5) * w
    edge_right = _edge(grid, right, np.nanmin) + shift
    edge_left = _edge(grid, left, np.nanmax) + shift
    b_right, b_left = spine_bounds(task, frame, spine)
    closed = []
    for lane in range(lanes):
        gaps = ~covered[lane]
        edges = np.flatnonzero(np.diff(np.concatenate([[0], gaps.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            closed.append((lane, float(grid[a]) - 0.5, float(grid[b - 1]) + 0.5))
    goal_lane = None
    if goal_lanelets:
        lanes_of_goal = [lane_of[g] for g in goal_lanelets if g in lane_of]
        goal_lane = lanes_of_goal[0] if lanes_of_goal else n_right
    return Corridor(frame=frame, route=tuple(route), spine=tuple(spine), lanes=lanes,
                    spine_lane=n_right, lane_width=w,
                    lane_offsets=tuple(float(np.median(o)) if o else math.nan
                                       for o in offsets),
                    closed=tuple(closed), goal_lane=goal_lane,
                    oncoming=tuple(sorted({g[-1] for g in groups if oncoming and len(g) > 1
                                           and not _same_direction(task, g[-2], g[-1])})),
                    edge_s=grid, edge_right=edge_right, edge_left=edge_left,
                    width_range=(float(np.min(b_left - b_right)),
                                 float(np.max(b_left - b_right))))


def _bound_sd(frame: Frame, bound: FloatArray) -> FloatArray:
    """``(s, d)`` rows of a lanelet bound, densified to ``REF_STEP``, sorted by ``s``."""
    pts = _densify(bound, REF_STEP)
    s, d = frame.to_frenet(pts[:, 0], pts[:, 1])
    order = np.argsort(s)
    return np.stack([s[order], d[order]], axis=1)


def _edge(grid: FloatArray, bounds: list[FloatArray], pick: Any) -> FloatArray:
    """The edge ``d`` on ``grid`` from several lanelets' bounds: each interpolated over its
    own ``s`` extent, the outermost (``pick``) where they overlap, NaN where none is."""
    rows = np.full((max(len(bounds), 1), grid.size), np.nan)
    for i, sd in enumerate(bounds):
        inside = (grid >= sd[0, 0]) & (grid <= sd[-1, 0])
        rows[i, inside] = np.interp(grid[inside], sd[:, 0], sd[:, 1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns stay NaN
        out: FloatArray = pick(rows, axis=0)
    return out


def _same_direction(task: Task, a: int, b: int) -> bool:
    ll = task.lanelets[a]
    return not (ll.adj_left == b and not ll.adj_left_same)
