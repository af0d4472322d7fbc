"""Cross-check against CommonRoad's single-track model (commonroad-vehicle-models).

CommonRoad's ``vehicle_dynamics_st`` is nonlinear in its kinematics (states: slip angle beta
and total speed v) and writes tyre forces through friction and axle load. For a small
steering angle it must agree with the linear bicycle of ohmdrive with the equivalent
whole-axle cornering stiffnesses derived in :mod:`ohmdrive.params`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ohmdrive.params import PRESETS
from ohmdrive.vehicle import BicycleModel

vehiclemodels = pytest.importorskip("vehiclemodels")
from vehiclemodels.parameters_vehicle1 import parameters_vehicle1  # noqa: E402
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2  # noqa: E402
from vehiclemodels.parameters_vehicle3 import parameters_vehicle3  # noqa: E402
from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st  # noqa: E402

VEHICLES = {"commonroad1": parameters_vehicle1, "commonroad2": parameters_vehicle2,
            "commonroad3": parameters_vehicle3}


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_preset_values_are_commonroads(name: str) -> None:
    cr, ours = VEHICLES[name](), PRESETS[name]
    assert (ours.m, ours.iz, ours.lf, ours.lr) == (cr.m, cr.I_z, cr.a, cr.b)
    assert ours.steer_max == cr.steering.max
    assert ours.steer_rate_max == cr.steering.v_max
    f_zf = cr.m * 9.81 * cr.b / (cr.a + cr.b)
    assert ours.cf == pytest.approx(-cr.tire.p_ky1 * f_zf, rel=1e-12)


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_the_braking_bound_the_planner_names_is_the_ks_models(name: str) -> None:
    from ohmdrive.interop.commonroad.planner import KS_MAX_ACCEL

    assert VEHICLES[name]().longitudinal.a_max == KS_MAX_ACCEL


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_linear_bicycle_agrees_with_commonroad_single_track(name: str) -> None:
    p_cr = VEHICLES[name]()
    delta, vx, t_end = 0.002, 15.0, 2.0
    t_eval = np.linspace(0.0, t_end, 201)

    def st(t: float, x: np.ndarray) -> list[float]:
        return vehicle_dynamics_st(list(x), [0.0, 0.0], p_cr)

    x0 = [0.0, 0.0, delta, vx, 0.0, 0.0, 0.0]  # steering angle held, no acceleration
    ref = solve_ivp(st, (0.0, t_end), x0, t_eval=t_eval, rtol=1e-11, atol=1e-13)
    beta, speed, r_cr = ref.y[6], ref.y[3], ref.y[5]
    vy_cr = speed * np.sin(beta)

    model = BicycleModel(PRESETS[name])
    ours = solve_ivp(lambda t, x: model.derivatives(x, delta, vx, 0.0), (0.0, t_end),
                     model.initial_state(), t_eval=t_eval, rtol=1e-11, atol=1e-13)
    vy, r = ours.y[model.index("vy")], ours.y[model.index("r")]
    # the kinematic nonlinearity of the reference is O(beta^2) ~ 1e-6 here
    assert np.allclose(r, r_cr, rtol=1e-4, atol=1e-4 * np.abs(r_cr).max())
    assert np.allclose(vy, vy_cr, rtol=1e-4, atol=1e-4 * np.abs(vy_cr).max())
    assert math.isclose(ours.y[model.index("Y")][-1], ref.y[1][-1], rel_tol=1e-3)
