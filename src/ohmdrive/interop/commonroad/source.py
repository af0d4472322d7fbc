"""The ``[road] commonroad = "PATH.xml"`` table of a TOML scenario (no commonroad import)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ohmdrive.errors import ScenarioError
from ohmdrive.schema import Table

DEFAULT_LATERAL_ACCEL = 3.0  # m/s^2, road curvature and lane change together
DEFAULT_MARGIN = 0.3  # m
#: m/s^3, lateral-jerk limit of the lane change with the road's own jerk taken off: the
#: upper end of the planner's 2-5 range (B471's overtake of a car stopped 26 m ahead needs
#: more than the TOML planner's default of 3)
DEFAULT_LATERAL_JERK = 5.0


@dataclass(frozen=True)
class CommonRoadSource:
    """Where a scenario's road, traffic and task come from.

    Attributes
    ----------
    path : Path
        The CommonRoad XML file.
    planning_problem : int or None
        Planning-problem id (None: the first in the file).
    max_lateral_accel : float
        Lateral-acceleration limit of the plan [m/s^2] (``planner.max_lateral_accel``).
    margin : float
        Safety margin around obstacles [m] (``planner.margin``).
    max_lateral_jerk : float
        Lateral-jerk limit of the plan [m/s^3] (``planner.max_lateral_jerk``), road and
        lane change together (default 5).
    """

    path: Path
    planning_problem: int | None = None
    max_lateral_accel: float = DEFAULT_LATERAL_ACCEL
    margin: float = DEFAULT_MARGIN
    max_lateral_jerk: float = DEFAULT_LATERAL_JERK


def is_commonroad(root: Table) -> bool:
    """Whether the scenario's ``[road]`` table points at a CommonRoad file.

    Parameters
    ----------
    root
        The scenario file's root table.
    """
    road = root.data.get("road")
    return isinstance(road, dict) and "commonroad" in road


def commonroad_source(root: Table, source: str) -> CommonRoadSource:
    """Read ``[road] commonroad``, ``planning_problem`` and the optional ``[planner]``
    ``max_lateral_accel``, ``margin`` and ``max_lateral_jerk``; the path is relative to the
    TOML file.

    Parameters
    ----------
    root
        The scenario file's root table.
    source
        The scenario file (the CommonRoad path is relative to it).
    """
    vehicle = root.data.get("vehicle", {})
    for key in ("vx", "vx_profile"):
        if isinstance(vehicle, dict) and key in vehicle:
            raise ScenarioError("the speed of a CommonRoad scenario comes from its plan "
                                "(initial state and goal): remove it", key=f"vehicle.{key}")
    road = root.table("road")
    raw = Path(road.string("commonroad"))
    base = Path(source).parent if source != "<inline>" else Path.cwd()
    path = raw if raw.is_absolute() else base / raw
    pp = road.integer("planning_problem") if road.has("planning_problem") else None
    road.done()
    planner = root.table("planner", {})
    a_lat = planner.number("max_lateral_accel", DEFAULT_LATERAL_ACCEL, positive=True)
    margin = planner.number("margin", DEFAULT_MARGIN, nonnegative=True)
    jerk = planner.number("max_lateral_jerk", DEFAULT_LATERAL_JERK, positive=True)
    planner.done()
    return CommonRoadSource(path=path, planning_problem=pp, max_lateral_accel=a_lat,
                            margin=margin, max_lateral_jerk=jerk)
