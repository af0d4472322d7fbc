"""The CommonRoad solution of a simulated run (``CommonRoadSolutionWriter``).

Vehicle model KS (kinematic single track); the vehicle type is the CommonRoad car whose
parameters the simulated car has (:data:`VEHICLE_TYPES`: ohmdrive's presets ``commonroad1``
to ``commonroad3`` are CommonRoad's vehicles 1-3; any other car is refused). The default,
type 2 (BMW 320i): ohmdrive's ``commonroad2`` preset *is* that car (mass, inertia, axle
distances, footprint 4.508 x 1.610 m from commonroad-vehicle-models 3.0.2), and the presets'
cornering stiffnesses (proportional to the static axle loads) make them neutral-steer, so
the kinematic model's yaw rate ``v tan(delta) / L`` matches the dynamic plant with
``delta = atan(L r / v)``. States: the plant's centre of gravity (CommonRoad's
position; the KS feasibility check moves it back by ``b`` to the rear axle), heading,
speed ``Vx`` and that kinematic steering angle, at every step of the scenario's ``dt``,
starting at the planning problem's initial step. Cost function SM1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import ScenarioError
from ohmdrive.params import PRESETS, VehicleParams

FloatArray = NDArray[np.float64]
#: ohmdrive preset -> CommonRoad vehicle type (commonroad-vehicle-models 3.0.2, vehicles 1-3)
VEHICLE_TYPES = {"commonroad1": "FORD_ESCORT", "commonroad2": "BMW_320i",
                 "commonroad3": "VW_VANAGON"}
VEHICLE_MODEL = "KS"
COST_FUNCTION = "SM1"
PRESET = "commonroad2"


def vehicle_type_of(params: VehicleParams) -> str:
    """The CommonRoad vehicle type whose parameters ``params`` are.

    Parameters
    ----------
    params
        Vehicle parameters.

    Raises
    ------
    ScenarioError
        For a car that is none of them (a solution must name the car it was driven with).
    """
    for preset, kind in VEHICLE_TYPES.items():
        if params == PRESETS[preset]:
            return kind
    raise ScenarioError("a CommonRoad solution names a CommonRoad vehicle: use preset "
                        f"{', '.join(VEHICLE_TYPES)} without parameter overrides",
                        key="vehicle.preset")


@dataclass(frozen=True, eq=False)
class EgoTrajectory:
    """The ego at the scenario's time steps (``steps[0]`` is the initial state's).

    Attributes
    ----------
    steps
        CommonRoad time steps.
    x
        Global x of the CG [m].
    y
        Global y of the CG [m].
    psi
        Heading [rad].
    v
        Speed [m/s].
    steer
        Road-wheel angle [rad].
    length
        Vehicle length [m].
    width
        Vehicle width [m].
    wheelbase
        Wheelbase [m].
    vehicle_type
        CommonRoad vehicle type of the solution.
    """

    steps: NDArray[np.int64]
    x: FloatArray
    y: FloatArray
    psi: FloatArray
    v: FloatArray
    steer: FloatArray
    length: float
    width: float
    wheelbase: float
    vehicle_type: str = "BMW_320i"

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
    """The solution file's text (``CommonRoadSolutionWriter.dump``).

    Parameters
    ----------
    scenario_id
        The CommonRoad scenario id.
    problem_id
        Planning problem id.
    traj
        The ego trajectory.
    """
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
                                  vehicle_type=VehicleType[traj.vehicle_type],
                                  cost_function=CostFunction[COST_FUNCTION],
                                  trajectory=traj.cr_trajectory())
    text: str = CommonRoadSolutionWriter(Solution(scenario_id, [pps])).dump()
    return text
