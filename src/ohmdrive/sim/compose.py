"""The batch kernel, composed per structure from the components' compiled leaves.

A *structure* names one leaf of each component: the vehicle model's
(:class:`~ohmdrive.vehicle.base.ModelLeaves`), the controller's law
(:data:`~ohmdrive.control.base.ControllerLaw`), the reference's, and the sizes of the state
blocks. :func:`kernel` composes them into one RK4 stage in the order of
:func:`ohmdrive.sim.simulate` (speed, measurement, reference, sensors, nominal model,
controller, actuator with its faults, plant) and compiles that stage, the integration loop
and the online metrics with Numba; everything numeric (vehicle and tyre parameters, gains,
paths, speed profiles, fault rows, sensor noise) is data, packed by
:mod:`ohmdrive.sim.batch` from the same objects ``simulate`` runs. No equation is written
here: adding a model, controller or fault kind adds its own leaf, never an edit of this
module.

The per-scenario scalars (:class:`RunParams`) and metrics (:class:`RunMetrics`) are named
by the fields of those dataclasses; their columns are derived, not numbered by hand.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import importlib.util
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

from ohmdrive.compiled import LEAF_OPTIONS, compiled, constants_digest, source_digest
from ohmdrive.control.base import tracked_values
from ohmdrive.diagnosis.leaves import no_monitor, no_monitor_end
from ohmdrive.faults import actuator_rate, actuator_target
from ohmdrive.faults.effect import actuator_affine, held_angle
from ohmdrive.sensors import healthy_reading, sensed_channels
from ohmdrive.vehicle.base import ModelLeaves
from ohmdrive.vehicle.speed import speed_values


def no_reference(t: float, m: Any, p: Any, path: Any, out: Any) -> None:
    """The reference of an open-loop manoeuvre: NaN (scalar kernel).

    Parameters
    ----------
    t
        Time [s].
    m
        Measurement array.
    p
        Parameters (unused).
    path
        Packed path (unused).
    out
        Reference array.
    """
    for i in range(out.shape[0]):
        out[i] = math.nan


@dataclass(frozen=True)
class Structure:
    """What must match for scenarios to share a compiled kernel.

    Attributes
    ----------
    model
        The plant's leaves.
    law
        The controller's law.
    reference
        The reference's leaf (:func:`no_reference` for an open-loop manoeuvre).
    n_plant, n_actuator, n_controller
        Sizes of the state blocks.
    sensing
        Whether the sensors or sensor faults act (else the controller reads the truth).
    estimates
        Indices of the states the ``estimates`` failure check bounds.
    theta, h
        Indices of ``theta^`` and ``h^`` (-1: none).
    work
        Scratch floats of the law (:attr:`~ohmdrive.control.base.Controller.work_size`).
    monitor, monitor_end
        The fault monitor's stage and end-of-run leaves
        (:func:`~ohmdrive.diagnosis.leaves.monitor_stage`,
        :func:`~ohmdrive.diagnosis.leaves.monitor_end`;
        :func:`~ohmdrive.diagnosis.leaves.no_monitor` without ``[diagnosis]``).
    """

    model: ModelLeaves
    law: Callable[..., float]
    reference: Callable[..., None]
    n_plant: int
    n_actuator: int
    n_controller: int
    sensing: bool
    estimates: tuple[int, ...]
    theta: int
    h: int
    work: int
    monitor: Callable[..., None] = no_monitor
    monitor_end: Callable[..., None] = no_monitor_end


def kernel(structure: Structure) -> Callable[..., None]:
    """The compiled kernel of ``structure`` (loaded from Numba's on-disk cache, or compiled,
    on first use in the process).

    ``kernel(steps, dt, run, pm, pc, pr, path, speed, act, srows, bias, noise, z0, pmon,
    smon, bounds, slots, every, traces, out, status)`` integrates row ``i`` of every
    per-scenario array: :class:`~ohmdrive.sim.layout.RunParams` ``run``, the packed model,
    controller and reference parameters, path, speed profile, actuator-fault rows,
    sensor-fault rows, sensor bias and noise (``noise[i, k]``: step ``k``'s sample; one row
    when noise-free), initial state ``z0``, the fault monitor's packed parameters and state
    (:mod:`ohmdrive.diagnosis.packing`; the state is updated in place). It writes
    :class:`~ohmdrive.sim.layout.RunMetrics` into ``out``, failure bits into ``status`` and
    the decimated traces of rows with ``slots[i] >= 0`` into ``traces[slots[i]]``.

    Parameters
    ----------
    structure
        The structure.
    """
    return _load(structure)


@functools.cache
def _load(st: Structure) -> Callable[..., None]:
    """Bind ``st`` into a copy of :mod:`ohmdrive.sim._kernel` named by its digest, import it."""
    bindings = _bindings(st)
    digest = _digest(st)
    name = f"ohmdrive_kernel_{digest}"
    path = cache_dir() / f"{name}.py"
    if not path.exists():  # published once: Numba's index keys on the file's time and size
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(_TEMPLATE.read_text(encoding="utf-8"), encoding="utf-8")
        try:
            os.link(tmp, path)
        except FileExistsError:  # another process published it first
            pass
        except OSError:  # pragma: no cover - a file system without hard links
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # pragma: no cover - a file we just wrote
        raise OSError(f"cannot import the kernel {path}")
    module = importlib.util.module_from_spec(spec)
    module.__dict__.update(bindings)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    run_group: Callable[..., None] = module.run_group
    return run_group


_TEMPLATE = Path(__file__).with_name("_kernel.py")


def _leaves(st: Structure) -> dict[str, Callable[..., Any]]:
    """The plain leaves the template calls, by its global names."""
    return {"measure": st.model.measure, "rhs": st.model.rhs, "nominal": st.model.nominal,
            "law": st.law, "reference": st.reference, "speed_at": speed_values,
            "sense": sensed_channels, "affine": actuator_affine, "target": actuator_target,
            "rate": actuator_rate, "hold_at": held_angle, "monitor": st.monitor,
            "monitor_end": st.monitor_end, "tracked": tracked_values,
            "healthy": healthy_reading}


def _bindings(st: Structure) -> dict[str, Any]:
    """The template's globals for ``st``: compiled leaves and the block sizes."""
    ic = st.n_plant + st.n_actuator
    return {**{k: compiled(f) for k, f in _leaves(st).items()}, "n_plant": st.n_plant,
            "n_act": st.n_actuator, "ic": ic, "nz": ic + st.n_controller,
            "sensing": st.sensing, "estimates": np.array(st.estimates, dtype=np.int64),
            "i_theta": st.theta, "i_h": st.h, "work_size": st.work}


