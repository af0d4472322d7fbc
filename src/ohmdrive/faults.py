"""The steering actuator: fault model (eq. 10), saturation and rate limit.

``delta_f = p v + d`` (eq. 10) from the fault instant ``t`` on, with effectiveness
``p`` in (0, 1] and bias ``d`` [rad]. Before the fault ``p = 1`` and ``d = 0``.

With limits on, the road-wheel angle is a state driven by a high-gain servo:
``delta' = clip(bandwidth * (sat(p v + d) - delta), -rate_max, rate_max)``, the
continuous-time form of a saturated, rate-limited actuator (as ``bandwidth`` grows it tends
to a pure rate limiter). The fault sits in the actuator's command path, before the physical
angle and rate limits of the rack.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ohmdrive.errors import ScenarioError, require_positive


def actuator_target(v: float, p: float, d: float, steer_max: float) -> float:
    """``sat(p v + d)`` (eq. 10 then the angle limit; scalar kernel).

    Parameters
    ----------
    v
        The controller's command [rad].
    p
        Steering effectiveness.
    d
        Steering bias [rad].
    steer_max
        Road-wheel angle limit [rad] (``inf``: none).
    """
    angle = p * v + d  # eq. (10)
    return min(max(angle, -steer_max), steer_max)


def actuator_rate(target: float, state: float, bandwidth: float, rate_max: float) -> float:
    """Rate-limited servo: ``clip(bandwidth (target - state), +-rate_max)`` (scalar kernel).

    Parameters
    ----------
    target
        Angle driven toward [rad].
    state
        Current road-wheel angle [rad].
    bandwidth
        Servo bandwidth [1/s].
    rate_max
        Rate limit [rad/s].
    """
    rate = bandwidth * (target - state)
    return min(max(rate, -rate_max), rate_max)


@dataclass(frozen=True)
class ActuatorFault:
    """An actuator fault switched on at time ``t`` (eq. 10).

    Attributes
    ----------
    t : float
        Fault instant [s], >= 0.
    p : float
        Steering effectiveness in (0, 1] (1 = healthy).
    d : float
        Steering bias [rad].
    """

    t: float
    p: float
    d: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.t) or self.t < 0:
            raise ScenarioError(f"must be a finite time >= 0 s, got {self.t!r}", key="t")
        if not math.isfinite(self.p) or not 0.0 < self.p <= 1.0:
            raise ScenarioError(f"must be in (0, 1], got {self.p!r}", key="p")
        if not math.isfinite(self.d):
            raise ScenarioError(f"must be finite, got {self.d!r}", key="d")

    def at(self, time: float) -> tuple[float, float]:
        """Effectiveness and bias ``(p, d)`` in force at ``time`` [s].

        Parameters
        ----------
        time
            Time [s].
        """
        return (self.p, self.d) if time >= self.t else (1.0, 0.0)


NO_FAULT = ActuatorFault(t=0.0, p=1.0, d=0.0)


@dataclass(frozen=True)
class SteeringLimits:
    """Physical limits of the steering actuator.

    Attributes
    ----------
    steer_max : float
        Road-wheel angle limit [rad].
    rate_max : float
        Road-wheel rate limit [rad/s].
    bandwidth : float
        Servo gain [1/s] of the rate-limited position loop (default 100 1/s, i.e. a 10 ms
        time constant when the rate limit is not active).
    """

    steer_max: float
    rate_max: float
    bandwidth: float = 100.0

    def __post_init__(self) -> None:
        require_positive(self, "steer_max", "rate_max", "bandwidth")


@dataclass(frozen=True)
class Actuator:
    """Steering actuator: fault (eq. 10) and optional limits.

    Without limits the road-wheel angle is algebraic, ``delta = p v + d`` (the paper).
    With limits it is the state ``delta`` described in the module docstring.

    Attributes
    ----------
    fault : ActuatorFault
        The injected fault (``NO_FAULT``: healthy).
    limits : SteeringLimits or None
        Angle, rate and bandwidth limits (None: the paper's ideal actuator).
    """

    fault: ActuatorFault = NO_FAULT
    limits: SteeringLimits | None = None

    @property
    def state_names(self) -> tuple[str, ...]:
        """``("delta",)`` with limits (the angle is a state), else ``()``."""
        return ("delta",) if self.limits is not None else ()

    def target(self, t: float, v: float) -> float:
        """Angle the actuator drives toward for command ``v``: ``sat(p v + d)``.

        Parameters
        ----------
        t
            Time [s].
        v
            The controller's command [rad].
        """
        p, d = self.fault.at(t)
        return actuator_target(v, p, d, math.inf if self.limits is None else
                               self.limits.steer_max)

    def angle(self, t: float, v: float, state: float) -> float:
        """Road-wheel angle [rad] applied to the vehicle.

        Parameters
        ----------
        t
            Time [s].
        v
            The controller's command [rad].
        state
            The actuator state (the road-wheel angle with limits) [rad].
        """
        return self.target(t, v) if self.limits is None else state

    def derivative(self, t: float, v: float, state: float) -> float:
        """Time derivative of the actuator state (only meaningful with limits).

        Parameters
        ----------
        t
            Time [s].
        v
            The controller's command [rad].
        state
            The actuator state [rad].
        """
        if self.limits is None:
            return 0.0
        lim = self.limits
        return actuator_rate(self.target(t, v), state, lim.bandwidth, lim.rate_max)
