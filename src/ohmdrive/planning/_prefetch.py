"""Software prefetch for the compiled planner kernels (``llvm.prefetch``).

The banded Cholesky writes its factor once, front to back, and the back substitution reads
it once, back to front. On a long road the band leaves the L2 cache (10 km: 20 MB) and both
sweeps wait for memory although the next rows they need are known in advance. A prefetch a
few rows ahead hides that latency; it is only a hint (no effect on results, a no-op where
the target has no prefetch instruction). Measured in ``docs/planner.md`` ("Scaling").

numba's on-disk cache keys a kernel on the contents of its own source file only: after
editing this module, delete the kernels' cache (``*.nbi``/``*.nbc`` in the ``__pycache__``
next to ``_kernels.py``, or in ``NUMBA_CACHE_DIR``) so that they are rebuilt with it.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_I32 = ir.IntType(32)
_LOCALITY = 3  # keep in all cache levels
_DATA_CACHE = 1


def _prefetch_intrinsic(write: bool) -> Any:
    """An intrinsic ``f(array, i)`` that prefetches the cache line of ``array.flat[i]``
    (``array`` C-contiguous, ``i`` in range: no check, as a prefetch cannot fault)."""

    @intrinsic
    def prefetch(typingctx: Any, arr: Any, i: Any) -> Any:
        if not (
            isinstance(arr, types.Array) and arr.layout == "C" and isinstance(i, types.Integer)
        ):
            return None  # numba reports a typing error: C-contiguous array and an integer
        sig = types.void(arr, i)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            aryty = signature.args[0]
            ary = context.make_array(aryty)(context, builder, args[0])
            ptr = builder.gep(ary.data, [args[1]])
            i8p = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [i8p, _I32, _I32, _I32])
            fn = cgutils.get_or_insert_function(  # type: ignore[no-untyped-call]
                builder.module, fnty, "llvm.prefetch.p0i8"
            )
            flags = [ir.Constant(_I32, v) for v in (int(write), _LOCALITY, _DATA_CACHE)]
            builder.call(fn, [builder.bitcast(ptr, i8p), *flags])
            return context.get_dummy_value()

        return sig, codegen

    return prefetch


#: ``prefetch_read(a, i)``: the line holding ``a.flat[i]`` will be read soon.
prefetch_read = _prefetch_intrinsic(write=False)
#: ``prefetch_write(a, i)``: the line holding ``a.flat[i]`` will be written soon.
prefetch_write = _prefetch_intrinsic(write=True)
