"""The baselines' compiled leaves: the object ``evaluate`` equals the published formulas
(computed here independently, with python-control for the LQR gains and the path's
vectorised ``evaluate``), and the batch runner equals ``simulate`` on the same scenario."""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np
import pytest

from ohmdrive.compiled import compiled
from ohmdrive.control.base import Controller
from ohmdrive.control.lqi import LQIController, LQIGains, lqi_law
from ohmdrive.control.lqr import LQRController, LQRGains, lqr_law, round_tenths
from ohmdrive.control.pure_pursuit import PurePursuitController, PurePursuitGains
from ohmdrive.control.smc import SlidingModeController, SMCGains
from ohmdrive.control.smc_integral import IntegralSlidingModeController
from ohmdrive.control.stanley import StanleyController, StanleyGains
from ohmdrive.metrics import METRIC_NAMES, compute_metrics
from ohmdrive.planning import Path
from ohmdrive.reference import ReferenceSample
from ohmdrive.report import scenario_path
from ohmdrive.scenario import Scenario, build_closed_loop, load_scenario
from ohmdrive.sim import SimulationResult, simulate
from ohmdrive.sim.batch import simulate_batch
from ohmdrive.vehicle.base import Measurement, measurement_array
from ohmdrive.vehicle.bicycle import BicycleModel

TOL = 1e-12
REL = 1e-9
KINDS = ("lqr", "lqi", "smc", "smc-integral", "stanley", "pure-pursuit", "open-loop")


def _scenario(kind: str) -> Scenario:
    if kind == "open-loop":
        return load_scenario(scenario_path("step-steer"), {"simulation.duration": 2.0})
    return load_scenario(scenario_path("lane-change-nonlinear"),
                         {"controller": {"kind": kind}, "simulation.duration": 2.0})


@pytest.fixture(scope="module")
def loops() -> dict[str, Any]:
    return {kind: build_closed_loop(_scenario(kind)) for kind in KINDS}


def _measurements(path: Path) -> list[Measurement]:
    """Hand-made measurements: stations across the lane change, speeds on and off the
    0.1 m/s grid (ties and near-ties of round(vx, 1) included)."""
    x0, x1 = float(path.x_start[0]), float(path.x_end[0])
    rows = [(0.3, 0.2, 0.02, 0.05, 0.1, 0.1, 10.0, 0.0), (-0.4, 0.5, -0.03, 0.1, -0.2, 0.35,
                                                           10.04, 0.3),
            (1.2, -0.3, 0.04, -0.08, 0.3, 0.5, 9.96, -0.2), (2.9, 0.1, 0.01, 0.02, 0.0, 0.8,
                                                             10.25, 0.1),
            (3.4, 0.0, -0.01, 0.0, 0.05, 0.97, 10.35, 0.0), (3.5, 0.02, 0.0, 0.01, 0.0, 1.3,
                                                             12.65, 0.5)]
    return [Measurement(pos, vel, yaw, r, vy, x0 + u * (x1 - x0), vx, vx, ax)
            for pos, vel, yaw, r, vy, u, vx, ax in rows]


REFS = [ReferenceSample(0.2, 0.1, -0.3, 0.5), ReferenceSample(-0.1, 0.4, 0.2, -1.0),
        ReferenceSample(1.0, -0.2, 0.05, 0.0)]


def _path_values(path: Path, x: float) -> tuple[float, float, float]:
    y, dy, d2y = path.evaluate(np.array([x]))
    return float(y[0]), float(dy[0]), float(d2y[0])


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= TOL * max(abs(b), 1e-3)


# -- the row of round(vx, 1) -----------------------------------------------------------


def test_round_tenths_is_pythons_round() -> None:
    """Compiled and plain, on random speeds, every exact half, its neighbours and the grid
    (np.round's rint(10 x) / 10 disagrees with round on some of these)."""
    rng = np.random.default_rng(7)
    xs = [float(v) for v in rng.uniform(0.0, 60.0, 2000)]
    for k in range(600):
        h = (2 * k + 1) / 20
        xs += [h, math.nextafter(h, 0.0), math.nextafter(h, 99.0), k / 10]
    fast = compiled(round_tenths)
    assert all(fast(x) / 10.0 == round(x, 1) == round_tenths(x) / 10.0 for x in xs)
    assert any(float(np.round(x, 1)) != round(x, 1) for x in xs)  # the trap it avoids


