"""The compiled (numba) pipeline equals the NumPy/LAPACK one it replaces on narrow lattices."""

from __future__ import annotations

import numpy as np
import pytest

import ohmdrive.planning.network as network
from ohmdrive.errors import BlockedRoadError, NoPathError
from ohmdrive.planning import Ego, Obstacle, Plan, PlannerConfig, Road, plan

EGO = Ego(length=4.5, width=1.8, speed=10.0, margin=0.3)
CASES = [
    (Road(2, 3.5, 100.0), [Obstacle(50.0, 1.75, 4.5, 1.8)], PlannerConfig(1.75, 1)),
    (Road(2, 3.5, 101.0), [Obstacle(50.0, 1.75, 4.5, 1.8)], PlannerConfig(1.75, 1)),
    (Road(2, 3.5, 100.0), [], PlannerConfig(1.75, 0)),
    (Road(2, 3.5, 3.0), [], PlannerConfig(1.75, 0)),
    (Road(2, 3.5, 2.0), [], PlannerConfig(3.0, 0)),
    (
        Road(3, 3.5, 80.0),
        [
            Obstacle(20.0, 1.75, 4.5, 1.8),
            Obstacle(30.0, 5.25, 4.0, 1.8, vx=3.0),
            Obstacle(45.0, 8.75, 5.0, 2.0, vx=-2.0),
            Obstacle(60.0, 3.0, 4.5, 1.8, vx=10.0),  # moves with the ego
        ],
        # the paper's potential: with the timed one (its start-lane pull on a 3-lane road)
        # the network is ill-conditioned enough that both pipelines differ from a SuperLU
        # solve by ~5e-8 of the largest current, and so from each other (the other cases
        # agree to 1e-12 with either potential)
        PlannerConfig(1.75, 2, station_step=1.5, lateral_step=0.5, potential="paper"),
    ),
    (
        Road(2, 3.5, 40.0),
        [Obstacle(15.0, 5.25, 4.5, 1.8, vx=-3.0)],
        PlannerConfig(1.75, 1, station_step=2.5),
    ),
]


def _numpy_plan(
    monkeypatch: pytest.MonkeyPatch, road: Road, obs: list[Obstacle], cfg: PlannerConfig
) -> Plan:
    with monkeypatch.context() as m:
        m.setattr(network, "COMPILED_MAX_OFFSETS", 0)
        return plan(road, obs, cfg, EGO)


