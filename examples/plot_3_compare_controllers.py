"""
Compare controllers on the lane change
======================================

A small slice of ``ohmdrive compare``: the lane change on the nonlinear plant at 10 m/s with
the effectiveness-and-bias fault at mid-manoeuvre, each controller with its own tuning. The
full matrix (every controller, fault, plant and speed) is the ``ohmdrive compare`` command.
"""

import matplotlib.pyplot as plt

from ohmdrive.compare import FAULTS, Case, run_case

p, d = FAULTS["both"]
rows = [run_case(Case("matrix", c, "both", "nonlinear", 10.0, p, d))
        for c in ("rbf-ftc", "backstepping", "lqr")]
for r in rows:
    print(f"{r['controller']:13s} RMS error {r['rms_error']:.4g} m, "
          f"max after the fault {r['max_error_after_fault']:.4g} m, "
          f"left the lane: {r['left_lane']}")

fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
ax.bar([r["controller"] for r in rows], [r["rms_error"] for r in rows], color="tab:blue")
ax.set(yscale="log", ylabel="RMS lateral error [m]",
       title=f"nonlinear plant, 10 m/s, fault p = {p:g}, d = {d:g} rad")
plt.show()
