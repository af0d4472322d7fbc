"""``actuator-hardover``: the steering runs away to a fixed ``angle`` [rad] from ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import ActuatorFaultKind
from ohmdrive.faults.effect import ActuatorEffect


@dataclass(frozen=True, kw_only=True)
class ActuatorHardover(ActuatorFaultKind):
    """``u = angle`` on ``[t, t_end)``, whatever the command (a hard-over or runaway).

    The angle then passes the rack's limits: with steering limits the servo slews to
    ``sat(angle)`` at its rate limit.

    Attributes
    ----------
    angle
        The angle the command path is driven to [rad].
    """

    kind = "actuator-hardover"
    angle: float
    finite = ("angle",)

    def effect(self) -> ActuatorEffect:
        """No effectiveness left and a bias of ``angle``: ``u = 0 v + angle``."""
        return ActuatorEffect(t_on=self.t, t_end=self.t_end, p=0.0, d=self.angle)
