"""``ohmdrive sweep``: the subcommand, registered by :func:`add_sweep_parser`.

A layer above the core (it imports :mod:`ohmdrive.plots`), like :mod:`ohmdrive.report`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ohmdrive.errors import OhmdriveError, ScenarioError


def write_plots(table: Path, out: Path, controllers: tuple[str, ...],
                axes: tuple[str, ...]) -> list[Path]:
    """Heat map per controller and the error-distribution plot, next to the table."""
    import pandas as pd

    from ohmdrive.outputs import write_bytes_atomic
    from ohmdrive.plots.sweep import error_distribution_figure, heatmap_figure
    from ohmdrive.plots.tracking import png_bytes

    df = pd.read_parquet(table)
    written = []
    for ctrl in controllers:
        path = out / f"heatmap-{ctrl}.png"
        write_bytes_atomic(path, png_bytes(heatmap_figure(df, ctrl, axes[0], axes[1])))
        written.append(path)
    path = out / "error-distribution.png"
    write_bytes_atomic(path, png_bytes(error_distribution_figure(df)))
    written.append(path)
    return written


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a sweep file; write the table and plots."""
    from tqdm import tqdm

    from ohmdrive.sweep.runner import run_sweep, summary
    from ohmdrive.sweep.spec import load_sweep

    if args.workers is not None and args.scheduler is not None:
        raise ScenarioError("give --workers or --scheduler, not both", key="--workers")
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"must be >= 1, got {args.workers}", key="--workers")
    spec = load_sweep(args.sweep)
    bar: Any = None
    steps_done = [0.0]

    def start(total: int, done: int) -> None:
        nonlocal bar
        bar = tqdm(total=total, initial=done, desc=spec.name, unit="run", unit_scale=True,
                   disable=True if args.quiet else None, mininterval=0.5, file=sys.stderr,
                   dynamic_ncols=True)

    def progress(runs: int, steps: float) -> None:
        steps_done[0] += steps
        if bar is not None:
            elapsed = bar.format_dict.get("elapsed", 0.0) or 1e-9
            bar.set_postfix_str(f"{steps_done[0] / elapsed / 1e6:.3g}M steps/s", refresh=False)
            bar.update(runs)

    try:
        table = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                          progress=progress, on_start=start)
    finally:
        if bar is not None:
            bar.close()
    lines = summary(table, spec.controllers)
    for line in lines:
        print(line)
    if not args.no_plots:
        try:
            write_plots(table, Path(args.out), spec.controllers, spec.plot_axes)
        except OhmdriveError:
            raise
        from ohmdrive.provenance import command_line
        from ohmdrive.webreport import write_sweep_report

        write_sweep_report(Path(args.out), table, spec, lines,
                           command_line(getattr(args, "argv", None)))
    print(f"wrote {table}" + ("" if args.no_plots else ", plots and report.html"))
    return 0


def add_sweep_parser(sub: Any) -> None:
    """Register ``ohmdrive sweep`` on the CLI's subparsers."""
    p = sub.add_parser("sweep", help="run a parameter sweep (fault campaign)",
                       description="Run every scenario of a sweep file with every controller; "
                                   "write DIR/results.parquet, heat maps and the error "
                                   "distribution. Resumable: run the same command again.")
    p.add_argument("sweep", type=Path, help="sweep TOML file (docs/sweep.md)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="run chunks on a local Dask cluster of N processes (needs ohmdrive[dask])")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run chunks on an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--no-plots", action="store_true",
                   help="write the table only (no plots, no report.html)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
