"""Plan a CommonRoad task in the curvilinear frame with ohmdrive's resistance network.

Steps (docs/commonroad.md):

1. Route and road (:mod:`.route`): reference path, lanes, widths, closed lane stretches.
2. Speed profile ``v(sigma)`` along the start lane's arc length ``sigma``
   (``d sigma = (1 - kappa_ref d0) ds``): the constant initial speed when it meets the goal's
   time window, velocity interval and the curve-speed limit; otherwise
   ``v = min(v_cruise, v_curve, v_goal)`` with a backward pass at ``DECEL`` and a forward
   pass from the initial speed at ``ACCEL`` up and ``DECEL`` down (no jump of speed),
   ``v_cruise`` found by bisection so that the ego is at the middle of the goal region at
   the middle of its time window. ``v_curve = sqrt(ROAD_SHARE a_lat / kappa_w)``,
   ``kappa_w`` the road curvature averaged over +-5 m (a 10 m chord, as the data README).
3. Obstacles in ``(s, d)``: every obstacle footprint (its real polygon and orientation) is
   projected into the frame *at the time the ego reaches each station* (from the obstacle's
   own predicted trajectory); the stations where it overlaps the ego along the road form
   runs, and each run becomes one box of the planner (the union of the obstacle's ``d``
   extents over the run). Closed lane stretches are boxes too.
4. :func:`~ohmdrive.planning.drivable.plan_path` (network, piecewise-jerk QP, oriented
   footprint and drivability checks) on a straight :class:`~ohmdrive.planning.Road` in
   ``(s - s0, y)`` at the profile's fastest speed: the lane change gets the
   lateral-acceleration budget the road's own curvature leaves and the jerk bound.
5. Back to global ``(x, y, psi, kappa)`` through the frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from matplotlib.path import Path as MplPath
from numpy.typing import NDArray

from ohmdrive.errors import BlockedRoadError, NoPathError, OhmdriveError
from ohmdrive.interop.commonroad.frame import Frame
from ohmdrive.interop.commonroad.reader import Goal, Task
from ohmdrive.interop.commonroad.route import (
    MIN_CURVATURE_ACROSS,
    Corridor,
    build_corridor,
    lanelets_at,
)
from ohmdrive.interop.commonroad.source import DEFAULT_LATERAL_JERK
from ohmdrive.planning import Ego, Obstacle, Path, Plan, PlannerConfig, Road
from ohmdrive.planning.drivable import plan_path
from ohmdrive.vehicle.speed import SpeedProfile

FloatArray = NDArray[np.float64]
ACCEL = 1.5  # m/s^2, largest longitudinal acceleration of the comfort profile
DECEL = 3.0  # m/s^2, largest deceleration of the comfort profile
V_MIN = 1.5  # m/s, slowest speed (the linear-tyre plant needs Vx > 0)
ROAD_SHARE = 0.75  # part of the lateral-acceleration limit the road's curvature may use
STATION_STEP = 1.0  # m
CURVE_WINDOW = 5.0  # m, half window of the curvature average for the curve speed
TIME_MARGIN = 0.3  # s, kept inside the goal's time window
GAP_GAIN = 1.5  # 1/s, natural frequency of the gap-following law
#: m/s, slowest speeds of the gap-following profile, tried in turn: US101 (the ego creeps
#: in a jam) solves at 0.6 m/s, and the closed loop's RK4 step (stable at the lowest
#: speed, ``run._stable_step``) is twice that of 0.3 m/s
CREEP_SPEEDS = (0.6, 0.3)
#: Cruise-speed caps tried in turn, as fractions of the initial speed (1.0: no cap)
CRUISE_SCALES = (1.0, 0.75, 0.5, 0.3)
YIELD_STEP = 20.0  # m, resume stations of a yield (_plan_yield) are this far apart
WINDOW_MISSED = "no speed profile reaches the goal region in its time window"
EDGE_TOL = 0.05  # m, a real road edge this little inside the planner's gets no box
STEER_SHARE = 0.5  # part of the steering-rate limit the path's curvature rate may use
CURVATURE_TOL = 0.02  # relative excess of v^2 |kappa| over the limit that triggers a re-plan
CURVATURE_PASSES = 4  # speed-profile passes over the planned path's total curvature
#: Largest scale of the minimum-time profile's longitudinal limits a refusal looks at
MAX_LON_SCALE = 10.0
#: The last clause of a minimum-time refusal: what ohmdrive does not plan
NO_MIN_TIME_LINE = ("; missing capability: a minimum-time trajectory (path and speed "
                    "optimised together within the KS limits); ohmdrive's lines minimise "
                    "the squared curvature and its profile follows the line")


@dataclass(frozen=True)
class Longitudinal:
    """How a speed profile is built: its limits and the curvature its curve speed reads.

    Parameters
    ----------
    name
        Shown in ``plan.json`` and in the messages.
    accel
        Largest longitudinal acceleration [m/s^2].
    decel
        Largest deceleration [m/s^2].
    road_share
        Part of the lateral-acceleration limit the road's curvature may use.
    window
        Half window [m] of the moving average of the road's ``|kappa|`` for the curve
        speed (0: one reference vertex each side).
    min_curvature
        Plan on the in-lane minimum-curvature line instead of the centre line.
    """

    name: str
    accel: float
    decel: float
    road_share: float
    window: float
    min_curvature: bool


#: The comfort profile, tried first: the centre line, 0.75 of the lateral limit for the
#: road, its curvature averaged over a 10 m chord (as the data README measures it)
COMFORT = Longitudinal("comfort", ACCEL, DECEL, ROAD_SHARE, CURVE_WINDOW, False)
#: The largest longitudinal acceleration [m/s^2] the KS models of CommonRoad's three cars
#: allow (commonroad-vehicle-models' ``longitudinal.a_max``; ``tests/test_commonroad.py``)
KS_MAX_ACCEL = 11.5
#: The minimum-time profile, when the comfort one misses the goal's time window: the
#: in-lane minimum-curvature line, the whole lateral limit on its curvature, firm braking
#: (6 m/s^2, 0.6 g) and acceleration (3 m/s^2); the KS model of the BMW 320i allows
#: :data:`KS_MAX_ACCEL`
MIN_TIME = Longitudinal("minimum-time", 3.0, 6.0, 1.0, 0.0, True)


@dataclass(frozen=True)
class PlanOptions:
    """Options of the CommonRoad planner.

    Parameters
    ----------
    max_lateral_accel
        Lateral-acceleration limit [m/s^2], road curvature and lane change together.
    margin
        Safety margin around obstacles [m].
    max_lateral_jerk
        Lateral-jerk limit [m/s^3], road and lane change together (``planner.max_lateral_jerk``
        of a TOML scenario; the default is
        :data:`~ohmdrive.interop.commonroad.source.DEFAULT_LATERAL_JERK`).
    wheelbase
        Wheelbase [m] of the car (the steering angle of a curvature).
    max_steer_rate
        Road-wheel steering-rate limit [rad/s] of the car; the speed profile keeps the
        kinematic steering rate of the path within ``STEER_SHARE`` of it (``inf``: no cap).
        CommonRoad's KS feasibility check bounds the same rate (0.4 rad/s for its three
        cars).
    min_turning_radius
        The car's minimum turning radius [m] (``wheelbase / tan(steer_max)``; 0: no limit):
        the planner bounds the lane change's curvature by what the road's own curvature
        leaves of it.
    """

    max_lateral_accel: float = 3.0
    margin: float = 0.3
    max_lateral_jerk: float = DEFAULT_LATERAL_JERK
    wheelbase: float = 2.579
    max_steer_rate: float = math.inf
    min_turning_radius: float = 0.0


@dataclass(frozen=True, eq=False)
class GoalWindow:
    """Where and when the ego should be: frame ``s`` range [m], lane, time window [s].

    Attributes
    ----------
    s_lo
        Start of the goal's frame ``s`` range [m].
    s_hi
        End of the range [m].
    lane
        Goal lane of the corridor (None: any).
    t_lo
        Start of the time window [s].
    t_hi
        End of the time window [s].
    velocity
        Goal speed interval [m/s] (None: any).
    goal
        The CommonRoad goal it comes from.
    """

    s_lo: float
    s_hi: float
    lane: int | None
    t_lo: float
    t_hi: float
    velocity: tuple[float, float] | None
    goal: Goal


@dataclass(frozen=True, eq=False)
class CRPlan:
    """A plan for a CommonRoad task.

    Attributes
    ----------
    corridor : Corridor
        Route and road.
    goal : GoalWindow
        The goal in the frame.
    s0, d0 : float
        Ego start in the frame [m].
    raw : Plan
        The lattice plan (planner coordinates ``x = s - s0``, ``y`` from the right edge).
    path : Path
        The smoothed plan ``y(x)``.
    obstacles : tuple of Obstacle
        Boxes given to the planner.
    s, d, x, y, psi, kappa : ndarray
        The plan in the frame and in global coordinates [m, m, m, m, rad, 1/m].
    speed : SpeedProfile
        Speed schedule ``Vx(t)``.
    v : ndarray
        Planned speed at the samples [m/s].
    t : ndarray
        Planned time at the samples [s, from the initial state].
    horizon : float
        Time to simulate [s].
    constant_speed : bool
        Whether the profile is the constant initial speed.
    peak_lateral_accel : float
        ``max v^2 |kappa|`` of the plan [m/s^2].
    planning_time : float
        Wall-clock time of the plan [s].
    cruise_cap : float
        Cap on the cruise speed that the plan needed [m/s] (``inf``: none).
    cruise_resume : float
        Distance from the start [m] over which ``cruise_cap`` holds (``inf``: all the
        way; finite: a yield, the profile accelerates again after it).
    longitudinal : str
        Name of the profile's :class:`Longitudinal` limits (``"comfort"`` or
        ``"minimum-time"``).
    """

    corridor: Corridor
    goal: GoalWindow
    s0: float
    d0: float
    raw: Plan
    path: Path
    obstacles: tuple[Obstacle, ...]
    s: FloatArray
    d: FloatArray
    x: FloatArray
    y: FloatArray
    psi: FloatArray
    kappa: FloatArray
    speed: SpeedProfile
    v: FloatArray
    t: FloatArray
    horizon: float
    constant_speed: bool
    peak_lateral_accel: float
    planning_time: float
    cruise_cap: float = math.inf
    longitudinal: str = "comfort"
    cruise_resume: float = math.inf


def _goal_lanelets(task: Task, goal: Goal) -> set[int]:
    if goal.lanelets:
        return set(goal.lanelets)
    out: set[int] = set()
    for poly in goal.polygons:
        c = poly.mean(axis=0)
        out.update(lanelets_at(task, float(c[0]), float(c[1])))
        shape = MplPath(poly)
        out.update(ll.id for ll in task.lanelets.values()
                   if shape.contains_points(ll.center).any())
    return out


def _goal_window(task: Task, goal: Goal, corridor: Corridor) -> GoalWindow:
    t0 = task.start.step * task.dt
    t_lo, t_hi = goal.steps.lo * task.dt - t0, goal.steps.hi * task.dt - t0
    vel = (goal.velocity.lo, goal.velocity.hi) if goal.velocity is not None else None
    if not goal.polygons:
        return GoalWindow(-math.inf, math.inf, None, t_lo, t_hi, vel, goal)
    pts = np.concatenate(goal.polygons)
    s, _ = corridor.frame.to_frenet(pts[:, 0], pts[:, 1])
    return GoalWindow(float(s.min()), float(s.max()), corridor.goal_lane, t_lo, t_hi, vel, goal)


def _curve_speed(frame: Frame, a_road: float, window: float = CURVE_WINDOW) -> FloatArray:
    """``sqrt(a_road / kappa_w)`` [m/s] at the frame's vertices, ``kappa_w`` the moving
    average of ``|kappa|`` over ``+-window`` [m] (at least one vertex each side)."""
    k = np.abs(frame.kappa)
    n = max(1, round(window / float(np.median(np.diff(frame.s)))))
    kernel = np.ones(2 * n + 1) / (2 * n + 1)
    kw = np.convolve(np.pad(k, n, mode="edge"), kernel, mode="valid")
    with np.errstate(divide="ignore"):
        out: FloatArray = np.sqrt(a_road / np.maximum(kw, 1e-9))
    return out


def _steer_speed(s: FloatArray, kappa: FloatArray, opts: PlanOptions) -> FloatArray:
    """Fastest speed [m/s] at which a car following ``kappa(s)`` steers within
    ``STEER_SHARE`` of ``opts.max_steer_rate``: the kinematic steering angle is
    ``delta = atan(L kappa)``, so ``ddelta/dt = L kappa' v / (1 + (L kappa)^2)`` and
    ``v <= STEER_SHARE rate (1 + (L kappa)^2) / (L |kappa'|)`` (``kappa'`` by central
    differences, each station's the larger of its two sides')."""
    if not math.isfinite(opts.max_steer_rate) or s.size < 3:
        return np.full(s.size, math.inf)
    slope = np.abs(np.diff(kappa) / np.maximum(np.diff(s), 1e-9))
    k1 = np.maximum(np.r_[slope[0], slope], np.r_[slope, slope[-1]])
    lk = opts.wheelbase * kappa
    with np.errstate(divide="ignore"):
        out: FloatArray = STEER_SHARE * opts.max_steer_rate * (1.0 + lk * lk) / (
            opts.wheelbase * k1)
    return out


@dataclass(frozen=True, eq=False)
class _Profile:
    s: FloatArray  # frame stations
    sigma: FloatArray  # arc length along the start lane
    v: FloatArray
    t: FloatArray


def _profile(s: FloatArray, sigma: FloatArray, v0: float, cap: FloatArray,
             accel: float = ACCEL, decel: float = DECEL) -> _Profile:
    """``v <= cap`` where the limits allow: a backward pass at ``decel`` into the lower caps
    ahead, then a forward pass from the initial speed ``v0`` (the ego's, at the first
    station) at most ``accel`` up and ``decel`` down: a cap below ``v0`` near the start is
    reached after the braking distance, never by a jump of speed. With ``v0`` within the
    caps this is the minimum-time profile under the caps and the two limits (the
    forward-backward method: each station's speed is the largest that the braking limit
    towards every lower cap ahead and the acceleration limit from the start allow)."""
    v = np.array(cap, dtype=np.float64)
    ds = np.diff(sigma)
    for k in range(v.size - 2, -1, -1):  # backward pass: deceleration limit
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2.0 * decel * ds[k]))
    v[0] = v0
    for k in range(1, v.size):  # forward pass: acceleration and deceleration limits
        v[k] = min(v[k], math.sqrt(v[k - 1] ** 2 + 2.0 * accel * ds[k - 1]))
        v[k] = max(v[k], math.sqrt(max(v[k - 1] ** 2 - 2.0 * decel * ds[k - 1], 0.0)))
    v = np.maximum(v, V_MIN)
    t = np.concatenate([[0.0], np.cumsum(2.0 * ds / (v[1:] + v[:-1]))])
    return _Profile(s, sigma, v, t)


def _speed_plan(task: Task, corridor: Corridor, goal: GoalWindow, s0: float, d0: float,
                opts: PlanOptions, v_top: float = math.inf, limits: Longitudinal = COMFORT,
                path_cap: tuple[FloatArray, FloatArray, FloatArray] | None = None,
                resume: float = math.inf) -> tuple[_Profile, bool]:
    """The speed profile (and whether it is the constant initial speed); cruise speeds at
    most ``v_top`` [m/s] over the first ``resume`` [m] from the start (``inf``: all the
    way; after it the profile accelerates again, a yield), within ``limits``, and, where
    ``path_cap`` is given (stations [m], ``|kappa|`` [1/m], steering-rate speed cap [m/s]
    of a planned path), within the lateral-acceleration limit on the path's total
    curvature and its steering rate."""
    frame = corridor.frame
    s = np.arange(s0, frame.length, STATION_STEP)
    sigma = np.concatenate([[0.0], np.cumsum(
        (1.0 - frame.curvature(s[:-1]) * d0) * STATION_STEP)])
    v0 = task.start.v
    s_target = 0.5 * (max(goal.s_lo, s0) + min(goal.s_hi, s[-1])) if math.isfinite(
        goal.s_lo) else None

    steer = np.interp(s, frame.s, _steer_speed(frame.s, frame.kappa, opts))
    top = np.where(s - s0 < resume, v_top, math.inf)  # the cruise cap, up to the resume

    def caps(a_lat: float, steer_scale: float = 1.0) -> FloatArray:
        """The speed caps at lateral limit ``a_lat``, steering-rate caps scaled."""
        out: FloatArray = np.minimum(np.interp(s, frame.s, _curve_speed(
            frame, limits.road_share * a_lat, limits.window)), top)
        out = np.minimum(out, steer_scale * steer)
        if path_cap is not None:
            at, kappa_env, steer_cap = path_cap  # the path's curve speed at this limit
            out = np.minimum(out, _station_min(s, at, np.minimum(
                np.sqrt(a_lat / np.maximum(kappa_env, 1e-9)), steer_scale * steer_cap)))
        if goal.velocity is not None:
            lo, hi = goal.velocity
            out[s >= goal.s_lo] = np.minimum(out[s >= goal.s_lo],
                                             max(min(hi, 0.5 * (lo + hi)), min(V_MIN, hi)))
        return np.asarray(out, dtype=np.float64)

    def ok(p: _Profile) -> bool:
        if s_target is None:
            return bool(p.t[-1] >= goal.t_hi)
        t_in = np.interp([max(goal.s_lo, s0) + 1.0, goal.s_hi - 1.0], p.s, p.t)
        return bool(t_in[0] <= goal.t_hi - TIME_MARGIN and t_in[1] >= goal.t_lo + TIME_MARGIN)

    def profile(cap_v: FloatArray) -> _Profile:
        return _profile(s, sigma, v0, cap_v, limits.accel, limits.decel)

    cap = caps(opts.max_lateral_accel)
    const = profile(np.full(s.size, v0))
    if bool(np.all(cap >= v0)) and ok(const):
        return const, True
    if s_target is None:
        return profile(np.minimum(cap, v0)), False
    t_goal = 0.5 * (max(goal.t_lo, 0.0) + min(goal.t_hi, goal.t_lo + 10.0))
    v_fast = min(max(v0, 1.25 * v0 + 1.0), v_top if math.isinf(resume) else math.inf)

    def arrival(vc: float) -> tuple[_Profile, float]:
        p = profile(np.minimum(cap, vc))
        return p, float(np.interp(s_target, p.s, p.t))

    lo_v, hi_v = V_MIN, v_fast
    best = arrival(hi_v)[0]
    for _ in range(40):
        mid = 0.5 * (lo_v + hi_v)
        best, t_arr = arrival(mid)
        if t_arr > t_goal:
            lo_v = mid
        else:
            hi_v = mid
    if ok(best):
        return best, False
    fast = arrival(v_fast)[0]  # the fastest: a window too short for the bisection's aim
    if ok(fast):
        return fast, False
    entry = float(np.interp(max(goal.s_lo, s0) + 1.0, fast.s, fast.t))
    window = f"[{goal.t_lo:g}, {goal.t_hi:g}] s"
    if limits is COMFORT:
        what = f"the lateral-acceleration limit {opts.max_lateral_accel:g} m/s^2 (curve speed)"
        if goal.velocity is not None:
            what += " and the goal velocity"
        raise NoPathError(
            f"{WINDOW_MISSED} {window}: within "
            f"{what} the ego enters it at {entry:.2f} s at the earliest; ohmdrive's profile "
            "is a curve-limited cruise speed (no speed planning beyond it)", key="goal",
            file=task.source)

    def fastest_entry(a_lat: float, steer_scale: float = 1.0, lon_scale: float = 1.0
                      ) -> float:
        p = _profile(s, sigma, v0, np.minimum(caps(a_lat, steer_scale), v_fast),
                     lon_scale * limits.accel, lon_scale * limits.decel)
        return float(np.interp(max(goal.s_lo, s0) + 1.0, p.s, p.t))

    latest = goal.t_hi - TIME_MARGIN
    shared = fastest_entry(1e3)  # no lateral limit, the profile's share of the steer rate
    full = fastest_entry(1e3, 1.0 / STEER_SHARE)  # no lateral limit, the whole steer rate
    velocity = " and the goal velocity" if goal.velocity is not None else ""
    def lateral_need(steer_scale: float) -> float:
        """The smallest lateral limit [m/s^2] with which the fastest profile enters by
        ``latest`` (bisection in the logarithm; it does at no limit)."""
        lo_a, hi_a = opts.max_lateral_accel, 1e3
        for _ in range(40):
            mid = math.sqrt(lo_a * hi_a)
            lo_a, hi_a = (lo_a, mid) if fastest_entry(mid, steer_scale) <= latest \
                else (mid, hi_a)
        return hi_a

    if shared <= latest:
        need = (f"it needs a lateral-acceleration limit of about {lateral_need(1.0):.2f} "
                "m/s^2 (planner.max_lateral_accel; estimated on this path, whose own "
                "curvature changes with the speed)")
    elif full <= latest:
        whole = 1.0 / STEER_SHARE
        if fastest_entry(opts.max_lateral_accel, whole) <= latest:
            lateral = f"within the lateral-acceleration limit {opts.max_lateral_accel:g} m/s^2"
        else:
            lateral = (f"with a lateral-acceleration limit of about {lateral_need(whole):.2f} "
                       "m/s^2 (estimated on this path)")
        need = (f"with no lateral limit it enters at {shared:.2f} s, at the full steering "
                f"rate {opts.max_steer_rate:g} rad/s at {full:.2f} s, {lateral}: missing "
                f"capability, steering faster than {STEER_SHARE:g} of the limit (the "
                "feedback's reserve)")
    else:
        need = (f"even at the full steering rate {opts.max_steer_rate:g} rad/s (CommonRoad's "
                f"KS bound) and no lateral limit it enters at {full:.2f} s, "
                f"{_steer_bottleneck(frame, s, steer, s0, goal.s_hi)}; "
                f"{_longitudinal_need(fastest_entry, latest, limits)}")
    raise NoPathError(
        f"{WINDOW_MISSED} {window}: the minimum-time profile ({corridor.reference}, "
        f"{corridor.reference_shift:.2f} m off the centre line at most; lateral "
        f"acceleration <= {opts.max_lateral_accel:g} m/s^2 on its curvature{velocity}; "
        f"steering rate <= {STEER_SHARE:g} x {opts.max_steer_rate:g} rad/s; "
        f"+{limits.accel:g}/-{limits.decel:g} m/s^2) enters it at {entry:.2f} s at the "
        f"earliest ({TIME_MARGIN:g} s inside the window needed); {need}", key="goal",
        file=task.source)


def _steer_bottleneck(frame: Frame, s: FloatArray, steer: FloatArray, s0: float,
                      s_hi: float) -> str:
    """Where the steering-rate cap (``steer``: at ``STEER_SHARE`` of the rate, at the
    stations ``s``) is lowest before the end ``s_hi`` of the goal region, and why: the
    reference's curvature and curvature rate there, and the speed the full rate allows."""
    ahead = (s >= s0) & (s <= s_hi)
    if not ahead.any():
        ahead = s >= s0
    k = int(np.flatnonzero(ahead)[np.argmin(steer[ahead])])
    kappa = float(np.interp(s[k], frame.s, frame.kappa))
    slope = np.abs(np.diff(frame.kappa) / np.maximum(np.diff(frame.s), 1e-9))
    rate = float(np.interp(s[k], 0.5 * (frame.s[1:] + frame.s[:-1]), slope))
    return (f"held back by the steering rate where the reference's curvature changes "
            f"fastest ({s[k] - s0:.0f} m ahead: curvature {abs(kappa):.3f} 1/m changing at "
            f"up to {rate:.3f} 1/m per m, so the full rate allows "
            f"{steer[k] / STEER_SHARE:.2f} m/s there; the line's sharpest curvature is "
            f"{float(np.max(np.abs(frame.kappa[frame.s >= s0]))):.3f} 1/m)")


