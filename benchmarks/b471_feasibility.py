"""Does C-DEU_B471-1_3_T-1 have a solution? A linear program per candidate speed profile.

The task (docs/commonroad.md, Limits): the ego starts at 17 m/s; a stopped 6 x 3 m obstacle
sits in its lane about 23 m ahead; a car overtaking at 25.9 m/s in the oncoming lane is
beside it when the ego arrives; the goal (the ego lane beyond the obstacle) must be reached
by step 50 (5 s). The only order that can work: the ego passes the obstacle on its left
(through the oncoming lane; its right is the road edge) and stays right of the car, or
behind it, whenever the two overlap along the road (left of the car is beyond the road edge).

For a given speed profile ``v(s)`` (so a given time ``t(s)`` at each station), the lateral
path ``d(s)`` in the road's frame (``ohmdrive.interop.commonroad.route``, centre line of
the ego lane, oncoming lane included) is then the solution of a linear program in the
small-angle model (``kappa ~ d''``, ``dkappa/ds ~ d'''``, heading ``theta ~ d'``):

* start: ``d(0) = d0``, ``d'(0) = 0``, ``d''(0) = 0`` (the initial state, steering angle 0);
* lateral acceleration ``v^2 (|d''| + kappa_road) <= A`` (``kappa_road``: the largest road
  curvature, 0.0042 1/m as the data README measures it), ``A`` minimised;
* steering rate ``L |d'''| v <= rate`` (the kinematic ``delta = atan(L kappa)``, the factor
  ``1 / (1 + (L kappa)^2)`` dropped);
* lateral jerk ``|v^3 d''' + 2 v a_x d''| <= j`` (optional, as the planner's budget);
* the ego box (4.508 x 1.610 m, the BMW 320i) plus a margin: its lateral extent is
  ``d +- (HW + HL |d'| + margin)`` (``|d'|`` through an auxiliary ``q >= |d'|``), its extent
  along the road ``s +- (HL + 0.35 HW + margin)``; at every station whose ego extent
  overlaps an obstacle's ``s`` extent at the profile's time, the ego stays on its side of
  the obstacle's ``d`` extent (axis-aligned ``(s, d)`` extents of the real polygons at each
  0.1 s step, linearly interpolated in time); within the road edges at every station;
* the goal: at the last station reached by 5.0 s within the goal's ``s`` range less 1 m,
  ``|d| <= 1.1`` m (the goal rectangle is 2.2 m wide) and ``|d'| <= 0.2`` (the goal's
  orientation interval is the road heading +-0.2 rad).

The speed profiles: brake at ``b`` from station ``s_b`` down to ``v_low``, hold it, and from
station ``s_acc`` accelerate at ``a_acc`` (at most 30 m/s). For each maximal deceleration
the family is searched for the smallest ``A``; the table gives, per setting, the smallest
``A`` found at each deceleration and the smallest deceleration that admits ``A <= a_lat``.

What this is: an exact answer for each profile of a finite family within the small-angle
model, not a proof over every speed profile. The extent model is conservative (``HL |d'|``
over-estimates the box's lateral reach, the ``s`` extent adds ``0.35 HW``); the steering
rate drops a factor that helps at large curvature.

The path found at the KS model's 11.5 m/s^2 is then written as a KS trajectory (its rear
axle on the path) and judged by CommonRoad's drivability checker (``check.check``).

Usage: ``python benchmarks/b471_feasibility.py [--shared DIR]`` (about 4 minutes at load 4).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog
from scipy.sparse import csr_matrix, diags, hstack, identity, vstack

from ohmdrive.interop.commonroad.planner import _goal_lanelets
from ohmdrive.interop.commonroad.reader import Task, read_task
from ohmdrive.interop.commonroad.route import build_corridor, spine_bounds
from ohmdrive.interop.commonroad.solution import EgoTrajectory

FloatArray = NDArray[np.float64]
ROOT = Path(__file__).resolve().parents[1]
NAME = "C-DEU_B471-1_3_T-1.xml"
WHEELBASE = 1.156 + 1.423  # m, the BMW 320i (commonroad2)
HL, HW = 4.508 / 2.0, 1.610 / 2.0  # m, half length and half width of its box
KAPPA_ROAD = 0.0042  # 1/m, the road's largest curvature (data README)
STEP = 0.5  # m, station spacing of the program
LENGTH = 70.0  # m of road from the start
T_GOAL = 5.0  # s, the goal's last time step (50 x 0.1 s)
GOAL_HEADING = 0.2  # rad, the goal's orientation interval about the road heading
GOAL_HALF_WIDTH = 1.1  # m, half the goal rectangle's 2.2 m less nothing
#: The profile family: slowest speeds [m/s], braking starts [m], acceleration starts [m]
V_LOW = (1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
S_BRAKE = (0.0, 3.0)
S_ACCEL = tuple(float(x) for x in np.arange(4.0, 40.0, 2.0))
DECELS = (3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 11.5)  # m/s^2 (KS: 11.5)


@dataclass(frozen=True)
class Setting:
    """Limits of one row: margin [m], steering rate [rad/s], lateral jerk [m/s^3] (None:
    unbounded), acceleration after the pass [m/s^2], the lateral limit to meet [m/s^2]."""

    label: str
    margin: float
    rate: float
    jerk: float | None
    a_acc: float
    a_lat: float


SETTINGS = (
    Setting("ohmdrive's limits: margin 0.3 m, steering 0.5 x 0.4 rad/s, jerk 5 m/s^3, "
            "+3 m/s^2, lateral 3 m/s^2", 0.3, 0.2, 5.0, 3.0, 3.0),
    Setting("the same at the full KS steering rate 0.4 rad/s, no jerk limit", 0.3, 0.4,
            None, 3.0, 3.0),
    Setting("margin 0.3 m, 0.4 rad/s, no jerk limit, +6 m/s^2, lateral 6 m/s^2", 0.3, 0.4,
            None, 6.0, 6.0),
    Setting("no margin (CommonRoad's own collision check), 0.4 rad/s, no jerk limit, "
            "+6 m/s^2, lateral 6 m/s^2", 0.0, 0.4, None, 6.0, 6.0),
)


@dataclass(frozen=True, eq=False)
class Geometry:
    """The task in the road frame: stations, edges, obstacle extents, goal."""

    task: Task
    s: FloatArray  # stations from the ego's start [m]
    d0: float
    right: FloatArray  # road edges [m] at the stations
    left: FloatArray
    extents: FloatArray  # (obstacle, step, [s_lo, s_hi, d_lo, d_hi]) from the start
    goal_s: tuple[float, float]


def geometry(task: Task) -> Geometry:
    """The task's road (ego and oncoming lane), obstacles and goal in the road frame.

    Parameters
    ----------
    task
        The B471 task.
    """
    goal = task.goals[0]
    corridor = build_corridor(task, 200.0, _goal_lanelets(task, goal), True)
    frame = corridor.frame
    s0a, d0a = frame.to_frenet(task.start.x, task.start.y)
    s0 = float(s0a)
    s = np.arange(0.0, LENGTH + 1e-9, STEP)
    right, _ = spine_bounds(task, frame, corridor.spine)
    far, _ = spine_bounds(task, frame, corridor.oncoming)  # the oncoming lane's own right
    steps = round(T_GOAL / task.dt) + 1
    ext = np.full((len(task.obstacles), steps, 4), np.nan)
    for i, tr in enumerate(task.obstacles):
        for k in range(steps):
            poly = tr.footprint(task.start.step + k)
            if poly is not None:
                ps, pd = frame.to_frenet(poly[:, 0], poly[:, 1])
                ext[i, k] = (ps.min() - s0, ps.max() - s0, pd.min(), pd.max())
    pts = np.concatenate(goal.polygons)
    gs, _ = frame.to_frenet(pts[:, 0], pts[:, 1])
    return Geometry(task, s, float(d0a), np.interp(s + s0, frame.s, right),
                    np.interp(s + s0, frame.s, far), ext,
                    (float(gs.min()) - s0, float(gs.max()) - s0))


def profile(s: FloatArray, v0: float, decel: float, v_low: float, s_brake: float,
            s_accel: float, accel: float) -> tuple[FloatArray, FloatArray]:
    """Speed [m/s] and time [s] at the stations: brake at ``decel`` from ``s_brake`` to
    ``v_low``, hold, accelerate at ``accel`` from ``s_accel`` (at most 30 m/s).

    Parameters
    ----------
    s
        Stations [m].
    v0
        Initial speed [m/s].
    decel, accel
        Braking and acceleration [m/s^2].
    v_low
        Slowest speed [m/s].
    s_brake, s_accel
        Where braking and acceleration start [m].
    """
    braking = np.sqrt(np.maximum(v0**2 - 2.0 * decel * np.maximum(s - s_brake, 0.0),
                                 v_low**2))
    v_at = float(np.interp(s_accel, s, braking))
    rising = np.minimum(np.sqrt(v_at**2 + 2.0 * accel * np.maximum(s - s_accel, 0.0)), 30.0)
    v = np.where(s > s_accel, rising, braking)
    t = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(s) / (v[1:] + v[:-1]))])
    return v, t


def min_lateral_accel(g: Geometry, v: FloatArray, t: FloatArray, setting: Setting
                      ) -> float | None:
    """The smallest lateral-acceleration limit [m/s^2] with which a path exists for the
    profile ``(v, t)`` (the module's linear program); None if none exists.

    Parameters
    ----------
    g
        The geometry.
    v, t
        Speed [m/s] and time [s] at the stations.
    setting
        Margin, steering rate, jerk limit.
    """
    found = lateral_path(g, v, t, setting)
    return None if found is None else found[0]


def lateral_path(g: Geometry, v: FloatArray, t: FloatArray, setting: Setting
                 ) -> tuple[float, FloatArray] | None:
    """The linear program's solution for the profile ``(v, t)``: the smallest lateral
    limit [m/s^2] and the path's ``d`` [m] at the stations; None if no path exists.

    Parameters
    ----------
    g
        The geometry.
    v, t
        Speed [m/s] and time [s] at the stations.
    setting
        Margin, steering rate, jerk limit.
    """
    s, n, h = g.s, g.s.size, STEP
    d1 = diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n)) / h
    d2 = diags([np.ones(n - 2), -2.0 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2],
               shape=(n - 2, n)) / h**2
    d3 = diags([-np.ones(n - 3), 3.0 * np.ones(n - 3), -3.0 * np.ones(n - 3),
                np.ones(n - 3)], [0, 1, 2, 3], shape=(n - 3, n)) / h**3
    nv = n + (n - 1) + 1  # d, q >= |d'|, A
    rows: list[csr_matrix] = []
    rhs: list[FloatArray] = []

    def add(m_d: object = None, m_q: object = None, m_a: FloatArray | None = None,
            bound: FloatArray | None = None) -> None:
        m = next(x.shape[0] for x in (m_d, m_q) if x is not None)  # type: ignore[attr-defined]
        cols = [csr_matrix(m_d) if m_d is not None else csr_matrix((m, n)),
                csr_matrix(m_q) if m_q is not None else csr_matrix((m, n - 1)),
                csr_matrix(m_a.reshape(-1, 1)) if m_a is not None else csr_matrix((m, 1))]
        rows.append(csr_matrix(hstack(cols)))
        rhs.append(np.asarray(bound, dtype=np.float64))

    eye_q = identity(n - 1, format="csr")
    add(d1, -eye_q, None, np.zeros(n - 1))  # q >= d'
    add(-d1, -eye_q, None, np.zeros(n - 1))  # q >= -d'
    vm = v[1:-1]
    for sign in (1.0, -1.0):  # v^2 (|d''| + kappa_road) <= A
        add(sign * diags(vm**2) @ d2, None, -np.ones(n - 2), -vm**2 * KAPPA_ROAD)
    v3 = 0.5 * (v[1:-2] + v[2:-1])
    for sign in (1.0, -1.0):  # L |d'''| v <= rate
        add(sign * WHEELBASE * diags(v3) @ d3, None, None, np.full(n - 3, setting.rate))
    if setting.jerk is not None:
        ax = v * np.gradient(v, h)
        d2c = csr_matrix(d2)
        jerk = diags(v3**3) @ d3 + diags(v3 * (ax[1:-2] + ax[2:-1])) @ (
            0.5 * (d2c[:-1] + d2c[1:]))
        for sign in (1.0, -1.0):
            add(sign * jerk, None, None, np.full(n - 3, setting.jerk))
    q_at = csr_matrix((np.ones(n), (np.arange(n), np.minimum(np.arange(n), n - 2))),
                      shape=(n, n - 1))
    eye = identity(n, format="csr")
    side = HW + setting.margin
    add(eye, HL * q_at, None, g.left - side)  # inside the left road edge
    add(-eye, HL * q_at, None, -(g.right + side))  # inside the right one
    reach = HL + 0.35 * HW + setting.margin
    room_left, room_right = float(np.median(g.left)), float(np.median(g.right))
    times = np.arange(g.extents.shape[1]) * g.task.dt
    for ext in g.extents:
        cols = [np.interp(t, times, ext[:, j], left=np.nan, right=np.nan) for j in range(4)]
        on = np.isfinite(cols[0]) & (s + reach > cols[0]) & (s - reach < cols[1])
        k = np.flatnonzero(on)
        if k.size == 0:
            continue
        centre = 0.5 * (np.nanmedian(cols[2]) + np.nanmedian(cols[3]))
        if room_left - centre > centre - room_right:  # more room on its left: pass there
            add(-eye[k], HL * q_at[k], None, -(cols[3][k] + side))
        else:
            add(eye[k], HL * q_at[k], None, cols[2][k] - side)
    goal = np.flatnonzero((t <= T_GOAL + 1e-9) & (s >= g.goal_s[0] + 1.0)
                          & (s <= g.goal_s[1] - 1.0))
    if goal.size == 0:
        return None
    free: tuple[float | None, float | None] = (None, None)
    positive: tuple[float | None, float | None] = (0.0, None)
    bounds = [free] * n + [positive] * n
    i = int(goal[-1])
    bounds[i] = (-GOAL_HALF_WIDTH, GOAL_HALF_WIDTH)
    bounds[n + min(i, n - 2)] = (0.0, GOAL_HEADING)
    a_eq = csr_matrix(([1.0, -1.0, 1.0, 1.0, -2.0, 1.0], ([0, 1, 1, 2, 2, 2],
                                                          [0, 0, 1, 0, 1, 2])), shape=(3, nv))
    cost = np.zeros(nv)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=vstack(rows).tocsr(), b_ub=np.concatenate(rhs), A_eq=a_eq,
                  b_eq=np.array([g.d0, 0.0, 0.0]), bounds=bounds, method="highs")
    if res.status != 0:
        return None
    return float(res.x[-1]), np.asarray(res.x[:n], dtype=np.float64)


def trajectory(g: Geometry, v: FloatArray, t: FloatArray, d: FloatArray) -> EgoTrajectory:
    """The KS trajectory of the BMW 320i at the task's steps (0 to 5 s) whose rear axle
    follows ``d(s)`` with the station speed ``v`` at the times ``t``: heading along the
    rear axle's path, steering ``atan(L kappa)`` of its curvature, the box centre (the
    CG, CommonRoad's position) ``b = 1.423 m`` ahead of the axle.

    Parameters
    ----------
    g
        The geometry.
    v, t, d
        Station speed [m/s], time [s] and path offset [m] at the stations.
    """
    corridor = build_corridor(g.task, 200.0, _goal_lanelets(g.task, g.task.goals[0]), True)
    frame = corridor.frame
    s0 = float(frame.to_frenet(g.task.start.x, g.task.start.y)[0])
    x, y = frame.to_global(s0 + g.s, d)
    psi = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    kappa = np.gradient(psi, arc)
    steps = np.arange(round(T_GOAL / g.task.dt) + 1, dtype=np.int64)
    at = np.interp(steps * g.task.dt, t, g.s)
    heading = np.interp(at, g.s, psi)
    speed = np.interp(at, g.s, v * np.gradient(arc, g.s))  # along the axle's path
    rear = 1.423  # m, CG to rear axle of the BMW 320i
    return EgoTrajectory(
        steps=steps, x=np.interp(at, g.s, x) + rear * np.cos(heading),
        y=np.interp(at, g.s, y) + rear * np.sin(heading), psi=heading, v=speed,
        steer=np.arctan(WHEELBASE * np.interp(at, g.s, kappa)), length=2.0 * HL,
        width=2.0 * HW, wheelbase=WHEELBASE)


def best_at(g: Geometry, decel: float, setting: Setting
            ) -> tuple[float, tuple[float, float, float], float] | None:
    """The smallest lateral limit over the profile family at one deceleration, with its
    profile ``(v_low, s_brake, s_accel)`` and the time it reaches the goal station.

    Parameters
    ----------
    g
        The geometry.
    decel
        Braking deceleration [m/s^2].
    setting
        The limits.
    """
    best: tuple[float, tuple[float, float, float], float] | None = None
    for v_low in V_LOW:
        for s_brake in S_BRAKE:
            for s_accel in S_ACCEL:
                if s_accel <= s_brake:
                    continue
                v, t = profile(g.s, g.task.start.v, decel, v_low, s_brake, s_accel,
                               setting.a_acc)
                a = min_lateral_accel(g, v, t, setting)
                if a is not None and (best is None or a < best[0]):
                    reach = (t <= T_GOAL + 1e-9) & (g.s <= g.goal_s[1] - 1.0)
                    best = (a, (v_low, s_brake, s_accel), float(t[np.flatnonzero(reach)[-1]]))
    return best


def _shared(arg: str | None) -> Path | None:
    cands = [Path(arg)] if arg else [ROOT / "../shared/commonroad",
                                     ROOT / "../../shared/commonroad"]
    return next((p.resolve() for p in cands if p.is_dir()), None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shared", help="folder of the public CommonRoad scenarios")
    args = ap.parse_args()
    shared = _shared(args.shared)
    if shared is None or not (shared / NAME).is_file():
        raise SystemExit(f"{NAME} not found (give --shared DIR)")
    began = time.perf_counter()
    print(f"load average {os.getloadavg()[0]:.2f} at the start")
    g = geometry(read_task(shared / NAME))
    print("| limits | smallest lateral acceleration found [m/s^2] at braking b [m/s^2] "
          "| smallest b with a path within the lateral limit [m/s^2] |")
    print("| --- | --- | ---: |")
    for setting in SETTINGS:
        cells: list[str] = []
        needed = math.nan
        for decel in DECELS:
            found = best_at(g, decel, setting)
            cells.append(f"b = {decel:g}: " + ("none" if found is None else
                                               f"{found[0]:.2f} (goal at {found[2]:.2f} s)"))
            if found is not None and found[0] <= setting.a_lat:
                needed = decel
                break
        need = f"{needed:g}" if math.isfinite(needed) else f"none up to {DECELS[-1]:g}"
        print(f"| {setting.label} | {'; '.join(cells)} | {need} |", flush=True)
    limits = SETTINGS[0]
    v, t = profile(g.s, g.task.start.v, DECELS[-1], 6.0, 0.0, 24.0, limits.a_acc)
    path = lateral_path(g, v, t, limits)
    if path is not None:
        from ohmdrive.interop.commonroad.check import check

        verdict = check(g.task, trajectory(g, v, t, path[1]))
        print(f"\nthe path at b = {DECELS[-1]:g} m/s^2 (slowest 6 m/s, accelerating from "
              f"24 m, lateral {path[0]:.2f} m/s^2), checked by the drivability checker: "
              + ", ".join(f"{k} {verdict[k]}" for k in (
                  "collision", "road_departure", "goal_reached", "feasible",
                  "min_clearance_m")))
    print(f"\nwall-clock {time.perf_counter() - began:.0f} s")


if __name__ == "__main__":
    main()
