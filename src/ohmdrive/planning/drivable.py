"""Plans a car can drive: network, smoothing and the drivability bounds as one call.

:func:`plan_path` plans on the resistance network, smooths with ``config.smoothing``
(``"qp"``: the piecewise-jerk optimizer inside the network's corridor; ``"g2"``, ``"paper"``:
blends), checks the oriented footprint against every obstacle and the path against the
bounds of :mod:`ohmdrive.planning.bounds`. A path that breaks a bound is a
:class:`ohmdrive.errors.NoPathError` naming the bound and where, unless
``config.allow_over_limit`` (then it is returned, flagged ``over_limit``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ohmdrive.planning.bounds import Drivability, DriveBounds, assess, curvature_and_rate
from ohmdrive.planning.footprint import clearances
from ohmdrive.planning.network import Plan, PlannerConfig, drive_bounds, plan
from ohmdrive.planning.path import Path
from ohmdrive.planning.road import Ego, Obstacle, Road
from ohmdrive.planning.smoothing import smooth


@dataclass(frozen=True)
class DrivablePlan:
    """A raw network plan, its smoothed path and the path's drivability.

    Attributes
    ----------
    plan
        The network's raw path and branches.
    path
        The smoothed path.
    drivability
        Peak lateral acceleration and jerk, and the bound they break (if any).
    over_limit
        True when the path breaks a bound (returned only with ``allow_over_limit``).
    """

    plan: Plan
    path: Path
    drivability: Drivability
    over_limit: bool


def path_drivability(path: Path, bounds: DriveBounds) -> Drivability:
    """Peak lateral acceleration and jerk of ``path`` at ``bounds.speed`` and the first bound
    it breaks; a ``"paper"`` blend's curvature steps count as unbounded jerk.

    Parameters
    ----------
    path
        The path.
    bounds
        The bounds to check it against.
    """
    xs, dy, d2y, d3y = path.check_derivatives()
    kappa, rate = curvature_and_rate(dy, d2y, d3y)
    steps = path.curvature_steps()
    if steps.size:
        xs = np.concatenate((xs, steps))
        kappa = np.concatenate((kappa, np.zeros(steps.size)))
        rate = np.concatenate((rate, np.full(steps.size, np.inf)))
    return assess(xs, kappa, rate, bounds)


def smooth_plan(
    raw: Plan, road: Road, obstacles: Sequence[Obstacle], config: PlannerConfig, ego: Ego
) -> Path:
    """Smooth the network path with ``config.smoothing`` under the config's bounds.

    Parameters
    ----------
    raw
        The network (raw) plan.
    road
        The road.
    obstacles
        The obstacles.
    config
        The planner configuration.
    ego
        The ego vehicle (footprint, speed, margin).
    """
    bounds = drive_bounds(config, ego)
    if config.smoothing == "qp":
        from ohmdrive.planning.qp import optimize_path

        return optimize_path(raw, road, obstacles, config, ego, bounds)
    return smooth(raw, config.smoothing, road, obstacles, ego,
                  max_curvature=bounds.max_curvature,
                  max_curvature_rate=bounds.max_curvature_rate)


def plan_path(
    road: Road, obstacles: Sequence[Obstacle], config: PlannerConfig, ego: Ego
) -> DrivablePlan:
    """Plan, smooth and check a lane change.

    Parameters
    ----------
    road, obstacles, config, ego
        The planning problem (``config`` holds the method, smoothing and bounds).

    Returns
    -------
    DrivablePlan
        The plan, the path and its drivability.

    Raises
    ------
    ScenarioError
        For an invalid layout.
    NoPathError
        If no collision-free path exists, the optimizer finds none in the corridor, or the
        path breaks a bound (key: the bound) and ``config.allow_over_limit`` is false.
    """
    raw = plan(road, obstacles, config, ego)
    path = smooth_plan(raw, road, obstacles, config, ego)
    drive = path_drivability(path, drive_bounds(config, ego))
    if drive.violation is not None and not config.allow_over_limit:
        from ohmdrive.planning.bounds import over_limit_error

        raise over_limit_error(drive, config.smoothing)
    return DrivablePlan(raw, path, drive, drive.violation is not None)


def path_metrics(
    planned: DrivablePlan, road: Road, obstacles: Sequence[Obstacle], ego: Ego
) -> dict[str, Any]:
    """The figures ``ohmdrive plan`` prints and writes to ``plan.json``.

    Peak lateral acceleration and jerk (and where), the minimum signed distance between the
    oriented ego footprint and each obstacle (and the margin it must keep), the arc length,
    the number of lane changes, the network resistance and the over-limit flag.

    Parameters
    ----------
    planned
        The drivable plan.
    road
        The road.
    obstacles
        The obstacles.
    ego
        The ego vehicle (footprint, speed, margin).
    """
    path, drive = planned.path, planned.drivability
    xs = path.check_points()
    y, dy, _ = path.evaluate(xs)
    arc = float(np.sum(np.hypot(np.diff(xs), np.diff(y))))
    clear = clearances(path.x, path.y, path.psi, obstacles, ego)
    return {
        "method": planned.plan.method,
        "smoothing": path.method,
        "resistance": planned.plan.resistance,
        "peak_lateral_accel": drive.peak_lateral_accel,
        "peak_lateral_accel_x": drive.x_accel,
        "peak_lateral_jerk": drive.peak_lateral_jerk,
        "peak_lateral_jerk_x": drive.x_jerk,
        "length": arc,
        "lane_changes": count_lane_changes(path, road),
        "margin": ego.margin,
        "clearance": [{"obstacle": i, "distance": d, "x": x}
                      for i, (d, x) in enumerate(clear)],
        "over_limit": planned.over_limit,
        "violation": None if drive.violation is None else
        {"key": drive.violation[0], "message": drive.violation[1]},
        "peak_heading": float(np.max(np.abs(np.arctan(dy)), initial=0.0)),
    }


def count_lane_changes(path: Path, road: Road) -> int:
    """How often the ego centre moves into another lane along the path's samples.

    Parameters
    ----------
    path
        The path.
    road
        The road.
    """
    return int(np.count_nonzero(np.diff(road.lane_of(path.y))))