def _longitudinal_need(entry: Callable[[float, float, float], float], latest: float,
                       limits: Longitudinal) -> str:
    """The longitudinal limits (``limits``' scaled together) with which the fastest
    profile at the full steering rate and no lateral limit enters the goal by ``latest``
    [s], up to ``MAX_LON_SCALE`` times them."""
    full = 1.0 / STEER_SHARE
    if entry(1e3, full, MAX_LON_SCALE) > latest:
        return (f"not even at {MAX_LON_SCALE:g} times its longitudinal limits: no "
                "profile through this line reaches the goal in its window")
    lo_c, hi_c = 1.0, MAX_LON_SCALE
    for _ in range(30):
        mid = 0.5 * (lo_c + hi_c)
        lo_c, hi_c = (lo_c, mid) if entry(1e3, full, mid) <= latest else (mid, hi_c)
    return (f"it would take about +{hi_c * limits.accel:.1f}/-{hi_c * limits.decel:.1f} "
            f"m/s^2 along the road as well (its +{limits.accel:g}/-{limits.decel:g} "
            f"scaled together), with no steering reserve for the feedback and no lateral "
            f"limit: beyond what ohmdrive plans (the KS models of CommonRoad's three cars "
            f"bound the braking by {KS_MAX_ACCEL:g} m/s^2)")


