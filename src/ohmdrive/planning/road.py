"""Road, obstacles and ego footprint for the lane-change planner.

Coordinates: ``x`` [m] along the road from its start, ``y`` [m] from the right road edge,
positive to the left. Lane ``i`` spans ``[i * lane_width, (i + 1) * lane_width]``; lane 0 is
the rightmost. A road read from a map may give its lanes' measured centre lines instead
(``Road.centres``); the lane lines are then midway between neighbouring centres.
Obstacles are axis-aligned rectangles; each one is *inflated* by half the ego
length/width plus the ego margin, so that the ego becomes a point (its centre) on the lattice.

A moving obstacle (``vx != 0``) is placed where it will be when the ego, moving at
``ego.speed`` from ``x = 0`` at ``t = 0``, reaches station ``x``: its centre is then at
``obstacle.x + obstacle.vx * x / ego.speed``. In the *relative* coordinate
``u = x * (1 - vx / speed) - obstacle.x`` the obstacle is at rest, so every collision test
below is exact for straight segments (``u`` is affine in ``x``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import ScenarioError

if TYPE_CHECKING:
    from ohmdrive.planning.network import PlannerConfig

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Collision tolerance [m]: boxes are grown by this much so that the planner is never on the
#: wrong side of a floating-point tie with an independent geometric check.
COLLISION_TOL = 1e-9


def _check(value: float, key: str, *, positive: bool = True, allow_zero: bool = False) -> None:
    if not math.isfinite(value):
        raise ScenarioError(f"must be a finite number, got {value!r}", key=key)
    if positive and (value < 0.0 or (value == 0.0 and not allow_zero)):
        bound = "non-negative" if allow_zero else "positive"
        raise ScenarioError(f"must be {bound}, got {value!r}", key=key)


@dataclass(frozen=True)
class Road:
    """A straight multi-lane road.

    Parameters
    ----------
    lanes
        Number of lanes (>= 1). Lane 0 is the rightmost.
    lane_width
        Width of one lane [m] (> 0).
    length
        Length of the planned stretch [m] (> 0).
    centres
        Lateral positions [m] of the lanes' centre lines, lane 0 first: strictly increasing
        and inside the road (``0 < y < lanes * lane_width``). ``None`` (the default): the
        middle of each lane, ``(i + 0.5) * lane_width``. A road built from a map passes the
        measured centres of its lanelets, which need not be one width apart.
    """

    lanes: int
    lane_width: float
    length: float
    centres: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.lanes, bool) or not isinstance(self.lanes, int) or self.lanes < 1:
            raise ScenarioError(f"must be an integer >= 1, got {self.lanes!r}", key="lanes")
        _check(self.lane_width, "lane_width")
        _check(self.length, "length")
        if self.centres is not None:
            self._check_centres(self.centres)

    def _check_centres(self, centres: tuple[float, ...]) -> None:
        if len(centres) != self.lanes:
            raise ScenarioError(f"must give one centre per lane ({self.lanes}), got "
                                f"{len(centres)}", key="centres")
        for c in centres:
            if not math.isfinite(c) or not 0.0 < c < self.width:
                raise ScenarioError(f"must lie on the road (0 < y < {self.width:g} m), got "
                                    f"{c!r}", key="centres")
        if any(b <= a for a, b in itertools.pairwise(centres)):
            raise ScenarioError(f"must increase from lane 0 to lane {self.lanes - 1}, got "
                                f"{list(centres)}", key="centres")

    @property
    def width(self) -> float:
        """Total road width [m]."""
        return self.lanes * self.lane_width

    def lane_center(self, lane: int) -> float:
        """Lateral position [m] of the centre line of ``lane``.

        Parameters
        ----------
        lane
            Lane index, from 0 (the rightmost).
        """
        if self.centres is not None:
            return self.centres[lane]
        return (lane + 0.5) * self.lane_width

    def lane_lines(self) -> FloatArray:
        """Lateral positions [m] of the interior lane lines (``lanes - 1`` of them): one
        lane width apart, or midway between neighbouring ``centres``."""
        if self.centres is not None:
            c = np.asarray(self.centres, dtype=np.float64)
            mid: FloatArray = 0.5 * (c[:-1] + c[1:])
            return mid
        return np.arange(1, self.lanes, dtype=np.float64) * self.lane_width

    def lane_of(self, y: FloatArray) -> NDArray[np.int64]:
        """Index of the lane that contains each lateral position ``y`` [m] (a position on a
        lane line belongs to the lane on its left; off the road: the outermost lane).

        Parameters
        ----------
        y
            Lateral positions [m].
        """
        return np.searchsorted(self.lane_lines(), np.asarray(y, dtype=np.float64),
                               side="right").astype(np.int64)

    def lane_span(self, lane: int) -> tuple[float, float]:
        """Lateral extent ``(lo, hi)`` [m] of ``lane``: between its lane lines, or the road
        edge for an outermost lane.

        Parameters
        ----------
        lane
            Lane index, from 0 (the rightmost).
        """
        lines = self.lane_lines()
        lo = 0.0 if lane == 0 else float(lines[lane - 1])
        hi = self.width if lane == self.lanes - 1 else float(lines[lane])
        return lo, hi


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned rectangular obstacle.

    Parameters
    ----------
    x
        Centre position along the road at ``t = 0`` [m].
    y
        Centre lateral position [m] (must lie on the road).
    length
        Extent along the road [m] (> 0).
    width
        Extent across the road [m] (> 0).
    vx
        Constant velocity along the road [m/s] (default 0, a stopped vehicle).
    """

    x: float
    y: float
    length: float
    width: float
    vx: float = 0.0

    def __post_init__(self) -> None:
        _check(self.x, "x", positive=False)
        _check(self.y, "y", positive=False)
        _check(self.length, "length")
        _check(self.width, "width")
        _check(self.vx, "vx", positive=False)


