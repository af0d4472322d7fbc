"""Plan, drive, write and check a CommonRoad task: what ``ohmdrive plan|simulate FILE.xml`` do.

Defaults for a CommonRoad file given directly (docs/commonroad.md): vehicle preset
``commonroad2`` (the BMW 320i of the solution), the ``bicycle`` plant, the ``rbf-ftc``
controller with the robust tuning of docs/control.md (:data:`ROBUST_RBF_FTC`), the first
planning problem, RK4 at 0.01 s (refined for low speeds).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ohmdrive.errors import NoPathError, ScenarioError
from ohmdrive.faults import Actuator, ActuatorFaultKind
from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.interop.commonroad import require
from ohmdrive.interop.commonroad.check import check, steps_in_goal
from ohmdrive.interop.commonroad.drive import (
    FootPointReference,
    GlobalClosedLoop,
    LocalFrameController,
    LocalPath,
)
from ohmdrive.interop.commonroad.planner import CRPlan, PlanOptions, plan_task
from ohmdrive.interop.commonroad.reader import Task, read_task
from ohmdrive.interop.commonroad.solution import (
    PRESET,
    EgoTrajectory,
    solution_xml,
    vehicle_type_of,
)
from ohmdrive.interop.commonroad.source import CommonRoadSource
from ohmdrive.scenario import Scenario, _make_controller, apply_overrides, parse_scenario
from ohmdrive.sim.result import SimulationResult
from ohmdrive.sim.simulate import simulate
from ohmdrive.vehicle import BicycleModel, NonlinearModel, VehicleModel
from ohmdrive.vehicle.base import lateral_coefficients

DEFAULT_CONTROLLER = "rbf-ftc"
#: The robust rbf-ftc tuning of docs/control.md (scenarios/lane-change-nonlinear.toml):
#: a preview point 0.2 s ahead, theta^ from half the nominal gain within [0.25, 1] of it,
#: slower weights, anti-windup. The paper's tuning (no preview) leaves the road on curves.
ROBUST_RBF_FTC: dict[str, Any] = {
    "preview_time": 0.2, "theta0_ratio": 0.5, "theta_min_ratio": 0.25,
    "theta_max_ratio": 1.0, "r1": 0.1, "r2": 0.02, "r3": 0.02, "antiwindup": "both",
}
DEFAULT_DT = 0.01  # s, RK4 step (the scenario's dt is a multiple of it)
MAX_DURATION = 600.0  # s, upper bound of a run given directly as XML
LOST_PATH = 0.5  # m of cross-track error: the controller no longer follows the plan
SETTLE = 2.0  # s: the tracking error after it excludes the start on the snapped lattice


def xml_scenario(path: Path, problem_id: int | None = None,
                 overrides: dict[str, Any] | None = None) -> Scenario:
    """The scenario of a CommonRoad file given directly, with the documented defaults.

    Parameters
    ----------
    path
        The CommonRoad XML file.
    problem_id
        Planning problem id (None: the first).
    overrides
        Dotted keys to set (``--set``), e.g. ``{"vehicle.model": "nonlinear"}``.
    """
    road: dict[str, Any] = {"commonroad": str(Path(path).resolve())}
    if problem_id is not None:
        road["planning_problem"] = problem_id
    data: dict[str, Any] = {
        "name": Path(path).stem,
        "vehicle": {"preset": PRESET, "model": "bicycle"},
        "reference": {"kind": "lane-change"},
        "controller": {"kind": DEFAULT_CONTROLLER, **ROBUST_RBF_FTC},
        "road": road,
        "simulation": {"duration": MAX_DURATION, "dt": DEFAULT_DT},
    }
    try:
        return parse_scenario(apply_overrides(data, overrides or {}), source=str(path))
    except ScenarioError as exc:
        raise exc.in_file(str(path)) from None


def _source(s: Scenario) -> CommonRoadSource:
    if s.commonroad is None:
        raise ScenarioError("the scenario has no [road] commonroad file", key="road",
                            file=s.source)
    if s.model == "paper":
        raise ScenarioError("a CommonRoad road needs a plant with a global pose: use "
                            "vehicle.model = 'bicycle' or 'nonlinear'", key="vehicle.model",
                            file=s.source)
    return s.commonroad


def plan_scenario(s: Scenario) -> tuple[Task, CRPlan]:
    """Read the CommonRoad file of ``s`` and plan its task.

    Parameters
    ----------
    s
        A scenario with a CommonRoad road.

    Raises
    ------
    ScenarioError
        Bad input (see :func:`~ohmdrive.interop.commonroad.reader.read_task`).
    NoPathError
        Unroutable goal, unreachable time window, or no collision-free path.
    """
    src = _source(s)
    task = read_task(src.path, src.planning_problem)
    opts = PlanOptions(max_lateral_accel=src.max_lateral_accel, margin=src.margin,
                       max_lateral_jerk=src.max_lateral_jerk,
                       wheelbase=s.params.wheelbase, max_steer_rate=s.params.steer_rate_max,
                       min_turning_radius=_turning_radius(s))
    return task, plan_task(task, s.params.length, s.params.width, opts)


def _turning_radius(s: Scenario) -> float:
    """The car's minimum turning radius [m] (0 for a steering limit of 90 degrees or none)."""
    steer = s.params.steer_max
    if not math.isfinite(steer) or steer >= 0.5 * math.pi:
        return 0.0
    return s.params.wheelbase / math.tan(steer)


