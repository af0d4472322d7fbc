"""The fault registry: one place that maps a ``[[faults]]`` ``kind`` to its definition.

The schema's choices, the key check, the batch runner's refusals and the table in
``docs/scenarios.md`` derive from it. A new kind is its own module plus one line here.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import fields
from types import MappingProxyType

from ohmdrive.faults.actuator import ActuatorFault
from ohmdrive.faults.actuator_drift import ActuatorDrift
from ohmdrive.faults.actuator_hardover import ActuatorHardover
from ohmdrive.faults.actuator_intermittent import ActuatorIntermittent
from ohmdrive.faults.actuator_stuck import ActuatorStuck
from ohmdrive.faults.base import Fault
from ohmdrive.faults.sensor_bias import SensorBias
from ohmdrive.faults.sensor_drift import SensorDrift
from ohmdrive.faults.sensor_dropout import SensorDropout
from ohmdrive.faults.sensor_stuck import SensorStuck

_KINDS: tuple[type[Fault], ...] = (
    ActuatorFault,
    ActuatorStuck,
    ActuatorDrift,
    ActuatorIntermittent,
    ActuatorHardover,
    SensorBias,
    SensorDrift,
    SensorStuck,
    SensorDropout,
)
FAULTS: Mapping[str, type[Fault]] = MappingProxyType({c.kind: c for c in _KINDS})
"""Every fault kind, in documentation order."""
FAULT_KINDS: tuple[str, ...] = tuple(FAULTS)


def fault_keys(kind: str) -> tuple[str, ...]:
    """The keys of a ``[[faults]]`` table of ``kind`` (besides ``kind``).

    Parameters
    ----------
    kind
        The fault kind.
    """
    return tuple(f.name for f in fields(FAULTS[kind]))


def summary(kind: str) -> str:
    """One line on the kind: its module docstring's first line after the kind's name.

    Parameters
    ----------
    kind
        The fault kind.
    """
    doc = (sys.modules[FAULTS[kind].__module__].__doc__ or "").strip().splitlines()[0]
    doc = doc.replace("``", "`")
    return doc.split(": ", 1)[1] if ": " in doc else doc


def markdown_table() -> str:
    """The table of kinds and keys in ``docs/scenarios.md`` (tested to match)."""
    lines = ["| kind | path | keys | what it is |", "|---|---|---|---|"]
    for kind, cls in FAULTS.items():
        keys = ", ".join(f"`{k}`" for k in fault_keys(kind))
        lines.append(f"| `{kind}` | {cls.path} | {keys} | {summary(kind)} |")
    return "\n".join(lines) + "\n"
