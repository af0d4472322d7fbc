"""CommonRoad planner: the minimum-time speed profile, the in-lane minimum-curvature line,
the steering-rate and lateral-jerk budgets, the real road edges and ``planner.max_lateral_jerk``
(issue 12, docs/commonroad.md, "Speed profile")."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("commonroad")
pytest.importorskip("commonroad_dc")

from ohmdrive.cli import main
from ohmdrive.errors import NoPathError
from ohmdrive.interop.commonroad import generate
from ohmdrive.interop.commonroad.frame import Frame
from ohmdrive.interop.commonroad.planner import (
    EDGE_TOL,
    MIN_TIME,
    STEER_SHARE,
    PlanOptions,
    _edge_boxes,
    _lateral_budgets,
    _Profile,
    _profile,
    _station_min,
    _steer_speed,
)
from ohmdrive.interop.commonroad.route import Corridor, min_curvature_line
from ohmdrive.interop.commonroad.run import plan_scenario, xml_scenario
from ohmdrive.planning import Ego

_ROOT = Path(__file__).resolve().parents[1]
SHARED = next((p for p in (_ROOT / "../shared/commonroad", _ROOT / "../../shared/commonroad")
               if p.is_dir()), _ROOT / "../shared/commonroad")
needs_shared = pytest.mark.skipif(not SHARED.is_dir(),
                                  reason=f"public CommonRoad scenarios not found at {SHARED}")


def _corridor(frame: Frame, **kw: object) -> Corridor:
    base: dict[str, object] = dict(frame=frame, route=(), spine=(), lanes=1, spine_lane=0,
                                   lane_width=3.5, lane_offsets=(0.0,), closed=(),
                                   goal_lane=None)
    base.update(kw)
    return Corridor(**base)  # type: ignore[arg-type]


# --- the minimum-time profile (forward-backward passes) -----------------------------------

@settings(max_examples=60, deadline=None)
@given(caps=st.lists(st.floats(2.0, 25.0), min_size=5, max_size=40),
       v0=st.floats(2.0, 25.0), accel=st.floats(0.5, 4.0), decel=st.floats(1.0, 9.0))
def test_profile_is_the_fastest_within_the_caps_and_limits(
        caps: list[float], v0: float, accel: float, decel: float) -> None:
    # stations 2 m apart, a cap at each; v0 within what braking can bring down to every
    # cap ahead (the other case, braking forced from t = 0, has its own test)
    sigma = np.arange(len(caps)) * 2.0
    cap = np.array(caps)
    gap = sigma[None, :] - sigma[:, None]
    ahead = np.where(gap >= 0.0, np.sqrt(np.maximum(cap[None, :]**2 + 2.0 * decel * gap, 0.0)),
                     np.inf).min(axis=1)
    v0 = min(v0, float(ahead[0]))
    prof = _profile(sigma, sigma, v0, cap, accel, decel)
    v = prof.v
    assert v[0] == pytest.approx(max(v0, 1.5))
    dv2 = np.diff(v**2) / np.diff(sigma)
    assert dv2.max() <= 2.0 * accel + 1e-6 and dv2.min() >= -2.0 * decel - 1e-6
    assert np.all(v <= np.maximum(cap, 1.5) + 1e-6) or v0 > cap[0]
    # the fastest such profile: any profile within the caps and the two limits has, at
    # station i, v_i <= sqrt(c_j^2 + 2 decel (s_j - s_i)) for every j >= i and
    # v_i <= sqrt(c_j^2 + 2 accel (s_i - s_j)) for every j <= i (c_0 = v0): v reaches it
    start = cap.copy()
    start[0] = v0
    behind = np.where(gap <= 0.0, np.sqrt(np.maximum(start[None, :]**2 - 2.0 * accel * gap,
                                                     0.0)), np.inf).min(axis=1)
    bound = np.minimum(ahead, behind)
    bound[0] = v0
    assert np.allclose(v, np.maximum(bound, 1.5), atol=1e-6)
    # time: the trapezoid rule of d sigma / v
    assert prof.t[-1] == pytest.approx(float(np.sum(2.0 * np.diff(sigma) / (v[1:] + v[:-1]))))


def test_station_min_holds_the_cap_between_stations() -> None:
    s = np.arange(0.0, 10.0, 1.0)
    at = np.array([2.5, 7.2])
    value = np.array([3.0, 4.0])
    out = _station_min(s, at, value)
    # a sample between two stations caps both (the profile is linear between them)
    near = np.abs(s[:, None] - at[None, :]) < 1.0
    expect = np.minimum(np.interp(s, at, value),
                        np.where(near, value[None, :], np.inf).min(axis=1))
    assert np.array_equal(out, expect)
    assert out[2] == out[3] == 3.0 and out[8] == 4.0


# --- steering rate and lateral jerk ---------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(c=st.floats(1e-3, 0.05), k0=st.floats(-0.2, 0.2), wheelbase=st.floats(2.0, 3.5),
       rate=st.floats(0.2, 1.0))
def test_steer_speed_is_the_kinematic_steering_rate_bound(
        c: float, k0: float, wheelbase: float, rate: float) -> None:
    # a clothoid kappa = k0 + c s: a car at the cap speed v steers at
    # d/dt atan(L kappa) = L c v / (1 + (L kappa)^2) = STEER_SHARE rate exactly
    s = np.linspace(0.0, 10.0, 41)
    kappa = k0 + c * s
    v = _steer_speed(s, kappa, PlanOptions(wheelbase=wheelbase, max_steer_rate=rate))
    steer_rate = wheelbase * c * v / (1.0 + (wheelbase * kappa) ** 2)
    assert np.allclose(steer_rate, STEER_SHARE * rate, rtol=1e-9)
    assert np.all(np.isinf(_steer_speed(s, kappa, PlanOptions())))  # no limit: no cap


def test_lateral_budgets_take_the_roads_curvature_rate_off() -> None:
    # a clothoid road kappa_r = c s at constant speed v: the road's own lateral jerk is
    # v^3 c (a_x = 0), the lane change may use j - v^3 c; on a straight road the whole j
    c, v = 1e-4, 10.0
    s = np.linspace(0.0, 200.0, 801)
    theta = 0.5 * c * s**2
    x = np.concatenate([[0.0], np.cumsum(np.cos(theta[:-1]) * np.diff(s))])
    y = np.concatenate([[0.0], np.cumsum(np.sin(theta[:-1]) * np.diff(s))])
    frame = Frame.from_points(x, y)
    stations = np.arange(0.0, 150.0, 1.0)
    prof = _Profile(stations, stations, np.full(stations.size, v), stations / v)
    opts = PlanOptions()
    accel, jerk = _lateral_budgets(_corridor(frame), prof, 20.0, 100.0, opts, v)
    assert jerk == pytest.approx(opts.max_lateral_jerk - v**3 * c, rel=0.02)
    # the curvature is largest at the far end of the stretch: a_lat - v^2 kappa_r there
    assert accel == pytest.approx(opts.max_lateral_accel - v**2 * c * 119.0, rel=0.02)
    straight = Frame.from_points(s, np.zeros_like(s))
    accel, jerk = _lateral_budgets(_corridor(straight), prof, 20.0, 100.0, opts, v)
    assert (accel, jerk) == pytest.approx((opts.max_lateral_accel, opts.max_lateral_jerk))


# --- the in-lane minimum-curvature line ---------------------------------------------------

def _corner(angle: float, radius: float, straight: float = 30.0) -> Frame:
    """A straight, a circular arc turning left by ``angle``, a straight (0.5 m vertices)."""
    a = np.linspace(0.0, angle, max(3, math.ceil(radius * angle / 0.5) + 1))
    arc = np.stack([straight + radius * np.sin(a), radius * (1.0 - np.cos(a))], axis=1)
    lead = np.stack([np.arange(0.0, straight, 0.5), np.zeros(round(straight / 0.5))], axis=1)
    h = np.array([math.cos(angle), math.sin(angle)])
    tail = arc[-1] + np.arange(0.5, straight, 0.5)[:, None] * h
    pts = np.concatenate([lead, arc, tail])
    return Frame.from_points(pts[:, 0], pts[:, 1])


def _energy(centre: Frame, shift: np.ndarray) -> float:
    """The objective of :func:`min_curvature_line` at ``shift`` (in its own units)."""
    from ohmdrive.interop.commonroad.route import SHIFT_WEIGHT

    h = float(np.median(np.diff(centre.s)))
    qx, qy = centre.x + shift * centre.nx, centre.y + shift * centre.ny
    return float(np.sum(np.diff(qx, 2) ** 2 + np.diff(qy, 2) ** 2)
                 + SHIFT_WEIGHT * h**2 * np.sum(shift**2))


@settings(max_examples=30, deadline=None)
@given(angle=st.floats(0.3, 1.5), radius=st.floats(6.0, 40.0), half=st.floats(0.1, 1.0))
def test_min_curvature_line_stays_in_its_bounds_and_lowers_the_curvature(
        angle: float, radius: float, half: float) -> None:
    centre = _corner(angle, radius)
    n = centre.s.size
    line, shift = min_curvature_line(centre, np.full(n, -half), np.full(n, half), passes=1)
    assert np.all(shift >= -half - 1e-9) and np.all(shift <= half + 1e-9)
    # its objective is at most the centre line's (shift 0 is feasible) and the KKT
    # conditions hold: the gradient vanishes where the shift is inside its bounds
    assert _energy(centre, shift) <= _energy(centre, np.zeros(n)) + 1e-15
    eps = 1e-6
    inside = np.flatnonzero((shift > -half + 1e-6) & (shift < half - 1e-6))
    for i in inside[:: max(1, inside.size // 10)]:
        up, down = shift.copy(), shift.copy()
        up[i] += eps
        down[i] -= eps
        slope = (_energy(centre, up) - _energy(centre, down)) / (2.0 * eps)
        assert abs(slope) < 1e-6
    assert np.allclose(line.x, centre.x + shift * centre.nx)


@pytest.mark.parametrize(("angle", "radius", "half"),
                         [(1.5, 6.0, 0.25), (0.3125, 7.0, 1.0), (1.0, 15.0, 0.6)])
def test_min_curvature_line_is_the_bounded_least_squares_minimum(
        angle: float, radius: float, half: float) -> None:
    # cross-check against scipy's bounded-variable least squares (BVLS, an independent
    # active-set code) on the same objective
    from scipy.optimize import lsq_linear
    from scipy.sparse import diags, identity, vstack

    from ohmdrive.interop.commonroad.route import SHIFT_WEIGHT

    centre = _corner(angle, radius, straight=8.0)
    n = centre.s.size
    lo, hi = np.full(n, -half), np.full(n, half)
    _, shift = min_curvature_line(centre, lo, hi, passes=1)  # the unweighted problem
    d2 = diags([np.ones(n - 2), -2.0 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2],
               shape=(n - 2, n))
    h = float(np.median(np.diff(centre.s)))
    a = vstack([d2 @ diags(centre.nx), d2 @ diags(centre.ny),
                math.sqrt(SHIFT_WEIGHT) * h * identity(n)]).toarray()
    b = np.concatenate([-(d2 @ centre.x), -(d2 @ centre.y), np.zeros(n)])
    ref = lsq_linear(a, b, bounds=(lo, hi), method="bvls", tol=1e-14)
    assert np.allclose(shift, ref.x, atol=1e-7)
    assert _energy(centre, shift) == pytest.approx(_energy(centre, ref.x), rel=1e-9)


def _bending(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """``integral kappa^2 ds`` and ``max |kappa|`` of a polyline, from the circle through
    each three consecutive points (Menger curvature ``4 area / (a b c)``), independent of
    the line's construction."""
    ax, ay, bx, by = x[1:-1] - x[:-2], y[1:-1] - y[:-2], x[2:] - x[1:-1], y[2:] - y[1:-1]
    a, b = np.hypot(ax, ay), np.hypot(bx, by)
    c = np.hypot(x[2:] - x[:-2], y[2:] - y[:-2])
    kappa = 2.0 * np.abs(ax * by - ay * bx) / (a * b * c)
    return float(np.sum(kappa**2 * 0.5 * (a + b))), float(np.max(kappa))


