"""The CommonRoad solution of a simulated run (``CommonRoadSolutionWriter``).

Vehicle model KS (kinematic single track) and vehicle type 2 (BMW 320i): ohmdrive's
``commonroad2`` preset *is* that car (mass, inertia, axle distances, footprint
4.508 x 1.610 m from commonroad-vehicle-models 3.0.2), and its cornering stiffnesses make it
neutral-steer, so the kinematic model's yaw rate ``v tan(delta) / L`` matches the dynamic
plant with ``delta = atan(L r / v)``. States: the plant's centre of gravity (CommonRoad's
position; the KS feasibility check moves it back by ``b`` to the rear axle), heading,
speed ``Vx`` and that kinematic steering angle, at every step of the scenario's ``dt``,
starting at the planning problem's initial step. Cost function SM1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
VEHICLE_TYPE = "BMW_320i"  # CommonRoad vehicle type 2, ohmdrive preset "commonroad2"
VEHICLE_MODEL = "KS"
COST_FUNCTION = "SM1"
PRESET = "commonroad2"


@dataclass(frozen=True, eq=False)
class EgoTrajectory:
    """The ego at the scenario's time steps (``steps[0]`` is the initial state's)."""

    steps: NDArray[np.int64]
    x: FloatArray
    y: FloatArray
    psi: FloatArray
    v: FloatArray
    steer: FloatArray
    length: float
    width: float
    wheelbase: float

    def cr_trajectory(self) -> Any:
        """The commonroad-io ``Trajectory`` of KS states."""
        from commonroad.scenario.state import KSState
        from commonroad.scenario.trajectory import Trajectory

        states = [KSState(time_step=int(k), position=np.array([x, y]), steering_angle=float(d),
                          velocity=float(v), orientation=float(p))
                  for k, x, y, p, v, d in zip(self.steps, self.x, self.y, self.psi, self.v,
                                              self.steer, strict=True)]
        return Trajectory(initial_time_step=int(self.steps[0]), state_list=states)


def solution_xml(scenario_id: Any, problem_id: int, traj: EgoTrajectory) -> str:
    """The solution file's text (``CommonRoadSolutionWriter.dump``)."""
    from commonroad.common.solution import (
        CommonRoadSolutionWriter,
        CostFunction,
        PlanningProblemSolution,
        Solution,
        VehicleModel,
        VehicleType,
    )

    pps = PlanningProblemSolution(planning_problem_id=problem_id,
                                  vehicle_model=VehicleModel[VEHICLE_MODEL],
                                  vehicle_type=VehicleType[VEHICLE_TYPE],
                                  cost_function=CostFunction[COST_FUNCTION],
                                  trajectory=traj.cr_trajectory())
    text: str = CommonRoadSolutionWriter(Solution(scenario_id, [pps])).dump()
    return text
