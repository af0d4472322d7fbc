"""Judge an ego trajectory with CommonRoad's drivability checker (commonroad-dc 2025.4).

- collision: ``create_collision_checker(scenario)``, sliced at every step
  (``time_slice``), against the ego's oriented box (``pycrcc.RectOBB``);
- road departure: the ego box against ``create_road_boundary_obstacle(scenario,
  method="obb_rectangles")`` (the full helper needs the non-free ``triangle`` package);
- goal reached: ``PlanningProblem.goal_reached``;
- feasible: ``trajectory_feasibility`` for the KS model of the solution's vehicle type;
- min_clearance_m: smallest distance (shapely) between the ego box and any obstacle that
  exists at the same step.
"""

from __future__ import annotations

import importlib
import math
from typing import Any

import numpy as np

from ohmdrive.interop.commonroad.reader import Task
from ohmdrive.interop.commonroad.solution import VEHICLE_MODEL, EgoTrajectory


def _box(x: float, y: float, psi: float, length: float, width: float) -> Any:
    import shapely

    c, s = math.cos(psi), math.sin(psi)
    hl, hw = 0.5 * length, 0.5 * width
    pts = [(x + c * a - s * b, y + s * a + c * b)
           for a, b in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]
    return shapely.Polygon(pts)


def check(task: Task, traj: EgoTrajectory, cr_trajectory: Any | None = None
          ) -> dict[str, Any]:
    """The drivability checks of ``traj`` in ``task``'s scenario.

    Parameters
    ----------
    task
        The scenario and planning problem.
    traj
        The ego trajectory (box centre, heading, speed, steering) at the scenario's steps.
    cr_trajectory
        The commonroad-io trajectory to judge (default: ``traj``'s own); a solution read back
        with ``CommonRoadSolutionReader`` is re-checked through this.

    Returns
    -------
    dict
        ``collision``, ``first_collision_step``, ``road_departure``,
        ``first_departure_step``, ``goal_reached``, ``feasible``, ``min_clearance_m``.
    """
    import shapely
    from commonroad.common.solution import VehicleType
    from commonroad_dc.boundary.boundary import create_road_boundary_obstacle
    from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
        create_collision_checker,
    )
    from commonroad_dc.feasibility.feasibility_checker import trajectory_feasibility
    from commonroad_dc.feasibility.vehicle_dynamics import VehicleDynamics

    # imported by name: the package's pycrcc.pyi is not valid Python for type checkers
    pycrcc: Any = importlib.import_module("commonroad_dc.pycrcc")
    scenario = task.cr_scenario
    trajectory = cr_trajectory if cr_trajectory is not None else traj.cr_trajectory()
    states = trajectory.state_list
    obstacles = create_collision_checker(scenario)
    _, boundary_sg = create_road_boundary_obstacle(scenario, method="obb_rectangles")
    boundary = pycrcc.CollisionChecker()
    boundary.add_collision_object(boundary_sg)
    first_collision = first_departure = None
    clearance = math.inf
    for st in states:
        k = int(st.time_step)
        x, y = float(st.position[0]), float(st.position[1])
        psi = float(st.orientation)
        rect = pycrcc.RectOBB(0.5 * traj.length, 0.5 * traj.width, psi, x, y)
        if first_collision is None and obstacles.time_slice(k).collide(rect):
            first_collision = k
        if first_departure is None and boundary.collide(rect):
            first_departure = k
        ego = _box(x, y, psi, traj.length, traj.width)
        for tr in task.obstacles:
            poly = tr.footprint(k)
            if poly is not None:
                clearance = min(clearance, float(shapely.distance(ego, shapely.Polygon(poly))))
    reached = bool(task.cr_problem.goal_reached(trajectory)[0])
    vehicle_type = traj.vehicle_type
    dynamics = VehicleDynamics.from_model(_model(VEHICLE_MODEL), VehicleType[vehicle_type])
    feasible, _ = trajectory_feasibility(trajectory, dynamics, task.dt)
    return {"collision": first_collision is not None, "first_collision_step": first_collision,
            "road_departure": first_departure is not None,
            "first_departure_step": first_departure, "goal_reached": reached,
            "feasible": bool(feasible),
            "min_clearance_m": None if not math.isfinite(clearance) else round(clearance, 4),
            "steps": [int(states[0].time_step), int(states[-1].time_step)],
            "vehicle_model": VEHICLE_MODEL, "vehicle_type": vehicle_type}


def _model(name: str) -> Any:
    from commonroad.common.solution import VehicleModel

    return VehicleModel[name]


def steps_in_goal(task: Task, traj: EgoTrajectory) -> np.ndarray:
    """Indices of the trajectory states that reach the goal (commonroad-io's ``is_reached``).

    Parameters
    ----------
    task
        The CommonRoad task (scenario and planning problem).
    traj
        The ego trajectory.
    """
    states = traj.cr_trajectory().state_list
    goal = task.cr_problem.goal
    return np.array([i for i, st in enumerate(states) if goal.is_reached(st)], dtype=np.int64)
