"""``sensor-stuck``: one measured signal freezes at its last reading before ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.faults.effect import SensorEffect


@dataclass(frozen=True, kw_only=True)
class SensorStuck(SensorFaultKind):
    """The sensor keeps reporting, as valid, the reading of the last step before ``t``
    (of ``t = 0`` if it is stuck from the start). Silent: nothing marks it.

    Attributes
    ----------
    signal
        The measured signal, ``"y"``, ``"psi"`` or ``"r"``.
    """

    kind = "sensor-stuck"

    def effect(self) -> SensorEffect:
        """A held reading."""
        return SensorEffect(channel=self.channel, t_on=self.t, t_end=self.t_end, hold=1.0)
