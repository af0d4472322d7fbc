"""Diagnosis-campaign figures (``ohmdrive diagnose``): ROC curves and delay distributions."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure


def roc_figure(summary: Mapping[str, Any], methods: tuple[str, ...]) -> Figure:
    """Detection probability against measured false alarms per hour, one panel per method,
    one curve per fault case, as the target interval (hence the threshold) moves.

    Parameters
    ----------
    summary
        :func:`ohmdrive.diagnosis.campaign.summarise`'s output.
    methods
        The detectors to draw.
    """
    fig = Figure(figsize=(5.0 * len(methods), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(methods), sharey=True))
    for ax, method in zip(axes, methods, strict=True):
        curve = summary[method]["roc"]
        # zero false alarms cannot sit on a log axis: drawn at half the smallest non-zero
        # rate seen, marked in the label
        rates = np.array(curve["false_alarms_per_hour"], dtype=float)
        floor = 0.5 * np.min(rates[rates > 0]) if np.any(rates > 0) else 1e-2
        x = np.where(rates > 0, rates, floor)
        for case in [k for k in curve if k not in ("interval", "false_alarms_per_hour")]:
            ax.plot(x, curve[case], marker="o", ms=3, lw=2.0 if case == "all" else 1.0,
                    color="black" if case == "all" else None, label=case)
        ax.set_xscale("log")
        ax.set_xlabel(f"false alarms per hour (0 drawn at {floor:.2g})")
        ax.set_title(method)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("detection probability")
    axes[-1].legend(fontsize=7, loc="lower right")
    return fig


def delay_figure(summary: Mapping[str, Any], methods: tuple[str, ...]) -> Figure:
    """Detection-delay distribution per fault case (box plots, log scale), per method.

    Parameters
    ----------
    summary
        :func:`ohmdrive.diagnosis.campaign.summarise`'s output.
    methods
        The detectors to draw.
    """
    fig = Figure(figsize=(9.0, 1.2 + 2.6 * len(methods)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(methods), 1, sharex=True))
    for ax, method in zip(axes, methods, strict=True):
        cases = summary[method]["cases"]
        names = list(cases)
        data = [np.maximum(cases[c]["delays"], 1e-3) if cases[c]["delays"] else [np.nan]
                for c in names]
        ax.boxplot(data, orientation="horizontal", whis=(5, 95))
        ax.set_yticks(range(1, len(names) + 1),
                      [f"{c} ({cases[c]['missed']}/{cases[c]['runs']} missed)" for c in names],
                      fontsize=7)
        ax.set_xscale("log")
        ax.axvline(0.5, color="tab:red", lw=1, ls="--")
        ax.set_title(f"{method}: detection delay (whiskers 5-95 %, red: 0.5 s target)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("detection delay [s]")
    return fig