@pytest.mark.parametrize("method", ["current", "min-resistance"])
@pytest.mark.parametrize(("road", "obs", "cfg"), CASES)
def test_compiled_plan_equals_the_numpy_plan(
    monkeypatch: pytest.MonkeyPatch,
    road: Road,
    obs: list[Obstacle],
    cfg: PlannerConfig,
    method: str,
) -> None:
    cfg = PlannerConfig(**{**cfg.__dict__, "method": method})
    assert network._compiled_enabled(road.width, EGO.width, cfg.lateral_step)
    fast = plan(road, obs, cfg, EGO)
    ref = _numpy_plan(monkeypatch, road, obs, cfg)
    np.testing.assert_array_equal(fast.y, ref.y)
    np.testing.assert_array_equal(fast.x, ref.x)
    assert fast.resistance == pytest.approx(ref.resistance, rel=1e-12)
    for name in ("stations", "offsets", "edge_from", "edge_dir", "goal"):
        a, b = getattr(fast, name), getattr(ref, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    np.testing.assert_allclose(fast.edge_resistance, ref.edge_resistance, rtol=1e-12)
    if method == "current":
        assert fast.edge_current is not None and ref.edge_current is not None
        scale = np.abs(ref.edge_current).max()
        np.testing.assert_allclose(fast.edge_current, ref.edge_current, atol=1e-12 * scale)
    else:
        assert fast.edge_current is None and ref.edge_current is None


def test_compiled_no_path_error_is_the_numpy_one(monkeypatch: pytest.MonkeyPatch) -> None:
    road = Road(2, 3.5, 100.0)
    wall = [Obstacle(50.0, 1.75, 4.5, 1.8), Obstacle(50.0, 5.25, 4.5, 1.8)]
    cfg = PlannerConfig(1.75, 1)
    with pytest.raises(NoPathError) as fast:
        plan(road, wall, cfg, EGO)
    with pytest.raises(NoPathError) as ref:
        _numpy_plan(monkeypatch, road, wall, cfg)
    assert str(fast.value) == str(ref.value)
    assert fast.value.key == ref.value.key == "obstacles"


def test_a_blocked_road_names_its_blockers_and_stretch() -> None:
    """The error carries what its message says: which boxes, and where (no parsing)."""
    road = Road(2, 3.5, 100.0)
    wall = [Obstacle(50.0, 1.75, 4.5, 1.8), Obstacle(50.0, 5.25, 4.5, 1.8)]
    with pytest.raises(BlockedRoadError) as err:
        plan(road, wall, PlannerConfig(1.75, 1), EGO)
    e = err.value
    assert e.blockers == (0, 1)
    assert e.start < 50.0 - 2.25 and e.end > 50.0 + 2.25  # the cars, inflated by the ego
    assert f"between x={e.start:.3g} m and x={e.end:.3g} m" in e.message


def test_wide_lattices_use_the_numpy_path() -> None:
    assert not network._compiled_enabled(6 * 3.5, EGO.width, 0.25)  # 77 offsets
    assert network._compiled_enabled(2 * 3.5, EGO.width, 0.25)  # 21 offsets


@pytest.mark.parametrize("seed", range(6))
def test_streamed_schur_solve_is_bitwise_the_assembled_one(seed: int) -> None:
    """Assembling the Schur complement while factoring (``_schur_cholesky_solve``) gives
    exactly the numbers of assembling it all, then ``_band_cholesky_solve``."""
    from ohmdrive.planning._kernels import _band_cholesky_solve, _schur_cholesky_solve

    rng = np.random.default_rng(seed)
    n_st = int(rng.integers(2, 40))
    n_off = int(rng.integers(2, 9))
    n_pad = n_st | 1
    n_odd = (n_pad - 1) // 2
    n_even = n_odd + 1
    unknown = np.zeros((n_pad, n_off), dtype=bool)
    unknown[:n_st] = rng.random((n_st, n_off)) < 0.85
    unknown[0, int(rng.integers(0, n_off))] = True
    cidx = np.full((n_even, n_off), -1, dtype=np.int64)
    size = 0
    for i in range(n_even):
        for j in range(n_off):
            if unknown[2 * i, j]:
                cidx[i, j] = size
                size += 1
    nb_idx = np.full((n_odd, n_off, 6), -1, dtype=np.int32)
    odd_c = np.zeros((n_odd, n_off, 6))
    kd = 0
    for i in range(n_odd):
        for j in range(n_off):
            if not unknown[2 * i + 1, j]:
                continue
            for a, (e, jj) in enumerate(
                [(i, j + 1), (i, j), (i, j - 1), (i + 1, j - 1), (i + 1, j), (i + 1, j + 1)]
            ):
                if 0 <= jj < n_off and cidx[e, jj] >= 0 and rng.random() < 0.9:
                    nb_idx[i, j, a] = cidx[e, jj]
                    odd_c[i, j, a] = rng.uniform(0.1, 2.0)
            used = nb_idx[i, j][nb_idx[i, j] >= 0]
            if used.size:
                kd = max(kd, int(used.max() - used.min()))
    # diagonally dominant: each node's diagonal exceeds the sum of its couplings
    diag = np.ones((n_pad, n_off))
    diag[1::2] = odd_c.sum(axis=2) + rng.uniform(0.0, 1.0, (n_odd, n_off))
    for i in range(n_even):
        for j in range(n_off):
            p = cidx[i, j]
            if p >= 0:
                diag[2 * i, j] = float(odd_c[nb_idx == p].sum()) + rng.uniform(0.1, 1.0)
    start = int(cidx[0][cidx[0] >= 0][0])
    ref = np.zeros((size, kd + 1))
    for i in range(n_even):
        for j in range(n_off):
            if cidx[i, j] >= 0:
                ref[cidx[i, j], 0] = diag[2 * i, j]
    for i in range(n_odd):
        for j in range(n_off):
            if not unknown[2 * i + 1, j]:
                continue
            w = 1.0 / diag[2 * i + 1, j]
            for a in range(6):
                pa = nb_idx[i, j, a]
                if pa < 0:
                    continue
                for b in range(6):
                    pb = nb_idx[i, j, b]
                    if pb >= pa:
                        ref[pa, pb - pa] -= odd_c[i, j, a] * w * odd_c[i, j, b]
    x_ref = np.zeros(size)
    x_ref[start] = 1.0
    assert _band_cholesky_solve(ref, x_ref)
    lb = np.full((size, kd + 1), np.nan)  # must be initialised by the solver
    x = np.zeros(size)
    x[start] = 1.0
    assert _schur_cholesky_solve(lb, x, diag, cidx, nb_idx, odd_c, unknown)
    np.testing.assert_array_equal(lb, ref)
    np.testing.assert_array_equal(x, x_ref)


@pytest.mark.parametrize(
    ("n", "kd"), [(4, 0), (7, 0), (4, 1), (5, 3), (6, 23), (9, 2), (13, 5), (61, 23), (64, 7)]
)
def test_four_column_cholesky_step_is_bitwise_four_single_steps(n: int, kd: int) -> None:
    """``_factor_block4`` gives bitwise the factor of four ``_factor_column`` steps, also
    where the band is wider than the rows left (the last columns) and with zero entries
    (couplings cut by obstacles), and equals ``numpy.linalg.cholesky`` to rounding."""
    from ohmdrive.planning._kernels import _factor_block4, _factor_column

    rng = np.random.default_rng(n * 100 + kd)
    lb = rng.uniform(-1.0, 0.0, (n, kd + 1)) / (2.0 * max(kd, 1))
    lb[rng.random((n, kd + 1)) < 0.2] = 0.0
    lb[:, 0] = 1.0 + rng.random(n)  # diagonally dominant: positive definite
    for p in range(n):  # entries below the last row are not part of the matrix
        lb[p, min(kd, n - 1 - p) + 1 :] = 0.0
    single, block = lb.copy(), lb.copy()
    col = np.empty(kd + 1)
    for p in range(n):
        assert _factor_column(single, p, kd, n, col)
    p = 0
    while p + 4 <= n:
        assert _factor_block4(block, p, kd, n)
        p += 4
    for q in range(p, n):
        assert _factor_column(block, q, kd, n, col)
    np.testing.assert_array_equal(block, single)
    dense = np.zeros((n, n))
    for q in range(n):
        for t in range(min(kd, n - 1 - q) + 1):
            dense[q + t, q] = lb[q, t]
            dense[q, q + t] = lb[q, t]
    chol = np.linalg.cholesky(dense)
    for q in range(n):
        for t in range(min(kd, n - 1 - q) + 1):
            assert block[q, t] == pytest.approx(chol[q + t, q], rel=1e-12, abs=1e-14)


def test_four_column_cholesky_step_reports_a_non_positive_pivot() -> None:
    from ohmdrive.planning._kernels import _factor_block4

    # tridiagonal, off-diagonal 0.9: pivots 1, 1 - 0.81, then 0.5 - 0.81 / 0.19 < 0
    lb = np.array([[1.0, 0.9], [1.0, 0.9], [0.5, 0.0], [1.0, 0.0]])
    assert not _factor_block4(lb, 0, 1, 4)


def test_wide_plans_switch_numpy_huge_pages_off_and_restore_the_switch(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The NumPy path runs without NumPy's huge-page hint (docs/planner.md: first-touch
    stalls of 0.2-0.9 s) and leaves the process-wide switch as it found it."""
    switch = network._hugepage_switch()
    assert switch is not None
    seen: list[bool] = []
    inner = network._plan_numpy

    def spy(*args: object) -> Plan:
        seen.append(bool(switch(False)))  # the previous value: the state inside
        return inner(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(network, "_plan_numpy", spy)
    road = Road(6, 3.5, 30.0)  # 77 offsets: the NumPy path
    cfg = PlannerConfig(start_y=road.lane_center(0), target_lane=1)
    wall = [Obstacle(15.0, road.lane_center(i), 4.5, 1.8) for i in range(6)]
    original = bool(switch(True))
    try:
        for state in (True, False):
            switch(state)
            plan(road, [], cfg, EGO)
            assert bool(switch(state)) is state
            with pytest.raises(NoPathError):  # raised inside: the switch is still restored
                plan(road, wall, cfg, EGO)
            assert bool(switch(True)) is state
    finally:
        switch(original)
    assert seen == [False, False, False, False]


def test_paper_scenario_plan_matches_its_frozen_reference() -> None:
    """Frozen reference values of the paper scenario's plan (compiled path, session 2; equal
    to the NumPy path to 1e-12), and Kirchhoff: every station's branches carry the unit
    source current between them."""
    road = Road(2, 3.5, 100.0)
    p = plan(road, [Obstacle(50.0, 1.75, 4.5, 1.8)], PlannerConfig(1.75, 1, potential="paper"),
             EGO)
    assert p.resistance == pytest.approx(13204.347373623563, rel=1e-10)
    assert p.edge_from.size == 4538
    assert p.edge_current is not None
    assert np.abs(p.edge_current).max() == pytest.approx(0.5025527509516671, rel=1e-10)
    station = p.edge_from // p.offsets.size
    cut = np.bincount(station, weights=p.edge_current, minlength=p.stations.size - 1)
    np.testing.assert_allclose(cut, 1.0, rtol=1e-9)
    assert (p.y[0], p.y[-1]) == (1.75, 5.25)
