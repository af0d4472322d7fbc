"""The fault interface: an onset ``t``, an optional end ``t_end``, and the primitive the
fault compiles to (:mod:`ohmdrive.faults.effect`).

A fault kind is a frozen dataclass whose fields are its scenario keys (``t`` and
``t_end`` first), validated in ``__post_init__``, with a method ``effect()`` returning
its :class:`~ohmdrive.faults.effect.ActuatorEffect` or
:class:`~ohmdrive.faults.effect.SensorEffect`. The controller never sees it: the closed
loop applies the effect in the actuator or the measurement path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ohmdrive.errors import ScenarioError
from ohmdrive.faults.effect import SIGNALS, ActuatorEffect, SensorEffect


def require_finite(obj: object, *names: str) -> None:
    """Raise a :class:`ScenarioError` naming the first of ``names`` that is not finite.

    Parameters
    ----------
    obj
        The fault (or any object) whose attributes are checked.
    """
    for name in names:
        value = getattr(obj, name)
        if not math.isfinite(value):
            raise ScenarioError(f"must be finite, got {value!r}", key=name)


@dataclass(frozen=True, kw_only=True)
class Fault:
    """Base of every fault kind: active on ``[t, t_end)``.

    Attributes
    ----------
    t : float
        Onset [s], finite and >= 0.
    t_end : float
        End [s], > ``t`` (default: never).
    """

    kind: ClassVar[str] = ""
    path: ClassVar[str] = ""  # "actuator" or "sensor"
    finite: ClassVar[tuple[str, ...]] = ()  # keys of the kind that must be finite
    null_if_zero: ClassVar[str] = ""  # the key whose zero makes the fault change nothing
    t: float
    t_end: float = math.inf

    def __post_init__(self) -> None:
        if not math.isfinite(self.t) or self.t < 0:
            raise ScenarioError(f"must be a finite time >= 0 s, got {self.t!r}", key="t")
        if math.isnan(self.t_end) or self.t_end <= self.t:
            raise ScenarioError(f"must be after the onset t = {self.t!r} s, got "
                                f"{self.t_end!r}", key="t_end")
        require_finite(self, *self.finite)

    @property
    def is_null(self) -> bool:
        """True when the fault changes nothing (then no after-fault window is reported)."""
        return bool(self.null_if_zero) and getattr(self, self.null_if_zero) == 0.0


@dataclass(frozen=True, kw_only=True)
class ActuatorFaultKind(Fault):
    """A fault in the steering actuator's command path."""

    path: ClassVar[str] = "actuator"

    def effect(self) -> ActuatorEffect:  # pragma: no cover - every kind overrides it
        """The primitive this fault compiles to."""
        raise TypeError(f"{type(self).__name__} defines no effect")


@dataclass(frozen=True, kw_only=True)
class SensorFaultKind(Fault):
    """A fault on one measured signal (``signal = "y" | "psi" | "r"``).

    Attributes
    ----------
    signal
        The measured signal, ``"y"``, ``"psi"`` or ``"r"``.
    """

    path: ClassVar[str] = "sensor"
    signal: str

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.signal not in SIGNALS:
            raise ScenarioError(f"{self.signal!r} is not a measured signal (measured: "
                                f"{', '.join(map(repr, SIGNALS))})", key="signal")

    @property
    def channel(self) -> int:
        """Index of the signal's channel in :data:`ohmdrive.sensors.CHANNELS`."""
        from ohmdrive.sensors import CHANNELS

        return CHANNELS.index(SIGNALS[self.signal])

    def effect(self) -> SensorEffect:  # pragma: no cover - every kind overrides it
        """The primitive this fault compiles to."""
        raise TypeError(f"{type(self).__name__} defines no effect")
