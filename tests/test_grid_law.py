"""rbf-ftc's leaf: the law with its grid size as a compile-time constant
(:func:`ohmdrive.control.ftc.grid_law`) gives the general law's numbers bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ohmdrive.compiled import compiled, source_digest
from ohmdrive.control.ftc import RBFFaultTolerantController, RBFFTCGains, grid_law, rbf_ftc_law
from ohmdrive.errors import ScenarioError
from ohmdrive.reference import N_REFERENCE
from ohmdrive.vehicle.base import M_R, M_VEL, N_MEASUREMENT, N_NOMINAL

GRIDS = (1, 2, 4, 7)


def _controller(points: int) -> RBFFaultTolerantController:
    return RBFFaultTolerantController(RBFFTCGains(rbf_points=points, antiwindup="both"), 80.0)


def _evaluate(law: object, ctrl: RBFFaultTolerantController, seed: int, far: bool
              ) -> tuple[float, np.ndarray]:
    """``law`` at a random state; ``far``: the RBF inputs far off the grid (the direct
    evaluation's branch of :func:`~ohmdrive.rbf.rbf_axis`)."""
    rng = np.random.default_rng(seed)
    z = rng.normal(0.0, 1.0, len(ctrl.state_names))
    z[0] = 60.0  # theta^ inside its bounds
    m = rng.normal(0.0, 1.0, N_MEASUREMENT)
    if far:
        m[M_VEL], m[M_R] = rng.choice([-1.0, 1.0], 2) * rng.uniform(40.0, 400.0, 2)
    ref, nom = rng.normal(0.0, 1.0, N_REFERENCE), rng.normal(0.0, 1.0, N_NOMINAL)
    dz = np.zeros_like(z)
    work = np.zeros(ctrl.work_size)
    v = compiled(law)(0.3, z, 0, m, ref, nom, ctrl.packed(), ctrl.packed_path(), dz, work)
    return float(v), dz


@settings(max_examples=30, deadline=None)
@given(points=st.sampled_from(GRIDS), seed=st.integers(0, 2**31), far=st.booleans())
def test_the_leaf_equals_the_general_law_bit_for_bit(points: int, seed: int, far: bool
                                                     ) -> None:
    ctrl = _controller(points)
    assert ctrl.leaf is not rbf_ftc_law
    v_leaf, dz_leaf = _evaluate(ctrl.leaf, ctrl, seed, far)
    v_law, dz_law = _evaluate(rbf_ftc_law, ctrl, seed, far)
    assert np.isfinite(v_law) and np.all(np.isfinite(dz_law))
    assert v_leaf == v_law
    np.testing.assert_array_equal(dz_leaf, dz_law)


def test_one_copy_per_grid_size_with_its_own_cache_key() -> None:
    """Equal controllers share one leaf (so their scenarios share one kernel); another grid
    size gives another leaf, whose source digest (the kernel file's key) differs."""
    assert _controller(7).leaf is _controller(7).leaf is grid_law(rbf_ftc_law, 7)
    assert _controller(5).leaf is not _controller(7).leaf
    digests = {source_digest(rbf_ftc_law), source_digest(grid_law(rbf_ftc_law, 5)),
               source_digest(grid_law(rbf_ftc_law, 7))}
    assert len(digests) == 3


def test_a_grid_size_must_be_an_integer() -> None:
    with pytest.raises(TypeError):
        grid_law(rbf_ftc_law, 6.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="not a plain function"):
        grid_law(compiled(rbf_ftc_law), 7)


@pytest.mark.parametrize("points", [7.0, True])
def test_the_gains_refuse_a_grid_size_that_is_not_an_integer(points: object) -> None:
    """A library caller's ``rbf_points = 7.0`` would hash as 7 and reach the compiled law as
    a float: refused with the schema's message."""
    with pytest.raises(ScenarioError, match="rbf_points: must be an integer"):
        RBFFTCGains(rbf_points=points)  # type: ignore[arg-type]
