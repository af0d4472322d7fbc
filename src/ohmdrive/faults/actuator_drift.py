"""``actuator-drift``: a steering bias that ramps at ``rate`` [rad/s] from ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import ActuatorFaultKind, require_finite
from ohmdrive.faults.effect import ActuatorEffect


@dataclass(frozen=True, kw_only=True)
class ActuatorDrift(ActuatorFaultKind):
    """``u = v + rate (time - t)`` on ``[t, t_end)``; ``rate`` in rad/s."""

    kind = "actuator-drift"
    rate: float

    def __post_init__(self) -> None:
        super().__post_init__()
        require_finite(self, "rate")

    @property
    def is_null(self) -> bool:
        """A zero rate changes nothing."""
        return self.rate == 0.0

    def effect(self) -> ActuatorEffect:
        """A ramped bias."""
        return ActuatorEffect(t_on=self.t, t_end=self.t_end, rate=self.rate)
