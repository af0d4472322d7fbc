"""One test per documented input error."""

from __future__ import annotations

import re

import pytest

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan, smooth

ROAD = Road(lanes=2, lane_width=3.5, length=100.0)
EGO = Ego(length=4.5, width=1.8, speed=10.0, margin=0.3)


def _err(exc: pytest.ExceptionInfo[ScenarioError]) -> tuple[str | None, str]:
    return exc.value.key, exc.value.message


def test_obstacle_outside_the_road() -> None:
    obs = [Obstacle(50.0, 1.75, 4.0, 1.8), Obstacle(60.0, 7.5, 4.0, 1.8)]
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, obs, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert exc.value.key == "obstacles[1].y"
    assert "outside the road" in exc.value.message


def test_target_lane_does_not_exist() -> None:
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, [], PlannerConfig(start_y=1.75, target_lane=3), EGO)
    assert _err(exc) == ("planner.target_lane", "lane 3 does not exist: the road has 2 lanes")


def test_station_step_larger_than_road() -> None:
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, [], PlannerConfig(start_y=1.75, target_lane=0, station_step=150.0), EGO)
    assert exc.value.key == "planner.station_step"
    assert "larger than the road length" in exc.value.message


def test_lateral_step_larger_than_free_width() -> None:
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, [], PlannerConfig(start_y=1.75, target_lane=0, lateral_step=6.0), EGO)
    assert exc.value.key == "planner.lateral_step"


@pytest.mark.parametrize("start_y", [0.5, 6.5, -1.0])
def test_start_outside_the_road(start_y: float) -> None:
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, [], PlannerConfig(start_y=start_y, target_lane=0), EGO)
    assert exc.value.key == "planner.start_y"
    assert "outside the road" in exc.value.message


def test_start_inside_an_obstacle() -> None:
    obs = [Obstacle(2.0, 1.75, 4.0, 1.8)]
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, obs, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert _err(exc)[0] == "planner.start_y"
    assert "start is inside obstacle 0" in exc.value.message


def test_ego_wider_than_a_lane() -> None:
    with pytest.raises(ScenarioError) as exc:
        plan(ROAD, [], PlannerConfig(start_y=1.75, target_lane=0), Ego(4.5, 3.6, 10.0, 0.3))
    assert exc.value.key == "vehicle.width"


@pytest.mark.parametrize(
    ("factory", "key"),
    [
        (lambda: Road(0, 3.5, 100.0), "lanes"),
        (lambda: Road(2, -3.5, 100.0), "lane_width"),
        (lambda: Road(2, 3.5, 0.0), "length"),
        (lambda: Obstacle(1.0, 1.0, 0.0, 1.8), "length"),
        (lambda: Obstacle(1.0, 1.0, 4.0, -1.8), "width"),
        (lambda: Obstacle(1.0, float("nan"), 4.0, 1.8), "y"),
        (lambda: Ego(-4.5, 1.8, 10.0, 0.3), "length"),
        (lambda: Ego(4.5, 0.0, 10.0, 0.3), "width"),
        (lambda: Ego(4.5, 1.8, 0.0, 0.3), "speed"),
        (lambda: Ego(4.5, 1.8, 10.0, -0.1), "margin"),
        (lambda: PlannerConfig(1.75, 0, station_step=0.0), "station_step"),
        (lambda: PlannerConfig(1.75, 0, lateral_step=-0.25), "lateral_step"),
        (lambda: PlannerConfig(1.75, 0, method="dijkstra"), "method"),  # type: ignore[arg-type]
        (lambda: PlannerConfig(1.75, 0, smoothing="spline"), "smoothing"),  # type: ignore[arg-type]
        (lambda: PlannerConfig(1.75, 0, beta=0.0), "beta"),
        (lambda: PlannerConfig(1.75, 0, obstacle_scale=0.0), "obstacle_scale"),
    ],
)
def test_non_positive_sizes_and_unknown_options(factory: object, key: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        factory()  # type: ignore[operator]
    assert exc.value.key == key


def test_unknown_smoothing_method() -> None:
    with pytest.raises(ScenarioError) as exc:
        smooth(([0.0, 1.0], [0.0, 0.0]), "cubic", ROAD, [], EGO)  # type: ignore[arg-type]
    assert exc.value.key == "smoothing"


def test_no_path_names_the_blocking_obstacles() -> None:
    wall = [
        Obstacle(44.0, 1.75, 4.0, 1.8),
        Obstacle(80.0, 1.75, 4.0, 1.8),
        Obstacle(44.0, 5.25, 4.0, 1.8),
    ]
    with pytest.raises(NoPathError) as exc:
        plan(ROAD, wall, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert exc.value.key == "obstacles"
    m = re.fullmatch(
        r"no collision-free path: obstacles 0, 2 block the road "
        r"between x=([\d.]+) m and x=([\d.]+) m",
        exc.value.message,
    )
    assert m is not None, exc.value.message
    # inflated half length 2 + 2.25 + 0.3 = 4.55 m around x = 44
    assert float(m.group(1)) == pytest.approx(39.45, abs=0.06)
    assert float(m.group(2)) == pytest.approx(48.55, abs=0.06)
    assert str(exc.value).startswith("obstacles: no collision-free path")


def test_no_path_when_target_lane_closed_at_the_end() -> None:
    end = [Obstacle(99.0, 5.25, 4.0, 1.8)]
    with pytest.raises(NoPathError) as exc:
        plan(ROAD, end, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert "obstacle 0 blocks" in exc.value.message


@pytest.mark.parametrize(("centres", "problem"), [
    ((1.75,), "must give one centre per lane (2), got 1"),
    ((1.75, 7.5), "must lie on the road (0 < y < 7 m), got 7.5"),
    ((1.75, float("nan")), "must lie on the road (0 < y < 7 m), got nan"),
    ((5.25, 1.75), "must increase from lane 0 to lane 1, got [5.25, 1.75]"),
])
def test_measured_lane_centres_that_do_not_fit_the_road(centres: tuple[float, ...],
                                                        problem: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        Road(lanes=2, lane_width=3.5, length=100.0, centres=centres)
    assert _err(exc) == ("centres", problem)