@pytest.mark.parametrize(("radius", "half"), [(12.0, 2.0), (20.0, 3.0), (8.0, 1.5)])
def test_the_weighted_line_cuts_a_wide_bend_on_the_outside(radius: float, half: float) -> None:
    """With a band of some metres the unweighted sum undercounts the curvature where the
    points bunch up on the inside; the weighted passes measure ``sum kappa^2 l``, so on a
    wide 90-degree bend the line bends less, in total and at its sharpest, by the
    three-point curvature of its own points."""
    centre = _corner(math.pi / 2, radius, straight=20.0)
    n = centre.s.size
    lo, hi = np.full(n, -half), np.full(n, half)
    one, _ = min_curvature_line(centre, lo, hi, passes=1)
    line, shift = min_curvature_line(centre, lo, hi)
    e1, k1 = _bending(one.x, one.y)
    e3, k3 = _bending(line.x, line.y)
    assert e3 < 0.99 * e1 and k3 < k1
    assert np.all(shift >= lo - 1e-9) and np.all(shift <= hi + 1e-9)


@settings(max_examples=25, deadline=None)
@given(angle=st.floats(0.5, math.pi), radius=st.floats(5.0, 30.0), lo=st.floats(-4.0, -0.3),
       hi=st.floats(0.3, 4.2))
