"""The steering actuator: the faults of its command path, saturation and rate limit.

The actuator faults (:mod:`ohmdrive.faults.registry`) compose to ``u = g v + o`` and a
lock flag (:func:`ohmdrive.faults.effect.actuator_affine`); one ``actuator`` fault is
``delta_f = p v + d`` (eq. 10).

With limits on, the road-wheel angle is a state driven by a high-gain servo:
``delta' = clip(bandwidth * (sat(u) - delta), -rate_max, rate_max)``, the
continuous-time form of a saturated, rate-limited actuator (as ``bandwidth`` grows it tends
to a pure rate limiter). The fault sits in the actuator's command path, before the physical
angle and rate limits of the rack.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

from ohmdrive.errors import require_positive
from ohmdrive.faults.base import ActuatorFaultKind
from ohmdrive.faults.effect import N_ACTUATOR_COLUMNS, FloatArray, actuator_affine, pack


def actuator_target(v: float, p: float, d: float, steer_max: float) -> float:
    """``sat(p v + d)`` (eq. 10 then the angle limit; scalar kernel).

    Parameters
    ----------
    v
        Controller command [rad].
    p
        Effectiveness.
    d
        Bias [rad].
    steer_max
        Angle limit [rad].
    """
    angle = p * v + d  # eq. (10)
    return min(max(angle, -steer_max), steer_max)


def actuator_rate(target: float, state: float, bandwidth: float, rate_max: float) -> float:
    """Rate-limited servo: ``clip(bandwidth (target - state), +-rate_max)`` (scalar kernel).

    Parameters
    ----------
    target
        Target angle [rad].
    state
        Current angle [rad].
    bandwidth
        Servo bandwidth [rad/s].
    rate_max
        Rate limit [rad/s].
    """
    rate = bandwidth * (target - state)
    return min(max(rate, -rate_max), rate_max)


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
    """Steering actuator: the faults of its command path and optional limits.

    Without limits the road-wheel angle is algebraic, ``delta = sat(u)`` (the paper:
    ``p v + d``); with limits it is the state ``delta`` described in the module docstring.
    A fault whose effect holds the angle (lock-in-place) freezes it
    (:func:`ohmdrive.faults.effect.held_angle` without limits; a zero rate with limits).

    Attributes
    ----------
    faults
        The faults of the command path.
    limits
        Angle, rate and servo limits (None: an algebraic, unlimited actuator).
    """

    faults: tuple[ActuatorFaultKind, ...] = ()
    limits: SteeringLimits | None = None

    @cached_property
    def rows(self) -> FloatArray:
        """The faults' packed :class:`~ohmdrive.faults.effect.ActuatorEffect` rows."""
        return pack([f.effect().row() for f in self.faults], N_ACTUATOR_COLUMNS)

    @property
    def state_names(self) -> tuple[str, ...]:
        """``("delta",)`` with limits (the angle is a state), else ``()``."""
        return ("delta",) if self.limits is not None else ()

    def command(self, t: float, v: float) -> tuple[float, bool]:
        """Angle the actuator drives toward for command ``v``, ``sat(g v + o)``, and
        whether the angle is locked at ``t``.

        Parameters
        ----------
        t
            Time [s].
        v
            Controller command [rad].
        """
        g, o, hold = actuator_affine(t, self.rows)
        steer_max = math.inf if self.limits is None else self.limits.steer_max
        return actuator_target(v, float(g), float(o), steer_max), bool(hold)

    def derivative(self, target: float, hold: bool, state: float) -> float:
        """Time derivative of the actuator state (limits on; zero while locked).

        Parameters
        ----------
        target
            Target angle [rad].
        hold
            Whether the angle is locked.
        state
            Current angle [rad].
        """
        if self.limits is None or hold:
            return 0.0
        lim = self.limits
        return actuator_rate(target, state, lim.bandwidth, lim.rate_max)
