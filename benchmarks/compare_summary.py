"""The summary tables of ``docs/compare.md`` from an ``ohmdrive compare`` output folder.

Usage: ``ohmdrive compare --out DIR && python benchmarks/compare_summary.py DIR``. Prints:
the best controller per case (RMS lateral error), rbf-ftc against MPC, rbf-ftc against the
integral-action rivals under the fault cases, and the sensitivity tables.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

RIVALS = ("lqi", "smc-integral", "mpc-offset-free")


def _f(x: float) -> str:
    return "diverged" if not x < 1e3 else f"{x:.3f}"


def best_table(m: pd.DataFrame) -> None:
    print("| plant | vx [m/s] | fault | rbf-ftc RMS | rbf-ftc max after fault | best other RMS "
          "| rbf-ftc best? | left the lane |")
    print("|---|---|---|---|---|---|---|---|")
    for (plant, vx, fault), g in m.groupby(["plant", "vx", "fault"], sort=False):
        ftc = g[g.controller == "rbf-ftc"].iloc[0]
        others = g[g.controller != "rbf-ftc"].sort_values("rms_error")
        best = others.iloc[0]
        left = ", ".join(g[g.left_lane].controller) or "-"
        print(f"| {plant} | {vx:g} | {fault} | {_f(ftc.rms_error)} | "
              f"{_f(ftc.max_error_after_fault)} | {best.controller} {_f(best.rms_error)} | "
              f"{'yes' if ftc.rms_error <= best.rms_error else 'no'} | {left} |")


def versus(m: pd.DataFrame, kinds: tuple[str, ...], title: str) -> None:
    print(f"\n{title}: RMS / max after fault [m]\n")
    print("| plant | vx | fault | rbf-ftc | " + " | ".join(kinds) + " |")
    print("|---" * (4 + len(kinds)) + "|")
    for (plant, vx, fault), g in m.groupby(["plant", "vx", "fault"], sort=False):
        row = g.set_index("controller")
        cells = [f"{_f(row.loc[k].rms_error)} / {_f(row.loc[k].max_error_after_fault)}"
                 for k in ("rbf-ftc", *kinds)]
        print(f"| {plant} | {vx:g} | {fault} | " + " | ".join(cells) + " |")


def sensitivity(t: pd.DataFrame, study: str, col: str) -> None:
    s = t[t.study == study]
    values = list(dict.fromkeys(s[col]))
    print(f"\n{study}: max error after the fault [m]\n")
    print("| controller | " + " | ".join(f"{col} = {v:g}" for v in values) + " |")
    print("|---" * (1 + len(values)) + "|")
    for ctrl, g in s.groupby("controller", sort=False):
        print(f"| {ctrl} | " + " | ".join(_f(x) for x in g.max_error_after_fault) + " |")


def main() -> None:
    table = pd.read_csv(Path(sys.argv[1]) / "compare.csv")
    matrix = table[table.study == "matrix"]
    best_table(matrix)
    versus(matrix, ("mpc", "mpc-offset-free"), "rbf-ftc against MPC")
    versus(matrix[matrix.fault != "none"], RIVALS, "rbf-ftc against the integral-action rivals")
    sensitivity(table, "sensitivity-p", "p")
    sensitivity(table, "sensitivity-d", "d")
    mpc = matrix[matrix.controller.str.startswith("mpc")]
    print("\nMPC slack / fallback steps (matrix):",
          mpc.groupby("controller")[["mpc_slack_steps", "mpc_fallbacks"]].sum().to_dict())


if __name__ == "__main__":
    main()