@dataclass(frozen=True, eq=False)
class CRRun:
    """A planned and driven CommonRoad task.

    Attributes
    ----------
    task, plan
        The task and its plan.
    result : SimulationResult
        The closed-loop run (RK4 step).
    trajectory : EgoTrajectory
        The ego at the scenario's steps, up to the first step in the goal.
    checks : dict
        The drivability checks (``check.json``).
    clearance : ndarray
        Distance to the nearest obstacle at each step of ``trajectory`` [m].
    simulation_time : float
        Wall-clock time of the simulation [s].
    rk4_step : float
        The RK4 step used [s].
    """

    task: Task
    plan: CRPlan
    result: SimulationResult
    trajectory: EgoTrajectory
    checks: dict[str, Any]
    clearance: np.ndarray
    simulation_time: float
    rk4_step: float = math.nan

    def tracking_error_until(self, step: int) -> float:
        """Largest cross-track error [m] up to CommonRoad step ``step``.

        Parameters
        ----------
        step
            CommonRoad time step.
        """
        t = (step - self.task.start.step) * self.task.dt
        err = np.abs(_cross_track(self))[self.result.t <= t + 1e-9]
        return float(np.nanmax(err)) if err.size else 0.0

    def refusal(self) -> str | None:
        """Why this run is not a solution (None when every check passes)."""
        c = self.checks
        if self.result.diverged_at is not None:
            return f"the closed loop diverged at t = {self.result.diverged_at:.2f} s"
        if c["collision"] or c["road_departure"]:
            k = min(v for v in (c["first_collision_step"], c["first_departure_step"])
                    if v is not None)
            what = (f"collides at step {k}" if k == c["first_collision_step"]
                    else f"leaves the road at step {k}")
            err = self.tracking_error_until(k)
            if err > LOST_PATH:
                why = (f"the controller lost the plan first: {err:.2f} m of cross-track "
                       "error")
            elif c["collision"] and k == c["first_collision_step"]:
                why = ("on the plan: the speed profile is fixed before the path, ohmdrive "
                       "has no further speed planning around traffic")
            else:
                why = "tracking error of the controller"
            return f"the driven trajectory {what} ({why})"
        if not c["goal_reached"]:
            return "the driven trajectory does not reach the goal in its time window"
        if not c["feasible"]:
            return (f"the trajectory is not feasible for CommonRoad's {c['vehicle_model']} "
                    f"model of the {c['vehicle_type']}")
        return None


def _model(s: Scenario) -> VehicleModel:
    if s.model == "nonlinear":
        return NonlinearModel(s.params, s.tyres)
    return BicycleModel(s.params)


