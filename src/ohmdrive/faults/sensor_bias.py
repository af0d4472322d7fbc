"""``sensor-bias``: a constant offset ``value`` on one measured signal from ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import SensorFaultKind, require_finite
from ohmdrive.faults.effect import SensorEffect


@dataclass(frozen=True, kw_only=True)
class SensorBias(SensorFaultKind):
    """measured = healthy reading + ``value`` (the signal's unit: m, rad, rad/s)."""

    kind = "sensor-bias"
    value: float

    def __post_init__(self) -> None:
        super().__post_init__()
        require_finite(self, "value")

    @property
    def is_null(self) -> bool:
        """A zero offset changes nothing."""
        return self.value == 0.0

    def effect(self) -> SensorEffect:
        """An additive offset."""
        return SensorEffect(channel=self.channel, t_on=self.t, t_end=self.t_end,
                            value=self.value)
