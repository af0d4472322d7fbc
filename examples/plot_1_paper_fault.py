"""
Simulate the paper's steering fault
===================================

The paper's sine ``y_d = 4 sin t`` on the paper model with the fault of its Figs. 8-9
(effectiveness ``p`` and bias ``d`` switched on at ``t``), tracked by classic backstepping and
by the RBF fault-tolerant controller. The fault values are read from the shipped scenario.
"""

import matplotlib.pyplot as plt

from ohmdrive.describe import fault_text
from ohmdrive.metrics import compute_metrics
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario
from ohmdrive.sim import simulate

fig, (ax_y, ax_e) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), layout="constrained")
for controller in ("backstepping", "rbf-ftc"):
    s = load_scenario(scenario_path("paper-sine-fault"),
                      {"controller.kind": controller, "simulation.duration": 10.0})
    res = simulate(build_closed_loop(s), s.duration, s.dt)
    m = compute_metrics(res, s.settle_time)
    print(f"{controller:13s} RMS error after the fault: {m['rms_error_after_fault']:.4g} m")
    ax_y.plot(res.t, res["y"], label=controller)
    ax_e.plot(res.t, res["error"], label=controller)
ax_y.plot(res.t, res["y_ref"], "k", lw=2, alpha=0.3, label="reference")
ax_y.set(ylabel="y [m]", title=f"paper-sine-fault: {fault_text(s.fault)}")
ax_e.set(xlabel="t [s]", ylabel="error [m]", ylim=(-4, 4))
for ax in (ax_y, ax_e):
    ax.axvline(s.fault.t, color="0.3", ls=":")
    ax.legend(loc="lower left")
plt.show()
