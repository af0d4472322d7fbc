"""The batch kernel's memory: every array it allocates is freed, none per step.

The loop runs without Numba's reference counting on the scratch arrays its caller
allocates (``integrate`` and ``run_one`` of ``sim/_kernel.py``), on borrowed views
(:func:`ohmdrive.compiled.borrowed`) of the batch's arrays; a mistake there would leak or
free early. Numba's runtime counts its allocations when
``NUMBA_NRT_STATS=1`` is set before it starts, so the check runs in a fresh process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SCRIPT = """
import json
from numba.core.runtime import rtsys
from ohmdrive.report import scenario_path
from ohmdrive.scenario import load_scenario
from ohmdrive.sim.batch import simulate_batch

def counts(duration, monitored):
    over = {"simulation.duration": duration}
    if monitored:
        over["diagnosis"] = {}
    s = load_scenario(scenario_path("lane-change-nonlinear"), over)
    simulate_batch([s], threads=1)  # loads (or compiles) the kernel
    before = rtsys.get_allocation_stats()
    simulate_batch([s] * 3, traces=[1], trace_every=10, threads=1)
    after = rtsys.get_allocation_stats()
    return {"alloc": after.alloc - before.alloc, "free": after.free - before.free,
            "mi_alloc": after.mi_alloc - before.mi_alloc,
            "mi_free": after.mi_free - before.mi_free}

print(json.dumps([counts(2.0, MONITORED), counts(4.0, MONITORED)]))
"""


@pytest.mark.parametrize("monitored", [False, True])
def test_the_kernel_frees_what_it_allocates_and_allocates_nothing_per_step(
        monitored: bool) -> None:
    """With the fault monitor too (its KF bank: the filter updates and tests of each
    10 ms block)."""
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    out = subprocess.run([sys.executable, "-c", f"MONITORED = {monitored}\n{SCRIPT}"],
                         env=env, check=True,
                         capture_output=True, text=True).stdout
    short, long = json.loads(out.strip().splitlines()[-1])
    for c in (short, long):
        assert c["alloc"] > 0  # the counters are on: the kernel's own arrays
        assert c["alloc"] == c["free"] and c["mi_alloc"] == c["mi_free"]
    assert long == short  # twice the steps, the same allocations: none per step