def test_gain_table_rows_are_python_controls(loops: dict[str, Any]) -> None:
    params = loops["lqr"].controller.params
    ctrl = LQRController(LQRGains(), params, loops["lqr"].controller.path, (15.0, 17.04))
    p = ctrl.packed()
    first, rows, width = int(p[2]), int(p[3]), int(p[4])
    assert (first, first + rows - 1, width) == (149, 171, 4)
    q = np.diag(np.array([0.1, 0.5, 0.05, 0.1]) ** -2.0)
    for k in (149, 160, 171):
        sys = BicycleModel(params).linearize(k / 10)
        gain, _, _ = control.lqr(sys.A, sys.B, q, np.array([[0.05**-2.0]]))
        row = p[5 + (k - first) * width:5 + (k - first + 1) * width]
        np.testing.assert_allclose(row, np.ravel(gain), rtol=1e-12)


def test_a_speed_off_the_packed_table_commands_nan(loops: dict[str, Any]) -> None:
    """The batch runner packs the table once: off it the law's command is NaN (flagged
    diverged), never a neighbouring row's gain."""
    ctrl = loops["lqr"].controller
    m = _measurements(ctrl.path)[0]
    fast = compiled(lqr_law)
    args = (np.zeros(0), np.zeros(4), ctrl.packed(), ctrl.packed_path(), np.zeros(0),
            np.zeros(1))
    on = measurement_array(m)
    off = on.copy()
    off[7] = 30.0
    assert math.isfinite(fast(0.0, np.zeros(0), 0, on, *args))
    assert math.isnan(fast(0.0, np.zeros(0), 0, off, *args))


# -- object evaluate = the formulas -----------------------------------------------------


def _lqr_expected(ctrl: Any, m: Measurement, xi: float | None) -> tuple[float, float]:
    """delta_ff - K x (Rajamani sec. 2.5, 3.3) with K from python-control at round(vx, 1)."""
    p = ctrl.params
    y, dy, d2y = _path_values(ctrl.path, m.station)
    kappa = d2y / (1.0 + dy * dy) ** 1.5
    err = [m.pos - y, m.vy, m.yaw - math.atan(dy), m.yaw_rate - m.vx * kappa]
    k_us = p.m * (p.lr * p.cr - p.lf * p.cf) / ((p.lf + p.lr) * p.cf * p.cr)
    ff = (p.lf + p.lr + k_us * m.vx**2) * kappa
    sys = BicycleModel(p).linearize(round(m.vx, 1))
    g = ctrl.gains
    exc = [g.max_lateral, g.max_vy, g.max_heading, g.max_yaw_rate]
    a, b = sys.A, sys.B
    if xi is not None:
        a = np.block([[sys.A, np.zeros((4, 1))], [np.eye(1, 4), np.zeros((1, 1))]])
        b = np.vstack([sys.B, [[0.0]]])
        exc.append(g.max_integral)
        err.append(xi)
    gain, _, _ = control.lqr(a, b, np.diag(np.array(exc) ** -2.0),
                             np.array([[g.max_steer**-2.0]]))
    return ff - float(np.ravel(gain) @ np.array(err)), err[0]


@pytest.mark.parametrize("kind", ["lqr", "lqi"])
def test_lqr_and_lqi_evaluate_the_formulas(loops: dict[str, Any], kind: str) -> None:
    ctrl = loops[kind].controller
    assert ctrl.tenths == (99, 101)  # packed for the scenario's 10 m/s
    for m in _measurements(ctrl.path):  # speeds off the table widen it
        xi = 0.07 if kind == "lqi" else None
        v, dz = ctrl.evaluate(0.0, np.array([0.07] if xi is not None else []), m, REFS[0])
        v_ref, ey = _lqr_expected(ctrl, m, xi)
        assert _close(v, v_ref)
        if kind == "lqi":
            assert _close(float(dz[0]), ey)
    assert ctrl.tenths == (99, 128)  # 9.96 rounds to 10.0, 12.65 (binary 12.6500...04) to 12.7