def _station_min(s: FloatArray, at: FloatArray, value: FloatArray) -> FloatArray:
    """At each station of the even grid ``s``, the smallest ``value`` sampled at ``at`` within
    one station step (the profile is linear between stations: a cap met at the stations
    must hold between them too); the interpolated value where no sample is that near."""
    out = np.interp(s, at, value)
    if s.size < 2:
        return out
    step = float(s[1] - s[0])
    k = np.floor((at - s[0]) / step).astype(np.int64)
    for j in (k, k + 1):  # the stations on both sides of each sample
        ok = (j >= 0) & (j < s.size)
        np.minimum.at(out, j[ok], value[ok])
    return out


def _lane_intervals(task: Task, corridor: Corridor, s0: float, d0: float, band: float,
                    steps: NDArray[np.int64]) -> list[list[tuple[float, float]]]:
    """At each time step, the ``s`` extents (relative to ``s0``) of the obstacles whose
    ``d`` extent comes within ``band`` of ``d0``."""
    out: list[list[tuple[float, float]]] = [[] for _ in steps]
    for tr in task.obstacles:
        for i, k in enumerate(steps):
            poly = tr.footprint(int(k))
            if poly is None:
                continue
            ps, pd = corridor.frame.to_frenet(poly[:, 0], poly[:, 1])
            if pd.max() >= d0 - band and pd.min() <= d0 + band:
                out[i].append((float(ps.min()) - s0, float(ps.max()) - s0))
    return out