def test_the_weighted_passes_never_bend_the_line_more(angle: float, radius: float, lo: float,
                                                      hi: float) -> None:
    """The weights of a pass are frozen at the line before (a fixed point, not the minimum
    of the integral: on hairpins with a wide band further passes can bend the line more),
    so a pass is kept only if the line's own bending energy falls: never above the
    unweighted line's (measured here by the test's own three-point curvature)."""
    centre = _corner(angle, radius, straight=15.0)
    n = centre.s.size
    one, _ = min_curvature_line(centre, np.full(n, lo), np.full(n, hi), passes=1)
    line, shift = min_curvature_line(centre, np.full(n, lo), np.full(n, hi), passes=6)
    assert _bending(line.x, line.y)[0] <= _bending(one.x, one.y)[0] * (1.0 + 1e-12)
    assert np.all(shift >= lo - 1e-9) and np.all(shift <= hi + 1e-9)


def test_min_curvature_line_keeps_pinned_shifts() -> None:
    centre = _corner(1.0, 15.0)
    lo, hi = np.full(centre.s.size, -0.6), np.full(centre.s.size, 0.6)
    pin = centre.s <= 10.0
    lo[pin] = hi[pin] = 0.25
    _, shift = min_curvature_line(centre, lo, hi)
    assert np.allclose(shift[pin], 0.25, atol=1e-8)


