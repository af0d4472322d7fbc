"""The batch runner's packing shortcuts give exactly what the plain constructions give.

Packing (``ohmdrive.sim.batch._pack`` and the stacking of each group) skips work: one
numpy copy where nothing is padded, the noise drawn straight into the stacked array, one
RBF network and one packed row per distinct rbf-ftc controller, the closed loop's initial
state computed once. Each shortcut is checked bit for bit against the construction it
replaces, written out here as the oracle; the batch = simulate property tests
(``test_batch_property.py``) check the runs themselves.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ohmdrive.compiled import field_values
from ohmdrive.control.ftc import RBFFaultTolerantController, RBFFTCGains, RBFFTCParams
from ohmdrive.errors import ScenarioError
from ohmdrive.faults import SteeringLimits
from ohmdrive.faults.effect import INACTIVE_ACTUATOR_ROW, N_ACTUATOR_COLUMNS, pack
from ohmdrive.report import scenario_path
from ohmdrive.scenario import (
    Scenario,
    apply_overrides,
    build_closed_loop,
    build_closed_loop_with_state,
    load_scenario,
    parse_scenario,
    read_toml,
)
from ohmdrive.sensors import Channel, Sensors, SensorSampler, draw_noise
from ohmdrive.sim import batch

finite = st.floats(-1e6, 1e6, allow_nan=False)


def stack_oracle(rows: list[np.ndarray], pad: tuple[float, ...] | float) -> np.ndarray:
    """The padded stacking, element by element (the construction ``_stack`` shortcuts)."""
    ndim = rows[0].ndim
    shape = [max(r.shape[d] for r in rows) for d in range(ndim)]
    if ndim == 2:
        shape[0] = max(shape[0], 1)
    out = np.empty((len(rows), *shape))
    for i, r in enumerate(rows):
        for index in np.ndindex(*shape):
            inside = all(k < n for k, n in zip(index, r.shape, strict=True))
            if inside:
                out[(i, *index)] = r[index]
            else:
                out[(i, *index)] = pad[index[-1]] if isinstance(pad, tuple) else pad
    return out


@st.composite
def row_lists(draw: st.DrawFn) -> tuple[list[np.ndarray], tuple[float, ...] | float]:
    """Per-scenario arrays of one kernel argument: 1-D, or 2-D with a fixed column count
    (possibly no rows), of equal or different lengths."""
    n = draw(st.integers(1, 5))
    same = draw(st.booleans())
    if draw(st.booleans()):
        lengths = [draw(st.integers(0, 4))] * n if same else draw(
            st.lists(st.integers(0, 4), min_size=n, max_size=n))
        rows = [np.array(draw(st.lists(finite, min_size=k, max_size=k))) for k in lengths]
        return [r.astype(np.float64) for r in rows], draw(finite)
    cols = draw(st.integers(1, 3))
    counts = [draw(st.integers(0, 3))] * n if same else draw(
        st.lists(st.integers(0, 3), min_size=n, max_size=n))
    rows = [np.array(draw(st.lists(finite, min_size=k * cols, max_size=k * cols)),
                     dtype=np.float64).reshape(k, cols) for k in counts]
    pad = tuple(draw(st.lists(finite, min_size=cols, max_size=cols)))
    return rows, pad


@given(row_lists())
@settings(max_examples=200, deadline=None)
def test_stack_equals_padded_stacking(case: tuple[list[np.ndarray],
                                                  tuple[float, ...] | float]) -> None:
    rows, pad = case
    got = batch._stack(rows, pad)
    want = stack_oracle(rows, pad)
    assert got.dtype == np.float64 and got.flags.c_contiguous
    assert got.shape == want.shape
    assert np.array_equal(got, want)


@given(st.lists(st.tuples(*[finite] * N_ACTUATOR_COLUMNS), max_size=4),
       st.one_of(st.none(), st.integers(0, 6)))
@settings(max_examples=100, deadline=None)
def test_pack_equals_row_by_row(rows: list[tuple[float, ...]], n_rows: int | None) -> None:
    if n_rows is not None and n_rows < len(rows):
        n_rows = len(rows)
    got = pack(rows, N_ACTUATOR_COLUMNS, n_rows, INACTIVE_ACTUATOR_ROW)
    n = len(rows) if n_rows is None else n_rows
    want = np.array([rows[i] if i < len(rows) else INACTIVE_ACTUATOR_ROW for i in range(n)],
                    dtype=np.float64).reshape(n, N_ACTUATOR_COLUMNS)
    assert got.shape == want.shape and got.flags.c_contiguous
    assert np.array_equal(got, want)


@given(st.integers(0, 2**63 - 1), st.integers(0, 300),
       st.lists(st.floats(0.0, 10.0), min_size=4, max_size=4))
@settings(max_examples=50, deadline=None)
def test_draw_noise_is_the_generators_draw(seed: int, steps: int, std: list[float]) -> None:
    sensors = Sensors(*(Channel(std=s) for s in std), seed=seed)
    out = np.full((steps + 1, 4), np.nan)
    draw_noise(sensors, out)
    want = np.random.default_rng(seed).standard_normal((steps + 1, 4)) * np.array(std)
    assert np.array_equal(out.view(np.int64), want.view(np.int64))  # bit for bit


@dataclass(frozen=True)
class _One:
    a: float


@dataclass(frozen=True)
class _None:
    pass


def test_field_values_in_declaration_order() -> None:
    p = RBFFTCParams(*(float(i) for i in range(len(dataclasses.fields(RBFFTCParams)))))
    assert field_values(p) == tuple(getattr(p, f.name) for f in dataclasses.fields(p))
    assert field_values(_One(2.5)) == (2.5,)
    assert field_values(_None()) == ()
    with pytest.raises(TypeError):
        field_values(1.0)


def realistic(seed: int, kind: dict[str, object], **over: object) -> Scenario:
    table = apply_overrides(read_toml(scenario_path("lane-change-nonlinear")), {
        "simulation.duration": 0.2, "sensors.seed": seed, "faults": [kind], **over})
    table.pop("fault")
    return parse_scenario(table)


def test_initial_state_computed_once_is_the_loops() -> None:
    paper = load_scenario(scenario_path("paper-sine-fault"))
    for s in (paper, replace(paper, start="on-reference"),
              realistic(3, {"kind": "actuator-stuck", "t": 0.1})):
        loop, z0 = build_closed_loop_with_state(s)
        assert np.array_equal(z0, build_closed_loop(s).initial_state())
        assert np.array_equal(z0, loop.initial_state())
        assert loop.state_names == build_closed_loop(s).state_names


def test_stacked_noise_is_each_runs_sampler_noise() -> None:
    """A group mixing noisy, noise-free and ideal-sensor runs: each stacked row is what
    ``simulate``'s SensorSampler draws, zeros where it draws none."""
    runs = [realistic(11, {"kind": "actuator", "t": 0.1, "p": 0.6}),
            realistic(12, {"kind": "sensor-bias", "t": 0.1, "signal": "y", "value": 0.1},
                      **{"sensors.pos.std": 0.0, "sensors.vel.std": 0.0,
                         "sensors.yaw.std": 0.0, "sensors.yaw_rate.std": 0.0}),
            realistic(13, {"kind": "actuator", "t": 0.1, "p": 0.7})]
    packed = [batch._pack(s) for s in runs]
    assert packed[0].structure == packed[1].structure == packed[2].structure
    steps = packed[0].steps
    samplers = [SensorSampler(pk.loop.sensors, steps, s.dt, pk.loop.sensor_faults)
                for pk, s in zip(packed, runs, strict=True)]
    assert not np.any(samplers[1].noise) and np.any(samplers[0].noise)
    args = batch._stack_group(packed, [0, 1, 2], steps)
    assert args["noise"].shape == (3, steps + 1, 4)
    for i, sampler in enumerate(samplers):
        assert np.array_equal(args["noise"][i], sampler.noise)
        assert np.array_equal(args["bias"][i], sampler.bias)
        assert np.array_equal(args["srows"][i, :len(sampler.rows)], sampler.rows)
        assert args["run"][i, batch.L.P_LAG] == sampler.lag
        assert packed[i].channels == sampler.channels
    assert all(not pk.arrays for pk in packed)  # released once stacked