def _gap_profile(task: Task, corridor: Corridor, goal: GoalWindow, s0: float, d0: float,
                 ego_length: float, ego_width: float, opts: PlanOptions) -> _Profile:
    """:func:`_gap_profile_at` at the slowest speeds of :data:`CREEP_SPEEDS` in turn
    (the fastest that works: the closed loop's RK4 step shrinks with the slowest speed);
    the last one's error if none works."""
    error: NoPathError | None = None
    for creep in CREEP_SPEEDS:
        try:
            return _gap_profile_at(task, corridor, goal, s0, d0, ego_length, ego_width, opts,
                                   creep)
        except NoPathError as exc:
            error = exc
    raise error if error is not None else NoPathError("no creep speed", key="obstacles")


def _gap_profile_at(task: Task, corridor: Corridor, goal: GoalWindow, s0: float, d0: float,
                    ego_length: float, ego_width: float, opts: PlanOptions, creep: float
                    ) -> _Profile:
    """Keep the lane and ride in the middle of the gap the ego starts in.

    At each step the gap is bounded by the nearest obstacle in the lane behind and ahead of
    the ego (their predicted trajectories); the ego's station follows the gap's middle
    through a critically damped second-order law (``GAP_GAIN``) within ``-DECEL`` to
    ``ACCEL`` and speeds >= ``creep`` [m/s]; with nobody ahead it keeps its initial speed, with
    nobody behind it aims 2 m behind the gap's front.

    Raises
    ------
    NoPathError
        If the ego's box (with the margin) would touch an obstacle in the lane, or the
        gap does not carry it into the goal region within the window.
    """
    dt = task.dt
    t_end = goal.t_hi if math.isfinite(goal.t_hi) else 20.0
    n = max(1, math.ceil(t_end / dt - 1e-9))
    steps = task.start.step + np.arange(n + 1, dtype=np.int64)
    reach = 0.5 * ego_length + opts.margin
    lanes = _lane_intervals(task, corridor, s0, d0, 0.5 * ego_width + opts.margin, steps)
    v0 = task.start.v
    pos, vel = np.zeros(n + 1), np.full(n + 1, v0)
    mid_prev = math.nan
    for k in range(n):
        behind = [hi for lo, hi in lanes[k] if hi <= pos[k]]
        ahead = [lo for lo, hi in lanes[k] if lo >= pos[k]]
        rear = max(behind) + reach if behind else -math.inf
        front = min(ahead) - reach if ahead else math.inf
        if math.isfinite(front):
            mid = 0.5 * (front + rear) if math.isfinite(rear) else front - 2.0
        else:
            mid = pos[k] + v0 * dt
        rate = 0.0 if math.isnan(mid_prev) else (mid - mid_prev) / dt
        mid_prev = mid
        acc = GAP_GAIN**2 * (mid - pos[k]) + 2.0 * GAP_GAIN * (rate - vel[k])
        vel[k + 1] = max(vel[k] + dt * min(max(acc, -DECEL), ACCEL), creep)
        pos[k + 1] = pos[k] + 0.5 * dt * (vel[k] + vel[k + 1])
    for k in range(n + 1):
        for lo, hi in lanes[k]:
            if pos[k] + reach > lo and pos[k] - reach < hi:
                raise NoPathError(f"keeping the lane, the ego's gap closes at step "
                                  f"{int(steps[k])}", key="obstacles", file=task.source)
    t = np.arange(n + 1) * dt
    in_goal = (t >= goal.t_lo) & (t <= goal.t_hi) & (pos + s0 >= goal.s_lo + 0.5) \
        & (pos + s0 <= goal.s_hi - 0.5)
    if goal.velocity is not None:
        in_goal &= (vel >= goal.velocity[0]) & (vel <= goal.velocity[1])
    if not in_goal.any():
        raise NoPathError("keeping the lane, the gap does not carry the ego into the goal "
                          "in its window", key="goal", file=task.source)
    more = np.arange(1, 400) * dt  # beyond the window: the last speed held (for the road)
    times: FloatArray = np.concatenate([t, t[-1] + more]).astype(np.float64)
    pos = np.concatenate([pos, pos[-1] + vel[-1] * more])
    vel = np.concatenate([vel, np.full(more.size, vel[-1])])
    s = s0 + pos
    sigma = np.concatenate([[0.0], np.cumsum((1.0 - corridor.frame.curvature(s[:-1]) * d0)
                                             * np.diff(s))])
    keep = s <= corridor.frame.length
    return _Profile(s[keep], sigma[keep], vel[keep], times[keep])


