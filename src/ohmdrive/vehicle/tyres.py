"""Nonlinear lateral tyre force: Pacejka's magic formula (pure lateral slip).

``F_y(alpha) = D sin(C atan(B alpha - E (B alpha - atan(B alpha))))`` with peak ``D = mu F_z``
and stiffness factor ``B = C_alpha / (C D)``, so that ``dF_y/dalpha (0) = C_alpha``: the
small-slip limit is exactly the linear tyre of eqs. (1)-(2) with the same cornering
stiffness. Defaults are CommonRoad's (``parameters_tire.yaml``: ``p_dy1``, ``p_cy1``,
``p_ey1``), with camber and the small offsets ``p_hy*``, ``p_vy*`` (zero at zero camber) left
out, as CommonRoad's own ``formula_lateral`` does at zero camber.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ohmdrive.errors import ScenarioError


@dataclass(frozen=True)
class TyreParams:
    """Magic-formula shape of both axles.

    Attributes
    ----------
    mu : float
        Peak friction coefficient [-], in (0, 2] (CommonRoad ``p_dy1`` = 1.0489, dry asphalt).
    shape : float
        Shape factor C [-], in [1, 2) (CommonRoad ``p_cy1`` = 1.3507).
    curvature : float
        Curvature factor E [-], <= 1 (CommonRoad ``p_ey1`` = -0.0074722).
    """

    mu: float = 1.0489
    shape: float = 1.3507
    curvature: float = -0.0074722

    def __post_init__(self) -> None:
        if not math.isfinite(self.mu) or not 0.0 < self.mu <= 2.0:
            raise ScenarioError(f"friction must be in (0, 2], got {self.mu!r}", key="mu")
        if not math.isfinite(self.shape) or not 1.0 <= self.shape < 2.0:
            raise ScenarioError(f"shape factor must be in [1, 2), got {self.shape!r}",
                                key="tyre_shape")
        if not math.isfinite(self.curvature) or self.curvature > 1.0:
            raise ScenarioError(f"curvature factor must be <= 1, got {self.curvature!r}",
                                key="tyre_curvature")


def magic_formula(alpha: float, stiffness: float, peak: float, shape: float, curvature: float
                  ) -> float:
    """Lateral force [N] at slip angle ``alpha`` [rad] (scalar kernel).

    ``stiffness`` is the cornering stiffness C_alpha [N/rad], ``peak`` = mu F_z [N].

    Parameters
    ----------
    alpha
        Slip angle [rad].
    stiffness
        Cornering stiffness C_alpha [N/rad].
    peak
        Peak force mu F_z [N].
    shape
        Shape factor C.
    curvature
        Curvature factor E.
    """
    b = stiffness / (shape * peak)
    ba = b * alpha
    return peak * math.sin(shape * math.atan(ba - curvature * (ba - math.atan(ba))))