def _tracked(model: Any, m: Measurement, ref: ReferenceSample, tp: float
             ) -> tuple[float, float, float, float, float, float]:
    """e1, e1', x_d'' and the nominal (f, g) of the point tp * vx ahead (base.preview)."""
    f1, g1 = model.nominal_drift(m)
    f2, g2 = model.nominal_yaw_drift(m)
    d = tp * m.vx
    s, c = math.sin(m.yaw), math.cos(m.yaw)
    pos, vel = m.pos + d * s, m.vel + d * m.yaw_rate * c + tp * m.ax * s
    rp, rv, ra = ref.pos + tp * ref.vel, ref.vel + tp * ref.acc, ref.acc + tp * ref.jerk
    f, g = f1 + d * (c * f2 - m.yaw_rate**2 * s), g1 + d * c * g2
    return pos - rp, vel - rv, ra, f, g, d


@pytest.mark.parametrize("preview", [0.0, 0.2])
@pytest.mark.parametrize("integral", [False, True])
def test_smc_evaluates_the_formulas(loops: dict[str, Any], preview: float, integral: bool
                                    ) -> None:
    """Slotine and Li ch. 7: delta = (x_d'' - lam e1' - f - eta sat(s / phi)) / g, and the
    integral surface's (sec. 7.1), on the plant's nominal model."""
    model = loops["smc"].model
    gains = SMCGains(lam=4.0, eta=8.0, phi=0.3, preview_time=preview)
    cls = IntegralSlidingModeController if integral else SlidingModeController
    ctrl = cls(gains, model.nominal_drift, model.nominal_yaw_drift)
    xi = -0.04
    for m in _measurements(loops["lqr"].controller.path):
        for ref in REFS:
            e1, e1d, acc, f, g, _ = _tracked(model, m, ref, preview)
            lam = gains.lam
            if integral:
                s = e1d + 2 * lam * e1 + lam * lam * xi
                v_ref = (acc - 2 * lam * e1d - lam * lam * e1 - f
                         - gains.eta * float(np.clip(s / gains.phi, -1, 1))) / g
            else:
                s = e1d + lam * e1
                v_ref = (acc - lam * e1d - f - gains.eta * float(np.clip(s / gains.phi, -1, 1))
                         ) / g
            v, dz = ctrl.evaluate(0.0, np.array([xi] if integral else []), m, ref)
            assert _close(v, v_ref)
            if integral:
                assert _close(float(dz[0]), e1)


def test_stanley_evaluates_the_formula(loops: dict[str, Any]) -> None:
    """Hoffmann et al. 2007: -(psi - psi_path) - atan(k e / (k_soft + vx)) at the front axle."""
    ctrl = loops["stanley"].controller
    lf, g = ctrl.params.lf, ctrl.gains
    for m in _measurements(ctrl.path):
        x_f, y_f = m.station + lf * math.cos(m.yaw), m.pos + lf * math.sin(m.yaw)
        y, dy, _ = _path_values(ctrl.path, x_f)
        psi_p = math.atan(dy)
        v_ref = -(m.yaw - psi_p) - math.atan(g.k * (y_f - y) * math.cos(psi_p)
                                             / (g.k_soft + m.vx))
        assert _close(ctrl.evaluate(0.0, np.zeros(0), m, REFS[0])[0], v_ref)


def test_pure_pursuit_evaluates_the_formula(loops: dict[str, Any]) -> None:
    """Coulter 1992: atan(2 L sin(alpha) / l_d) to the goal a lookahead ahead of the rear
    axle."""
    ctrl = loops["pure-pursuit"].controller
    p, g = ctrl.params, ctrl.gains
    for m in _measurements(ctrl.path):
        x_r, y_r = m.station - p.lr * math.cos(m.yaw), m.pos - p.lr * math.sin(m.yaw)
        x_g = x_r + max(g.lookahead_min, g.lookahead_time * m.vx)
        y_g = _path_values(ctrl.path, x_g)[0]
        alpha = math.atan2(y_g - y_r, x_g - x_r) - m.yaw
        v_ref = math.atan(2 * (p.lf + p.lr) * math.sin(alpha)
                          / math.sqrt((x_g - x_r) ** 2 + (y_g - y_r) ** 2))
        assert _close(ctrl.evaluate(0.0, np.zeros(0), m, REFS[0])[0], v_ref)