#: Largest spacing [m] of the points along an obstacle's edges mapped into ``(s, d)``: on a
#: curve of radius r a straight edge bulges by up to L^2 / (8 r) between two points L apart
#: (1 mm at 0.25 m and r = 7 m), which the points' ``(s, d)`` extent would miss
EDGE_STEP = 0.25


def densified(polygon: FloatArray, step: float = EDGE_STEP) -> FloatArray:
    """The polygon's vertices with points inserted along every edge, at most ``step`` apart.

    Parameters
    ----------
    polygon
        Vertices (K, 2), not closed.
    step
        Largest spacing [m].
    """
    nxt = np.roll(polygon, -1, axis=0)
    counts = np.maximum(1, np.ceil(np.hypot(*(nxt - polygon).T) / step).astype(np.int64))
    parts = [polygon[i] + np.outer(np.arange(c) / c, nxt[i] - polygon[i])
             for i, c in enumerate(counts)]
    out: FloatArray = np.concatenate(parts)
    return out


def _obstacle_boxes(task: Task, corridor: Corridor, prof: _Profile, s0: float, road: Road,
                    ego: Ego, labels: list[str]) -> list[Obstacle]:
    """Planner boxes on ``road``; ``labels`` receives what each one stands for."""
    frame, width, length = corridor.frame, road.width, road.length
    stations = np.minimum(np.arange(0.0, length + 1e-9, STATION_STEP), length)  # on the road
    t_st = np.interp(stations + s0, prof.s, prof.t)
    steps = task.start.step + np.rint(t_st / task.dt).astype(np.int64)
    reach = 0.5 * ego.length + ego.margin
    side = 0.5 * ego.width + ego.margin
    boxes: list[Obstacle] = []
    labels.clear()
    for tr in task.obstacles:
        outline = densified(tr.outline)  # edges bulge between vertices on a curve
        polys = [tr.footprint(int(n), outline) for n in steps]
        have = [k for k, p in enumerate(polys) if p is not None]
        if not have:
            continue
        pts = np.concatenate([polys[k] for k in have])
        ps, pd = frame.to_frenet(pts[:, 0], pts[:, 1])
        nv = outline.shape[0]
        ps, pd = ps.reshape(-1, nv), corridor.y_of_d(pd.reshape(-1, nv))
        s_lo, s_hi = ps.min(1) - s0, ps.max(1) - s0
        y_lo, y_hi = pd.min(1), pd.max(1)
        idx = np.array(have)
        # (an s extent over 50 m and over twice the obstacle's own size is a polygon that
        # straddles the reference's end or its centre of curvature: far from the road, not
        # an obstacle on it; a long obstacle, road works say, is one)
        size = 2.0 * float(np.max(np.hypot(*(outline - outline.mean(axis=0)).T)))
        hit = (stations[idx] >= s_lo - reach) & (stations[idx] <= s_hi + reach) \
            & (y_hi >= -side) & (y_lo <= width + side) \
            & (s_hi - s_lo < max(50.0, 2.0 * size))
        runs = _runs(idx[hit], y_lo[hit], y_hi[hit])
        for a, b, lo, hi in runs:
            xa, xb = stations[a], stations[b]
            lo_c, hi_c = max(lo, 0.0), min(hi, width)
            if hi_c <= lo_c:  # just beside the road: a sliver at its edge
                lo_c, hi_c = (0.0, 1e-3) if hi <= 0.0 else (width - 1e-3, width)
            seg = (xb - xa) + STATION_STEP - 2.0 * reach
            boxes.append(Obstacle(x=0.5 * (xa + xb), y=0.5 * (lo_c + hi_c),
                                  length=max(seg, 1e-3), width=max(hi_c - lo_c, 1e-3)))
            labels.append(f"CommonRoad obstacle {tr.id}")
    boxes += _edge_boxes(corridor, stations, s0, ego, labels)
    for lane, s_a, s_b in corridor.closed:
        xa, xb = max(s_a - s0, 0.0), min(s_b - s0, length)
        if xb > xa:
            lo, hi = road.lane_span(lane)
            boxes.append(Obstacle(x=0.5 * (xa + xb), y=0.5 * (lo + hi), length=xb - xa,
                                  width=hi - lo - 2e-3))
            labels.append(f"lane {lane} (absent from s = {s_a:.0f} to {s_b:.0f} m)")
    return boxes


def _edge_boxes(corridor: Corridor, stations: FloatArray, s0: float, ego: Ego,
                labels: list[str]) -> list[Obstacle]:
    """Boxes where the real road edge lies inside the planner's road (a lane narrower than
    ``corridor.lane_width``, or off-centre from the reference).

    The planner keeps the ego's centre half its width inside its own road edges and
    inflates a box by the half width *and* the margin, so a box reaching ``e - margin``
    keeps the ego box off a real edge ``e`` (``e`` inside by more than the margin); an
    edge inside by ``EDGE_TOL`` to the margin gets a 1 mm sliver at the planner's edge
    (conservative by the margin less ``e``). ``labels`` receives what each box stands for.
    """
    width = corridor.lanes * corridor.lane_width
    out: list[Obstacle] = []
    if corridor.edge_s.size == 0:
        return out
    reach = 0.5 * ego.length + ego.margin
    for side, edge in (("right", corridor.edge_right), ("left", corridor.edge_left)):
        e = np.interp(s0 + stations, corridor.edge_s, edge)
        depth = e if side == "right" else width - e  # how far the real edge is inside
        hit = np.flatnonzero(np.isfinite(depth) & (depth > EDGE_TOL))
        for a, b, _, deepest in _runs(hit, depth[hit], depth[hit], tol=0.1):
            t = max(deepest - ego.margin, 1e-3)
            xa, xb = stations[a], stations[b]
            seg = (xb - xa) + STATION_STEP - 2.0 * reach
            out.append(Obstacle(x=0.5 * (xa + xb),
                                y=0.5 * t if side == "right" else width - 0.5 * t,
                                length=max(seg, 1e-3), width=t))
            labels.append(f"the {side} road edge ({deepest:.2f} m inside the "
                          f"planner's from s = {xa + s0:.0f} to {xb + s0:.0f} m)")
    return out


