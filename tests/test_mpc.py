"""MPC (kinds ``mpc``, ``mpc-offset-free``): checked against python-control, the limits and
the steady-state theory of offset-free MPC."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest

from ohmdrive.cli import main
from ohmdrive.control.mpc import (
    N_STATE,
    LateralMPC,
    MPCGains,
    continuous_model,
    discretize,
    weights,
)
from ohmdrive.params import preset
from ohmdrive.report import Run, run_scenario, scenario_path
from ohmdrive.scenario import load_scenario

PARAMS = preset("dyna")
BANDWIDTH = 20.0  # 1/s, the 50 ms servo of lane-change-nonlinear


def test_the_discrete_model_is_python_controls_zoh_discretisation() -> None:
    g = MPCGains()
    dm = discretize(PARAMS, g, 25.0, BANDWIDTH)
    a, b, e = continuous_model(PARAMS, 25.0, BANDWIDTH)
    sys = control.c2d(control.ss(a, np.column_stack([b, e]), np.eye(N_STATE),
                                 np.zeros((N_STATE, 2))), g.sample_time, "zoh")
    np.testing.assert_allclose(dm.a, sys.A, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dm.b, sys.B[:, 0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dm.e, sys.B[:, 1], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(("vx", "horizon"), [(10.0, 0.1), (25.0, 1.5)])
def test_unconstrained_mpc_is_the_discrete_lqr_of_python_control(vx: float, horizon: float
                                                                 ) -> None:
    """Far from its limits, on a straight path, the first move is -K x with K = dlqr (the
    DARE terminal weight makes this exact at any horizon)."""
    g = MPCGains(horizon=horizon, max_lateral_error=100.0)
    dm = discretize(PARAMS, g, vx, BANDWIDTH)
    q, r = weights(g)
    k, _, _ = control.dlqr(dm.a, dm.b[:, None], q, np.array([[r]]))
    qp = LateralMPC(PARAMS, g, steer_max=10.0, rate_max=1e3, bandwidth=BANDWIDTH)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x0 = rng.normal(scale=[0.05, 0.05, 0.01, 0.02, 0.005])
        u = qp.solve(x0, np.zeros(g.steps + 1), (vx,) * g.steps, v_prev=0.0)
        assert u[0] == pytest.approx(float(-(k @ x0)[0]), rel=2e-3, abs=1e-5)
    assert qp.stats.slack_steps == qp.stats.fallbacks == 0


def test_a_speed_change_updates_the_workspace_to_a_fresh_solve() -> None:
    """Accelerating stages (A and P values updated in place) give the plan a workspace set up
    at those speeds gives."""
    g = MPCGains()
    x0 = np.array([0.1, 0.05, -0.01, 0.02, 0.0])
    kappa = np.linspace(0.0, 0.01, g.steps + 1)
    ramp = tuple(round(12.0 + 0.05 * j, 1) for j in range(g.steps))
    warm = LateralMPC(PARAMS, g, steer_max=0.6, rate_max=0.4, bandwidth=BANDWIDTH)
    warm.solve(x0, kappa, (10.0,) * g.steps, v_prev=0.0)
    fresh = LateralMPC(PARAMS, g, steer_max=0.6, rate_max=0.4, bandwidth=BANDWIDTH)
    np.testing.assert_allclose(warm.solve(x0, kappa, ramp, v_prev=0.0),
                               fresh.solve(x0, kappa, ramp, v_prev=0.0), atol=1e-4)


def test_on_a_circle_the_plan_is_the_steady_cornering_command() -> None:
    """Started in steady cornering the MPC keeps the analytic steady-state command."""
    g = MPCGains()
    vx, kappa = 10.0, 0.01
    dm = discretize(PARAMS, g, vx, BANDWIDTH)
    x_ss = dm.x_ss * kappa
    qp = LateralMPC(PARAMS, g, steer_max=0.6, rate_max=0.4, bandwidth=BANDWIDTH)
    u = qp.solve(x_ss, np.full(g.steps + 1, kappa), (vx,) * g.steps, v_prev=dm.v_ss * kappa)
    np.testing.assert_allclose(u, dm.v_ss * kappa, atol=1e-4)  # OSQP eps = 1e-5
    # and it is the bicycle's own steady state: L/R + K_us Vx^2 (Rajamani eq. 3.15)
    assert dm.v_ss == pytest.approx(PARAMS.wheelbase + PARAMS.understeer_gradient * vx**2,
                                    rel=1e-9)


def test_the_hard_limits_hold_when_they_bind() -> None:
    """A large error asks for more than the limits allow: every planned move stays inside."""
    g = MPCGains()
    qp = LateralMPC(PARAMS, g, steer_max=0.05, rate_max=0.4, bandwidth=BANDWIDTH)
    v_prev = 0.0
    for _ in range(20):
        u = qp.solve(np.array([-0.8, 0.0, 0.0, 0.0, v_prev]), np.zeros(g.steps + 1),
                     (10.0,) * g.steps, v_prev=v_prev)
        steps = np.diff(np.concatenate([[v_prev], u]))
        assert np.max(np.abs(u)) <= 0.05 + 1e-5
        assert np.max(np.abs(steps)) <= 0.4 * g.sample_time + 1e-5
        # the applied move: exactly inside the rate window as the law forms it in floats
        # (|u0 - v_prev| itself may round one ulp above the step)
        assert v_prev - 0.4 * g.sample_time <= u[0] <= v_prev + 0.4 * g.sample_time
        v_prev = float(u[0])
    assert v_prev == pytest.approx(0.05, abs=1e-6)  # it saturates, toward the path


LANE_CHANGE = {"vehicle.model": "bicycle", "sensors": {}, "simulation.duration": 6.0}


@cache
def _cached(kind: str, d: float, extra: tuple[tuple[str, Any], ...]) -> Run:
    overrides = {**LANE_CHANGE, "controller": {"kind": kind},
                 "fault": {"t": 1.6, "p": 1.0, "d": d}, **dict(extra)}
    return run_scenario(load_scenario(scenario_path("lane-change-nonlinear"), overrides))


def _run(kind: str, d: float = 0.0, **extra: Any) -> Run:
    """The bicycle-model lane change (ideal sensors) with a bias ``d`` from t = 1.6 s."""
    return _cached(kind, d, tuple(sorted((k.replace("__", "."), v) for k, v in extra.items())))


def test_a_run_respects_the_actuator_limits_and_reports_its_counters() -> None:
    run = _run("mpc")
    cmd = run.result["delta_cmd"]
    assert np.max(np.abs(cmd)) <= 0.6
    rate = np.abs(np.diff(cmd[::20])) / 0.02  # one MPC sample = 20 RK4 steps
    assert np.max(rate) <= 0.4 + 1e-9
    assert run.metrics["mpc_solves"] == 301  # t = 0, 0.02, ..., 6 s
    assert run.metrics["mpc_slack_steps"] == run.metrics["mpc_fallbacks"] == 0
    assert run.metrics["max_error"] < 0.1


def test_limits_that_cannot_hold_the_path_use_the_slack_and_count_it() -> None:
    """0.024 rad of steering cannot hold a 0.02 m lateral-error bound through the drivable
    (qp) lane change, which needs about 0.026 rad (with that the largest error is 0.018 m):
    the QP stays feasible through the slack, the run completes, the steps are counted."""
    run = _run("mpc", actuator__steer_max=0.024, controller__max_lateral_error=0.02)
    assert not run.metrics["diverged"]
    assert np.max(np.abs(run.result["delta_cmd"])) <= 0.024
    assert run.metrics["max_error"] > 0.02  # the bound could not hold ...
    assert 0 < run.metrics["mpc_slack_steps"] < run.metrics["mpc_solves"]  # ... and it says so
    assert run.metrics["mpc_fallbacks"] == 0


def test_a_failing_solver_falls_back_to_a_feasible_command_and_is_counted() -> None:
    """With one OSQP iteration per solve no QP is solved: every step falls back to the
    nearest feasible command (the limits still hold) and every fallback is counted."""
    run = _run("mpc", controller__max_iter=1)
    assert run.metrics["mpc_fallbacks"] == run.metrics["mpc_solves"] == 301
    cmd = run.result["delta_cmd"]
    assert np.max(np.abs(np.diff(cmd[::20]))) <= 0.4 * 0.02 + 1e-12


def _offset(run: Run) -> float:
    """Mean lateral error over the last second (the steady offset)."""
    t, err = run.result.t, run.result["error"]
    return float(np.mean(err[t >= 5.0]))


def test_offset_free_mpc_removes_the_steady_offset_of_a_bias() -> None:
    """A 0.03 rad steering bias from t = 1.6 s: plain MPC settles off the path, offset-free MPC
    on it."""
    plain, free = _run("mpc", 0.03), _run("mpc-offset-free", 0.03)
    assert abs(_offset(plain)) > 0.05
    assert abs(_offset(free)) < 0.1 * abs(_offset(plain))
    assert abs(_offset(free)) < 0.005


def test_the_counters_are_keys_of_metrics_json(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert main(["simulate", str(scenario_path("lane-change-nonlinear")), "--out", str(out),
                 "--set", "controller={kind='mpc'}", "--set", "simulation.duration=1.0",
                 "--set", "fault.t=0.5"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["mpc_solves"] == 51  # t = 0, 0.02, ..., 1 s
    assert metrics["mpc_slack_steps"] == metrics["mpc_fallbacks"] == 0
