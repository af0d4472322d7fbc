"""Compiled leaf functions: one plain-Python definition, run compiled by both runners.

A component's equations are written once as plain scalar Python on float arrays (a
*leaf*). :func:`compiled` compiles a leaf with Numba, after compiling the ohmdrive functions
it calls (recursively), so that the object components used by
:func:`ohmdrive.sim.simulate` and the batch kernel composed by :mod:`ohmdrive.sim.compose`
execute the same machine code. Compilation is lazy and memoized per process.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import types
from collections.abc import Callable
from typing import Any

import numba

_NATIVE = ("numpy", "numba", "math")  # functions Numba compiles itself


def _plain_callees(fn: types.FunctionType) -> dict[str, types.FunctionType]:
    """The plain Python functions ``fn`` calls by global name (those Numba needs compiled)."""
    out: dict[str, types.FunctionType] = {}
    for name in sorted(fn.__code__.co_names):
        obj = fn.__globals__.get(name)
        if isinstance(obj, types.FunctionType) and not str(obj.__module__).startswith(_NATIVE):
            out[name] = obj
    return out


@functools.cache
def compiled(fn: Callable[..., Any]) -> Any:
    """``fn`` compiled with Numba (nopython, GIL released, NumPy error model).

    Parameters
    ----------
    fn
        A plain scalar leaf function of ohmdrive (its callees compiled first).
    """
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"not a plain function: {fn!r}")
    callees = {name: compiled(f) for name, f in _plain_callees(fn).items()}
    target = fn
    if callees:
        target = types.FunctionType(fn.__code__, {**fn.__globals__, **callees}, fn.__name__,
                                    fn.__defaults__, fn.__closure__)
        target.__module__ = fn.__module__
        target.__qualname__ = fn.__qualname__
    return numba.njit(nogil=True, error_model="numpy")(target)


@functools.cache
def source_digest(fn: Callable[..., Any]) -> str:
    """SHA-256 of ``fn``'s source and, recursively, of the plain functions it calls by
    global name (what :func:`compiled` compiles with it).

    Parameters
    ----------
    fn
        A plain leaf function.
    """
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"not a plain function: {fn!r}")
    h = hashlib.sha256(inspect.getsource(fn).encode())
    for name, callee in _plain_callees(fn).items():
        h.update(name.encode() + source_digest(callee).encode())
    return h.hexdigest()
