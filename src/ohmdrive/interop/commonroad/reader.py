"""Read a CommonRoad XML scenario (format 2020a) into ohmdrive's own typed objects.

The file is first screened as XML (root ``commonRoad``; lanelet bounds of >= 2 points;
every obstacle with a shape), so that each bad input gets one clear line naming the file;
then commonroad-io (``CommonRoadFileReader``) reads it. Positions are CommonRoad's global
``(x, y)`` [m], orientations [rad], time in steps of ``dt`` [s].
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import ScenarioError
from ohmdrive.interop.commonroad import require

FloatArray = NDArray[np.float64]
_OBSTACLE_TAGS = ("staticObstacle", "dynamicObstacle", "environmentObstacle",
                  "phantomObstacle", "obstacle")


@dataclass(frozen=True, eq=False)
class Lanelet:
    """One lanelet: its bounds, centre line and links.

    Attributes
    ----------
    id : int
        Lanelet id.
    left, right, center : ndarray, shape (N, 2)
        Left and right bounds and centre line [m], in driving direction.
    successors, predecessors : tuple of int
        Longitudinal links.
    adj_left, adj_right : int or None
        Lateral neighbours.
    adj_left_same, adj_right_same : bool
        Whether that neighbour runs in the same direction.
    """

    id: int
    left: FloatArray
    right: FloatArray
    center: FloatArray
    successors: tuple[int, ...]
    predecessors: tuple[int, ...]
    adj_left: int | None
    adj_left_same: bool
    adj_right: int | None
    adj_right_same: bool


@dataclass(frozen=True, eq=False)
class Track:
    """An obstacle: its outline in its own frame and its pose at each time step.

    A static obstacle has one pose, valid at every step. A dynamic one exists from its
    first to its last step only.

    Attributes
    ----------
    id : int
        Obstacle id.
    kind : str
        CommonRoad obstacle type (``"car"``, ``"parkedVehicle"``, ...).
    static : bool
        Static obstacle.
    outline : ndarray, shape (K, 2)
        Polygon of the shape in the obstacle's frame [m] (a circle: its 16-gon hull).
    steps : ndarray of int, shape (T,)
        Time steps of the poses.
    x, y, psi : ndarray, shape (T,)
        Pose of the shape's frame at each step [m, m, rad].
    """

    id: int
    kind: str
    static: bool
    outline: FloatArray
    steps: NDArray[np.int64]
    x: FloatArray
    y: FloatArray
    psi: FloatArray

    def footprint(self, step: int, outline: FloatArray | None = None) -> FloatArray | None:
        """Global polygon (K, 2) at time step ``step``, None where the obstacle does not exist.

        Parameters
        ----------
        step
            Time step.
        outline
            Points in the obstacle's frame to place instead of :attr:`outline` (its edges
            sampled more densely, say).
        """
        if self.static:
            k = 0
        else:
            k = int(step - self.steps[0])
            if k < 0 or k >= self.steps.size:
                return None
        c, s = np.cos(self.psi[k]), np.sin(self.psi[k])
        rot = np.array([[c, -s], [s, c]])
        shape = self.outline if outline is None else outline
        out: FloatArray = shape @ rot.T + np.array([self.x[k], self.y[k]])
        return out

    @property
    def last_step(self) -> float:
        """Last step at which the obstacle exists (``inf`` for a static one)."""
        return float("inf") if self.static else float(self.steps[-1])


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[lo, hi]``.

    Attributes
    ----------
    lo
        Lower end.
    hi
        Upper end.
    """

    lo: float
    hi: float

    def contains(self, value: float, tol: float = 1e-9) -> bool:
        """Whether ``value`` lies in the interval (within ``tol``).

        Parameters
        ----------
        value
            The value.
        tol
            Tolerance.
        """
        return self.lo - tol <= value <= self.hi + tol


@dataclass(frozen=True, eq=False)
class Goal:
    """One goal state of a planning problem (reaching any one of them is enough).

    Attributes
    ----------
    steps : Interval
        Time steps at which the goal counts.
    velocity, orientation : Interval or None
        Velocity [m/s] and orientation [rad] intervals, if given.
    polygons : tuple of ndarray (K, 2)
        Goal position as polygons [m] (empty: no position, a goal in time only).
    lanelets : tuple of int
        ``lanelets_of_goal_position`` (or the lanelets under the goal polygons).
    """

    steps: Interval
    velocity: Interval | None
    orientation: Interval | None
    polygons: tuple[FloatArray, ...]
    lanelets: tuple[int, ...]


