"""The diamond resistance network planner (the paper's reference [8]).

Lattice: stations ``x_k`` along the road, lateral offsets ``y_j`` across it, each node
``(k, j)`` joined forward to ``(k+1, j-1)``, ``(k+1, j)`` and ``(k+1, j+1)``. Each branch has
resistance ``R = length * exp(beta * U)`` with ``U`` a potential field of road edges, lane
lines, target-lane preference and obstacles; branches that touch an inflated obstacle are
open circuits (removed). The lattice is pruned to the nodes reachable from the start *and*
able to reach the goal (every node of the target lane at the last station). A unit current
is injected at the start, the goal nodes are grounded, the nodal equations are solved
(the odd stations eliminated exactly, then banded Cholesky on the even ones) and the path
follows the largest outgoing branch current from the start to the goal. See
``docs/planner.md``.
"""

from __future__ import annotations

import functools
import importlib
import math
from collections.abc import Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dpbsv as _pbsv

from ohmdrive.errors import BlockedRoadError, NoPathError, ScenarioError
from ohmdrive.planning._bits import ints_to_rows, rows_to_ints
from ohmdrive.planning.bounds import DriveBounds
from ohmdrive.planning.road import (
    Ego,
    InflatedBoxes,
    Obstacle,
    Road,
    checked_boxes,
    inflation,
    segments_hit_box_unchecked,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

Method = Literal["current", "min-resistance"]
Smoothing = Literal["paper", "g2", "qp"]
Potential = Literal["timed", "paper"]
#: The smoothing methods (``"qp"``: the piecewise-jerk path optimizer).
SMOOTHINGS: tuple[str, ...] = ("qp", "g2", "paper")
#: The potentials: ``"timed"`` (lateral-motion cost and a target-lane pull that waits for
#: the target lane to be free; default) and ``"paper"`` (the paper's field, Fig. 10).
POTENTIALS: tuple[str, ...] = ("timed", "paper")

#: Branch offsets ``j -> j + d`` of the three forward branches, in the last axis' order.
DIRECTIONS = (-1, 0, 1)
#: Obstacle potential is truncated beyond this many ``obstacle_scale`` from the box.
_OBSTACLE_CUTOFF = 8.0


@dataclass(frozen=True)
class PlannerConfig:
    """Options of the resistance-network planner.

    Parameters
    ----------
    start_y
        Lateral position of the ego centre at ``x = 0`` [m]; snapped to the nearest lattice
        offset.
    target_lane
        Lane index the plan must end in (0 = rightmost).
    station_step
        Longitudinal spacing of the stations [m]; the effective step is
        ``length / ceil(length / station_step)`` so that the last station is the road's end.
    lateral_step
        Lateral spacing of the offsets [m]; offsets are the multiples of it that keep the ego
        on the road (``lane_width / 2`` a multiple of it keeps lane centres on the lattice).
    method
        ``"current"`` (the paper's largest-branch-current walk) or ``"min-resistance"``
        (shortest path by resistance on the same network).
    smoothing
        ``"qp"`` (piecewise-jerk path optimizer inside the network's corridor; default),
        ``"g2"`` (quintic blends) or ``"paper"`` (eq. 7, corrected).
    potential
        ``"timed"`` (default): lateral motion costs ``lateral_weight`` and the target-lane
        pull is switched to the start lane at the stations from which the target lane is
        occupied (where the ego will be, moving obstacles included) within one lane-change
        length; ``"paper"``: the paper's field (a target pull everywhere, no lateral cost).
    lateral_weight
        Lateral-motion potential ``lateral_weight * |dy/dx|`` added to a diagonal branch's
        ``U`` [-] (``"timed"`` only).
    max_lateral_accel
        Lateral acceleration bound [m/s^2] at the ego speed (curvature ``a / v^2``).
    max_lateral_jerk
        Lateral jerk bound [m/s^3] (curvature rate ``j / v^3``).
    allow_over_limit
        Return the best path even if it breaks a bound (flagged) instead of raising
        :class:`ohmdrive.errors.NoPathError`.
    beta
        Exponent of the resistance law ``R = length * exp(beta * U)`` [-].
    edge_weight, edge_scale
        Road-edge potential ``edge_weight * exp(-d / edge_scale)``; ``d`` [m] is the distance
        of the ego centre from its outermost allowed position at each edge.
    line_weight, line_scale
        Lane-line potential ``line_weight * exp(-(y - y_line)^2 / (2 line_scale^2))`` [-, m].
    target_weight
        Target-lane pull ``target_weight * |y - y_target| / lane_width`` [-] (V-shaped: a
        quadratic pull is too flat near the centre line to channel the current).
    max_nodes
        Largest lattice accepted (default 10 million nodes, about 5.5 GB at the measured
        ~550 bytes per node); a finer one is an error rather than an out-of-memory crash.
    obstacle_weight, obstacle_scale
        Obstacle potential ``obstacle_weight * exp(-d / obstacle_scale)`` [-, m] with ``d``
        the distance from the inflated obstacle.
    """

    start_y: float
    target_lane: int
    station_step: float = 1.0
    lateral_step: float = 0.25
    method: Method = "current"
    smoothing: Smoothing = "qp"
    potential: Potential = "timed"
    lateral_weight: float = 1.0
    max_lateral_accel: float = 2.0
    max_lateral_jerk: float = 3.0
    allow_over_limit: bool = False
    beta: float = 3.0
    edge_weight: float = 1.0
    edge_scale: float = 0.15
    line_weight: float = 0.2
    line_scale: float = 0.3
    target_weight: float = 3.0
    obstacle_weight: float = 1.0
    obstacle_scale: float = 1.0
    max_nodes: int = 10_000_000

    def __post_init__(self) -> None:
        if isinstance(self.max_nodes, bool) or not isinstance(self.max_nodes, int) \
                or self.max_nodes < 1:
            raise ScenarioError(f"must be a positive integer, got {self.max_nodes!r}",
                                key="max_nodes")
        for key in ("start_y", "station_step", "lateral_step", "beta"):
            value = getattr(self, key)
            if not math.isfinite(value) or (key != "start_y" and value <= 0.0):
                raise ScenarioError(f"must be a positive finite number, got {value!r}", key=key)
        for key in ("max_lateral_accel", "max_lateral_jerk"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value) or value <= 0.0:
                raise ScenarioError(f"must be a positive finite number, got {value!r}", key=key)
        if not isinstance(self.allow_over_limit, bool):
            raise ScenarioError(f"must be true or false, got {self.allow_over_limit!r}",
                                key="allow_over_limit")
        if self.potential not in POTENTIALS:
            raise ScenarioError(f"unknown potential {self.potential!r} (use "
                                + " or ".join(repr(p) for p in POTENTIALS) + ")", key="potential")
        for key in ("edge_weight", "line_weight", "target_weight", "obstacle_weight",
                    "lateral_weight"):
            if not getattr(self, key) >= 0.0:
                raise ScenarioError(f"must be non-negative, got {getattr(self, key)!r}", key=key)
        for key in ("edge_scale", "line_scale", "obstacle_scale"):
            if not getattr(self, key) > 0.0:
                raise ScenarioError(f"must be positive, got {getattr(self, key)!r}", key=key)
        if isinstance(self.target_lane, bool) or not isinstance(self.target_lane, int):
            raise ScenarioError(f"must be an integer, got {self.target_lane!r}", key="target_lane")
        if self.method not in ("current", "min-resistance"):
            raise ScenarioError(
                f"unknown method {self.method!r} (use 'current' or 'min-resistance')", key="method"
            )
        if self.smoothing not in SMOOTHINGS:
            raise ScenarioError(f"unknown smoothing {self.smoothing!r} (use "
                                + ", ".join(repr(m) for m in SMOOTHINGS) + ")", key="smoothing")


@dataclass(frozen=True)
class Plan:
    """A raw lattice path and the (pruned) network it was found on.

    Attributes
    ----------
    x, y
        Raw path at the stations [m].
    method
        The extraction method used.
    resistance
        Total resistance of the path (sum of its branch resistances) [m].
    stations
        Station positions ``x_k`` [m], shape ``(K,)``.
    offsets
        Lateral offsets ``y_j`` [m], shape ``(J,)``.
    edge_from
        Flat index ``k * J + j`` of each branch's rear node (pruned network only).
    edge_dir
        Lateral step ``d`` in {-1, 0, 1} of each branch: it ends at ``(k + 1, j + d)``.
    edge_resistance
        Branch resistances [m].
    edge_current
        Branch currents for a unit source [A], forward positive (``None`` for
        ``"min-resistance"``, which does not solve the network).
    goal
        Flat indices of the goal (grounded) nodes.
    """

    x: FloatArray
    y: FloatArray
    method: Method
    resistance: float
    stations: FloatArray
    offsets: FloatArray
    edge_from: NDArray[np.int32]
    edge_dir: NDArray[np.int8]
    edge_resistance: FloatArray
    edge_current: FloatArray | None
    goal: IntArray

    def edge_endpoints(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Branch end coordinates ``(x0, y0, x1, y1)`` [m]."""
        n_off = self.offsets.size
        k, j = np.divmod(self.edge_from.astype(np.int64), n_off)
        j1 = j + self.edge_dir
        return self.stations[k], self.offsets[j], self.stations[k + 1], self.offsets[j1]


@dataclass(frozen=True)
class _Lattice:
    stations: FloatArray  # (K,)
    offsets: FloatArray  # (J,)
    start: int  # lateral index of the start node at station 0
    goal_mask: BoolArray  # (J,) goal nodes at the last station
    alive: BoolArray  # (K-1, J, 3) collision-free branches inside the lattice
    length: FloatArray  # (K-1, 3) branch lengths


def plan(road: Road, obstacles: Sequence[Obstacle], config: PlannerConfig, ego: Ego) -> Plan:
    """Plan a lane change on the diamond resistance network.

    Parameters
    ----------
    road
        The road.
    obstacles
        Obstacles (static or moving at constant ``vx``).
    config
        Planner options; ``config.method`` selects the extraction.
    ego
        Ego footprint, speed and margin.

    Returns
    -------
    Plan
        The raw path at the stations and the network data.

    Raises
    ------
    ScenarioError
        If the layout is invalid (see :func:`ohmdrive.planning.road.validate_layout`).
    NoPathError
        If no collision-free lattice path reaches the target lane; ``key="obstacles"`` and
        the message names the blocking obstacles and where they block.
    """
    boxes = checked_boxes(road, obstacles, config, ego)
    if _compiled_enabled(road.width, ego.width, config.lateral_step):
        compiled = _plan_compiled(road, boxes, config, ego)
        if compiled is not None:
            return compiled
    with _small_pages():
        return _plan_numpy(road, boxes, config, ego)


def _plan_numpy(road: Road, boxes: InflatedBoxes, config: PlannerConfig, ego: Ego) -> Plan:
    """:func:`plan` by NumPy and LAPACK (any lattice width)."""
    lat = _build_lattice(road, boxes, config, ego)
    active, pruned = _prune(lat)
    if not active[0, lat.start]:
        raise _no_path_error(lat, boxes, road)
    potential = _potential(lat, road, boxes, config, ego)
    conductance = _conductance(lat, potential, pruned, config.beta)
    if config.method == "current":
        with _one_blas_thread():
            current = _branch_currents(lat, active, conductance)
        path_j = _max_current_walk(lat, pruned, current)
    else:
        current = None
        path_j = _min_resistance_walk(lat, conductance)
    return _make_plan(lat, config.method, path_j, pruned, conductance, current)


#: The compiled pipeline is used up to this many lateral offsets (its banded Cholesky is
#: unblocked, like LAPACK's below a bandwidth of 32; wider lattices use ``pbsv``).
COMPILED_MAX_OFFSETS = 40


def _compiled_enabled(road_width: float, ego_width: float, dy: float) -> bool:
    return _offsets(road_width, ego_width, dy).size <= COMPILED_MAX_OFFSETS


def _plan_compiled(
    road: Road, boxes: InflatedBoxes, config: PlannerConfig, ego: Ego
) -> Plan | None:
    """:func:`plan` by the compiled pipeline (:mod:`ohmdrive.planning._kernels`); ``None``
    if there is no path (the NumPy path then builds the error)."""
    from ohmdrive.planning._kernels import plan_kernel

    stations, length = _stations(road.length, config.station_step, config.lateral_step)
    offsets = _offsets(road.width, ego.width, config.lateral_step)
    start = int(np.abs(offsets - config.start_y).argmin())
    center = road.lane_center(config.target_lane)
    goal_mask = _goal_mask(offsets, center, road.lane_width, ego.width)
    u_lat, u_row = _lateral_rows(stations, offsets, start, road, boxes, config, ego)
    by_current = config.method == "current"
    ok, path_j, resistance, edge_from, edge_dir, edge_res, edge_cur = plan_kernel(
        stations,
        _branch_scale(length, config),
        offsets,
        start,
        goal_mask,
        boxes.x0,
        boxes.y0,
        boxes.half_length,
        boxes.half_width,
        boxes.rate,
        u_lat,
        u_row,
        float(config.obstacle_weight),
        float(config.obstacle_scale),
        _OBSTACLE_CUTOFF * config.obstacle_scale,
        float(config.beta),
        by_current,
    )
    if not ok:
        return None
    n_off = offsets.size
    return Plan(
        x=stations.copy(),
        y=offsets[path_j],
        method=config.method,
        resistance=float(resistance),
        stations=stations.copy(),
        offsets=offsets.copy(),
        edge_from=edge_from,
        edge_dir=edge_dir,
        edge_resistance=edge_res,
        edge_current=edge_cur if by_current else None,
        goal=(stations.size - 1) * n_off + np.flatnonzero(goal_mask),
    )


@contextmanager
def _small_pages() -> Iterator[None]:
    """Switch off NumPy's huge-page hint for the arrays allocated inside (restored after).

    NumPy asks the kernel to back every array of 4 MB or more with transparent huge pages
    (``madvise(MADV_HUGEPAGE)``). Where the kernel compacts memory on the spot for such
    regions (``transparent_hugepage/defrag = madvise``, this VM's setting) the first touch
    of the million-node lattice's ~0.5 GB of short-lived arrays stalled for 0.2-0.9 s of
    system time, varying run to run: plan 0.94-1.78 s with the hint, 0.79-0.84 s without
    (``docs/planner.md``). The switch is process-wide: while a wide lattice is planned,
    other threads' large arrays get 4 KB pages too, and if two threads' wide plans overlap
    the one that leaves last restores the state *it* saw, so the hint can stay off for the
    rest of the process (set ``NUMPY_MADVISE_HUGEPAGE`` or the switch yourself if that
    matters). Results never depend on it.
    """
    toggle = _hugepage_switch()
    if toggle is None:  # pragma: no cover - a NumPy without the switch
        yield
        return
    previous = toggle(False)
    try:
        yield
    finally:
        toggle(previous)


def _hugepage_switch() -> Any:
    """NumPy's ``_set_madvise_hugepage(enabled) -> previous`` (``None`` if it has none);
    the switch behind the documented ``NUMPY_MADVISE_HUGEPAGE`` variable."""
    for name in ("numpy._core.multiarray", "numpy.core.multiarray"):  # NumPy 2, then 1
        try:
            module = importlib.import_module(name)
        except ImportError:  # pragma: no cover - depends on the NumPy version
            continue
        return getattr(module, "_set_madvise_hugepage", None)
    return None  # pragma: no cover


def _one_blas_thread() -> AbstractContextManager[Any]:
    """Limit BLAS to one thread (banded solves gain nothing from threads; 1e6 nodes: 25 %)."""
    controller = _blas_controller()
    if controller is None:  # pragma: no cover - threadpoolctl not installed
        return nullcontext()
    limits: AbstractContextManager[Any] = controller.limit(limits=1, user_api="blas")
    return limits


@functools.lru_cache(maxsize=1)
def _blas_controller() -> Any:
    """A cached ``threadpoolctl.ThreadpoolController`` (a fresh ``threadpool_limits`` scans
    the loaded libraries each time: ~0.4 ms, a third of a paper-scale plan)."""
    try:
        from threadpoolctl import ThreadpoolController  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ImportError:  # pragma: no cover - optional
        return None
    return ThreadpoolController()


def _build_lattice(road: Road, boxes: InflatedBoxes, config: PlannerConfig, ego: Ego) -> _Lattice:
    stations, length = _stations(road.length, config.station_step, config.lateral_step)
    offsets = _offsets(road.width, ego.width, config.lateral_step)
    start = int(np.abs(offsets - config.start_y).argmin())
    center = road.lane_center(config.target_lane)
    goal_mask = _goal_mask(offsets, center, road.lane_width, ego.width)
    alive = _inside(stations.size - 1, offsets.size).copy()
    if boxes.count:
        _cut_obstacles(alive, stations, offsets, boxes)
    return _Lattice(stations, offsets, start, goal_mask, alive, _branch_scale(length, config))


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a.flags.writeable = False
    return a


@functools.lru_cache(maxsize=32)
def _stations(road_length: float, step: float, dy: float) -> tuple[FloatArray, FloatArray]:
    """Stations ``(K,)`` and branch lengths ``(K-1, 3)`` (cached, read-only)."""
    n_int = max(1, math.ceil(road_length / step - 1e-9))
    stations = np.linspace(0.0, road_length, n_int + 1)
    dx = np.diff(stations)
    length = np.hypot(dx[:, None], np.asarray(DIRECTIONS)[None, :] * dy)
    return _frozen(stations), _frozen(length)


@functools.lru_cache(maxsize=32)
def _offsets(road_width: float, ego_width: float, dy: float) -> FloatArray:
    """Lateral offsets: the multiples of ``dy`` that keep the ego on the road (read-only)."""
    half = 0.5 * ego_width
    j_lo = math.ceil(half / dy - 1e-9)
    j_hi = math.floor((road_width - half) / dy + 1e-9)
    return _frozen(np.arange(j_lo, j_hi + 1, dtype=np.float64) * dy)


def _goal_mask(
    offsets: FloatArray, center: float, lane_width: float, ego_width: float
) -> BoolArray:
    dist = np.abs(offsets - center)
    goal_mask = dist <= 0.5 * (lane_width - ego_width) + 1e-9
    goal_mask[int(dist.argmin())] = True
    return goal_mask


@functools.lru_cache(maxsize=32)
def _inside(n_int: int, n_off: int) -> BoolArray:
    """Branches ``(K-1, J, 3)`` whose far end is on the lattice (cached, read-only)."""
    j = np.arange(n_off)[:, None] + np.asarray(DIRECTIONS)[None, :]
    inside = (j >= 0) & (j < n_off)
    return _frozen(np.broadcast_to(inside, (n_int, n_off, 3)).copy())


def _cut_obstacles(
    alive: BoolArray, stations: FloatArray, offsets: FloatArray, boxes: InflatedBoxes
) -> None:
    """Open-circuit every branch whose segment touches an inflated obstacle (in place)."""
    n_off = offsets.size
    ya = offsets[None, :, None]
    yb = offsets[_far_index(n_off)][None, :, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(boxes.count):
            window = _station_window(stations, boxes, i, 0.0)
            k0 = max(window.start - 1, 0)
            k1 = min(window.stop, stations.size - 1)  # segments k0 .. k1 - 1
            if k1 <= k0:
                continue
            rate, x0, hl = boxes.rate[i], boxes.x0[i], boxes.half_length[i]
            u = stations[k0 : k1 + 1] * rate - x0
            near = (np.minimum(u[:-1], u[1:]) <= hl) & (np.maximum(u[:-1], u[1:]) >= -hl)
            ks = k0 + np.flatnonzero(near)
            if ks.size == 0:
                continue
            xa = stations[ks][:, None, None]
            xb = stations[ks + 1][:, None, None]
            alive[ks] &= ~segments_hit_box_unchecked(xa, ya, xb, yb, boxes, i)


def _station_window(stations: FloatArray, boxes: InflatedBoxes, i: int, reach: float) -> slice:
    """Stations that may lie within ``reach`` [m] of inflated obstacle ``i`` along the road.

    A superset (two stations of margin each side) of those with
    ``|x rate - x0| <= half_length + reach``; callers apply that exact test on the window, so
    the result does not depend on rounding here. Keeps obstacle work linear in road length.
    """
    rate = float(boxes.rate[i])
    if abs(rate) < 1e-12:
        return slice(0, stations.size)
    half = float(boxes.half_length[i]) + reach
    x0 = float(boxes.x0[i])
    lo, hi = sorted(((x0 - half) / rate, (x0 + half) / rate))
    k_lo = max(int(np.searchsorted(stations, lo)) - 2, 0)
    k_hi = min(int(np.searchsorted(stations, hi)) + 2, stations.size)
    return slice(k_lo, k_hi)


@functools.lru_cache(maxsize=32)
def _far_index(n_off: int) -> IntArray:
    """Lateral index of each branch's far end, clipped to the lattice ``(J, 3)``."""
    j1 = np.clip(np.arange(n_off)[:, None] + np.asarray(DIRECTIONS)[None, :], 0, n_off - 1)
    return _frozen(j1.astype(np.int64))


def _prune(lat: _Lattice) -> tuple[BoolArray, BoolArray]:
    """Nodes reachable from the start and able to reach the goal; branches between them.

    Returns the active-node mask ``(K, J)`` and the pruned-branch mask ``(K-1, J, 3)``.
    Bitset sweeps over the stations (one Python int per station) keep this cheap.
    """
    n_st = lat.stations.size
    n_br = n_st - 1
    words = rows_to_ints(lat.alive.transpose(2, 0, 1).reshape(3 * n_br, -1))
    down, stay, up = words[:n_br], words[n_br : 2 * n_br], words[2 * n_br :]
    r = 1 << lat.start
    fwd = [r]
    for u_k, s_k, d_k in zip(up, stay, down, strict=True):
        r = ((r & u_k) << 1) | (r & s_k) | ((r & d_k) >> 1)
        fwd.append(r)
    goal = int.from_bytes(np.packbits(lat.goal_mask, bitorder="little").tobytes(), "little")
    c = goal & r
    back = [c]
    for f_k, u_k, s_k, d_k in zip(fwd[-2::-1], up[::-1], stay[::-1], down[::-1], strict=True):
        c = f_k & ((u_k & (c >> 1)) | (s_k & c) | (d_k & (c << 1)))
        back.append(c)
    back.reverse()
    active = ints_to_rows(back, lat.offsets.size)
    pruned = lat.alive & active[:-1, :, None]
    pruned &= active[1:, _far_index(lat.offsets.size)]  # far ends (clipped ones are dead)
    return active, pruned


def _potential(
    lat: _Lattice, road: Road, boxes: InflatedBoxes, config: PlannerConfig, ego: Ego
) -> FloatArray:
    """Potential ``U`` [-] at every node, shape ``(K, J)``; see :class:`PlannerConfig`."""
    y = lat.offsets
    u_lat, u_row = _lateral_rows(lat.stations, y, lat.start, road, boxes, config, ego)
    potential = np.empty((lat.stations.size, y.size))
    if u_lat.shape[0] == 1:
        potential[...] = u_lat[0]
    else:
        np.take(u_lat, u_row, axis=0, out=potential)
    reach = _OBSTACLE_CUTOFF * config.obstacle_scale
    for i in range(boxes.count):
        window = _station_window(lat.stations, boxes, i, reach)
        u = lat.stations[window] * boxes.rate[i] - boxes.x0[i]
        near = np.abs(u) <= boxes.half_length[i] + reach
        ks = window.start + np.flatnonzero(near)
        if ks.size == 0:
            continue
        du = np.maximum(np.abs(u[near]) - boxes.half_length[i], 0.0)[:, None]
        dv = np.maximum(np.abs(y - boxes.y0[i]) - boxes.half_width[i], 0.0)[None, :]
        dist = np.hypot(du, dv)
        potential[ks] += config.obstacle_weight * np.exp(-dist / config.obstacle_scale)
    return potential


def _branch_scale(length: FloatArray, config: PlannerConfig) -> FloatArray:
    """Branch lengths times the lateral-motion factor ``exp(beta lateral_weight |dy/dx|)``
    (``"timed"`` potential; the paper's lengths otherwise): ``R = scaled length * exp(beta
    U_mid)``."""
    if config.potential == "paper" or config.lateral_weight == 0.0:
        return length
    return _scaled_lengths(length.tobytes(), length.shape[0],
                           config.beta * config.lateral_weight)


@functools.lru_cache(maxsize=32)
def _scaled_lengths(length: bytes, n_br: int, weight: float) -> FloatArray:
    """:func:`_branch_scale` (cached, read-only): ``weight = beta * lateral_weight``."""
    lengths = np.frombuffer(length, dtype=np.float64).reshape(n_br, 3)
    dx = lengths[:, 1:2]
    slope = np.sqrt(np.maximum(lengths * lengths - dx * dx, 0.0)) / dx
    return _frozen(lengths * np.exp(weight * slope))


def _lateral_rows(
    stations: FloatArray,
    offsets: FloatArray,
    start: int,
    road: Road,
    boxes: InflatedBoxes,
    config: PlannerConfig,
    ego: Ego,
) -> tuple[FloatArray, IntArray]:
    """Lateral potential rows ``(R, J)`` and each station's row ``(K,)``.

    Row 0 pulls to the target lane. With the ``"timed"`` potential, row 1 pulls to the start
    offset instead, at every station from which the target lane is occupied within one
    lane-change length (:meth:`DriveBounds.quintic_length` of the lateral distance): where
    an obstacle lies in the target lane (its own extent, not inflated, overlaps the lane's
    span between its lines) at the positions ``x`` the ego reaches it (moving obstacles in
    space-time, as the branch cuts). An obstacle beside the lane, a closed neighbouring
    lane say, does not hold the ego back, though its inflated box may reach into the lane.
    """
    center = road.lane_center(config.target_lane)
    target = _lateral_row(offsets, road, config, ego, center)[None, :]
    rows = np.zeros(stations.size, dtype=np.int64)
    if config.potential == "paper" or boxes.count == 0:
        return target, rows
    bounds = drive_bounds(config, ego)
    reach = bounds.quintic_length(center - offsets[start])
    lane_lo, lane_hi = road.lane_span(config.target_lane)
    grow = inflation(ego)[1]
    blocked = False
    for i in range(boxes.count):
        y0, half = float(boxes.y0[i]), float(boxes.half_width[i]) - grow
        if y0 + half <= lane_lo or y0 - half >= lane_hi:  # beside the target lane
            continue
        span = boxes.x_interval(i)
        if span is None:
            continue
        k0 = int(np.searchsorted(stations, span[0] - reach))
        k1 = int(np.searchsorted(stations, span[1], side="right"))
        if k1 > k0:
            rows[k0:k1] = 1
            blocked = True
    if not blocked:
        return target, rows
    stay = _lateral_row(offsets, road, config, ego, float(offsets[start]))[None, :]
    return np.concatenate((target, stay)), rows


def drive_bounds(config: PlannerConfig, ego: Ego) -> DriveBounds:
    """The :class:`DriveBounds` of a plan: the config's bounds at the ego's speed and turning
    radius.

    Parameters
    ----------
    config
        The planner configuration (curvature, lateral-acceleration and jerk bounds).
    ego
        The ego vehicle (footprint, speed, margin).
    """
    return DriveBounds(ego.speed, config.max_lateral_accel, config.max_lateral_jerk,
                       ego.min_turning_radius)


def _lateral_row(
    offsets: FloatArray, road: Road, config: PlannerConfig, ego: Ego, center: float
) -> FloatArray:
    """:func:`_lateral_potential` of the offsets for this road, pull centre and config."""
    return _lateral_potential(
        offsets.tobytes(),
        road.width,
        road.lane_width,
        tuple(float(v) for v in road.lane_lines()),
        center,
        0.5 * ego.width,
        config.edge_weight,
        config.edge_scale,
        config.line_weight,
        config.line_scale,
        config.target_weight,
    )


@functools.lru_cache(maxsize=32)
def _lateral_potential(
    offsets: bytes,
    width: float,
    lane_width: float,
    lines: tuple[float, ...],
    center: float,
    half: float,
    edge_weight: float,
    edge_scale: float,
    line_weight: float,
    line_scale: float,
    target_weight: float,
) -> FloatArray:
    """Road-edge, lane-line and target-lane potential of the offsets (cached, read-only)."""
    y = np.frombuffer(offsets, dtype=np.float64)
    u_lat = edge_weight * (
        np.exp(-(y - half) / edge_scale) + np.exp(-(width - half - y) / edge_scale)
    )
    for line in lines:
        u_lat = u_lat + line_weight * np.exp(-0.5 * ((y - line) / line_scale) ** 2)
    u_lat = u_lat + target_weight * np.abs(y - center) / lane_width
    return _frozen(u_lat)


def _conductance(
    lat: _Lattice, potential: FloatArray, pruned: BoolArray, beta: float
) -> FloatArray:
    """Branch conductances ``1 / R`` with ``R = length * exp(beta * U_mid)`` (0 if pruned).

    ``exp(-beta (U_a + U_b) / 2) = h_a h_b`` with ``h = exp(-beta U / 2)`` per node: one
    exponential per node instead of one per branch.
    """
    n_off = lat.offsets.size
    h = np.exp(potential * (-0.5 * beta))
    g = np.zeros(pruned.shape)
    inv_len = 1.0 / lat.length
    for d_index, d in enumerate(DIRECTIONS):
        lo, hi = max(0, -d), min(n_off, n_off - d)
        out = g[:, lo:hi, d_index]
        np.multiply(h[:-1, lo:hi], h[1:, lo + d : hi + d], out=out)
        out *= inv_len[:, d_index : d_index + 1]
    g *= pruned
    return g


def _branch_currents(lat: _Lattice, active: BoolArray, g: FloatArray) -> FloatArray:
    """Nodal analysis: unit source at the start, goal nodes grounded; branch currents."""
    n_off = active.shape[1]
    unknown = active.copy()
    unknown[-1] &= ~lat.goal_mask
    v = _node_voltages(g, unknown, lat.goal_mask, lat.start)
    # far ends clipped onto the lattice belong to branches of conductance 0
    current = v[:-1, :, None] - v[1:, _far_index(n_off)]
    current *= g
    return current


def _node_voltages(g: FloatArray, unknown: BoolArray, goal: BoolArray, start: int) -> FloatArray:
    """Node voltages ``(K, J)`` for a unit source at node ``(0, start)``; 0 at non-unknowns.

    No branch joins two nodes of one station, so the Laplacian block of the odd stations is
    diagonal: they are eliminated exactly (Schur complement), leaving a system on the even
    stations with half the unknowns and ``J + 2`` super-diagonals in station-major order,
    solved by banded Cholesky (LAPACK ``pbsv``, band built in Fortran order: no copy). The
    odd voltages follow from their (diagonal) rows. Inactive and grounded nodes have no
    couplings and a unit diagonal, hence voltage 0.
    """
    n_br, n_off, _ = g.shape
    n_st = n_br + 1
    n_pad = n_st | 1  # odd number of stations: every odd station has two even neighbours
    n_odd = (n_pad - 1) // 2
    n_even = n_odd + 1
    size = n_even * n_off
    m = n_odd * n_off
    u = n_off + 2
    diag = np.zeros((n_pad, n_off))
    np.add(g[:, :, 0], g[:, :, 1], out=diag[:n_br])  # not .sum(axis=2): slow on 3 items
    diag[:n_br] += g[:, :, 2]
    # odd station 2i + 1, node j: back[d] to (2i, j - d), fwd[d] to (2i + 2, j + d)
    back = np.zeros((3, n_odd, n_off))
    fwd = np.zeros((3, n_odd, n_off))
    n_fwd = n_br // 2
    for d_index, d in enumerate(DIRECTIONS):
        lo, hi = max(0, -d), min(n_off, n_off - d)
        diag[1:n_st, lo + d : hi + d] += g[:, lo:hi, d_index]
        back[d_index, :, lo + d : hi + d] = g[0::2, lo:hi, d_index]
        fwd[d_index, :n_fwd] = g[1::2, :, d_index]
        # branches into grounded goal nodes are not couplings between unknowns
        if n_br % 2:  # last station odd: its goal nodes are odd
            back[d_index, -1, lo + d : hi + d] *= ~goal[lo + d : hi + d]
        else:
            fwd[d_index, -1, lo:hi] *= ~goal[lo + d : hi + d]
    ok = np.zeros((n_pad, n_off), dtype=bool)
    ok[:n_st] = unknown
    np.putmask(diag, ~ok, 1.0)
    back = back.reshape(3, m)
    fwd = fwd.reshape(3, m)
    w = 1.0 / diag[1::2].ravel()
    # upper band, column-major: ab[q, u - (q - p)] = S[p, q]; two spare rows at each end
    # absorb the shifted products of couplings that leave the lattice (they are zero)
    padded = np.zeros((size + 4, u + 1))
    ab = padded[2 : size + 2]
    ab[:, u] = diag[0::2].ravel()
    # (shift of the band row from the odd node, band column, couplings p-side, q-side)
    terms = [
        (s, r, side_p, a, side_q, b)
        for a, d1 in enumerate(DIRECTIONS)
        for b, d2 in enumerate(DIRECTIONS)
        for s, r, side_p, side_q, keep in (
            (2 - d2, u - (d1 - d2), 0, 0, d1 >= d2),  # both behind: p = o - d1, q = o - d2
            (2 + n_off + d2, 2 - d1 - d2, 0, 1, True),  # p = o - d1 behind, q = o + J + d2
            (2 + n_off + d2, u - (d2 - d1), 1, 1, d2 >= d1),  # both ahead: o + J + d1, d2
        )
        if keep
    ]
    # node blocks of about 1 MB of band: the strided column updates stay in cache
    chunk = max(1024, (1 << 20) // (8 * (u + 1)))
    tmp = np.empty(min(chunk, m))
    sides = (back, fwd)
    for c0 in range(0, m, chunk):
        c1 = min(c0 + chunk, m)
        t = tmp[: c1 - c0]
        wsides = (back[:, c0:c1] * w[c0:c1], fwd[:, c0:c1] * w[c0:c1])
        for s, r, side_p, a, side_q, b in terms:
            col = padded[s + c0 : s + c1, r]
            col -= np.multiply(wsides[side_p][a], sides[side_q][b, c0:c1], out=t)
    rhs = np.zeros(size)
    rhs[start] = 1.0
    _, x, info = _pbsv(ab.T, rhs, lower=0, overwrite_ab=1, overwrite_b=1)
    if info != 0:  # pragma: no cover - the reduced Laplacian is positive definite
        raise np.linalg.LinAlgError(f"banded Cholesky failed (LAPACK info {info})")
    xp = np.zeros(size + 2)
    xp[1 : size + 1] = x
    odd = np.zeros(m)
    for d_index, d in enumerate(DIRECTIONS):
        odd += back[d_index] * xp[1 - d : 1 - d + m]
        odd += fwd[d_index] * xp[1 + n_off + d : 1 + n_off + d + m]
    odd *= w
    v = np.empty((n_pad, n_off))
    v[0::2] = x.reshape(n_even, n_off)
    v[1::2] = odd.reshape(n_odd, n_off)
    return v[:n_st]


def _max_current_walk(lat: _Lattice, pruned: BoolArray, current: FloatArray) -> list[int]:
    """Follow the largest outgoing branch current from the start to the last station."""
    masked = np.where(pruned, current, -np.inf)
    c0, c1, c2 = masked[:, :, 0], masked[:, :, 1], masked[:, :, 2]
    # argmax over the three directions (first maximum wins), without a slow 3-item reduction
    best = (c1 > c0).astype(np.uint8)  # direction index 0, 1, 2 = step -1, 0, +1
    best[c2 > np.maximum(c0, c1)] = 2
    table = best.tobytes()  # indexing bytes is cheaper than converting to lists
    n_off = lat.offsets.size
    j = lat.start
    path = [j]
    for row in range(0, len(table), n_off):
        j += table[row + j] - 1
        path.append(j)
    return path


def _min_resistance_walk(lat: _Lattice, g: FloatArray) -> list[int]:
    """Minimum-resistance path: a dynamic programme over stations (the lattice is a DAG)."""
    n_st, n_off = lat.stations.size, lat.offsets.size
    with np.errstate(divide="ignore"):
        r = 1.0 / g
    cost = np.full(n_off, np.inf)
    cost[lat.start] = 0.0
    choice = np.zeros((n_st - 1, n_off), dtype=np.int64)
    for k in range(n_st - 1):
        cand = np.full((3, n_off), np.inf)
        for d_index, d in enumerate(DIRECTIONS):
            lo, hi = max(0, -d), min(n_off, n_off - d)
            cand[d_index, lo + d : hi + d] = cost[lo:hi] + r[k, lo:hi, d_index]
        choice[k] = np.argmin(cand, axis=0)
        cost = cand[choice[k], np.arange(n_off)]
    j = int(np.argmin(np.where(lat.goal_mask, cost, np.inf)))
    path = [j]
    for k in range(n_st - 2, -1, -1):
        j -= DIRECTIONS[int(choice[k, j])]
        path.append(j)
    path.reverse()
    return path


def _make_plan(
    lat: _Lattice,
    method: Method,
    path_j: list[int],
    pruned: BoolArray,
    g: FloatArray,
    current: FloatArray | None,
) -> Plan:
    n_off = lat.offsets.size
    idx = np.asarray(path_j)
    dirs = np.diff(idx) + 1
    resistance = float(np.sum(1.0 / g[np.arange(idx.size - 1), idx[:-1], dirs]))
    node, d_index = np.nonzero(pruned.reshape(-1, 3))
    edge_dir = d_index.astype(np.int8)
    edge_dir -= 1
    goal = (lat.stations.size - 1) * n_off + np.flatnonzero(lat.goal_mask)
    edge_resistance = g[pruned]
    np.divide(1.0, edge_resistance, out=edge_resistance)
    return Plan(
        x=lat.stations.copy(),
        y=lat.offsets[idx],
        method=method,
        resistance=resistance,
        stations=lat.stations.copy(),  # the lattice's arrays are shared, read-only caches
        offsets=lat.offsets.copy(),
        edge_from=node.astype(np.int32),
        edge_dir=edge_dir,
        edge_resistance=edge_resistance,
        edge_current=None if current is None else current[pruned],
        goal=goal.astype(np.int64),
    )


def _no_path_error(lat: _Lattice, boxes: InflatedBoxes, road: Road) -> NoPathError:
    """Name the obstacles that close the road where the forward sweep dies."""
    down = rows_to_ints(lat.alive[:, :, 0])
    stay = rows_to_ints(lat.alive[:, :, 1])
    up = rows_to_ints(lat.alive[:, :, 2])
    r = 1 << lat.start
    x = lat.stations
    k_front = 0
    for k in range(x.size - 1):
        r = ((r & up[k]) << 1) | (r & stay[k]) | ((r & down[k]) >> 1)
        if r == 0:
            break
        k_front = k + 1
    lo, hi = (x[k_front], x[min(k_front + 1, x.size - 1)])
    if k_front == x.size - 1:
        lo = x[-2]
    blockers: list[int] = []
    spans: list[tuple[float, float]] = []
    for i in range(boxes.count):
        span = boxes.x_interval(i)
        if span is not None and span[0] <= hi and span[1] >= lo:
            blockers.append(i)
            spans.append((max(span[0], 0.0), min(span[1], road.length)))
    if not blockers:
        return NoPathError(
            "no collision-free path on the lattice to the target lane "
            "(try a smaller lateral_step or station_step)",
            key="planner",
        )
    names = ", ".join(str(i) for i in blockers)
    a = min(s[0] for s in spans)
    b = max(s[1] for s in spans)
    noun = "obstacle" if len(blockers) == 1 else "obstacles"
    verb = "blocks" if len(blockers) == 1 else "block"
    return BlockedRoadError(
        f"no collision-free path: {noun} {names} {verb} the road "
        f"between x={a:.3g} m and x={b:.3g} m",
        key="obstacles", blockers=tuple(blockers), start=float(a), end=float(b),
    )