def test_open_loop_commands_the_step(loops: dict[str, Any]) -> None:
    ctrl = loops["open-loop"].controller
    step = ctrl.manoeuvre
    m = _measurements(loops["lqr"].controller.path)[0]
    for t in (0.0, step.t0 - 1e-9, step.t0, step.t0 + 0.5):
        assert ctrl.evaluate(t, np.zeros(0), m, None)[0] == (step.steer if t >= step.t0
                                                             else 0.0)


class _ObjectPath:
    """A path with ``evaluate_at`` only (as CommonRoad's LocalPath): no packed array."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def evaluate(self, x: Any) -> Any:
        return self.path.evaluate(x)

    def evaluate_at(self, x: float) -> tuple[float, float, float]:
        return _path_values(self.path, x)


@pytest.mark.parametrize("kind", ["lqr", "lqi", "stanley", "pure-pursuit"])
def test_a_path_without_a_packed_array_runs_the_same_leaves(loops: dict[str, Any], kind: str
                                                            ) -> None:
    packed = loops[kind].controller
    cls, gains = {"lqr": (LQRController, LQRGains()), "lqi": (LQIController, LQIGains()),
                  "stanley": (StanleyController, StanleyGains()),
                  "pure-pursuit": (PurePursuitController, PurePursuitGains())}[kind]
    ctrl: Controller = cls(gains, packed.params, _ObjectPath(packed.path))  # type: ignore[arg-type]
    assert np.array_equal(ctrl.packed_path(), Controller.packed_path(ctrl))  # the default
    z = np.array([0.02] * len(ctrl.state_names))
    for m in _measurements(packed.path):
        v, dz = ctrl.evaluate(0.0, z, m, REFS[1])
        v_ref, dz_ref = packed.evaluate(0.0, z, m, REFS[1])
        assert _close(v, v_ref)
        np.testing.assert_allclose(dz, dz_ref, rtol=TOL)


def test_lqi_law_writes_only_its_state(loops: dict[str, Any]) -> None:
    ctrl = loops["lqi"].controller
    m = measurement_array(_measurements(ctrl.path)[0])
    z = np.array([9.0, 9.0, 0.05])
    dz = np.full(3, -1.0)
    compiled(lqi_law)(0.0, z, 2, m, np.zeros(4), np.zeros(4), ctrl.packed(),
                      ctrl.packed_path(), dz, np.zeros(1))
    assert dz[0] == dz[1] == -1.0 and dz[2] != -1.0


# -- batch = simulate -------------------------------------------------------------------


@pytest.fixture(scope="module")
def batch_vs_single() -> tuple[list[Scenario], Any, list[SimulationResult]]:
    scenarios = [_scenario(kind) for kind in KINDS]
    res = simulate_batch(scenarios, traces=range(len(scenarios)), threads=2)
    singles = [simulate(build_closed_loop(s), s.duration, s.dt) for s in scenarios]
    return scenarios, res, singles


@pytest.mark.parametrize("case", range(len(KINDS)), ids=KINDS)
def test_batch_equals_simulate(batch_vs_single: tuple[Any, Any, Any], case: int) -> None:
    scenarios, res, singles = batch_vs_single
    s, single, tr = scenarios[case], singles[case], res.traces[case]
    assert not res.failed[case]
    expected = compute_metrics(single, s.settle_time)
    for name in METRIC_NAMES:
        if expected[name] is not None:  # open loop: no tracking error
            assert res.metrics[name][case] == pytest.approx(expected[name], rel=REL,
                                                            abs=1e-12)
    for sig in ("y", "delta", "delta_cmd"):
        ref = single[sig]
        assert np.max(np.abs(tr[sig].to_numpy() - ref)) <= REL * np.max(np.abs(ref))
    states = tr[[c for c in tr.columns if c.startswith("state.")]].to_numpy()
    scale = np.maximum(np.max(np.abs(single.states), axis=0), 1e-300)
    assert np.max(np.abs(states - single.states) / scale) < REL
