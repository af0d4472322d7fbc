"""The printed laws' blow-up instant is set by rounding (docs/paper-errata.md).

``paper-sine-fault`` with ``controller.law = "printed"`` and ``r1 = 1e-3`` diverges (theta^
crosses zero). The run is repeated with the RBF layer of the compiled law evaluated two ways
that agree to about 1e-15: the separable recurrence the law uses (:func:`ohmdrive.rbf.
rbf_axis`) and one exponential per centre. The instants at which the error passes the 50 m
bound are printed; at commit 364f5aa (NumPy's vectorised exponentials,
``RBFNetwork.activations``) the same run passed it at 15.55 s.

Usage: ``python benchmarks/printed_law_rounding.py``.
"""

from __future__ import annotations

import math
import types
from typing import Any

from ohmdrive.control import ftc
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario
from ohmdrive.sim import simulate


def direct_axis(x: float, lower: float, upper: float, step: float, n: int,
                inv_two_b2: float, ratio: float, out: Any) -> None:
    """``rbf_axis`` with one exponential per centre (no recurrence)."""
    for i in range(n):
        c = upper if i == n - 1 else lower + i * step
        if n == 1:
            c = 0.5 * (lower + upper)
        d = x - c
        out[i] = math.exp(-(d * d) * inv_two_b2)


def diverged_at(direct: bool) -> float | None:
    """The instant the printed-law run passes the divergence bound."""
    s = load_scenario(scenario_path("paper-sine-fault"),
                      {"controller.law": "printed", "controller.r1": 1e-3})
    loop = build_closed_loop(s)
    if direct:
        law = ftc.rbf_ftc_law
        mutant = types.FunctionType(law.__code__, {**law.__globals__, "rbf_axis": direct_axis},
                                    law.__name__)
        ftc.RBFFaultTolerantController.law = staticmethod(mutant)
    try:
        return simulate(loop, s.duration, s.dt).diverged_at
    finally:
        ftc.RBFFaultTolerantController.law = staticmethod(ftc.rbf_ftc_law)


def main() -> None:
    for name, direct in (("separable recurrence (the law's)", False),
                         ("one exponential per centre", True)):
        print(f"{name:34s} diverged at {diverged_at(direct)} s")


if __name__ == "__main__":
    main()
