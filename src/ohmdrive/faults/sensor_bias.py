"""``sensor-bias``: a constant offset ``value`` on one measured signal from ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.faults.effect import SensorEffect


@dataclass(frozen=True, kw_only=True)
class SensorBias(SensorFaultKind):
    """measured = healthy reading + ``value`` (the signal's unit: m, rad, rad/s).

    Attributes
    ----------
    signal
        The measured signal, ``"y"``, ``"psi"`` or ``"r"``.
    value
        Bias (the signal's unit: m, rad, rad/s).
    """

    kind = "sensor-bias"
    value: float
    finite = ("value",)
    null_if_zero = "value"  # a zero value changes nothing

    def effect(self) -> SensorEffect:
        """An additive offset."""
        return SensorEffect(channel=self.channel, t_on=self.t, t_end=self.t_end,
                            value=self.value)
