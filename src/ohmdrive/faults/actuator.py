"""``actuator``: loss of effectiveness and bias, ``delta_f = p v + d`` (eq. 10), from ``t``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ohmdrive.errors import ScenarioError
from ohmdrive.faults.base import ActuatorFaultKind, require_finite
from ohmdrive.faults.effect import ActuatorEffect


@dataclass(frozen=True, kw_only=True)
class ActuatorFault(ActuatorFaultKind):
    """Effectiveness ``p`` in (0, 1] (1 = healthy) and bias ``d`` [rad] (eq. 10).

    The old ``[fault]`` table is this kind.

    Attributes
    ----------
    p
        Effectiveness in (0, 1] (1 = healthy).
    d
        Bias [rad].
    """

    kind = "actuator"
    p: float = 1.0
    d: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not math.isfinite(self.p) or not 0.0 < self.p <= 1.0:
            raise ScenarioError(f"must be in (0, 1], got {self.p!r}", key="p")
        require_finite(self, "d")

    @property
    def is_null(self) -> bool:
        """``p = 1`` and ``d = 0``: healthy."""
        return self.p == 1.0 and self.d == 0.0

    def at(self, time: float) -> tuple[float, float]:
        """Effectiveness and bias ``(p, d)`` in force at ``time`` [s].

        Parameters
        ----------
        time
            Time [s].
        """
        return (self.p, self.d) if self.t <= time < self.t_end else (1.0, 0.0)

    def effect(self) -> ActuatorEffect:
        """``u = p v + d`` on ``[t, t_end)``."""
        return ActuatorEffect(t_on=self.t, t_end=self.t_end, p=self.p, d=self.d)


NO_FAULT = ActuatorFault(t=0.0, p=1.0, d=0.0)