def test_noise_free_group_has_one_row_of_zeros() -> None:
    paper = load_scenario(scenario_path("paper-sine-fault"), {
        "simulation.duration": 0.1, "simulation.settle_time": 0.0, "fault.t": 0.05})
    packed = [batch._pack(paper), batch._pack(paper)]
    args = batch._stack_group(packed, [0, 1], packed[0].steps)
    assert args["noise"].shape == (2, 1, 4) and not np.any(args["noise"])


def test_rbf_ftc_controllers_share_one_immutable_network() -> None:
    g = RBFFTCGains()
    a, b = RBFFaultTolerantController(g, 80.0), RBFFaultTolerantController(g, 90.0)
    assert a.net is b.net and a.net.size == 49 and a.n_w == 49
    for arr in (a.net.centers, a.net.widths, a.net._inv_two_b2):  # type: ignore[attr-defined]
        with pytest.raises(ValueError):
            arr[0] = 0.0
    fresh = g.network()
    assert np.array_equal(fresh.centers, a.net.centers) and fresh is not a.net
    assert a.state_names == ("theta_hat", "h_hat", *(f"w{j}" for j in range(49)))
    aux = RBFFaultTolerantController(replace(g, antiwindup="auxiliary"), 80.0,
                                     SteeringLimits(0.5, 1.0))
    assert aux.state_names[-2:] == ("delta_model", "xi") and len(aux.state_names) == 53
    with pytest.raises(ScenarioError, match="lower < upper"):  # still refused when built
        RBFFaultTolerantController(replace(g, rbf_lower=6.0, rbf_upper=-6.0), 80.0)