def _runs(k: NDArray[np.int64], lo: FloatArray, hi: FloatArray, tol: float = 0.5
          ) -> list[tuple[int, int, float, float]]:
    """Contiguous station runs with d extents within ``tol`` [m] of the run's first."""
    out: list[tuple[int, int, float, float]] = []
    start = 0
    for i in range(1, k.size + 1):
        if i == k.size or k[i] != k[i - 1] + 1 or abs(lo[i] - lo[start]) > tol \
                or abs(hi[i] - hi[start]) > tol:
            out.append((int(k[start]), int(k[i - 1]), float(lo[start:i].min()),
                        float(hi[start:i].max())))
            start = i
    return out


def plan_task(task: Task, ego_length: float, ego_width: float,
              opts: PlanOptions | None = None) -> CRPlan:
    """Plan the task's planning problem.

    Parameters
    ----------
    task
        The scenario and planning problem.
    ego_length, ego_width
        Ego footprint [m].
    opts
        Planner options.

    Raises
    ------
    NoPathError
        No route, no speed profile that meets the goal's time window, or no collision-free
        path; the message names the missing capability.
    """
    opts = opts or PlanOptions()
    began = time.perf_counter()
    goal = task.goals[0]
    lanelets = _goal_lanelets(task, goal) if goal.polygons or goal.lanelets else None
    if goal.polygons and not lanelets:
        raise NoPathError("the goal position lies on no lanelet", key="goal", file=task.source)
    errors: list[NoPathError] = []  # each attempt's, in order
    for scale in CRUISE_SCALES:  # full speed first, then slower cruise speeds
        top = math.inf if scale == 1.0 else scale * task.start.v
        for oncoming in (False, True):
            try:
                return _plan_on(task, goal, lanelets, oncoming, ego_length, ego_width, opts,
                                began, top)
            except _Blocked as blocked:
                errors.append(blocked.error)
                if not blocked.corridor_has_oncoming:
                    break
            except NoPathError as exc:  # the goal window cannot be met at this speed
                errors.append(exc)
                break
    first = errors[0]  # CRUISE_SCALES is not empty: every scale records one
    if first.key == "goal" and first.message.startswith(WINDOW_MISSED):
        return _plan_min_time(task, goal, lanelets, ego_length, ego_width, opts, began)
    if first.key == "obstacles":
        try:  # keep the lane and follow the gap the ego starts in (docs/commonroad.md)
            return _plan_on(task, goal, lanelets, False, ego_length, ego_width, opts, began,
                            0.0)
        except _Blocked as blocked:
            gap = blocked.error
        except NoPathError as exc:
            gap = exc
        yielded = _plan_yield(task, goal, lanelets, ego_length, ego_width, opts, began)
        if yielded is not None:
            return yielded
        low = CRUISE_SCALES[-1] * task.start.v
        v0 = task.start.v
        message = (f"{first.message}; nor at cruise speeds capped down to {low:.3g} m/s "
                   f"(each reached from {v0:g} m/s braking at {DECEL:g} m/s^2: "
                   f"{v0 * v0 / (2.0 * DECEL):.0f} m to stop{_stopping_need(first, v0)}); "
                   f"nor {gap.message}; nor yielding (those caps held over the first "
                   f"{YIELD_STEP:g} m, {2 * YIELD_STEP:g} m, ... to the goal, then "
                   "accelerating)")
        if isinstance(first, BlockedRoadError) and first.start > 0.0 \
                and v0 * v0 / (2.0 * first.start) > MIN_TIME.decel:
            message += (f"; missing capability: a speed plan that brakes harder than "
                        f"{MIN_TIME.decel:g} m/s^2 (the firmest ohmdrive plans) to wait for "
                        "the traffic, then passes the obstacle")
        if isinstance(first, BlockedRoadError):
            raise BlockedRoadError(message, key=first.key, file=task.source,
                                   blockers=first.blockers, start=first.start, end=first.end)
        raise NoPathError(message, key=first.key, file=task.source)
    raise first


def _plan_yield(task: Task, goal: Goal, lanelets: set[int] | None, ego_length: float,
                ego_width: float, opts: PlanOptions, began: float) -> CRPlan | None:
    """A yield: slow to a cruise cap (:data:`CRUISE_SCALES` below 1), hold it over the
    first ``r`` metres (:data:`YIELD_STEP` apart, short of the goal region), then accelerate
    again, so that traffic can pass or a gap open before the path needs it (a merge behind
    a car). The fastest cap first, at each the earliest resume; ``None`` if none gives a
    path. At one cap a resume that misses the goal's time window ends the search (a later
    one arrives later still)."""
    st = task.start
    corridor = build_corridor(task, 0.0 if lanelets else 200.0, lanelets, False)
    window = _goal_window(task, goal, corridor)
    s0 = float(corridor.frame.to_frenet(st.x, st.y)[0])
    if math.isfinite(window.s_lo):
        reach = window.s_lo - s0
    else:  # a goal in time only: the distance at the initial speed
        reach = st.v * max(goal.steps.hi - st.step, 0) * task.dt \
            if math.isfinite(goal.steps.hi) else 200.0
    for scale in CRUISE_SCALES[1:]:
        for resume in np.arange(YIELD_STEP, reach, YIELD_STEP):
            try:
                return _plan_on(task, goal, lanelets, False, ego_length, ego_width, opts,
                                began, scale * st.v, resume=float(resume))
            except _Blocked:
                continue
            except NoPathError as exc:
                if exc.key == "goal" and exc.message.startswith(WINDOW_MISSED):
                    break
                continue
    return None


def _stopping_need(error: NoPathError, v0: float) -> str:
    """``"; stopping within the X m before the blocked stretch takes A m/s^2"`` for a
    blocked road (``X``: the ego's travel until its box plus margin reaches the blocking
    box, :attr:`BlockedRoadError.start`), else nothing."""
    if not isinstance(error, BlockedRoadError) or not error.start > 0.0:
        return ""
    x = error.start
    return (f"; stopping within the {x:.3g} m before the blocked stretch takes "
            f"{v0 * v0 / (2.0 * x):.1f} m/s^2")


def _plan_min_time(task: Task, goal: Goal, lanelets: set[int] | None, ego_length: float,
                   ego_width: float, opts: PlanOptions, began: float) -> CRPlan:
    """The :data:`MIN_TIME` profile on the minimum-curvature line: the comfort profile
    misses the goal's time window. The in-lane line on the same-direction lanes first;
    then, with the oncoming lane beside the ego's, the line across both (to pass an
    obstacle, or to meet a window the in-lane line misses); its own error (the earliest
    entry it reaches, the limit it would need) when both fail."""
    try:
        return _plan_on(task, goal, lanelets, False, ego_length, ego_width, opts, began,
                        math.inf, MIN_TIME)
    except _Blocked as blocked:
        if not blocked.corridor_has_oncoming:
            raise blocked.error from None
        in_lane: NoPathError | None = None
    except NoPathError as exc:
        if exc.key != "goal" or not exc.message.startswith(WINDOW_MISSED):
            raise
        in_lane = exc
    try:
        return _plan_on(task, goal, lanelets, True, ego_length, ego_width, opts, began,
                        math.inf, MIN_TIME)
    except _Blocked as blocked:
        if in_lane is None:
            raise blocked.error from None
        across = f"across the oncoming lane no collision-free path: {blocked.error.message}"
    except NoPathError as exc:
        if in_lane is None:
            raise
        across = (f"nor across the oncoming lane: {exc.message.split(': ', 1)[-1]}"
                  if MIN_CURVATURE_ACROSS in exc.message  # (after "... window [a, b] s: ")
                  else "no oncoming lane beside the ego's to cut across")
    message = f"{in_lane.message}; {across}"
    if "missing capability" not in message:  # neither line named what it would need
        message += NO_MIN_TIME_LINE
    raise NoPathError(message, key="goal", file=task.source)


