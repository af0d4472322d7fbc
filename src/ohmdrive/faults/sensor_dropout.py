"""``sensor-dropout``: one measured signal stops arriving from ``t``."""

from __future__ import annotations

from dataclasses import dataclass

from ohmdrive.faults.base import SensorFaultKind
from ohmdrive.faults.effect import SensorEffect


@dataclass(frozen=True, kw_only=True)
class SensorDropout(SensorFaultKind):
    """No reading from ``t`` to ``t_end``: the controller's input holds the last valid
    reading (that of the last step before ``t``; zero-order hold) and the trace's
    ``valid_<signal>`` flag is 0. Unlike ``sensor-stuck`` the receiver knows the value is
    stale.

    Attributes
    ----------
    signal
        The measured signal, ``"y"``, ``"psi"`` or ``"r"``.
    """

    kind = "sensor-dropout"

    def effect(self) -> SensorEffect:
        """A held reading, marked invalid."""
        return SensorEffect(channel=self.channel, t_on=self.t, t_end=self.t_end, hold=1.0,
                            signalled=1.0)
