"""``sensor-drift``: an offset ramping at ``rate`` (unit/s) on one measured signal."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import SensorFaultKind, require_finite
from ohmdrive.faults.effect import SensorEffect


@dataclass(frozen=True, kw_only=True)
class SensorDrift(SensorFaultKind):
    """measured = healthy reading + ``rate (time - t)``."""

    kind = "sensor-drift"
    rate: float

    def __post_init__(self) -> None:
        super().__post_init__()
        require_finite(self, "rate")

    @property
    def is_null(self) -> bool:
        """A zero rate changes nothing."""
        return self.rate == 0.0

    def effect(self) -> SensorEffect:
        """A ramped offset."""
        return SensorEffect(channel=self.channel, t_on=self.t, t_end=self.t_end,
                            rate=self.rate)
