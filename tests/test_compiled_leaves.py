"""How :func:`ohmdrive.compiled.compiled` compiles a leaf: without Numba's reference
counting unless the leaf, or a caller on its path, allocates."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ohmdrive.compiled import allocates, compiled
from ohmdrive.control.ftc import rbf_ftc_law
from ohmdrive.diagnosis.leaves import ekf_predict, ekf_step, monitor_stage
from ohmdrive.rbf import rbf_axis


def _scaled(x: float, out: Any) -> None:
    for i in range(out.shape[0]):
        out[i] = x * i


def _sum_of_scaled(x: float, n: int) -> float:
    buf = np.empty(n)
    _scaled(x, buf)
    return float(buf.sum())


def _first_of_list(x: float) -> float:
    values = [x, 2.0 * x]
    return _head(values)


def _head(values: Any) -> float:
    return float(values[0])


def _runtime(dispatcher: Any) -> bool:
    return bool(dispatcher.targetoptions.get("_nrt", True))


def test_allocation_is_read_from_the_source() -> None:
    assert allocates(_sum_of_scaled) and allocates(_first_of_list)
    assert not allocates(_scaled) and not allocates(_head)
    assert not allocates(rbf_ftc_law) and not allocates(rbf_axis)
    assert allocates(ekf_predict)  # the EKF's Jacobian in Python lists


def test_leaves_that_allocate_nothing_run_without_reference_counts() -> None:
    assert not _runtime(compiled(rbf_ftc_law))
    assert not _runtime(compiled(_scaled))
    out = np.empty(4)
    compiled(_scaled)(1.5, out)
    np.testing.assert_array_equal(out, [0.0, 1.5, 3.0, 4.5])


def test_what_an_allocating_caller_calls_is_compiled_with_the_runtime() -> None:
    """``_head`` receives the list its caller built; ``_scaled`` the caller's array."""
    assert _runtime(compiled(_sum_of_scaled)) and _runtime(compiled(_first_of_list))
    assert math.isclose(compiled(_sum_of_scaled)(2.0, 4), 12.0)
    assert compiled(_first_of_list)(3.0) == 3.0
    callees = compiled(_first_of_list).py_func.__globals__
    assert _runtime(callees["_head"])
    # the same leaf compiled on its own stays without the runtime
    assert not _runtime(compiled(_head))
    ekf_globals = compiled(ekf_predict).py_func.__globals__
    assert _runtime(ekf_globals["ekf_step"])
    assert not _runtime(compiled(ekf_step))
    assert not _runtime(compiled(monitor_stage))  # it allocates nothing itself
