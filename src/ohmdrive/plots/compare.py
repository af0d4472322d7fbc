"""Figures of ``ohmdrive compare``."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

_COLORS = {"rbf-ftc": "tab:blue", "backstepping": "tab:red", "lqr": "tab:green",
           "smc": "tab:purple", "stanley": "tab:orange", "pure-pursuit": "tab:brown",
           "lqi": "tab:olive", "smc-integral": "tab:pink", "mpc": "tab:gray",
           "mpc-offset-free": "tab:cyan"}


def error_bars_figure(matrix: pd.DataFrame) -> Figure:
    """RMS lateral error of each controller per fault, one panel per plant and speed."""
    combos = sorted({(str(plant), float(vx)) for plant, vx in
                     zip(matrix.plant.tolist(), matrix.vx.tolist(), strict=True)})
    fig = Figure(figsize=(11, 3.2 * len(combos)), layout="constrained")
    axes = fig.subplots(len(combos), 1, squeeze=False)[:, 0]
    faults = list(dict.fromkeys(matrix.fault))
    controllers = list(dict.fromkeys(matrix.controller))
    width = 0.8 / len(controllers)
    for ax, (plant, vx) in zip(axes, combos, strict=True):
        sub = matrix[(matrix.plant == plant) & (matrix.vx == vx)]
        for i, ctrl in enumerate(controllers):
            vals = [float(sub[(sub.controller == ctrl) & (sub.fault == f)].rms_error.iloc[0])
                    for f in faults]
            shown = np.clip(np.nan_to_num(vals, nan=1e3, posinf=1e3), 1e-4, 1e3)
            ax.bar(np.arange(len(faults)) + i * width, shown, width, label=ctrl,
                   color=_COLORS.get(ctrl), hatch="//" if i >= 6 else None)
        ax.set_yscale("log")
        ax.axhline(1.0, color="k", ls=":", lw=1, label="1 m: left the lane")
        ax.set_xticks(np.arange(len(faults)) + 0.4 - width / 2, faults)
        ax.set(ylabel="RMS lateral error [m]", title=f"{plant} plant, {vx:g} m/s")
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(ncol=6, fontsize=8, loc="upper left")
    return fig


def sensitivity_figure(sens: pd.DataFrame) -> Figure:
    """Largest lateral error after the fault against effectiveness p and bias d."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_p, ax_d = fig.subplots(1, 2)
    for ctrl in dict.fromkeys(sens.controller):
        sp = sens[(sens.study == "sensitivity-p") & (sens.controller == ctrl)]
        sd = sens[(sens.study == "sensitivity-d") & (sens.controller == ctrl)]
        ax_p.plot(sp.p, np.clip(sp.max_error_after_fault, 1e-4, 1e3), "o-", label=ctrl,
                  color=_COLORS.get(ctrl))
        ax_d.plot(sd.d, np.clip(sd.max_error_after_fault, 1e-4, 1e3), "o-", label=ctrl,
                  color=_COLORS.get(ctrl))
    ax_p.invert_xaxis()
    ax_p.set(xlabel="steering effectiveness p [-]", ylabel="max lateral error after fault [m]",
             yscale="log", title="effectiveness loss (d = 0), nonlinear plant, 10 m/s")
    ax_d.set(xlabel="steering bias d [rad]", ylabel="max lateral error after fault [m]",
             yscale="log", title="bias (p = 1), nonlinear plant, 10 m/s")
    for ax in (ax_p, ax_d):
        ax.axhline(1.0, color="k", ls=":", lw=1)
        ax.grid(alpha=0.3)
    ax_d.legend(fontsize=8)
    return fig
