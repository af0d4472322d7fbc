"""Specification of the smoothing (eq. 7 corrected, quintic G2) and of Path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planning_oracle import polyline_clear

from ohmdrive.errors import ScenarioError
from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road, plan, smooth, transitions
from ohmdrive.planning.footprint import oriented_hits
from ohmdrive.planning.path import evaluate_transitions
from ohmdrive.planning.smoothing import lane_changes, min_transition_length

ROAD = Road(lanes=2, lane_width=3.5, length=100.0)
EGO = Ego(length=4.5, width=1.8, speed=10.0, margin=0.3)
RAW = (np.array([0.0, 10.0, 50.0, 100.0]), np.array([0.0, 0.0, 3.5, 3.5]))


def test_transitions_split_monotone_runs() -> None:
    y = np.array([0, 0, 1, 2, 2, 2, 1, 0, 0, 1, 0.5, 0.5])
    assert transitions(y) == [(1, 3), (5, 7), (8, 9), (9, 10)]


def test_paper_blend_maps_ends_for_nonzero_y1() -> None:
    # eq. (7) as printed (S_y = y1 + y2) fails this for y1 != 0; the corrected form holds it
    x, y = np.array([0.0, 20.0, 60.0, 100.0]), np.array([1.75, 1.75, 5.25, 5.25])
    path = smooth((x, y), "paper", ROAD, [], EGO)
    yy, dy, _ = path.evaluate([20.0, 40.0, 60.0])
    np.testing.assert_allclose(yy, [1.75, 3.5, 5.25], atol=1e-12)
    np.testing.assert_allclose(dy[[0, 2]], 0.0, atol=1e-12)


def test_paper_smoother_curvature_jumps_at_the_ends() -> None:
    path = smooth(RAW, "paper", ROAD, [], EGO)
    expected = 3.5 / 2 * (math.pi / 40.0) ** 2
    assert expected == pytest.approx(0.0108, abs=1e-4)
    _, _, d2 = path.evaluate([10.0 - 1e-9, 10.0, 50.0 - 1e-9, 50.0])
    np.testing.assert_allclose(d2, [0.0, expected, -expected, 0.0], rtol=1e-6, atol=1e-12)
    # the jump does not shrink with the sampling: it is a discontinuity
    for step in (0.5, 0.05):
        p = smooth(RAW, "paper", ROAD, [], EGO, sample_step=step)
        assert np.max(np.abs(np.diff(p.kappa))) == pytest.approx(expected, rel=2e-2)


def test_g2_curvature_is_continuous_and_jumps_shrink_with_spacing() -> None:
    jumps = []
    for step in (1.0, 0.5, 0.25, 0.125):
        p = smooth(RAW, "g2", ROAD, [], EGO, sample_step=step)
        jumps.append(float(np.max(np.abs(np.diff(p.kappa)))))
    ratios = np.array(jumps[:-1]) / np.array(jumps[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)  # first order: O(step)
    _, _, d2 = smooth(RAW, "g2", ROAD, [], EGO).evaluate([10.0, 50.0])
    np.testing.assert_allclose(d2, 0.0, atol=1e-15)


def test_g2_peak_curvature_is_about_16_percent_above_paper() -> None:
    xs = np.linspace(10, 50, 40001)
    g2 = np.max(np.abs(smooth(RAW, "g2", ROAD, [], EGO).evaluate(xs)[2]))
    paper = np.max(np.abs(smooth(RAW, "paper", ROAD, [], EGO).evaluate(xs)[2]))
    assert g2 == pytest.approx(10 / math.sqrt(3) * 3.5 / 40**2, rel=1e-6)
    assert g2 / paper == pytest.approx(20 / (math.sqrt(3) * math.pi**2), rel=1e-6)  # 1.17


@pytest.mark.parametrize("method", ["paper", "g2"])
def test_evaluate_derivatives_match_finite_differences(method: str) -> None:
    path = smooth(RAW, method, ROAD, [], EGO)  # type: ignore[arg-type]
    x = np.linspace(11.0, 49.0, 77)
    h = 1e-5
    y, dy, d2y = path.evaluate(x)
    yp, _, _ = path.evaluate(x + h)
    ym, _, _ = path.evaluate(x - h)
    np.testing.assert_allclose(dy, (yp - ym) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(d2y, (yp - 2 * y + ym) / h**2, atol=1e-4)
    np.testing.assert_allclose(path.psi, np.arctan(path.evaluate(path.x)[1]))
    _, dys, d2s = path.evaluate(path.x)
    np.testing.assert_allclose(path.kappa, d2s / (1 + dys**2) ** 1.5)


def test_evaluate_is_flat_outside_and_keeps_shape() -> None:
    path = smooth(RAW, "g2", ROAD, [], EGO)
    y, dy, d2y = path.evaluate(np.array([[-5.0, 0.0], [120.0, 100.0]]))
    assert y.shape == (2, 2)
    np.testing.assert_allclose(y, [[0.0, 0.0], [3.5, 3.5]])
    np.testing.assert_allclose(dy, 0.0)
    np.testing.assert_allclose(d2y, 0.0)


def test_double_lane_change_has_two_transitions() -> None:
    obs = [Obstacle(40.0, 1.75, 4.5, 1.8)]
    p = plan(ROAD, obs, PlannerConfig(start_y=1.75, target_lane=0), EGO)
    path = smooth(p, "g2", ROAD, obs, EGO)
    up = path.y_end > path.y_start
    assert up.any() and (~up).any()
    assert path.y[-1] == pytest.approx(1.75)
    assert polyline_clear(path.x, path.y, obs, EGO)


def test_clipping_transition_is_lengthened_forwards() -> None:
    # raw lane change 20 m -> 34 m passes under an obstacle whose box ends at x = 31 m; the
    # quintic leads the raw line in its second half and would clip it
    x = np.arange(0.0, 101.0)
    y = np.clip(1.75 + 0.25 * (x - 20.0), 1.75, 5.25)
    obs = [Obstacle(x=26.5, y=6.7, length=3.9, width=1.8)]
    assert polyline_clear(x, y, obs, EGO)
    naive, _, _ = evaluate_transitions(
        x, "g2", 1.75, np.array([20.0]), np.array([34.0]), np.array([1.75]), np.array([5.25])
    )
    assert not polyline_clear(x, naive, obs, EGO)
    # without a curvature bound the raw 14 m manoeuvre is the preferred placement
    path = smooth((x, y), "g2", ROAD, obs, EGO, max_curvature=math.inf)
    assert polyline_clear(path.x, path.y, obs, EGO)
    assert path.x_start[0] == 20.0
    assert path.x_end[0] > 34.0
    # the rule: the smallest extension (in stations) that the planner's oriented-footprint
    # test clears, so one station less does not clear it
    shorter, dy, d2y = evaluate_transitions(
        path.x, "g2", 1.75, path.x_start, path.x_end - 1.0, path.y_start, path.y_end
    )
    assert oriented_hits(path.x, shorter, np.arctan(dy), obs, EGO,
                         max_d2y=float(np.abs(d2y).max())) == [0]


def test_plot_plan_renders(tmp_path: object) -> None:
    from ohmdrive.plots.planning import plot_plan

    obs = [Obstacle(50.0, 1.75, 4.5, 1.8)]
    p = plan(ROAD, obs, PlannerConfig(start_y=1.75, target_lane=1), EGO)
    fig = plot_plan(p, smooth(p, "g2", ROAD, obs, EGO), ROAD, obs, EGO)
    top, bottom = fig.axes[0], fig.axes[1]
    assert "[m]" in top.get_ylabel() and "[1/m]" in bottom.get_ylabel()
    assert "[m]" in bottom.get_xlabel()


CAP = 0.02  # default max_curvature [1/m]


def _peak_d2y(path: object) -> float:
    xs = np.linspace(path.x[0], path.x[-1], 20001)  # type: ignore[attr-defined]
    return float(np.max(np.abs(path.evaluate(xs)[2])))  # type: ignore[attr-defined]


@pytest.mark.parametrize("method", ["current", "min-resistance"])
@pytest.mark.parametrize("blend", ["g2", "paper"])
@pytest.mark.parametrize(
    "ego", [EGO, Ego(length=4.8, width=1.9, speed=10.0, margin=0.3)], ids=["4.5m", "4.8m"]
)
def test_paper_scenario_is_one_clean_lane_change(method: str, blend: str, ego: Ego) -> None:
    obs = [Obstacle(x=50.0, y=1.75, length=4.5, width=1.8)]
    cfg = PlannerConfig(
        start_y=1.75,
        target_lane=1,
        station_step=1.0,
        lateral_step=0.25,
        method=method,  # type: ignore[arg-type]
    )
    p = plan(ROAD, obs, cfg, ego)
    path = smooth(p, blend, ROAD, obs, ego)  # type: ignore[arg-type]
    assert path.x_start.size == 1
    assert path.y_start[0] == 1.75 and path.y_end[0] == 5.25
    assert np.max(np.abs(path.kappa)) < CAP
    assert _peak_d2y(path) < CAP
    assert path.x_end[0] - path.x_start[0] >= min_transition_length(blend, 3.5, CAP)  # type: ignore[arg-type]
    assert polyline_clear(path.x, path.y, obs, ego)


def test_minimum_length_formula_matches_the_blend_peak() -> None:
    for blend, c in (("g2", 10 / math.sqrt(3)), ("paper", math.pi**2 / 2)):
        length = min_transition_length(blend, 3.5, CAP)  # type: ignore[arg-type]
        assert length == pytest.approx(math.sqrt(c * 3.5 / CAP))
        raw = (np.array([0.0, 20.0, 20.0 + length, 100.0]), np.array([0.0, 0.0, 3.5, 3.5]))
        assert _peak_d2y(smooth(raw, blend, ROAD, [], EGO)) == pytest.approx(CAP, rel=1e-6)  # type: ignore[arg-type]


def test_lane_changes_merge_steps_gaps_and_overshoot_but_keep_returns() -> None:
    x = np.arange(0.0, 61.0)
    y = np.full(61, 1.75)
    y[5:10] = [2.0, 2.25, 2.25, 2.5, 2.75]  # steps with a one-station flat gap
    y[10:13] = [3.0, 3.25, 3.0]  # overshoot by one lattice step, then settle
    y[13:35] = 3.0  # settled (22 m)
    y[35:40] = [2.75, 2.5, 2.75, 2.25, 2.0]  # zig-zag on the way back
    y[40:] = 1.75
    assert transitions(y) != lane_changes(x, y)
    assert lane_changes(x, y) == [(4, 12), (34, 40)]
    path = smooth((x, y), "g2", Road(2, 3.5, 60.0), [], EGO, max_curvature=math.inf)
    np.testing.assert_allclose(path.y_start, [1.75, 3.0])
    np.testing.assert_allclose(path.y_end, [3.0, 1.75])


def test_an_unsettled_excursion_beyond_the_overshoot_is_its_own_manoeuvre() -> None:
    x = np.arange(0.0, 41.0)
    y = np.full(41, 1.75)
    y[10:18] = [2.0, 2.25, 2.5, 2.75, 2.75, 2.5, 2.25, 2.0]  # a 1 m dodge: > 2 lattice steps
    assert lane_changes(x, y, settle_length=5.0) == [(9, 13), (14, 18)]
    assert lane_changes(x, y, settle_length=5.0, overshoot=1.0) == []


def test_double_lane_change_keeps_two_transitions_within_the_cap() -> None:
    obs = [Obstacle(40.0, 1.75, 4.5, 1.8)]
    for method in ("current", "min-resistance"):
        cfg = PlannerConfig(start_y=1.75, target_lane=0, method=method)  # type: ignore[arg-type]
        p = plan(ROAD, obs, cfg, EGO)
        for blend in ("g2", "paper"):
            path = smooth(p, blend, ROAD, obs, EGO)  # type: ignore[arg-type]
            assert path.x_start.size == 2, (method, blend, path.x_start, path.x_end)
            assert path.y_end[0] > path.y_start[0] and path.y_end[1] < path.y_start[1]
            assert _peak_d2y(path) <= CAP * (1 + 1e-9)
            assert polyline_clear(path.x, path.y, obs, EGO)


def test_smooth_rejects_bad_options() -> None:
    for kwargs, key in (
        ({"max_curvature": 0.0}, "max_curvature"),
        ({"settle_length": -1.0}, "settle_length"),
        ({"overshoot": -0.1}, "overshoot"),
    ):
        with pytest.raises(ScenarioError) as exc:
            smooth(RAW, "g2", ROAD, [], EGO, **kwargs)  # type: ignore[arg-type]
        assert exc.value.key == key


def test_windowed_polyline_test_equals_the_full_slab_test() -> None:
    from ohmdrive.planning.road import inflate, polyline_hits, segments_hit_box

    rng = np.random.default_rng(3)
    for _ in range(200):
        n_obs = int(rng.integers(1, 4))
        obs = [
            Obstacle(
                x=float(rng.uniform(0, 60)),
                y=float(rng.uniform(0.5, 6.5)),
                length=float(rng.uniform(1, 6)),
                width=float(rng.uniform(0.5, 2)),
                vx=float(rng.choice([0.0, 10.0, -4.0, 6.0])),  # 10 m/s: rate 0
            )
            for _ in range(n_obs)
        ]
        boxes = inflate(obs, EGO)
        x = np.sort(rng.uniform(0, 60, int(rng.integers(2, 30))))
        y = rng.uniform(0, 7, x.size)
        full = [
            i
            for i in range(boxes.count)
            if segments_hit_box(x[:-1], y[:-1], x[1:], y[1:], boxes, i).any()
        ]
        assert polyline_hits(x, y, boxes) == full
