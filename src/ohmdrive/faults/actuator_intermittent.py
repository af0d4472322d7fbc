"""``actuator-intermittent``: eq. (10)'s ``p``, ``d`` switched on and off periodically."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ohmdrive.errors import ScenarioError, require_positive
from ohmdrive.faults.base import ActuatorFaultKind, require_finite
from ohmdrive.faults.effect import ActuatorEffect


@dataclass(frozen=True, kw_only=True)
class ActuatorIntermittent(ActuatorFaultKind):
    """On for the first ``duty`` fraction of every ``period`` [s] from ``t``; while on,
    ``u = p v + d`` (eq. 10), while off healthy.

    Attributes
    ----------
    period
        Period of the on/off cycle [s].
    duty
        Fraction of each period the fault is on, in (0, 1].
    p
        Effectiveness while on, in (0, 1].
    d
        Bias while on [rad].
    """

    kind = "actuator-intermittent"
    period: float
    duty: float
    p: float = 1.0
    d: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        require_positive(self, "period")
        if not math.isfinite(self.duty) or not 0.0 <= self.duty <= 1.0:
            raise ScenarioError(f"must be in [0, 1], got {self.duty!r}", key="duty")
        if not math.isfinite(self.p) or not 0.0 < self.p <= 1.0:
            raise ScenarioError(f"must be in (0, 1], got {self.p!r}", key="p")
        require_finite(self, "d")

    @property
    def is_null(self) -> bool:
        """Never on, or healthy while on."""
        return self.duty == 0.0 or (self.p == 1.0 and self.d == 0.0)

    def effect(self) -> ActuatorEffect:
        """Eq. (10) in the on-phase."""
        return ActuatorEffect(t_on=self.t, t_end=self.t_end, p=self.p, d=self.d,
                              period=self.period, duty=self.duty)