@dataclass(frozen=True)
class Start:
    """Initial state of the ego: position [m], heading [rad], speed [m/s], time step.

    Attributes
    ----------
    x
        Global x [m].
    y
        Global y [m].
    psi
        Heading [rad].
    v
        Speed [m/s].
    step
        Time step of the initial state.
    """

    x: float
    y: float
    psi: float
    v: float
    step: int


@dataclass(frozen=True, eq=False)
class Task:
    """A CommonRoad scenario with the planning problem to solve.

    Attributes
    ----------
    source : str
        The file.
    scenario_id : str
        ``scenario.scenario_id`` (the benchmark id a solution must name).
    dt : float
        Time step [s].
    lanelets : dict of int to Lanelet
        The lanelet network.
    obstacles : tuple of Track
        Static and dynamic obstacles.
    problem_id : int
        Id of the chosen planning problem.
    start : Start
        Its initial state.
    goals : tuple of Goal
        Its goal region.
    cr_scenario, cr_problem : object
        The commonroad-io objects (for CommonRoad's own checks).
    """

    source: str
    scenario_id: str
    dt: float
    lanelets: dict[int, Lanelet]
    obstacles: tuple[Track, ...]
    problem_id: int
    start: Start
    goals: tuple[Goal, ...]
    cr_scenario: Any
    cr_problem: Any


def _screen_xml(path: Path) -> None:
    """Reject what is not CommonRoad XML, and the malformed parts commonroad-io trips over."""
    try:
        head = path.read_bytes()[:256]
    except OSError as exc:
        raise ScenarioError(f"cannot read the file: {exc.strerror}", file=str(path)) from None
    if path.suffix.lower() == ".pb" or not head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"<"):
        raise ScenarioError("not a CommonRoad XML file (a CommonRoad protobuf file or another "
                            "format: ohmdrive reads CommonRoad XML, format 2020a)",
                            file=str(path))
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(f"not a CommonRoad XML file: {exc}", file=str(path)) from None
    if root.tag != "commonRoad":
        raise ScenarioError(f"not a CommonRoad XML file: the root element is <{root.tag}>, "
                            "not <commonRoad>", file=str(path))
    for lanelet in root.findall("lanelet"):
        for bound in ("leftBound", "rightBound"):
            b = lanelet.find(bound)
            n = 0 if b is None else len(b.findall("point"))
            if n < 2:
                raise ScenarioError(f"its {bound} has {n} vertices (a lanelet needs >= 2)",
                                    key=f"lanelet {lanelet.get('id')}", file=str(path))
    for tag in _OBSTACLE_TAGS:
        for obstacle in root.findall(tag):
            shape = obstacle.find("shape")
            if shape is None or len(shape) == 0:
                raise ScenarioError("has no shape", key=f"obstacle {obstacle.get('id')}",
                                    file=str(path))
    if next(root.iter("planningProblem"), None) is None:
        raise ScenarioError("the scenario has no planning problem", key="planningProblem",
                            file=str(path))


def _polygon(shape: Any) -> list[FloatArray]:
    """Polygons (K, 2) of a commonroad-io shape (a ShapeGroup gives several)."""
    if hasattr(shape, "shapes"):
        return [p for sub in shape.shapes for p in _polygon(sub)]
    poly = shape.shapely_object  # Rectangle, Polygon and Circle all give a shapely Polygon
    return [np.asarray(poly.exterior.coords, dtype=np.float64)[:-1]]


def _outline(shape: Any) -> FloatArray:
    """Outline of an obstacle shape in its own frame (commonroad-io shapes are centred)."""
    name = type(shape).__name__
    if name == "Rectangle":
        hl, hw = 0.5 * shape.length, 0.5 * shape.width
        return np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    if name == "Circle":
        a = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        r = shape.radius / np.cos(np.pi / 16)  # the 16-gon that contains the circle
        return np.column_stack([r * np.cos(a), r * np.sin(a)])
    parts = _polygon(shape)
    verts = np.asarray(np.concatenate(parts), dtype=np.float64)
    if len(parts) > 1:  # a shape group: its convex hull, one valid polygon that holds all
        import shapely

        hull = shapely.MultiPoint(verts).convex_hull
        return np.asarray(hull.exterior.coords, dtype=np.float64)[:-1]
    return verts