# --- the real road edges ----------------------------------------------------------------

def test_edge_boxes_keep_the_ego_off_a_real_edge_inside_the_planners() -> None:
    frame = Frame.from_points(np.arange(0.0, 101.0), np.zeros(101))
    grid = np.arange(0.0, 101.0)
    right = np.where((grid >= 40.0) & (grid <= 60.0), 0.8, 0.0)  # the lane narrows by 0.8
    left = np.where(grid >= 80.0, 3.5 - 0.2, 3.5)  # 0.2 m inside: a sliver
    corridor = _corridor(frame, edge_s=grid, edge_right=right, edge_left=left)
    ego = Ego(length=4.5, width=1.6, speed=10.0, margin=0.3)
    labels: list[str] = []
    boxes = _edge_boxes(corridor, np.arange(0.0, 90.0, 1.0), 0.0, ego, labels)
    assert len(boxes) == len(labels) == 2
    r, lf = boxes
    # inflated by half the ego width and the margin, the box keeps the ego's centre
    # 0.8 + 0.8 m from the planner's right edge, its side on the real edge
    assert r.y + 0.5 * r.width + 0.5 * ego.width + ego.margin == pytest.approx(0.8 + 0.8)
    # ... over exactly the narrow stretch (inflated by the half length and the margin)
    assert r.x - 0.5 * r.length - 0.5 * ego.length - ego.margin == pytest.approx(39.5)
    assert r.x + 0.5 * r.length + 0.5 * ego.length + ego.margin == pytest.approx(60.5)
    # 0.2 m (> EDGE_TOL, < the margin) inside: a 1 mm sliver at the planner's left edge
    assert 0.2 > EDGE_TOL and lf.width == pytest.approx(1e-3) and lf.y > 3.49
    assert "right road edge (0.80 m inside" in labels[0]