class _Blocked(Exception):
    """No collision-free path on this corridor (carries the user-facing error)."""

    def __init__(self, error: NoPathError, corridor_has_oncoming: bool) -> None:
        super().__init__(str(error))
        self.error, self.corridor_has_oncoming = error, corridor_has_oncoming


def _plan_on(task: Task, goal: Goal, lanelets: set[int] | None, oncoming: bool,
             ego_length: float, ego_width: float, opts: PlanOptions, began: float,
             v_top: float, limits: Longitudinal = COMFORT, resume: float = math.inf
             ) -> CRPlan:
    """Plan on one corridor; the speed profile and the path are iterated until the profile
    keeps ``v^2 |kappa|`` of the planned path (road and lane change together) within the
    lateral-acceleration limit (``CURVATURE_PASSES`` passes at most). The cruise cap
    ``v_top`` holds over the first ``resume`` [m] (:func:`_speed_plan`)."""
    st = task.start
    inset = 0.5 * ego_width + opts.margin if limits.min_curvature else None
    corridor = build_corridor(task, st.v * max(goal.steps.hi - st.step, 0) * task.dt
                              if math.isfinite(goal.steps.hi) else 200.0, lanelets, oncoming,
                              inset)
    window = _goal_window(task, goal, corridor)
    s0a, d0a = corridor.frame.to_frenet(st.x, st.y)
    s0, d0 = float(s0a), float(d0a)
    a_lat = opts.max_lateral_accel
    path_cap: tuple[FloatArray, FloatArray, FloatArray] | None = None
    for _ in range(CURVATURE_PASSES):
        if v_top > 0.0:
            prof, constant = _speed_plan(task, corridor, window, s0, d0, opts, v_top, limits,
                                         path_cap, resume)
        else:
            prof, constant = _gap_profile(task, corridor, window, s0, d0, ego_length,
                                          ego_width, opts), False
        plan = _plan_path_at(task, corridor, window, s0, d0, prof, constant, ego_length,
                             ego_width, opts, oncoming, began, v_top, limits, resume)
        steer = _steer_speed(plan.s, plan.kappa, opts)
        over = (plan.v**2 * np.abs(plan.kappa) > a_lat * (1.0 + CURVATURE_TOL)) | (
            plan.v > steer * (1.0 + CURVATURE_TOL))
        # where the profile already brakes as hard as it may from the initial speed, no cap
        # can slow it further: that excess comes with the initial state (plan.json's peak)
        braking = np.sqrt(np.maximum(st.v**2 - 2.0 * limits.decel * (plan.s - s0), 0.0))
        over &= plan.v > braking + 1e-6
        if v_top == 0.0 or not over.any():
            return plan
        # forward-backward pass again under the curve speed of the path's total curvature
        kappa_env = np.abs(plan.kappa)
        if path_cap is not None:
            kappa_env = np.maximum(kappa_env, np.interp(plan.s, path_cap[0], path_cap[1]))
            steer = np.minimum(steer, np.interp(plan.s, path_cap[0], path_cap[2]))
        path_cap = (plan.s, kappa_env, steer)
    raise NoPathError(
        f"after {CURVATURE_PASSES} passes of the speed profile over the planned path's "
        f"curvature it still breaks the limits: lateral acceleration up to "
        f"{plan.peak_lateral_accel:.2f} m/s^2 (limit {a_lat:g}), steering rate up to "
        f"{float(np.max(plan.v / steer)) * STEER_SHARE * opts.max_steer_rate:.2f} rad/s "
        f"({STEER_SHARE:g} of {opts.max_steer_rate:g} allowed)",
        key="planner.max_lateral_accel", file=task.source)


def _lateral_budgets(corridor: Corridor, prof: _Profile, s0: float, length: float,
                     opts: PlanOptions, speed: float) -> tuple[float, float]:
    """The lane change's lateral-acceleration and lateral-jerk bounds at ``speed`` [m/s]:
    what the road's own curvature and curvature rate leave of the limits along the profile.

    Along the road at speed ``v`` the car has ``a_road = v^2 kappa_r`` and
    ``j_road = d/dt (v^2 kappa_r) = v^3 kappa_r' + 2 v a_x kappa_r`` (``a_x = v dv/ds``);
    the lane change may use ``max(a_lat - |a_road|, 0.1 a_lat)`` and
    ``max(j_lat - |j_road|, 0.1 j_lat)`` (``kappa_r`` for the jerk: averaged over
    ``+-CURVE_WINDOW``, as for the comfort curve speed). The planner bounds curvature by
    ``a / v^2`` and curvature rate by ``j / v^3`` at one speed, so the tightest station
    sets them:
    ``kappa_max = min_s a_left / v^2``, ``kappa'_max = min_s j_left / v^3``, handed over as
    ``kappa_max speed^2`` and ``kappa'_max speed^3``.
    """
    frame = corridor.frame
    st = s0 + np.arange(0.0, length, 1.0)
    v = np.interp(st, prof.s, prof.v)
    a_left = np.maximum(opts.max_lateral_accel
                        - v**2 * np.interp(st, frame.s, np.abs(frame.kappa)),
                        0.1 * opts.max_lateral_accel)
    # the curvature rate of the road's curvature averaged over +-CURVE_WINDOW (a 10 m
    # chord): the reference's vertex-to-vertex rate is noise (and the smoothing spline's
    # ends bend it over a vertex or two)
    n = max(1, round(CURVE_WINDOW / float(np.median(np.diff(frame.s)))))
    k_avg = np.convolve(np.pad(frame.kappa, n, mode="edge"), np.ones(2 * n + 1) / (2 * n + 1),
                        mode="valid")
    kr = np.interp(st, frame.s, k_avg)
    kr1 = np.interp(st, frame.s, np.gradient(k_avg, frame.s))
    ax = v * np.gradient(v, st) if st.size > 1 else np.zeros_like(v)
    j_road = np.abs(v**3 * kr1 + 2.0 * v * ax * kr)
    j_left = np.maximum(opts.max_lateral_jerk - j_road, 0.1 * opts.max_lateral_jerk)
    return (float(np.min(a_left / v**2)) * speed**2,
            float(np.min(j_left / v**3)) * speed**3)


def _turning_left(corridor: Corridor, s0: float, length: float, opts: PlanOptions,
                  task: Task) -> float:
    """The turning radius [m] the lane change may use: the car's curvature limit less the
    road's largest curvature over the planned stretch (0: no limit)."""
    if opts.min_turning_radius <= 0.0:
        return 0.0
    frame = corridor.frame
    ahead = (frame.s >= s0) & (frame.s <= s0 + length)
    road = float(np.max(np.abs(frame.kappa[ahead]))) if ahead.any() else 0.0
    left = 1.0 / opts.min_turning_radius - road
    if left <= 0.0:
        raise NoPathError(f"the road's curvature ({road:.3f} 1/m) is beyond the car's "
                          f"turning limit (radius {opts.min_turning_radius:.2f} m)",
                          key="vehicle", file=task.source)
    return 1.0 / left


