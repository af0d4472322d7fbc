"""
A small fault sweep
===================

A sweep file written inline: the paper's sine with faults on a 3 x 3 grid of effectiveness
``p`` and bias ``d``, both controllers, 4 s runs. ``run_sweep`` writes the resumable chunks and
the Parquet table; the heat map is the one ``ohmdrive sweep`` draws.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from ohmdrive.plots.sweep import heatmap_grid
from ohmdrive.report import scenario_path
from ohmdrive.sweep import load_sweep, run_sweep

folder = Path(tempfile.mkdtemp())
sweep_file = folder / "small.toml"
sweep_file.write_text(f"""
[sweep]
name = "gallery"
base = "{scenario_path('paper-sine-fault').as_posix()}"
controllers = ["backstepping", "rbf-ftc"]
chunk_size = 9

[set]
"simulation.duration" = 4.0

[axes]
"fault.p" = {{min = 0.4, max = 1.0, num = 3}}
"fault.d" = {{values = [0.0, 0.3, 0.6]}}
""")
table = run_sweep(load_sweep(sweep_file), folder / "out")
df = pd.read_parquet(table)
print(df.groupby("controller")["rms_error"].median())

fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
for ax, ctrl in zip(axes, ("backstepping", "rbf-ftc"), strict=True):
    grid = heatmap_grid(df, ctrl, "fault.p", "fault.d")
    mesh = ax.pcolormesh(grid.x_edges, grid.y_edges, grid.rms, cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="median RMS error [m]")
    ax.set(xlabel="fault.p", ylabel="fault.d [rad]", title=ctrl)
plt.show()