@dataclass(frozen=True)
class Ego:
    """The ego vehicle's footprint, speed and safety margin.

    Parameters
    ----------
    length
        Ego length [m] (> 0).
    width
        Ego width [m] (> 0).
    speed
        Constant longitudinal speed [m/s] (> 0), used to place moving obstacles.
    margin
        Safety margin [m] (>= 0) added around every obstacle.
    min_turning_radius
        Minimum turning radius [m] (>= 0; 0: no limit), ``wheelbase / tan(steer_max)``.
    """

    length: float
    width: float
    speed: float
    margin: float
    min_turning_radius: float = 0.0

    def __post_init__(self) -> None:
        _check(self.length, "length")
        _check(self.width, "width")
        _check(self.speed, "speed")
        _check(self.margin, "margin", allow_zero=True)
        _check(self.min_turning_radius, "min_turning_radius", allow_zero=True)


@dataclass(frozen=True)
class InflatedBoxes:
    """Obstacles inflated by the ego footprint and margin, in relative coordinates.

    For obstacle ``i`` and an ego position ``(x, y)`` the ego collides iff
    ``|x * rate[i] - x0[i]| <= half_length[i]`` and ``|y - y0[i]| <= half_width[i]``,
    with ``rate = 1 - vx / ego.speed``.

    Attributes
    ----------
    x0
        Station of each obstacle at t = 0 [m].
    y0
        Lateral position of each obstacle's centre [m].
    half_length
        Half-length of each inflated box [m].
    half_width
        Half-width of each inflated box [m].
    rate
        ``1 - vx / ego.speed`` of each obstacle.
    """

    x0: FloatArray
    y0: FloatArray
    half_length: FloatArray
    half_width: FloatArray
    rate: FloatArray

    @property
    def count(self) -> int:
        """Number of obstacles."""
        return int(self.x0.size)

    def x_interval(self, i: int) -> tuple[float, float] | None:
        """Ego positions ``x`` [m] at which obstacle ``i`` overlaps it along the road.

        Parameters
        ----------
        i
            Index of the obstacle.
        """
        r, hl, x0 = float(self.rate[i]), float(self.half_length[i]), float(self.x0[i])
        if abs(r) < 1e-12:
            return (-math.inf, math.inf) if abs(x0) <= hl else None
        a, b = (x0 - hl) / r, (x0 + hl) / r
        return (min(a, b), max(a, b))


def inflation(ego: Ego) -> tuple[float, float]:
    """What :func:`inflate` adds to each half length and half width [m]: half the ego's
    length or width, the margin and :data:`COLLISION_TOL`.

    Parameters
    ----------
    ego
        The ego footprint and margin.
    """
    return (0.5 * ego.length + ego.margin + COLLISION_TOL,
            0.5 * ego.width + ego.margin + COLLISION_TOL)


def inflate(obstacles: Sequence[Obstacle], ego: Ego) -> InflatedBoxes:
    """Inflate ``obstacles`` by half the ego length/width plus ``ego.margin``.

    Parameters
    ----------
    obstacles
        The obstacles.
    ego
        The ego footprint and margin.

    Returns
    -------
    InflatedBoxes
        The inflated boxes in relative coordinates (see the module docstring).
    """

    def arr(values: list[float]) -> FloatArray:
        return np.asarray(values, dtype=np.float64)

    grow_l, grow_w = inflation(ego)
    return InflatedBoxes(
        x0=arr([o.x for o in obstacles]),
        y0=arr([o.y for o in obstacles]),
        half_length=arr([0.5 * o.length + grow_l for o in obstacles]),
        half_width=arr([0.5 * o.width + grow_w for o in obstacles]),
        rate=arr([1.0 - o.vx / ego.speed for o in obstacles]),
    )