def simulate_scenario(s: Scenario, task: Task | None = None, plan: CRPlan | None = None
                      ) -> CRRun:
    """Plan (unless given), drive in closed loop, sample at the scenario's ``dt`` and check.

    Parameters
    ----------
    s
        A scenario with a CommonRoad road.
    task
        The task, if already read (with ``plan``).
    plan
        Its plan, if already planned (with ``task``).

    Raises
    ------
    ScenarioError, NoPathError
        As :func:`plan_scenario`; a ``simulation.dt`` that does not divide the scenario's
        time step is a ScenarioError, and so is a missing drivability checker (the extra).
    """
    require("commonroad_dc", s.source)  # the checks need it: say so before any work
    try:
        vehicle_type = vehicle_type_of(s.params)
    except ScenarioError as exc:
        raise exc.in_file(s.source) from None
    if task is None or plan is None:
        task, plan = plan_scenario(s)
    ratio = task.dt / s.dt
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(f"{s.dt:g} s does not divide the CommonRoad time step "
                            f"{task.dt:g} s", key="simulation.dt", file=s.source)
    every = round(ratio)
    while task.dt / every > _stable_step(s, min(plan.speed.speeds)):
        every *= 2  # refine RK4 until it is stable at the plan's lowest speed
    dt = task.dt / every
    steps = max(1, math.ceil(min(plan.horizon, s.duration) / task.dt - 1e-9))
    s2 = dataclasses.replace(s, speed=plan.speed)
    model = _model(s2)
    local = LocalPath(plan.x, plan.y, plan.psi, plan.kappa)
    # LocalPath is the LateralPath protocol the path controllers take (the factory's
    # annotation names ohmdrive.planning.Path)
    inner = _make_controller(s2, model, local)  # type: ignore[arg-type]
    actuator = Actuator(faults=tuple(f for f in s.all_faults if isinstance(f, ActuatorFaultKind)),
                        limits=s.limits)
    loop = GlobalClosedLoop(model=model, actuator=actuator,
                            controller=LocalFrameController(inner, local),
                            reference=FootPointReference(local), speed=plan.speed,
                            start="rest", sensors=s.sensors,
                            sensor_faults=tuple(f for f in s.faults
                                                if isinstance(f, SensorFaultKind)),
                            x0=task.start.x,
                            y0=task.start.y, psi0=task.start.psi)
    began = time.perf_counter()
    result = simulate(loop, steps * task.dt, dt)
    sim_time = time.perf_counter() - began
    idx = np.arange(0, result.t.size, every)
    x, y, psi = result["X"][idx], result["Y"][idx], result["psi"][idx]
    vx, r = result["vx"][idx], result["r"][idx]
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(psi)
    idx, x, y, psi, vx, r = idx[ok], x[ok], y[ok], psi[ok], vx[ok], r[ok]
    wb = s.params.wheelbase
    traj = EgoTrajectory(steps=task.start.step + np.arange(idx.size, dtype=np.int64), x=x,
                         y=y, psi=psi, v=vx, steer=np.arctan(wb * r / vx),
                         length=s.params.length, width=s.params.width, wheelbase=wb,
                         vehicle_type=vehicle_type)
    hits = steps_in_goal(task, traj)
    if hits.size:
        traj = _cut(traj, int(hits[0]) + 1)
    checks = check(task, traj)
    clearance = _clearance(task, traj)
    return CRRun(task, plan, result, traj, checks, clearance, sim_time, dt)


def _stable_step(s: Scenario, vx: float) -> float:
    """Largest RK4 step [s] that keeps the lateral modes at ``vx`` well inside RK4's
    stability region (2.78 on the real axis; half of it here): ``1.4 / (|a22| + |a44|)``,
    a bound on the spectral radius of eqs. (1)-(2)."""
    c = lateral_coefficients(s.params, vx)
    return 1.4 / (abs(c.a22) + abs(c.a44))


def _cut(t: EgoTrajectory, n: int) -> EgoTrajectory:
    return dataclasses.replace(t, steps=t.steps[:n], x=t.x[:n], y=t.y[:n], psi=t.psi[:n],
                               v=t.v[:n], steer=t.steer[:n])


def _clearance(task: Task, traj: EgoTrajectory) -> np.ndarray:
    import shapely

    from ohmdrive.interop.commonroad.check import _box

    out = np.full(traj.steps.size, np.inf)
    for i, k in enumerate(traj.steps):
        ego = _box(float(traj.x[i]), float(traj.y[i]), float(traj.psi[i]), traj.length,
                   traj.width)
        for tr in task.obstacles:
            poly = tr.footprint(int(k))
            if poly is not None:
                out[i] = min(out[i], float(shapely.distance(ego, shapely.Polygon(poly))))
    return out


def _finite(value: float, digits: int) -> float | None:
    """``value`` rounded, or None where it is not finite (JSON has no inf or NaN)."""
    return round(value, digits) if math.isfinite(value) else None


def plan_summary(task: Task, plan: CRPlan) -> dict[str, Any]:
    """``plan.json``: route, road, speed profile, goal window and the plan's figures.

    Parameters
    ----------
    task
        The CommonRoad task (scenario and planning problem).
    plan
        The plan.
    """
    c = plan.corridor
    return {
        "scenario_id": task.scenario_id, "planning_problem": task.problem_id,
        "route": list(c.route), "reference_lanelets": list(c.spine), "lanes": c.lanes,
        "lane_width_m": round(c.lane_width, 4),
        "spine_lane_width_range_m": [_finite(w, 4) for w in c.width_range],
        "reference": c.reference, "reference_shift_m": round(c.reference_shift, 4),
        "lane_offsets_m": [_finite(o, 3) for o in c.lane_offsets],
        "closed_lane_stretches": [list(v) for v in c.closed],
        "start_s_m": round(plan.s0, 3), "start_d_m": round(plan.d0, 3),
        "goal_s_m": [plan.goal.s_lo, plan.goal.s_hi] if math.isfinite(plan.goal.s_lo)
        else None,
        "goal_time_s": [_finite(plan.goal.t_lo, 4), _finite(plan.goal.t_hi, 4)],
        "goal_lane": plan.goal.lane,
        "oncoming_lanelets_used": list(c.oncoming),
        "cruise_cap_mps": None if not math.isfinite(plan.cruise_cap)
        else round(plan.cruise_cap, 3),
        "cruise_cap_for_m": None if not math.isfinite(plan.cruise_resume)
        else round(plan.cruise_resume, 3),
        "constant_speed": plan.constant_speed, "speed_profile": speed_kind(plan),
        "longitudinal_limits": plan.longitudinal,
        "speed_min_mps": round(float(plan.v.min()), 3),
        "speed_max_mps": round(float(plan.v.max()), 3),
        "horizon_s": round(plan.horizon, 3), "planner_boxes": len(plan.obstacles),
        "peak_lateral_accel_mps2": round(plan.peak_lateral_accel, 4),
        "max_road_curvature_1pm": round(float(np.max(np.abs(c.frame.kappa))), 5),
        "planning_time_s": round(plan.planning_time, 4),
    }


