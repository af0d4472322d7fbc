"""``actuator-stuck``: the road-wheel angle locks in place at ``t`` (lock-in-place)."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import ActuatorFaultKind
from ohmdrive.faults.effect import ActuatorEffect


@dataclass(frozen=True, kw_only=True)
class ActuatorStuck(ActuatorFaultKind):
    """The angle stays where it is from ``t`` to ``t_end``, whatever the command.

    With steering limits the angle is a state and its rate is zero while stuck (it keeps
    its value at ``t`` exactly); without limits it holds the angle of the last step before
    ``t``.
    """

    kind = "actuator-stuck"

    def effect(self) -> ActuatorEffect:
        """A held angle on ``[t, t_end)``."""
        return ActuatorEffect(t_on=self.t, t_end=self.t_end, hold=1.0)
