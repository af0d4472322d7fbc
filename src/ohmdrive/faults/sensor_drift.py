"""``sensor-drift``: an offset ramping at ``rate`` (unit/s) on one measured signal."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.faults.effect import SensorEffect


@dataclass(frozen=True, kw_only=True)
class SensorDrift(SensorFaultKind):
    """measured = healthy reading + ``rate (time - t)``.

    Attributes
    ----------
    signal
        The measured signal, ``"y"``, ``"psi"`` or ``"r"``.
    rate
        Drift rate (the signal's unit per s).
    """

    kind = "sensor-drift"
    rate: float
    finite = ("rate",)
    null_if_zero = "rate"  # a zero rate changes nothing

    def effect(self) -> SensorEffect:
        """A ramped offset."""
        return SensorEffect(channel=self.channel, t_on=self.t, t_end=self.t_end,
                            rate=self.rate)