def _digest(st: Structure) -> str:
    """SHA-256 (20 hex digits) of the template, every leaf's source (with its callees'),
    the structure's sizes and the leaves' compile options: a change of any gives another
    kernel file."""
    h = hashlib.sha256(_TEMPLATE.read_bytes())
    h.update(_template_constants().encode())
    for key, fn in sorted(_leaves(st).items()):
        h.update(key.encode() + source_digest(fn).encode())
    h.update(repr((st.n_plant, st.n_actuator, st.n_controller, st.sensing, st.estimates,
                   st.theta, st.h, st.work, LEAF_OPTIONS, numba.__version__,
                   sys.version_info[:2])).encode())
    return h.hexdigest()[:20]


@functools.cache
def _template_constants() -> str:
    """:func:`~ohmdrive.compiled.constants_digest` of the constants the template imports
    (the layout's column indices: the template's text names them, their values change)."""
    tree = ast.parse(_TEMPLATE.read_text(encoding="utf-8"))
    values: dict[str, Any] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(
                "ohmdrive"):
            module = importlib.import_module(node.module)
            values.update({a.name: getattr(module, a.name) for a in node.names})
    return constants_digest(values, values)


def cache_dir() -> Path:
    """Where the kernel files and Numba's cache of them live: ``$OHMDRIVE_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/ohmdrive/kernels`` (``~/.cache``), else a temporary folder when that
    is not writable."""
    env = os.environ.get("OHMDRIVE_CACHE_DIR")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME",
                                                     Path.home() / ".cache")) / "ohmdrive"
    folder = base if env else base / "kernels"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
        return folder
    except OSError:
        fallback = Path(tempfile.gettempdir()) / f"ohmdrive-kernels-{os.getuid()}"
        fallback.mkdir(parents=True, exist_ok=True)
        return fallback