def speed_kind(plan: CRPlan) -> str:
    """How the plan's speed profile was chosen (docs/commonroad.md, step 4).

    Parameters
    ----------
    plan
        The plan.
    """
    if plan.cruise_cap == 0.0:
        kind = "gap following"
    elif plan.constant_speed:
        kind = "constant"
    elif math.isfinite(plan.cruise_cap) and math.isfinite(plan.cruise_resume):
        kind = (f"yield: cruise capped at {plan.cruise_cap:.3g} m/s for "
                f"{plan.cruise_resume:.0f} m")
    elif math.isfinite(plan.cruise_cap):
        kind = f"cruise capped at {plan.cruise_cap:.3g} m/s"
    elif plan.longitudinal != "comfort":
        kind = f"{plan.longitudinal} on the {plan.corridor.reference}"
    else:
        kind = "curve-limited cruise"
    return kind + (", oncoming lane" if plan.corridor.oncoming else "")


def run_summary(run: CRRun) -> dict[str, Any]:
    """``check.json``: the drivability checks, with the run's own figures beside them.

    Parameters
    ----------
    run
        The planned and driven task.
    """
    lat = np.abs(run.result["vx"] * run.result["r"])
    lat = lat[np.isfinite(lat)]
    err = _cross_track(run)
    after = run.result.t >= SETTLE
    out = dict(run.checks)
    out.update({
        "peak_lateral_accel_mps2": round(float(lat.max()), 4) if lat.size else None,
        "start_offset_m": round(abs(float(err[0])), 4),
        "max_cross_track_error_m": round(float(np.nanmax(np.abs(err))), 4),
        "max_cross_track_error_after_2s_m": _finite(
            float(np.nanmax(np.abs(err[after]))) if after.any() else math.nan, 4),
        "planning_time_s": round(run.plan.planning_time, 4),
        "simulation_time_s": round(run.simulation_time, 4),
        "rk4_step_s": run.rk4_step,
        "speed_profile": speed_kind(run.plan),
        "refused": run.refusal(),
    })
    return out


def _cross_track(run: CRRun) -> np.ndarray:
    local = LocalPath(run.plan.x, run.plan.y, run.plan.psi, run.plan.kappa)
    out = np.full(run.result.t.size, np.nan)
    for k, (px, py) in enumerate(zip(run.result["X"], run.result["Y"], strict=True)):
        if math.isfinite(px) and math.isfinite(py):
            i, *_rest, off = local.foot(float(px), float(py))
            local.i0 = i
            out[k] = off
    return out


def trace_frame(run: CRRun) -> Any:
    """``trace.csv``: the run's signals with global ``x, y``, frame ``s_frenet, d_frenet``
    (not ``d``: the actuator fault's offset is a signal of the run) and the cross-track
    error to the plan.

    Parameters
    ----------
    run
        The planned and driven task.
    """
    df = run.result.to_dataframe()
    s, d = run.plan.corridor.frame.to_frenet(run.result["X"], run.result["Y"])
    df.insert(1, "x", run.result["X"])
    df.insert(2, "y_global", run.result["Y"])
    df["s_frenet"] = s
    df["d_frenet"] = d
    df["cross_track_error"] = _cross_track(run)
    return df


def check_json(run: CRRun) -> str:
    """The text of ``check.json``.

    Parameters
    ----------
    run
        The planned and driven task.
    """
    return json.dumps(run_summary(run), indent=2, allow_nan=False) + "\n"


def refuse(run: CRRun) -> None:
    """Raise a :class:`NoPathError` naming why ``run`` is not a solution, if it is not.

    Parameters
    ----------
    run
        The planned and driven task.
    """
    reason = run.refusal()
    if reason is not None:
        raise NoPathError(f"no solution written: {reason}", key="solution",
                          file=run.task.source)


def solution_text(run: CRRun) -> str:
    """The solution file of ``run``.

    Parameters
    ----------
    run
        The planned and driven task.
    """
    return solution_xml(run.task.cr_scenario.scenario_id, run.task.problem_id, run.trajectory)