def test_packed_row_follows_the_controller() -> None:
    """The cached row is keyed on what it is built from: other bounds, limits or gains give
    their own row, as the dataclass built in place would."""
    lim = SteeringLimits(0.5, 1.0, 50.0)
    for g, limits in ((RBFFTCGains(), None), (RBFFTCGains(antiwindup="both"), lim),
                      (RBFFTCGains(k1=3.0, law="printed"), lim)):
        for g1 in (80.0, 95.5):
            c = RBFFaultTolerantController(g, g1, limits)
            act = c.actuator
            nan = math.nan
            step = (g.rbf_upper - g.rbf_lower) / (g.rbf_points - 1)  # the grid's constants
            inv = 1.0 / (2.0 * g.rbf_width * g.rbf_width)
            want = np.array(field_values(RBFFTCParams(
                g.k1, g.k2, g.r1, g.r2, g.r3, g.theta_min_ratio * g1, g.theta_max_ratio * g1,
                g.theta0_ratio * g1, g.rbf_lower, g.rbf_upper, float(g.rbf_points),
                g.rbf_width, step, inv, math.exp(-2.0 * step * step * inv),
                g.sigma if g.uses_sigma else 0.0, float(act is not None),
                g.aux_gain, act.steer_max if act else nan, act.rate_max if act else nan,
                act.bandwidth if act else nan, 0.0, g.preview_time,
                float(g.law == "printed"))))
            assert np.array_equal(c.packed(), want, equal_nan=True)


def test_packed_row_keys_on_the_limits_and_the_nominal_model() -> None:
    """Controllers with the same gains and ``g1`` but other actuator limits get their own
    rows (a row keyed on the gains alone would hand the first one's limits to all), and the
    nominal model's column follows the controller."""
    col = {f.name: i for i, f in enumerate(dataclasses.fields(RBFFTCParams))}
    g = RBFFTCGains(antiwindup="auxiliary")
    rows = [RBFFaultTolerantController(g, 80.0, lim).packed()
            for lim in (None, SteeringLimits(0.5, 1.0, 50.0), SteeringLimits(0.3, 0.8, 20.0))]
    assert math.isnan(rows[0][col["steer_max"]]) and math.isnan(rows[0][col["bandwidth"]])
    assert [r[col["steer_max"]] for r in rows[1:]] == [0.5, 0.3]
    assert [r[col["bandwidth"]] for r in rows[1:]] == [50.0, 20.0]
    with_nominal = RBFFaultTolerantController(replace(g, nominal_model=True), 80.0, None,
                                              nominal=lambda m: (0.0, 80.0))
    without = RBFFaultTolerantController(g, 80.0, None)
    assert (with_nominal.packed()[col["nominal_model"]],
            without.packed()[col["nominal_model"]]) == (1.0, 0.0)