# --- the TOML key -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def scenarios(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("crs")
    return {p.stem: p for p in generate.write_all(folder)}


def _toml(xml: Path, extra: str) -> Path:
    toml = xml.parent / f"{xml.stem}-jerk.toml"
    toml.write_text(f'name = "x"\n[vehicle]\npreset = "commonroad2"\n[road]\n'
                    f'commonroad = "{xml.name}"\n[reference]\nkind = "lane-change"\n'
                    f'[controller]\nkind = "stanley"\n[planner]\n{extra}\n'
                    '[simulation]\nduration = 60.0\ndt = 0.01\n')
    return toml


def test_toml_max_lateral_jerk_reaches_the_planner(scenarios: dict[str, Path],
                                                   tmp_path: Path) -> None:
    from ohmdrive.scenario import load_scenario

    toml = _toml(scenarios["straight-stopped-car"], "max_lateral_jerk = 2.0")
    s = load_scenario(toml)
    assert s.commonroad is not None and s.commonroad.max_lateral_jerk == 2.0
    # the path's curvature rate stays within 2 / v^3 (v: the plan's top speed, at which
    # the planner checks it), below the default's 5 / v^3 that the default plan reaches
    def peak_rate(plan: object) -> float:
        _, _, d2 = plan.path.evaluate(plan.path.x)  # type: ignore[attr-defined]
        return float(np.abs(np.gradient(d2, plan.path.x)).max())  # type: ignore[attr-defined]

    _, soft = plan_scenario(s)
    _, hard = plan_scenario(xml_scenario(scenarios["straight-stopped-car"]))
    v = float(soft.v.max())
    assert peak_rate(soft) <= 2.0 / v**3 * 1.05
    assert peak_rate(hard) > 2.0 / v**3 * 1.05
    # the command line reads it too
    assert main(["plan", str(toml), "--out", str(tmp_path / "plan")]) == 0


