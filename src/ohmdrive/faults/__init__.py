"""Faults: the fault interface, one module per kind, and the registry that names them.

- :mod:`ohmdrive.faults.base`: what every kind has (onset ``t``, end ``t_end``);
- :mod:`ohmdrive.faults.effect`: the two primitives (actuator and sensor path) and the
  scalar kernels both runners execute;
- one module per kind (``actuator``, ``actuator_drift``, ...);
- :mod:`ohmdrive.faults.registry`: ``kind`` -> definition;
- :mod:`ohmdrive.faults.steering`: the steering actuator that applies the actuator faults.
"""

from ohmdrive.faults.actuator import NO_FAULT, ActuatorFault
from ohmdrive.faults.base import ActuatorFaultKind, Fault, SensorFaultKind
from ohmdrive.faults.registry import FAULT_KINDS, FAULTS
from ohmdrive.faults.steering import (
    Actuator,
    SteeringLimits,
    actuator_rate,
    actuator_target,
)

__all__ = [
    "FAULTS",
    "FAULT_KINDS",
    "NO_FAULT",
    "Actuator",
    "ActuatorFault",
    "ActuatorFaultKind",
    "Fault",
    "SensorFaultKind",
    "SteeringLimits",
    "actuator_rate",
    "actuator_target",
]
