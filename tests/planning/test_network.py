"""Specification of the diamond resistance network planner."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from planning_oracle import dijkstra_resistance, polyline_clear

from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan

ROAD = Road(lanes=2, lane_width=3.5, length=100.0)
EGO = Ego(length=4.5, width=1.8, speed=10.0, margin=0.3)
STOPPED = [Obstacle(x=50.0, y=1.75, length=4.5, width=1.8)]


def test_free_road_straight_path_has_the_analytic_resistance() -> None:
    cfg = PlannerConfig(start_y=1.75, target_lane=0)
    p = plan(ROAD, [], cfg, EGO)
    np.testing.assert_allclose(p.y, 1.75)
    # U(1.75) from the documented field: road edges + lane line (target pull is 0 here)
    half = 0.5 * EGO.width
    u = cfg.edge_weight * (
        math.exp(-(1.75 - half) / cfg.edge_scale) + math.exp(-(7.0 - half - 1.75) / cfg.edge_scale)
    ) + cfg.line_weight * math.exp(-0.5 * ((1.75 - 3.5) / cfg.line_scale) ** 2)
    assert p.resistance == pytest.approx(100.0 * math.exp(cfg.beta * u), rel=1e-12)


def test_lattice_geometry() -> None:
    p = plan(ROAD, STOPPED, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    np.testing.assert_allclose(p.stations, np.arange(101.0))
    np.testing.assert_allclose(p.offsets, np.arange(1.0, 6.01, 0.25))
    x0, y0, x1, y1 = p.edge_endpoints()
    np.testing.assert_allclose(x1 - x0, 1.0)
    assert set(np.round((y1 - y0) / 0.25).astype(int).tolist()) <= {-1, 0, 1}


def test_effective_station_step_ends_at_road_end() -> None:
    p = plan(
        Road(2, 3.5, 10.0), [], PlannerConfig(start_y=1.75, target_lane=0, station_step=3.0), EGO
    )
    np.testing.assert_allclose(p.stations, np.linspace(0.0, 10.0, 5))


@pytest.mark.parametrize("method", ["current", "min-resistance"])
def test_paper_scenario_changes_lane_and_clears_the_stopped_car(method: str) -> None:
    p = plan(ROAD, STOPPED, PlannerConfig(start_y=1.75, target_lane=1, method=method), EGO)  # type: ignore[arg-type]
    assert p.method == method
    assert p.y[0] == 1.75
    assert 3.5 + 0.9 - 1e-9 <= p.y[-1] <= 7.0 - 0.9 + 1e-9  # ends in the target lane
    assert polyline_clear(p.x, p.y, STOPPED, EGO)
    assert np.all(np.abs(np.diff(p.y)) <= 0.25 + 1e-12)  # diamond lattice moves


def test_kirchhoff_current_law_and_banded_solve_match_a_sparse_solve() -> None:
    p = plan(ROAD, STOPPED, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert p.edge_current is not None
    n_off, n_st = p.offsets.size, p.stations.size
    n = n_off * n_st
    a = p.edge_from.astype(np.int64)
    b = a + n_off + p.edge_dir
    net = np.zeros(n)
    np.add.at(net, a, p.edge_current)
    np.add.at(net, b, -p.edge_current)
    start = int(np.argmin(np.abs(p.offsets - 1.75)))
    expected = np.zeros(n)
    expected[start] = 1.0
    expected[p.goal] = net[p.goal]  # sinks
    np.testing.assert_allclose(net, expected, atol=1e-12)
    assert -net[p.goal].sum() == pytest.approx(1.0, abs=1e-12)
    # independent nodal analysis with SuperLU
    g = 1.0 / p.edge_resistance
    lap = sp.coo_matrix(
        (np.r_[g, g, -g, -g], (np.r_[a, b, a, b], np.r_[a, b, b, a])), shape=(n, n)
    ).tocsr()
    nodes = np.union1d(a, b)
    unknown = np.setdiff1d(nodes, p.goal)
    rhs = (unknown == start).astype(float)
    volts = np.zeros(n)
    volts[unknown] = sla.spsolve(lap[unknown][:, unknown].tocsc(), rhs)
    np.testing.assert_allclose(g * (volts[a] - volts[b]), p.edge_current, atol=1e-12)


def test_current_path_follows_the_largest_outgoing_current() -> None:
    p = plan(ROAD, STOPPED, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert p.edge_current is not None
    n_off = p.offsets.size
    j = np.round((p.y - 1.0) / 0.25).astype(int)
    for k in range(p.stations.size - 1):
        out = p.edge_from == k * n_off + j[k]
        best = p.edge_dir[out][np.argmax(p.edge_current[out])]
        assert j[k + 1] - j[k] == best


def test_min_resistance_equals_networkx_dijkstra() -> None:
    p = plan(
        ROAD, STOPPED, PlannerConfig(start_y=1.75, target_lane=1, method="min-resistance"), EGO
    )
    assert p.resistance == pytest.approx(dijkstra_resistance(p), rel=1e-12)
    q = plan(ROAD, STOPPED, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    assert q.resistance >= p.resistance * (1 - 1e-12)


def test_obstacle_moving_with_the_ego_is_never_reached() -> None:
    ahead = [Obstacle(x=20.0, y=1.75, length=4.5, width=1.8, vx=10.0)]
    p = plan(ROAD, ahead, PlannerConfig(start_y=1.75, target_lane=0), EGO)
    np.testing.assert_allclose(p.y, 1.75)
    stopped = [Obstacle(x=20.0, y=1.75, length=4.5, width=1.8)]
    q = plan(ROAD, stopped, PlannerConfig(start_y=1.75, target_lane=0), EGO)
    assert q.y.max() > 3.5


def test_slow_moving_obstacle_is_placed_at_arrival_time() -> None:
    # at 5 m/s from x=30 the car is caught at x=60: it blocks lane 0 around there, not at 30
    slow = [Obstacle(x=30.0, y=1.75, length=4.5, width=1.8, vx=5.0)]
    p = plan(ROAD, slow, PlannerConfig(start_y=1.75, target_lane=0, method="min-resistance"), EGO)
    assert polyline_clear(p.x, p.y, slow, EGO)
    moved = p.x[p.y > 2.5]
    assert moved.min() > 35.0 and moved.max() > 60.0


def test_edge_segment_not_just_endpoints_is_checked() -> None:
    # a thin obstacle between two stations: endpoints are clear, the straight branch is not
    thin = [Obstacle(x=50.5, y=1.75, length=0.05, width=0.5)]
    ego = Ego(length=0.1, width=1.0, speed=10.0, margin=0.0)
    p = plan(ROAD, thin, PlannerConfig(start_y=1.75, target_lane=0, station_step=1.0), ego)
    assert polyline_clear(p.x, p.y, thin, ego)
    assert abs(p.y[50] - 1.75) > 0.5 or abs(p.y[51] - 1.75) > 0.5


def _sparse_currents(p: object) -> np.ndarray:
    """Branch currents of the plan's pruned network by an independent SuperLU nodal solve."""
    n_off, n_st = p.offsets.size, p.stations.size  # type: ignore[attr-defined]
    n = n_off * n_st
    a = p.edge_from.astype(np.int64)  # type: ignore[attr-defined]
    b = a + n_off + p.edge_dir  # type: ignore[attr-defined]
    g = 1.0 / p.edge_resistance  # type: ignore[attr-defined]
    lap = sp.coo_matrix(
        (np.r_[g, g, -g, -g], (np.r_[a, b, a, b], np.r_[a, b, b, a])), shape=(n, n)
    ).tocsr()
    unknown = np.setdiff1d(np.union1d(a, b), p.goal)  # type: ignore[attr-defined]
    start = int(np.argmin(np.abs(p.offsets - p.y[0])))  # type: ignore[attr-defined]
    volts = np.zeros(n)
    volts[unknown] = sla.spsolve(lap[unknown][:, unknown].tocsc(), (unknown == start) * 1.0)
    return np.asarray(g * (volts[a] - volts[b]))


@pytest.mark.parametrize(
    ("length", "step", "obstacles"),
    [
        (100.0, 1.0, STOPPED),  # 101 stations: the last (grounded) station is even
        (101.0, 1.0, STOPPED),  # 102 stations: the grounded station is eliminated (odd)
        (40.0, 2.5, [Obstacle(x=15.0, y=5.25, length=4.5, width=1.8, vx=-3.0)]),
        (3.0, 1.0, []),  # 4 stations
        (2.0, 1.0, []),  # 3 stations
    ],
)
@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_odd_station_elimination_matches_a_sparse_solve(
    length: float,
    step: float,
    obstacles: list[Obstacle],
    compiled: bool,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if not compiled:  # the NumPy/LAPACK pipeline that wide lattices use
        monkeypatch.setattr("ohmdrive.planning.network.COMPILED_MAX_OFFSETS", 0)
    road = Road(lanes=2, lane_width=3.5, length=length)
    target = 1 if length > 10 else 0
    p = plan(road, obstacles, PlannerConfig(1.75, target, station_step=step), EGO)
    assert p.edge_current is not None
    scale = np.abs(p.edge_current).max()
    np.testing.assert_allclose(p.edge_current, _sparse_currents(p), atol=1e-12 * scale)
