"""Structural detectability/isolability of the bicycle model with faultdiagnosistoolbox.

The linear bicycle with global lateral position (eqs. 1-2, ``Y' = vx psi + vy``), a lagged
steering actuator and three sensors, with one fault each: ``fa`` (actuator: any change of the
command-to-wheel map, e.g. eq. 10's p and d), ``fy``, ``fpsi``, ``fr`` (additive sensor
faults). Prints the MSO sets' fault-signature matrix and the single-fault isolability
matrices (mixed and integral causality). Needs ``pip install faultdiagnosistoolbox``
(docs/diagnosis.md). Run: ``python benchmarks/structural_diagnosis.py``.
"""

from __future__ import annotations

import faultdiagnosistoolbox as fdt
import numpy as np
import sympy as sym

FAULTS = ["fa", "fy", "fpsi", "fr"]


def model() -> fdt.DiagnosisModel:
    x = ["Y", "vy", "psi", "r", "delta", "dY", "dvy", "dpsi", "dr", "ddelta"]
    z = ["u", "yY", "ypsi", "yr"]
    pars = ["vx", "a22", "a24", "a42", "a44", "g1", "g2", "bw"]
    s = {n: sym.Symbol(n) for n in x + z + FAULTS + pars}
    rels = [
        -s["dY"] + s["vx"] * s["psi"] + s["vy"],  # e1: kinematics (linearised)
        -s["dvy"] + s["a22"] * s["vy"] + s["a24"] * s["r"] + s["g1"] * s["delta"],  # eq. (1)
        -s["dpsi"] + s["r"],  # e3
        -s["dr"] + s["a42"] * s["vy"] + s["a44"] * s["r"] + s["g2"] * s["delta"],  # eq. (2)
        -s["ddelta"] + s["bw"] * (s["u"] + s["fa"] - s["delta"]),  # actuator (eq. 10 + lag)
        fdt.DiffConstraint("dY", "Y"),
        fdt.DiffConstraint("dvy", "vy"),
        fdt.DiffConstraint("dpsi", "psi"),
        fdt.DiffConstraint("dr", "r"),
        fdt.DiffConstraint("ddelta", "delta"),
        -s["yY"] + s["Y"] + s["fy"],  # sensors
        -s["ypsi"] + s["psi"] + s["fpsi"],
        -s["yr"] + s["r"] + s["fr"],
    ]
    return fdt.DiagnosisModel({"type": "Symbolic", "x": x, "f": FAULTS, "z": z,
                               "parameters": pars, "rels": rels}, name="bicycle")


def main() -> None:
    m = model()
    msos = m.MSO()
    fsm = np.asarray(m.FSM(msos), dtype=int)
    print(f"{len(msos)} MSO sets (equations 0-based: e0-e4 dynamics/actuator, e5-e9 "
          "derivatives, e10-e12 sensors y, psi, r)")
    print("MSO equations | " + " ".join(f"{f:>5}" for f in FAULTS))
    for eqs, row in zip(msos, fsm, strict=True):
        print(f"{sorted(int(e) for e in eqs)!s:<40} | " + " ".join(f"{v:>5}" for v in row))
    for causality in ("mixed", "int"):
        im = np.asarray(m.IsolabilityAnalysis(causality=causality), dtype=int)
        print(f"isolability ({causality} causality), im[i, j] = 1: fault i can NOT be "
              "isolated from fault j (the toolbox's convention; the diagonal is 1)")
        print("      " + " ".join(f"{f:>5}" for f in FAULTS))
        for f, row in zip(FAULTS, im, strict=True):
            print(f"{f:>5} " + " ".join(f"{v:>5}" for v in row))
    print("detectability:", m.DetectabilityAnalysis())


if __name__ == "__main__":
    main()
