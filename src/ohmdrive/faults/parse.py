"""Reading ``[[faults]]`` from a scenario: kinds and keys from the registry."""

from __future__ import annotations

import re
from typing import Any

from ohmdrive.errors import ScenarioError
from ohmdrive.faults.base import Fault, SensorFaultKind
from ohmdrive.faults.registry import FAULT_KINDS, FAULTS, fault_keys
from ohmdrive.schema import Table, build, read_fields

_INDEXED = re.compile(r"^([A-Za-z_][\w-]*)\[(\d+)\]$")


def parse_faults(raw: object) -> tuple[Fault, ...]:
    """The ``[[faults]]`` array of tables: each has a ``kind`` and that kind's keys.

    Parameters
    ----------
    raw
        The parsed value of the ``faults`` key.

    Raises
    ------
    ScenarioError
        Keyed ``faults[i].KEY``: an unknown kind, a key the kind does not have, a value
        out of range.
    """
    if not isinstance(raw, list):
        raise ScenarioError("must be an array of tables ([[faults]])", key="faults")
    out = []
    for i, item in enumerate(raw):
        prefix = f"faults[{i}]"
        table = Table(item, prefix)
        kind = table.choice("kind", FAULT_KINDS)
        keys = fault_keys(kind)
        for name in table.data:
            if name != "kind" and name not in keys:
                raise ScenarioError(f"unknown key for kind {kind!r} (its keys: "
                                    f"{', '.join(keys)})", key=table.key(name))
        cls = FAULTS[kind]
        out.append(build(cls, prefix, **read_fields(cls, table)))
        table.done()
    return tuple(out)


def check_faults(faults: tuple[Fault, ...], duration: float, open_loop: bool) -> None:
    """Refuse faults that start after the run or sense what an open-loop run never reads.

    Parameters
    ----------
    faults
        The scenario's faults.
    duration
        Duration of the run [s].
    open_loop
        Whether the run is open loop (no measurement is read).
    """
    for i, f in enumerate(faults):
        if f.t >= duration:
            raise ScenarioError(f"onset {f.t:g} s is not before the end of the run "
                                f"({duration:g} s)", key=f"faults[{i}].t")
        if open_loop and isinstance(f, SensorFaultKind):
            raise ScenarioError(f"{f.signal!r} is not measured: an open-loop run has no "
                                "controller reading its sensors", key=f"faults[{i}].signal")


def set_indexed(node: dict[str, Any], part: str) -> dict[str, Any]:
    """The table ``name[i]`` of ``node`` (``"faults[0]"``) for a dotted override key.

    Parameters
    ----------
    node
        The table that holds the array.
    part
        One part of the dotted key, ``name[i]``.
    """
    m = _INDEXED.match(part)
    if m is None:
        raise ScenarioError("is not a key or an array element name[i]", key=part)
    name, index = m.group(1), int(m.group(2))
    array = node.get(name)
    if not isinstance(array, list) or not index < len(array) \
            or not isinstance(array[index], dict):
        n = len(array) if isinstance(array, list) else 0
        raise ScenarioError(f"no such table: {name} has {n} element(s)", key=part)
    child: dict[str, Any] = array[index]
    return child