def test_toml_max_lateral_jerk_must_be_positive(scenarios: dict[str, Path], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    toml = _toml(scenarios["straight-stopped-car"], "max_lateral_jerk = -1.0")
    out = tmp_path / "out"
    assert main(["plan", str(toml), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "planner.max_lateral_jerk" in err and str(toml) in err
    assert not out.exists()


# --- Flensburg --------------------------------------------------------------------------

@needs_shared
def test_flensburg_needs_the_steering_reserve_on_the_in_lane_line() -> None:
    # the comfort profile misses the window [9.9, 10] s; so does the minimum-time profile
    # on the in-lane minimum-curvature line at half the 0.4 rad/s steering rate, even with
    # no lateral-acceleration limit; at the full rate (no reserve for the feedback) it
    # would enter in time. The line across the oncoming lane does worse: late even at the
    # full rate
    with pytest.raises(NoPathError) as info:
        plan_scenario(xml_scenario(SHARED / "DEU_Flensburg-15_1_T-1.xml"))
    msg = info.value.message
    latest = 10.0 - 0.3  # the window's end less TIME_MARGIN
    assert msg.startswith("no speed profile reaches the goal region in its time window "
                          "[9.9, 10] s: the minimum-time profile (in-lane minimum-curvature "
                          "line")
    in_lane, across = msg.split("; nor across the oncoming lane: ")
    assert f"+{MIN_TIME.accel:g}/-{MIN_TIME.decel:g} m/s^2" in in_lane
    found = re.search(r"with no lateral limit it enters at ([\d.]+) s, at the full steering "
                      r"rate 0.4 rad/s at ([\d.]+) s, with a lateral-acceleration limit of "
                      r"about ([\d.]+) m/s\^2 \(estimated on this path\): missing "
                      r"capability, steering faster than 0.5 of the limit", in_lane)
    assert found is not None
    assert float(found.group(1)) > latest >= float(found.group(2))
    assert float(found.group(3)) > 3.0  # and more than the default lateral limit
    assert across.startswith("the minimum-time profile (minimum-curvature line across the "
                             "oncoming lane")
    late = re.search(r"even at the full steering rate 0.4 rad/s \(CommonRoad's KS bound\) "
                     r"and no lateral limit it enters at ([\d.]+) s", across)
    assert late is not None and float(late.group(1)) > latest
    # what holds that line back: the steering rate where its curvature changes fastest
    bend = re.search(r"held back by the steering rate where the reference's curvature "
                     r"changes fastest \((\d+) m ahead: curvature ([\d.]+) 1/m changing "
                     r"at up to ([\d.]+) 1/m per m, so the full rate allows ([\d.]+) m/s "
                     r"there", across)
    assert bend is not None
    kappa, rate, v = (float(bend.group(i)) for i in (2, 3, 4))
    wheelbase = 1.156 + 1.423  # the BMW 320i (commonroad2)
    # the kinematic steering rate L kappa' v / (1 + (L kappa)^2) at that speed is 0.4 rad/s
    # (to the message's rounding; kappa' is the larger of the two sides' slopes there)
    assert wheelbase * rate * v / (1.0 + (wheelbase * kappa) ** 2) == pytest.approx(
        0.4, rel=0.15)


@needs_shared
def test_flensburg_plans_at_the_full_steering_rate_and_a_higher_lateral_limit() -> None:
    # what the refusal says, planned: half of 0.8 rad/s is the KS bound's full 0.4 rad/s;
    # with 7 m/s^2 of lateral acceleration (the refusal's estimate on one path is lower:
    # the profile and the path are iterated here) the minimum-time profile on the in-lane
    # line meets the window (ohmdrive does not do this by default: no steering reserve is left
    # for the feedback, and the solution's car is CommonRoad's, steering at 0.4 rad/s)
    from ohmdrive.interop.commonroad.planner import plan_task
    from ohmdrive.interop.commonroad.reader import read_task

    task = read_task(SHARED / "DEU_Flensburg-15_1_T-1.xml")
    opts = PlanOptions(max_steer_rate=0.8, wheelbase=1.156 + 1.423, max_lateral_accel=7.0,
                       min_turning_radius=1.42)
    plan = plan_task(task, 4.508, 1.610, opts)
    assert plan.longitudinal == "minimum-time"
    assert plan.corridor.reference == "in-lane minimum-curvature line"
    entry = float(np.interp(plan.goal.s_lo + 1.0, plan.s, plan.t))
    assert entry <= 10.0 - 0.3
    assert plan.peak_lateral_accel <= 7.0 * 1.02
    steer = _steer_speed(plan.s, plan.kappa, opts)
    assert float(np.max(plan.v / steer)) <= 1.02  # half of 0.8: the KS bound, not beyond


def _three_point_curvature(xy: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Curvature of the circle through the points ``spacing`` [m] before and after each
    point (every 0.25 m of arc length) of the polyline ``xy``, and the points."""
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    q = np.arange(spacing, arc[-1] - spacing, 0.25)

    def at(u: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(u, arc, xy[:, 0]), np.interp(u, arc, xy[:, 1])], axis=1)

    a, b, c = at(q - spacing), at(q), at(q + spacing)
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    sides = (np.linalg.norm(b - c, axis=1) * np.linalg.norm(a - c, axis=1)
             * np.linalg.norm(a - b, axis=1))
    return 2.0 * cross / sides, b


@needs_shared
def test_flensburg_line_is_less_curved_than_the_lanelet_centre_lines() -> None:
    # the data README's 0.136 1/m is a circle through centre-line points 10 m apart (a 20 m
    # chord) and averages the S-bend's right turn; at finer spacings the lanelet centre
    # lines (read with commonroad-io itself) are much sharper. The in-lane minimum-curvature
    # line is less curved than them at every spacing, and its vertex curvature agrees with
    # the three-point estimate at 1 m
    from commonroad.common.file_reader import CommonRoadFileReader

    from ohmdrive.interop.commonroad.planner import _goal_lanelets
    from ohmdrive.interop.commonroad.reader import read_task
    from ohmdrive.interop.commonroad.route import build_corridor

    xml = SHARED / "DEU_Flensburg-15_1_T-1.xml"
    scenario, _ = CommonRoadFileReader(str(xml)).open()
    network = scenario.lanelet_network
    route = (442, 1625, 476, 1656)  # the data README's route
    centre = np.concatenate([network.find_lanelet_by_id(route[0]).center_vertices]
                            + [network.find_lanelet_by_id(i).center_vertices[1:]
                               for i in route[1:]])
    task = read_task(xml)
    corridor = build_corridor(task, 0.0, _goal_lanelets(task, task.goals[0]), False,
                              0.5 * 1.610 + 0.3)  # the BMW 320i's half width and the margin
    line = corridor.frame
    assert corridor.route == route
    s0 = float(line.to_frenet(task.start.x, task.start.y)[0])
    goal = np.concatenate(task.goals[0].polygons)
    s_goal = float(line.to_frenet(goal[:, 0], goal[:, 1])[0].min())

    def peak(xy: np.ndarray, spacing: float) -> float:
        k, at = _three_point_curvature(xy, spacing)
        s = line.to_frenet(at[:, 0], at[:, 1])[0]
        return float(np.max(np.abs(k[(s > s0) & (s < s_goal)])))

    assert peak(centre, 10.0) == pytest.approx(0.136, abs=0.001)  # the README's number
    for spacing in (10.0, 5.0, 2.5, 1.0):
        assert peak(np.stack([line.x, line.y], axis=1), spacing) < peak(centre, spacing)
    assert peak(centre, 2.5) > 0.25  # the bend is sharp: R < 4 m at a 5 m chord
    vertex = float(np.max(np.abs(line.kappa[(line.s > s0) & (line.s < s_goal)])))
    assert vertex == pytest.approx(0.197, abs=0.001)  # the line's sharpest, at its vertices
    assert vertex == pytest.approx(peak(np.stack([line.x, line.y], axis=1), 1.0), rel=0.05)


def test_profile_is_run_again_over_the_planned_paths_curvature(
        scenarios: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    # curve-slow-car at 2.5 m/s^2: the first plan's pass around the slower car on the
    # curve steers faster than half the 0.4 rad/s limit; the speed profile runs again
    # under the path's caps and the path is planned again at the new times
    import ohmdrive.interop.commonroad.planner as planner

    calls: list[float] = []
    first = planner._plan_path_at

    def spy(*args: object, **kw: object) -> object:
        plan = first(*args, **kw)  # type: ignore[arg-type]
        calls.append(plan.peak_lateral_accel)
        return plan

    monkeypatch.setattr(planner, "_plan_path_at", spy)
    s = xml_scenario(scenarios["curve-slow-car"], None, {"planner.max_lateral_accel": 2.5})
    _, plan = plan_scenario(s)
    assert len(calls) >= 2
    opts = PlanOptions(max_steer_rate=s.params.steer_rate_max, wheelbase=s.params.wheelbase)
    steer = _steer_speed(plan.s, plan.kappa, opts)
    assert float(np.max(plan.v / steer)) <= 1.02
    assert plan.peak_lateral_accel <= 2.5 * 1.02


def _tight_curve(path: Path, steps: tuple[int, int]) -> Path:
    """One lane: a 20 m straight, then a left arc (right bound R = 25 m, 3 rad); the ego at
    10 m/s on the straight; the goal 8 m long, 48 m ahead, in the arc (R = 23.25 m at the
    lane centre: 8.35 m/s at 3 m/s^2)."""
    from ohmdrive.interop.commonroad.generate import LANE, _arc, _lanelet, _line, _problem, _write

    lead, radius = 20.0, 25.0
    lanes = [_lanelet(1, _line(0.0, lead, 0.0), _line(0.0, lead, LANE), successor=[2]),
             _lanelet(2, _arc(radius, 3.0, 0.0, lead), _arc(radius, 3.0, LANE, lead),
                      predecessor=[1])]
    rc = radius - 0.5 * LANE
    a = 30.0 / rc
    goal = (lead + rc * math.sin(a), radius - rc * math.cos(a))
    pp = _problem(100, (2.0, 0.5 * LANE, 0.0, 10.0), goal, (8.0, LANE), a, steps)
    return _write(path, "ohmdrive-tight-curve", lanes, [], pp)


def test_min_time_refusal_names_the_lateral_limit_it_would_need(tmp_path: Path) -> None:
    # window [4.2, 4.6] s: the comfort profile misses it, so the minimum-time profile is
    # tried; it enters the goal too late at 3 m/s^2 and says what limit would do
    xml = _tight_curve(tmp_path / "tight.xml", (42, 46))
    with pytest.raises(NoPathError) as info:
        plan_scenario(xml_scenario(xml))
    msg = info.value.message
    assert "the minimum-time profile (in-lane minimum-curvature line" in msg
    found = re.search(r"enters it at ([\d.]+) s at the earliest", msg)
    assert found is not None and float(found.group(1)) > 4.6 - 0.3
    need = re.search(r"needs a lateral-acceleration limit of about ([\d.]+) m/s\^2", msg)
    assert need is not None and float(need.group(1)) > 3.0


def test_min_time_profile_meets_a_window_the_comfort_one_misses(tmp_path: Path) -> None:
    # window [4.6, 5.0] s: the comfort profile (0.75 x 3 m/s^2 on the centre line's
    # curvature, -3 m/s^2) reaches the goal too late; the minimum-time profile on the
    # in-lane minimum-curvature line (3 m/s^2, -6 m/s^2) meets it, and the driven run
    # passes CommonRoad's checks
    from ohmdrive.interop.commonroad.planner import COMFORT, _goal_window, _speed_plan
    from ohmdrive.interop.commonroad.route import MIN_CURVATURE, build_corridor
    from ohmdrive.interop.commonroad.run import simulate_scenario

    xml = _tight_curve(tmp_path / "tight.xml", (46, 50))
    s = xml_scenario(xml)
    task, plan = plan_scenario(s)
    assert plan.longitudinal == MIN_TIME.name
    assert plan.corridor.reference == MIN_CURVATURE and plan.corridor.reference_shift > 0.3
    assert plan.peak_lateral_accel <= 3.0 * 1.02
    corridor = build_corridor(task, 0.0, {2}, False)
    window = _goal_window(task, task.goals[0], corridor)
    s0, d0 = corridor.frame.to_frenet(task.start.x, task.start.y)
    with pytest.raises(NoPathError, match="curve-limited cruise speed"):
        _speed_plan(task, corridor, window, float(s0), float(d0), PlanOptions(), math.inf,
                    COMFORT)
    run = simulate_scenario(s, task, plan)
    assert run.refusal() is None
    assert run.checks["goal_reached"] and run.checks["feasible"]
    assert not run.checks["collision"] and not run.checks["road_departure"]