def _plan_path_at(task: Task, corridor: Corridor, window: GoalWindow, s0: float, d0: float,
                  prof: _Profile, constant: bool, ego_length: float, ego_width: float,
                  opts: PlanOptions, oncoming: bool, began: float, v_top: float,
                  limits: Longitudinal, resume: float = math.inf) -> CRPlan:
    """The path for one speed profile (obstacles at the times the profile reaches them;
    ``v_top`` and ``resume``: the profile's cruise cap and how far it holds)."""
    st = task.start
    horizon = _horizon(window, prof)
    s_end = float(np.interp(horizon, prof.t, prof.s))
    lookahead = 10.0 + 1.0 * float(prof.v.max())
    length = min(s_end + lookahead, corridor.frame.length) - s0
    if s_end > corridor.frame.length - 1.0:
        raise NoPathError(f"the map ends {corridor.frame.length - s0:.0f} m ahead, before "
                          "the horizon", key="goal", file=task.source)
    # the fastest speed of the profile: the planner's curvature and jerk bounds at it hold at
    # every slower speed too
    ego = Ego(length=ego_length, width=ego_width, speed=max(float(prof.v.max()), V_MIN),
              margin=opts.margin, min_turning_radius=_turning_left(corridor, s0, length, opts,
                                                                  task))
    labels: list[str] = []
    road = corridor.planner_road(length)
    boxes = _obstacle_boxes(task, corridor, prof, s0, road, ego, labels)
    w = corridor.lane_width
    start_lane = int(road.lane_of(corridor.y_of_d(d0)))
    target = window.lane if window.lane is not None else start_lane
    accel, jerk = _lateral_budgets(corridor, prof, s0, length, opts, ego.speed)
    cfg = PlannerConfig(start_y=float(corridor.y_of_d(d0)), target_lane=target,
                        station_step=STATION_STEP, lateral_step=w / 12.0,
                        max_lateral_accel=accel, max_lateral_jerk=jerk)
    try:
        planned = plan_path(road, boxes, cfg, ego)
        raw, path = planned.plan, planned.path
    except NoPathError as exc:
        reason = _no_path_reason(task, corridor, exc, labels, oncoming)
        error = (BlockedRoadError(reason, key=exc.key, file=task.source,
                                  blockers=exc.blockers, start=exc.start, end=exc.end)
                 if isinstance(exc, BlockedRoadError)
                 else NoPathError(reason, key=exc.key, file=task.source))
        raise _Blocked(error, _oncoming_beside(task, corridor) is not None) from None
    except OhmdriveError as exc:
        raise exc.in_file(task.source) from None
    s = s0 + path.x
    d = corridor.d_of_y(path.y)
    gx, gy = corridor.frame.to_global(s, d)
    psi, kappa = _global_heading_curvature(corridor.frame, s, d, path)
    v = np.interp(s, prof.s, prof.v)
    t = np.interp(s, prof.s, prof.t)
    speed = _speed_schedule(prof, constant, st.v)
    return CRPlan(corridor=corridor, goal=window, s0=s0, d0=d0, raw=raw, path=path,
                  obstacles=tuple(boxes), s=s, d=d, x=gx, y=gy, psi=psi, kappa=kappa,
                  speed=speed, v=v, t=t, horizon=horizon, constant_speed=constant,
                  peak_lateral_accel=float(np.max(v**2 * np.abs(kappa))),
                  planning_time=time.perf_counter() - began, cruise_cap=v_top,
                  cruise_resume=resume,
                  longitudinal=limits.name)


def _global_heading_curvature(frame: Frame, s: FloatArray, d: FloatArray, path: Path
                              ) -> tuple[FloatArray, FloatArray]:
    """Heading and curvature of the curve ``d(s)`` in the frame, from the analytic ``d'`` and
    ``d''`` of the smoothed path (Werling et al., ICRA 2010, eqs. of the Frenet transform)::

        dpsi  = atan(d' / (1 - kr d))
        kappa = cos(dpsi) / (1 - kr d) * (kr + cos^2(dpsi) / (1 - kr d)
                * (d'' + (kr' d + kr d') tan(dpsi)))
    """
    _, d1, d2 = path.evaluate(s - s[0] + path.x[0])
    kr = frame.curvature(s)
    kr1 = np.interp(s, frame.s, np.gradient(frame.kappa, frame.s))
    one = 1.0 - kr * d
    dpsi = np.arctan(d1 / one)
    c = np.cos(dpsi)
    kappa = c / one * (kr + c * c / one * (d2 + (kr1 * d + kr * d1) * np.tan(dpsi)))
    psi: FloatArray = np.unwrap(frame.heading(s) + dpsi)
    out: FloatArray = kappa
    return psi, out


def _horizon(window: GoalWindow, prof: _Profile) -> float:
    """Time to simulate [s]: until the ego is well inside the goal region in its window."""
    if not math.isfinite(window.s_lo):
        return window.t_hi
    t_exit = float(np.interp(window.s_hi - 1.0, prof.s, prof.t))
    t_in = float(np.interp(window.s_lo + 1.0, prof.s, prof.t))
    end = min(window.t_hi, max(t_exit, window.t_lo))
    return max(end, min(t_in, window.t_hi))


SPEED_TOL = 0.01  # m/s, largest speed error of the simplified schedule


def _speed_schedule(prof: _Profile, constant: bool, v0: float) -> SpeedProfile:
    """The profile as ``Vx(t)`` knots, simplified (Ramer-Douglas-Peucker) to within
    ``SPEED_TOL``: the simulator's ``SpeedProfile.distance`` costs O(knots^2) a call."""
    if constant:
        return SpeedProfile.constant(v0)
    keep = np.concatenate([[True], np.diff(prof.t) > 1e-6])
    t, v = prof.t[keep], prof.v[keep]
    idx = _simplify(t, v, 0, t.size - 1, SPEED_TOL)
    return SpeedProfile(tuple(float(t[i]) for i in idx), tuple(float(v[i]) for i in idx))


def _simplify(t: FloatArray, v: FloatArray, a: int, b: int, tol: float) -> list[int]:
    """Knots of the polyline ``(t, v)[a..b]`` within ``tol`` of it (iterative RDP)."""
    keep = {a, b}
    stack = [(a, b)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        line = v[i] + (v[j] - v[i]) * (t[i + 1:j] - t[i]) / (t[j] - t[i])
        err = np.abs(v[i + 1:j] - line)
        k = int(np.argmax(err))
        if err[k] > tol:
            m = i + 1 + k
            keep.add(m)
            stack += [(i, m), (m, j)]
    return sorted(keep)


def _oncoming_beside(task: Task, corridor: Corridor) -> int | None:
    """The opposite-direction lanelet left of the spine, if any (and not already used)."""
    if corridor.oncoming:
        return None
    for lid in corridor.spine:
        ll = task.lanelets[lid]
        if ll.adj_left is not None and not ll.adj_left_same:
            return ll.adj_left
    return None


def _no_path_reason(task: Task, corridor: Corridor, exc: NoPathError, labels: list[str],
                    oncoming: bool) -> str:
    ids = exc.blockers if isinstance(exc, BlockedRoadError) else ()
    blocking = [labels[i] for i in ids if i < len(labels)]
    where = ("the same-direction lanes and the oncoming lane (lanelets "
             f"{', '.join(map(str, corridor.oncoming))}, its traffic as predicted)"
             if oncoming else "the same-direction lanes")
    text = f"no collision-free path on {where} ({exc.message})"
    if blocking:
        text += f" [planner boxes: {'; '.join(blocking)}]"
    return text + ("; the speed profile is fixed before the path (ohmdrive tries its "
                   f"profiles in turn: cruise caps, gap following, a yield; braking at "
                   f"{DECEL:g} m/s^2)")
