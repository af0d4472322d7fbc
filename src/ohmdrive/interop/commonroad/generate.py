"""ohmdrive's own small CommonRoad scenarios, written with commonroad-io.

``scripts/make_commonroad_scenarios.py`` writes them to ``src/ohmdrive/scenarios/commonroad/``;
the tests write them to a temporary folder. All use ``dt = 0.1 s`` and 3.5 m lanes.

- ``straight-stopped-car``: a straight two-lane road (one direction), a stopped car in the
  ego lane 50 m ahead; the goal lies beyond it in the ego lane.
- ``curve-slow-car``: a left curve of radius 120 m, two lanes in the ego's direction and one
  oncoming lane with a car coming; a car ahead in the ego lane at 9 m/s, the ego at 14 m/s.
- ``merge``: an on-ramp beside the main lane that ends after 80 m; a car on the main lane
  5 m ahead of the ego at the ego's speed, so that the ego must yield (slow down and merge
  behind it); the goal is on the main lane after the merge.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.interop.commonroad import require

FloatArray = NDArray[np.float64]
LANE = 3.5  # m
DT = 0.1  # s


def _line(x0: float, x1: float, y: float, n: int = 41) -> FloatArray:
    return np.column_stack([np.linspace(x0, x1, n), np.full(n, y)])


def _arc(radius: float, angle: float, offset: float, start: float = 0.0, n: int = 121
         ) -> FloatArray:
    """Points of a left arc (centre at (start, radius)), ``offset`` to the left of the
    reference circle, after a straight of length ``start``."""
    a = np.linspace(0.0, angle, n)
    r = radius - offset
    return np.column_stack([start + r * np.sin(a), radius - r * np.cos(a)])


def _lanelet(lid: int, right: FloatArray, left: FloatArray, **links: Any) -> Any:
    from commonroad.scenario.lanelet import Lanelet, LaneletType

    return Lanelet(left_vertices=left, center_vertices=0.5 * (left + right),
                   right_vertices=right, lanelet_id=lid, lanelet_type={LaneletType.URBAN},
                   **links)


def _state(x: float, y: float, psi: float, v: float, k: int) -> Any:
    from commonroad.scenario.state import InitialState

    return InitialState(position=np.array([x, y]), orientation=psi, velocity=v, time_step=k,
                        yaw_rate=0.0, slip_angle=0.0, acceleration=0.0)


def _car(oid: int, poses: list[tuple[float, float, float, float]]) -> Any:
    from commonroad.geometry.shape import Rectangle
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType
    from commonroad.scenario.state import CustomState
    from commonroad.scenario.trajectory import Trajectory

    shape = Rectangle(4.5, 1.8)
    states = [CustomState(position=np.array([x, y]), orientation=p, velocity=v, time_step=k)
              for k, (x, y, p, v) in enumerate(poses) if k > 0]
    x0, y0, p0, v0 = poses[0]
    return DynamicObstacle(oid, ObstacleType.CAR, shape, _state(x0, y0, p0, v0, 0),
                           TrajectoryPrediction(Trajectory(1, states), shape))


def _problem(pid: int, start: tuple[float, float, float, float], centre: tuple[float, float],
             size: tuple[float, float], heading: float, steps: tuple[int, int]) -> Any:
    from commonroad.common.util import AngleInterval, Interval
    from commonroad.geometry.shape import Rectangle
    from commonroad.planning.goal import GoalRegion
    from commonroad.planning.planning_problem import PlanningProblem
    from commonroad.scenario.state import CustomState

    goal = CustomState(position=Rectangle(size[0], size[1], np.array(centre), heading),
                       time_step=Interval(*steps),
                       orientation=AngleInterval(heading - 0.5, heading + 0.5))
    return PlanningProblem(pid, _state(*start, 0), GoalRegion([goal]))


def _write(path: Path, name: str, lanelets: list[Any], obstacles: list[Any], problem: Any
           ) -> Path:
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile
    from commonroad.planning.planning_problem import PlanningProblemSet
    from commonroad.scenario.scenario import Scenario, ScenarioID, Tag

    scenario = Scenario(DT, ScenarioID(country_id="ZAM", map_name=name, map_id=1,
                                       obstacle_behavior="T", prediction_id=1))
    scenario.add_objects(lanelets)
    scenario.add_objects(obstacles)
    path.parent.mkdir(parents=True, exist_ok=True)
    CommonRoadFileWriter(scenario, PlanningProblemSet([problem]), author="ohmdrive",
                         affiliation="ohmdrive", source="ohmdrive generate.py",
                         tags={Tag.SIMULATED}).write_to_file(
        str(path), OverwriteExistingFile.ALWAYS)
    return path


def straight_stopped_car(path: Path) -> Path:
    """Two same-direction lanes, 200 m; a stopped car in the ego lane at x = 60 m.

    Parameters
    ----------
    path
        The XML file to write.
    """
    require("commonroad")
    from commonroad.geometry.shape import Rectangle
    from commonroad.scenario.obstacle import ObstacleType, StaticObstacle

    r0, r1, r2 = _line(0, 200, 0), _line(0, 200, LANE), _line(0, 200, 2 * LANE)
    lanes = [_lanelet(1, r0, r1, adjacent_left=2, adjacent_left_same_direction=True),
             _lanelet(2, r1, r2, adjacent_right=1, adjacent_right_same_direction=True)]
    parked = StaticObstacle(10, ObstacleType.PARKED_VEHICLE, Rectangle(4.5, 1.8),
                            _state(60.0, 0.5 * LANE, 0.0, 0.0, 0))
    pp = _problem(100, (10.0, 0.5 * LANE, 0.0, 15.0), (150.0, 0.5 * LANE), (40.0, LANE), 0.0,
                  (60, 120))
    return _write(path, "ohmdrive-straight-stopped-car", lanes, [parked], pp)


def curve_slow_car(path: Path) -> Path:
    """A left curve (R = 120 m, 1.2 rad) with two ego-direction lanes and an oncoming lane.

    Parameters
    ----------
    path
        The XML file to write.
    """
    require("commonroad")
    radius, angle = 120.0, 1.2
    b0, b1, b2, b3 = (_arc(radius, angle, k * LANE) for k in range(4))
    lanes = [_lanelet(1, b0, b1, adjacent_left=2, adjacent_left_same_direction=True),
             _lanelet(2, b1, b2, adjacent_right=1, adjacent_right_same_direction=True,
                      adjacent_left=3, adjacent_left_same_direction=False),
             _lanelet(3, b3[::-1], b2[::-1], adjacent_left=2,
                      adjacent_left_same_direction=False)]

    def pose(offset: float, s: float, sign: float) -> tuple[float, float, float]:
        a = s / (radius - offset)
        r = radius - offset
        return r * np.sin(a), radius - r * np.cos(a), a if sign > 0 else a + np.pi

    steps = 100
    slow = [(*pose(0.5 * LANE, 35.0 + 9.0 * DT * k, 1), 9.0) for k in range(steps + 1)]
    length = (radius - 2.5 * LANE) * angle
    oncoming = [(*pose(2.5 * LANE, length - 15.0 - 12.0 * DT * k, -1), 12.0)
                for k in range(steps + 1)]
    slow_t = [(x, y, p, v) for x, y, p, v in slow]
    onc_t = [(x, y, p, v) for x, y, p, v in oncoming]
    gx, gy, gp = pose(0.5 * LANE, 120.0, 1)
    pp = _problem(100, (*pose(0.5 * LANE, 5.0, 1), 14.0), (gx, gy), (30.0, LANE), gp,
                  (60, 100))
    return _write(path, "ohmdrive-curve-slow-car", lanes,
                  [_car(20, slow_t), _car(21, onc_t)], pp)


def merge(path: Path, goal_x: float = 120.0, steps: tuple[int, int] = (80, 170)) -> Path:
    """An on-ramp (lanelet 1) beside the main lane (2) for 80 m; the main lane goes on (3).

    The car on the main lane starts 5 m ahead of the ego, centre to centre (about 0.5 m
    from the ego's front to the car's rear), at the ego's 12 m/s, and drives on to the end
    of the goal's time window: no merge at constant speed keeps the margin, so the ego has
    to slow down and merge behind it.

    Parameters
    ----------
    path
        The XML file to write.
    goal_x
        Centre of the 40 m goal rectangle on the main lane [m].
    steps
        The goal's time steps (the car's trajectory runs to the last).
    """
    require("commonroad")
    lanes = [_lanelet(1, _line(0, 80, 0), _line(0, 80, LANE), adjacent_left=2,
                      adjacent_left_same_direction=True),
             _lanelet(2, _line(0, 80, LANE), _line(0, 80, 2 * LANE), adjacent_right=1,
                      adjacent_right_same_direction=True, successor=[3]),
             _lanelet(3, _line(80, 200, LANE), _line(80, 200, 2 * LANE), predecessor=[2])]
    car = [(10.0 + 12.0 * DT * k, 1.5 * LANE, 0.0, 12.0) for k in range(steps[1] + 1)]
    pp = _problem(100, (5.0, 0.5 * LANE, 0.0, 12.0), (goal_x, 1.5 * LANE), (40.0, LANE), 0.0,
                  steps)
    return _write(path, "ohmdrive-merge", lanes, [_car(30, car)], pp)


SCENARIOS: dict[str, Callable[[Path], Path]] = {
    "straight-stopped-car": straight_stopped_car,
    "curve-slow-car": curve_slow_car,
    "merge": merge,
}
"""Name -> writer of each shipped scenario."""


def write_all(folder: Path) -> list[Path]:
    """Write every scenario of :data:`SCENARIOS` to ``folder/NAME.xml``.

    Parameters
    ----------
    folder
        The folder to write to.
    """
    return [make(Path(folder) / f"{name}.xml") for name, make in SCENARIOS.items()]
