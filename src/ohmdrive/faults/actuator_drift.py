"""``actuator-drift``: a steering bias that ramps at ``rate`` [rad/s] from ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import ActuatorFaultKind
from ohmdrive.faults.effect import ActuatorEffect


@dataclass(frozen=True, kw_only=True)
class ActuatorDrift(ActuatorFaultKind):
    """``u = v + rate (time - t)`` on ``[t, t_end)``; ``rate`` in rad/s.

    Attributes
    ----------
    rate
        Drift rate of the bias [rad/s].
    """

    kind = "actuator-drift"
    rate: float
    finite = ("rate",)
    null_if_zero = "rate"  # a zero rate changes nothing

    def effect(self) -> ActuatorEffect:
        """A ramped bias."""
        return ActuatorEffect(t_on=self.t, t_end=self.t_end, rate=self.rate)
