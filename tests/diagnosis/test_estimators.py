"""The estimators against python-control and against the filter's own statistics."""

from __future__ import annotations

import control
import numpy as np
import pytest

from ohmdrive.diagnosis.estimators import (
    ExtendedKalman,
    LinearKalman,
    NoiseModel,
    _steady_state,
    filter_states,
    output_matrix,
)
from ohmdrive.diagnosis.isolation import GROUPS
from ohmdrive.params import preset

PARAMS = preset("dyna")
NOISE = NoiseModel(meas_std=(0.02 / np.sqrt(10), 0.002 / np.sqrt(10), 0.005 / np.sqrt(10)))
TD = 0.01


@pytest.mark.parametrize("vx", [10.0, 25.0])
@pytest.mark.parametrize("group", list(GROUPS))
def test_steady_state_gain_is_python_controls_dlqe(group: str, vx: float) -> None:
    """P from scipy's DARE equals control.dlqe's, and dlqe's predictor gain is Ad K."""
    signals = GROUPS[group]
    ad, _, p, k = _steady_state(PARAMS, signals, NOISE, TD, vx)
    n = len(filter_states(signals))
    q = NOISE.process_cov(filter_states(signals), TD)
    gain, p_ref, _ = control.dlqe(ad, np.eye(n), output_matrix(signals), q,
                                  NOISE.measurement_cov(signals))
    np.testing.assert_allclose(p, p_ref, rtol=1e-7, atol=1e-14)
    np.testing.assert_allclose(ad @ k, gain, rtol=1e-7, atol=1e-12)


def test_discretisation_is_the_matrix_exponential() -> None:
    """ZOH Ad = expm(A Td) of the linear bicycle (an independent evaluation)."""
    import scipy.linalg

    from ohmdrive.vehicle.bicycle import BicycleModel

    a = np.asarray(BicycleModel(PARAMS).linearize(15.0).A)
    ad = _steady_state(PARAMS, ("y", "psi", "r"), NOISE, TD, 15.0)[0]
    np.testing.assert_allclose(ad, scipy.linalg.expm(a * TD), rtol=1e-10, atol=1e-13)


def _linear_data(vx: float, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Data drawn from exactly the model the KF assumes (its Q and R), random steering."""
    rng = np.random.default_rng(seed)
    signals = GROUPS["all"]
    ad, bd, _, _ = _steady_state(PARAMS, signals, NOISE, TD, vx)
    q = NOISE.process_cov(filter_states(signals), TD)
    u = 0.02 * np.sin(np.arange(n) * TD * 2.0)
    x = np.zeros(4)
    z = np.empty((n, 3))
    for k in range(n):
        z[k] = output_matrix(signals) @ x + rng.standard_normal(3) * np.array(NOISE.meas_std)
        x = ad @ x + bd[:, 0] * u[k] + rng.multivariate_normal(np.zeros(4), q)
    return u, z, np.full(n, vx)


@pytest.mark.parametrize("group", list(GROUPS))
def test_innovations_are_white_and_unit_variance_on_the_exact_model(group: str) -> None:
    """On data from its own model the normalised innovation is N(0, 1) and white."""
    u, z, vx = _linear_data(15.0, 6000, seed=3)
    out = LinearKalman(PARAMS, GROUPS[group], NOISE, TD).run(u, z, vx).normalised[500:]
    n = len(out)
    np.testing.assert_allclose(out.mean(axis=0), 0.0, atol=4.0 / np.sqrt(n))
    np.testing.assert_allclose(out.var(axis=0), 1.0, atol=0.08)
    lag1 = [np.corrcoef(out[1:, i], out[:-1, i])[0, 1] for i in range(out.shape[1])]
    np.testing.assert_allclose(lag1, 0.0, atol=4.0 / np.sqrt(n))


def test_ekf_converges_to_the_steady_state_kf_on_linear_tyres() -> None:
    """Linear tyres and small angles: the EKF's innovations approach the steady-state KF's.

    The data follow the linearised kinematics ``Y' = vx psi + vy``, the EKF the exact
    ``vx sin psi + vy cos psi``: after its covariance has converged the innovations differ by
    less than a tenth of their standard deviation (what matters for a residual)."""
    u, z, vx = _linear_data(20.0, 1500, seed=4)
    kf = LinearKalman(PARAMS, GROUPS["all"], NOISE, TD).run(u, z, vx)
    ekf = ExtendedKalman(PARAMS, GROUPS["all"], NOISE, TD, tyres=None).run(u, z, vx)
    late = slice(1000, None)
    np.testing.assert_allclose(ekf.std[late], kf.std[late], rtol=1e-3)
    gap = np.abs(ekf.innovation[late] - kf.innovation[late]) / kf.std[late]
    assert np.max(gap) < 0.1
