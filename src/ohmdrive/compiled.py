"""Compiled leaf functions: one plain-Python definition, run compiled by both runners.

A component's equations are written once as plain scalar Python on float arrays (a
*leaf*). :func:`compiled` compiles a leaf with Numba, after compiling the ohmdrive functions
it calls (recursively), so that the object components used by
:func:`ohmdrive.sim.simulate` and the batch kernel composed by :mod:`ohmdrive.sim.compose`
execute the same machine code. Compilation is lazy and memoized per process.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import inspect
import operator
import textwrap
import types
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numba import types as ntypes
from numba.core import cgutils
from numba.extending import intrinsic

_NATIVE = ("numpy", "numba", "math")  # functions Numba compiles itself

#: Numba's options for every leaf. A leaf that allocates nothing (:func:`allocates`) runs
#: without Numba's reference-counting runtime: with it, each array a leaf receives or slices
#: is counted on entry and on every exit through calls into the runtime (a null test for
#: the kernel's borrowed views, but a call that spills every live register), about a sixth
#: of rbf-ftc's law (``benchmarks/bench_leaves.py``). Part of every kernel's cache key
#: (:func:`ohmdrive.sim.compose.kernel`).
LEAF_OPTIONS: tuple[tuple[str, Any], ...] = (("nogil", True), ("error_model", "numpy"))

#: Calls that make a NumPy array (by the called name).
_ALLOCATING_CALLS = frozenset({
    "array", "asarray", "ascontiguousarray", "copy", "empty", "empty_like", "full",
    "full_like", "ones", "ones_like", "zeros", "zeros_like", "arange", "linspace",
    "concatenate", "stack", "outer", "dot"})
_CONTAINERS = (ast.List, ast.ListComp, ast.Dict, ast.DictComp, ast.Set, ast.SetComp)


@functools.cache
def allocates(fn: Callable[..., Any]) -> bool:
    """Whether ``fn``'s own body builds a list, dict, set or NumPy array (read from its
    source): its compiled code, and that of what it calls (which may receive those), then
    needs Numba's runtime.

    A leaf missed here fails to compile ("NRT required but not enabled"): never silently.

    Parameters
    ----------
    fn
        A plain leaf function.
    """
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"not a plain function: {fn!r}")
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    for node in ast.walk(tree):
        if isinstance(node, _CONTAINERS):
            return True
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in _ALLOCATING_CALLS:
                return True
    return False


def _plain_callees(fn: types.FunctionType) -> dict[str, types.FunctionType]:
    """The plain Python functions ``fn`` calls by global name (those Numba needs compiled)."""
    out: dict[str, types.FunctionType] = {}
    for name in sorted(fn.__code__.co_names):
        obj = fn.__globals__.get(name)
        if isinstance(obj, types.FunctionType) and not str(obj.__module__).startswith(_NATIVE):
            out[name] = obj
    return out


def compiled(fn: Callable[..., Any]) -> Any:
    """``fn`` compiled with Numba (nopython, GIL released, NumPy error model:
    :data:`LEAF_OPTIONS`), without reference counting unless it or a caller on its path
    :func:`allocates`.

    Parameters
    ----------
    fn
        A plain scalar leaf function of ohmdrive (its callees compiled first).
    """
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"not a plain function: {fn!r}")
    return _compiled(fn, False)


@functools.cache
def _compiled(fn: types.FunctionType, counted: bool) -> Any:
    """``fn`` compiled with its callees; ``counted``: with Numba's runtime (a caller
    allocates, and may pass what it built)."""
    counted = counted or allocates(fn)
    callees = {name: _compiled(f, counted) for name, f in _plain_callees(fn).items()}
    target = fn
    if callees:
        target = types.FunctionType(fn.__code__, {**fn.__globals__, **callees}, fn.__name__,
                                    fn.__defaults__, fn.__closure__)
        target.__module__ = fn.__module__
        target.__qualname__ = fn.__qualname__
    options: dict[str, Any] = {**dict(LEAF_OPTIONS), "_nrt": counted}
    return numba.njit(**options)(target)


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
    h.update(constants_digest(fn.__code__.co_names, fn.__globals__).encode())
    return h.hexdigest()


def constants_digest(names: Any, namespace: dict[str, Any]) -> str:
    """SHA-256 of the values of the constants among ``names`` in ``namespace``: numbers,
    strings, tuples and arrays (Numba freezes them into the compiled code, so a changed
    column index must change a cache key too).

    Parameters
    ----------
    names
        Global names a function or module reads.
    namespace
        Where they are bound.
    """
    h = hashlib.sha256()
    for name in sorted(set(names)):
        value = namespace.get(name)
        if isinstance(value, np.ndarray):
            h.update(f"{name}={value.dtype}{value.shape}".encode() + value.tobytes())
        elif isinstance(value, (bool, int, float, str, tuple, frozenset)):
            h.update(f"{name}={value!r}".encode())
    return h.hexdigest()


def field_values(obj: Any) -> tuple[Any, ...]:
    """The fields of a flat parameter dataclass, in declaration order: its packed columns.

    A shallow :func:`dataclasses.astuple` (which deep-copies every value, a cost that
    dominated packing thousands of scenarios).

    Parameters
    ----------
    obj
        A dataclass instance whose fields are numbers.
    """
    cls: type = type(obj)
    return _fields_of(cls)(obj)


@functools.lru_cache(maxsize=256)
def _fields_of(cls: type) -> Callable[[Any], tuple[Any, ...]]:
    """A function giving the fields of an instance of the dataclass ``cls`` as a tuple (the
    field names looked up once per class, not at every call)."""
    names = tuple(f.name for f in dataclasses.fields(cls))
    if len(names) < 2:
        return lambda obj: tuple(getattr(obj, name) for name in names)
    return operator.attrgetter(*names)  # a tuple for two names or more


def _borrowed(typingctx: Any, array: Any) -> Any:
    """A view of ``array`` that holds no reference to its memory (compiled code only).

    Numba counts every reference to an array's memory with an atomic increment and
    decrement, and a leaf call passes and slices several arrays: in the batch kernel's inner
    loop those operations were the hottest instructions (about 10 % of the step once
    removed). A borrowed view (and every slice of it) carries no memory-info pointer, so its
    counting is a null test (code compiled without Numba's runtime, as the leaves and the
    kernel's loop, does not count at all: :func:`compiled`).
    The caller must keep ``array`` itself alive while the view is used.

    Parameters
    ----------
    typingctx
        Numba's typing context (supplied by Numba).
    array
        The array's type.
    """
    if not isinstance(array, ntypes.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        view = cgutils.create_struct_proxy(array)(  # type: ignore[no-untyped-call]
            context, builder, value=args[0])
        view.meminfo = cgutils.get_null_value(  # type: ignore[no-untyped-call]
            view.meminfo.type)
        return view._getvalue()

    return array(array), codegen


#: ``borrowed(array)``: a view of ``array`` without a reference to its memory (above).
borrowed: Any = intrinsic(_borrowed)


def field_columns(cls: type[Any]) -> dict[str, int]:
    """Column of each field of a flat parameter dataclass in its packed array (field order).

    Parameters
    ----------
    cls
        The dataclass.
    """
    return {f.name: i for i, f in enumerate(dataclasses.fields(cls))}
