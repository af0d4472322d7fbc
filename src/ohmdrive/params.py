"""Vehicle parameters: one frozen dataclass, with units and the source of every value.

Presets
-------
``dyna``
    The paper's Table I (DYNA autonomous vehicle, paper ref. [18]).
``commonroad1``, ``commonroad2``, ``commonroad3``
    CommonRoad vehicles 1 (Ford Escort), 2 (BMW 320i) and 3 (VW Vanagon) from
    commonroad-vehicle-models 3.0.2, ``vehiclemodels/parameters/parameters_vehicle{1,2,3}.yaml``
    and ``parameters_tire.yaml``. CommonRoad's single-track model writes the axle lateral
    force as ``F_y = mu * C_S * F_z * alpha`` with ``mu * C_S = -p_ky1 = 21.92`` (the
    ``p_dy1`` of ``mu = p_dy1`` and ``C_S = -p_ky1/p_dy1`` cancels) and static axle loads
    ``F_zf = m g l_r / L``, ``F_zr = m g l_f / L``. The equivalent whole-axle cornering
    stiffnesses of the linear model are therefore ``C_f = -p_ky1 m g l_r / L`` and
    ``C_r = -p_ky1 m g l_f / L`` (derivation in ``docs/model.md``; checked against
    CommonRoad's own model in ``tests/test_commonroad.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from types import MappingProxyType
from typing import Any

from ohmdrive.errors import ScenarioError

GRAVITY = 9.81  # m/s^2, the value CommonRoad's models use


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the linear single-track (bicycle) model.

    Attributes
    ----------
    m : float
        Vehicle mass [kg].
    iz : float
        Yaw moment of inertia about the centre of gravity [kg m^2].
    cf : float
        Whole front-axle cornering stiffness [N/rad] (the model has no factor 2).
    cr : float
        Whole rear-axle cornering stiffness [N/rad].
    lf : float
        Distance from the centre of gravity to the front axle [m].
    lr : float
        Distance from the centre of gravity to the rear axle [m].
    length : float
        Body length [m] (footprint for the planner).
    width : float
        Body width [m] (footprint for the planner).
    steer_max : float
        Road-wheel steering limit [rad], symmetric.
    steer_rate_max : float
        Road-wheel steering rate limit [rad/s], symmetric.
    source : str
        Where the values come from.
    """

    m: float
    iz: float
    cf: float
    cr: float
    lf: float
    lr: float
    length: float
    width: float
    steer_max: float
    steer_rate_max: float
    source: str

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "source":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise ScenarioError(f"must be a number, got {value!r}", key=f.name)
            if not math.isfinite(value) or value <= 0:
                raise ScenarioError(f"must be a finite positive number, got {value!r}", key=f.name)

    @property
    def wheelbase(self) -> float:
        """Wheelbase ``lf + lr`` [m]."""
        return self.lf + self.lr

    @property
    def understeer_gradient(self) -> float:
        """Understeer gradient ``K = m (lr Cr - lf Cf) / (L Cf Cr)`` [rad s^2/m]."""
        return self.m * (self.lr * self.cr - self.lf * self.cf) / (
            self.wheelbase * self.cf * self.cr
        )

    def with_overrides(self, **overrides: Any) -> VehicleParams:
        """Return a copy with some fields replaced; an unknown field is a :class:`ScenarioError`.

        Examples
        --------
        >>> PRESETS["dyna"].with_overrides(m=1800.0).m
        1800.0
        """
        names = {f.name for f in fields(self)}
        for key in overrides:
            if key not in names:
                raise ScenarioError(
                    f"unknown vehicle parameter (known: {', '.join(sorted(names))})", key=key
                )
        return replace(self, **overrides)


def _commonroad(
    name: str, m: float, iz: float, a: float, b: float, length: float, width: float,
    steer_max: float, steer_rate_max: float,
) -> VehicleParams:
    """Build a preset from CommonRoad's values; cornering stiffnesses derived as documented."""
    mu_cs = 21.92  # -p_ky1 in parameters_tire.yaml (mu * C_S, 1/rad)
    wheelbase = a + b
    return VehicleParams(
        m=m,
        iz=iz,
        cf=mu_cs * m * GRAVITY * b / wheelbase,
        cr=mu_cs * m * GRAVITY * a / wheelbase,
        lf=a,
        lr=b,
        length=length,
        width=width,
        steer_max=steer_max,
        steer_rate_max=steer_rate_max,
        source=(f"commonroad-vehicle-models 3.0.2, parameters_vehicle{name}.yaml"
                " + parameters_tire.yaml"),
    )


def _presets() -> dict[str, VehicleParams]:
    dyna = VehicleParams(
        m=1719.0,  # Table I
        iz=3300.0,  # Table I
        cf=170550.0,  # Table I (whole axle)
        cr=137844.0,  # Table I (whole axle)
        lf=1.195,  # Table I
        lr=1.513,  # Table I
        length=4.8,  # not in the paper: a mid-size car, assumed
        width=1.9,  # not in the paper: a mid-size car, assumed
        steer_max=0.6,  # paper-notes section 4: about +-0.6 rad road wheel
        steer_rate_max=0.4,  # CommonRoad vehicles 1-3: v_max = 0.4 rad/s
        source="paper Table I (DYNA vehicle); footprint and steering limits assumed, see docs",
    )
    return {
        "dyna": dyna,
        "commonroad1": _commonroad(
            "1", m=1225.8878467253344, iz=1538.8533713561394, a=0.88392, b=1.50876,
            length=4.298, width=1.674, steer_max=0.91, steer_rate_max=0.4,
        ),
        "commonroad2": _commonroad(
            "2", m=1093.2952334674046, iz=1791.5995300122856, a=1.1561957064,
            b=1.4227170936, length=4.508, width=1.61, steer_max=1.066, steer_rate_max=0.4,
        ),
        "commonroad3": _commonroad(
            "3", m=1478.8979637767998, iz=2473.1176915564442, a=1.1507916024,
            b=1.3211363976000001, length=4.569, width=1.844, steer_max=1.023,
            steer_rate_max=0.4,
        ),
    }


PRESETS: Mapping[str, VehicleParams] = MappingProxyType(_presets())
"""Named parameter sets (read-only); derive variants with ``VehicleParams.with_overrides``."""


def preset(name: str) -> VehicleParams:
    """Return the preset ``name``; an unknown name is a :class:`ScenarioError` (key ``preset``).

    Parameters
    ----------
    name
        A key of ``PRESETS``.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise ScenarioError(
            f"unknown preset {name!r} (known: {', '.join(sorted(PRESETS))})", key="preset"
        ) from None