def segments_hit_box(
    xa: FloatArray,
    ya: FloatArray,
    xb: FloatArray,
    yb: FloatArray,
    boxes: InflatedBoxes,
    i: int,
) -> BoolArray:
    """Whether straight segments ``(xa, ya) -> (xb, yb)`` [m] hit inflated obstacle ``i``.

    A slab (Liang-Barsky) test in the obstacle's relative frame, exact for segments; closed
    boxes, so touching counts as a hit. Arrays broadcast together.

    Parameters
    ----------
    xa
        Segment start stations [m].
    ya
        Segment start lateral positions [m].
    xb
        Segment end stations [m].
    yb
        Segment end lateral positions [m].
    boxes
        The inflated obstacles.
    i
        Index of the obstacle.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return segments_hit_box_unchecked(xa, ya, xb, yb, boxes, i)


def segments_hit_box_unchecked(
    xa: FloatArray,
    ya: FloatArray,
    xb: FloatArray,
    yb: FloatArray,
    boxes: InflatedBoxes,
    i: int,
) -> BoolArray:
    """:func:`segments_hit_box` without its ``np.errstate``: call it inside one that ignores
    division by zero (axis-parallel segments).

    Parameters
    ----------
    xa
        Segment start stations [m].
    ya
        Segment start lateral positions [m].
    xb
        Segment end stations [m].
    yb
        Segment end lateral positions [m].
    boxes
        The inflated obstacles.
    i
        Index of the obstacle.
    """
    r = boxes.rate[i]
    x0 = boxes.x0[i]
    ua = xa * r - x0
    va = ya - boxes.y0[i]
    lo, hi = _slab(ua, xb * r - x0 - ua, boxes.half_length[i])
    lo2, hi2 = _slab(va, yb - ya, boxes.half_width[i])
    result: BoolArray = np.maximum(lo, lo2) <= np.minimum(hi, hi2)
    return result


def _slab(p: FloatArray, dp: FloatArray, half: float) -> tuple[FloatArray, FloatArray]:
    """Parameter interval ``t`` in [0, 1] where ``|p + t dp| <= half`` (empty: lo > hi).

    Divides by ``dp``: call under ``np.errstate(divide="ignore", invalid="ignore")``.
    """
    t1 = (-half - p) / dp
    t2 = (half - p) / dp
    moving = dp != 0.0
    inside = np.abs(p) <= half
    lo = np.where(moving, np.maximum(np.minimum(t1, t2), 0.0), np.where(inside, 0.0, 2.0))
    hi = np.where(moving, np.minimum(np.maximum(t1, t2), 1.0), np.where(inside, 1.0, -1.0))
    return lo, hi


def points_in_box(x: FloatArray, y: FloatArray, boxes: InflatedBoxes, i: int) -> BoolArray:
    """Whether ego centre points ``(x, y)`` [m] lie in inflated obstacle ``i`` (closed).

    Parameters
    ----------
    x
        Stations of the points [m].
    y
        Lateral positions of the points [m].
    boxes
        The inflated obstacles.
    i
        Index of the obstacle.
    """
    u = np.abs(x * boxes.rate[i] - boxes.x0[i])
    v = np.abs(y - boxes.y0[i])
    result: BoolArray = (u <= boxes.half_length[i]) & (v <= boxes.half_width[i])
    return result


def polyline_hits(x: FloatArray, y: FloatArray, boxes: InflatedBoxes) -> list[int]:
    """Indices of the inflated obstacles that the polyline ``(x, y)`` [m] touches.

    Parameters
    ----------
    x
        Stations of the vertices [m].
    y
        Lateral positions of the vertices [m].
    boxes
        The inflated obstacles.
    """
    if boxes.count == 0:
        return []
    hits: list[int] = []
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(boxes.count):
            s0, s1 = _segment_window(x, boxes, i)
            if s1 <= s0:
                continue
            xa, ya, xb, yb = x[s0:s1], y[s0:s1], x[s0 + 1 : s1 + 1], y[s0 + 1 : s1 + 1]
            if bool(segments_hit_box_unchecked(xa, ya, xb, yb, boxes, i).any()):
                hits.append(i)
    return hits


def _segment_window(x: FloatArray, boxes: InflatedBoxes, i: int) -> tuple[int, int]:
    """Segments ``s0 .. s1 - 1`` of the polyline through ``x`` that may reach obstacle ``i``.

    For increasing ``x``, a superset of those whose ``x`` range meets the obstacle's ``x``
    interval (grown by 1e-9 relative); other ``x`` orders get every segment.
    The exact slab test runs on the window only.
    """
    n_seg = x.size - 1
    rate = float(boxes.rate[i])
    if abs(rate) < 1e-12 or not bool(np.all(x[1:] >= x[:-1])):
        return 0, n_seg
    x0, hl = float(boxes.x0[i]), float(boxes.half_length[i])
    a, b = sorted(((x0 - hl) / rate, (x0 + hl) / rate))
    a -= 1e-9 * (1.0 + abs(a))  # generous against rounding: the slab test decides
    b += 1e-9 * (1.0 + abs(b))
    # segment s meets [a, b] iff x[s + 1] >= a and x[s] <= b
    lo = int(np.searchsorted(x, a)) - 1
    hi = int(np.searchsorted(x, b, side="right"))
    return max(lo, 0), min(hi, n_seg)


def validate_layout(
    road: Road, obstacles: Sequence[Obstacle], planner_config: PlannerConfig, ego: Ego
) -> None:
    """Check that a planning problem is well posed.

    Parameters
    ----------
    road, obstacles, planner_config, ego
        The planning problem.

    Raises
    ------
    ScenarioError
        With key ``obstacles[i].y`` or ``.x`` (obstacle off the road), ``vehicle.width`` (ego
        wider than a
        lane), ``planner.target_lane`` (no such lane), ``planner.station_step`` (longer than
        the road), ``planner.lateral_step`` (no lattice offset fits on the road) or
        ``planner.start_y`` (start off the road, or inside an inflated obstacle).
    """
    checked_boxes(road, obstacles, planner_config, ego)


def _check_layout(
    road: Road, obstacles: Sequence[Obstacle], planner_config: PlannerConfig, ego: Ego
) -> None:
    width = road.width
    for i, obstacle in enumerate(obstacles):
        if not 0.0 <= obstacle.y <= width:
            raise ScenarioError(
                f"y = {obstacle.y:g} m is outside the road (0 to {width:g} m)",
                key=f"obstacles[{i}].y",
            )
        if not 0.0 <= obstacle.x <= road.length:
            raise ScenarioError(
                f"x = {obstacle.x:g} m is beyond the road (0 to {road.length:g} m)",
                key=f"obstacles[{i}].x",
            )
    if ego.width >= road.lane_width:
        raise ScenarioError(
            f"ego width {ego.width:g} m does not fit in a {road.lane_width:g} m lane",
            key="vehicle.width",
        )
    cfg = planner_config
    if not 0 <= cfg.target_lane < road.lanes:
        raise ScenarioError(
            f"lane {cfg.target_lane} does not exist: the road has {road.lanes} lanes",
            key="planner.target_lane",
        )
    if cfg.station_step > road.length:
        raise ScenarioError(
            f"{cfg.station_step:g} m is larger than the road length {road.length:g} m",
            key="planner.station_step",
        )
    half = 0.5 * ego.width
    if cfg.lateral_step > width - ego.width:
        raise ScenarioError(
            f"{cfg.lateral_step:g} m is larger than the free road width {width - ego.width:g} m",
            key="planner.lateral_step",
        )
    nodes = (math.ceil(road.length / cfg.station_step) + 1) * (
        math.floor((width - ego.width) / cfg.lateral_step) + 1)
    if nodes > cfg.max_nodes:
        raise ScenarioError(
            f"this lattice would have {nodes:,} nodes, more than planner.max_nodes = "
            f"{cfg.max_nodes:,} (~550 bytes each): use a coarser station_step or "
            "lateral_step, or raise max_nodes",
            key="planner.station_step",
        )
    if not half <= cfg.start_y <= width - half:
        raise ScenarioError(
            f"start y = {cfg.start_y:g} m puts the ego outside the road "
            f"(its centre must lie in [{half:g}, {width - half:g}] m)",
            key="planner.start_y",
        )


def checked_boxes(
    road: Road, obstacles: Sequence[Obstacle], planner_config: PlannerConfig, ego: Ego
) -> InflatedBoxes:
    """:func:`validate_layout`, returning the inflated obstacles (``inflate``) it checked.

    Parameters
    ----------
    road
        The road.
    obstacles
        The obstacles.
    planner_config
        The planner configuration.
    ego
        The ego vehicle (footprint, speed, margin).
    """
    _check_layout(road, obstacles, planner_config, ego)
    boxes = inflate(obstacles, ego)
    if boxes.count:
        inside = (np.abs(boxes.x0) <= boxes.half_length) & (
            np.abs(planner_config.start_y - boxes.y0) <= boxes.half_width
        )
        if inside.any():
            raise ScenarioError(
                f"start is inside obstacle {int(inside.argmax())} (inflated by the ego "
                "footprint and margin)",
                key="planner.start_y",
            )
    return boxes