def _track(obstacle: Any, static: bool) -> Track:
    shape = obstacle.obstacle_shape
    outline = _outline(shape)
    if type(shape).__name__ in ("Rectangle", "Circle"):  # centre and orientation in the frame
        centre = np.asarray(shape.center, dtype=np.float64)
        rot0 = float(getattr(shape, "orientation", 0.0))
        c, s = np.cos(rot0), np.sin(rot0)
        outline = outline @ np.array([[c, -s], [s, c]]).T + centre
    states = [obstacle.initial_state]
    if not static and obstacle.prediction is not None:
        trajectory = getattr(obstacle.prediction, "trajectory", None)
        if trajectory is None:
            raise ScenarioError("has a set-based prediction (occupancy sets); ohmdrive reads "
                                "trajectory predictions only",
                                key=f"obstacle {obstacle.obstacle_id}")
        states += list(trajectory.state_list)
    steps = np.array([int(st.time_step) for st in states], dtype=np.int64)
    pos = np.array([np.asarray(st.position, dtype=np.float64) for st in states])
    psi = np.array([float(getattr(st, "orientation", 0.0) or 0.0) for st in states])
    return Track(id=int(obstacle.obstacle_id), kind=str(obstacle.obstacle_type.value),
                 static=static, outline=outline, steps=steps, x=pos[:, 0], y=pos[:, 1],
                 psi=psi)


def _lanelet(ll: Any) -> Lanelet:
    def arr(v: Any) -> FloatArray:
        return np.asarray(v, dtype=np.float64)

    return Lanelet(id=int(ll.lanelet_id), left=arr(ll.left_vertices),
                   right=arr(ll.right_vertices), center=arr(ll.center_vertices),
                   successors=tuple(int(i) for i in ll.successor or ()),
                   predecessors=tuple(int(i) for i in ll.predecessor or ()),
                   adj_left=ll.adj_left, adj_left_same=bool(ll.adj_left_same_direction),
                   adj_right=ll.adj_right, adj_right_same=bool(ll.adj_right_same_direction))


def _interval(value: Any) -> Interval | None:
    if value is None:
        return None
    if hasattr(value, "start"):
        return Interval(float(value.start), float(value.end))
    return Interval(float(value), float(value))


def _goal(state: Any, lanelets: list[int]) -> Goal:
    position = getattr(state, "position", None)
    polygons = tuple(_polygon(position)) if position is not None else ()
    steps = _interval(getattr(state, "time_step", None)) or Interval(0.0, float("inf"))
    return Goal(steps=steps, velocity=_interval(getattr(state, "velocity", None)),
                orientation=_interval(getattr(state, "orientation", None)),
                polygons=polygons, lanelets=tuple(lanelets))


def read_task(path: str | Path, problem_id: int | None = None) -> Task:
    """Read a CommonRoad scenario and pick one planning problem.

    Parameters
    ----------
    path
        CommonRoad XML file (format 2020a).
    problem_id
        Planning-problem id; None takes the first one in the file.

    Returns
    -------
    Task
        The scenario in ohmdrive's types, with the commonroad-io objects kept.

    Raises
    ------
    ScenarioError
        For a file that is not CommonRoad XML (or is protobuf), a lanelet with fewer than 2
        vertices, an obstacle without a shape, no planning problem, an unknown
        ``problem_id``, or a missing extra. The message names the file.
    """
    path = Path(path)
    require("commonroad", str(path))
    _screen_xml(path)
    from commonroad.common.file_reader import CommonRoadFileReader

    try:
        scenario, problems = CommonRoadFileReader(str(path)).open()
    except Exception as exc:  # commonroad-io raises bare exceptions on malformed files
        raise ScenarioError(f"commonroad-io cannot read it: {type(exc).__name__}: {exc}",
                            file=str(path)) from None
    table = problems.planning_problem_dict
    if not table:
        raise ScenarioError("the scenario has no planning problem", key="planningProblem",
                            file=str(path))
    if problem_id is None:
        problem_id = int(next(iter(table)))
    if problem_id not in table:
        known = ", ".join(str(k) for k in table)
        raise ScenarioError(f"no planning problem {problem_id} (the file has: {known})",
                            key="planning_problem", file=str(path))
    pp = table[problem_id]
    st = pp.initial_state
    start = Start(float(st.position[0]), float(st.position[1]), float(st.orientation),
                  float(st.velocity), int(st.time_step))
    goal_lanelets = pp.goal.lanelets_of_goal_position or {}
    goals = tuple(_goal(s, list(goal_lanelets.get(i, [])))
                  for i, s in enumerate(pp.goal.state_list))
    net = scenario.lanelet_network
    lanelets = {int(ll.lanelet_id): _lanelet(ll) for ll in net.lanelets}
    try:
        obstacles = tuple([_track(o, True) for o in scenario.static_obstacles]
                          + [_track(o, False) for o in scenario.dynamic_obstacles])
    except ScenarioError as exc:
        raise exc.in_file(str(path)) from None
    return Task(source=str(path), scenario_id=str(scenario.scenario_id), dt=float(scenario.dt),
                lanelets=lanelets, obstacles=obstacles, problem_id=int(problem_id),
                start=start, goals=goals, cr_scenario=scenario, cr_problem=pp)
