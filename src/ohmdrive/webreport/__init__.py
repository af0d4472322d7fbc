"""Self-contained HTML reports (``report.html``) of the commands: Bokeh plots, animations.

A layer above the core, like :mod:`ohmdrive.plots` and :mod:`ohmdrive.report`; the core
(vehicle, control, planning, sim, metrics) never imports it. The page builder is in
:mod:`ohmdrive.webreport.page`, the figures in :mod:`ohmdrive.webreport.figures`, the
pages of each command in :mod:`ohmdrive.webreport.reports`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ohmdrive.outputs import write_text_atomic

if TYPE_CHECKING:
    from ohmdrive.plots.animation import Animation
    from ohmdrive.progress import ProgressFactory
    from ohmdrive.report import Run
    from ohmdrive.sweep.spec import SweepSpec

REPORT = "report.html"


def drive_animation(run: Run, fps: float = 20.0,
                    progress_factory: ProgressFactory | None = None) -> Animation:
    """Render the top-down animation of a simulated run.

    Parameters
    ----------
    run
        The run.
    fps
        Frames per second.
    progress_factory
        Makes the per-frame progress callback, given the frame count.

    Returns
    -------
    Animation
        The frames.
    """
    from ohmdrive.plots.animation import frame_times, render, scene_from_signals

    scene = scene_from_signals(run.result, run.scenario)
    n = len(frame_times(float(scene.t[-1] - scene.t[0]), fps)[0])
    return render(scene, fps, progress=progress_factory(n) if progress_factory else None)


def write_simulate_report(folder: Path, run: Run, scenario_file: str | Path,
                          overrides: Mapping[str, Any], command: str,
                          progress_factory: ProgressFactory | None = None) -> Path:
    """Write ``scenario.toml``, ``run.json`` and ``report.html`` of ``ohmdrive simulate``.

    Parameters
    ----------
    folder
        The run folder (``trace.csv`` and ``metrics.json`` already written).
    run
        The simulated run.
    scenario_file
        The scenario file the run read.
    overrides
        The overrides applied to it.
    command
        The command line.
    progress_factory
        Progress of the animation's frames.

    Returns
    -------
    Path
        The report's path.
    """
    from ohmdrive.rundir import write_inputs
    from ohmdrive.webreport.reports import simulate_report

    text = write_inputs(folder, scenario_file, overrides, command)
    metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    from ohmdrive.plots.animation import encode

    anim = encode(drive_animation(run, progress_factory=progress_factory))
    path = folder / REPORT
    write_text_atomic(path, simulate_report(run, text, overrides, metrics, command, anim))
    return path


def write_compare_report(folder: Path, rows: Sequence[Mapping[str, Any]], base: Path,
                         description: str, command: str) -> Path:
    """Write ``report.html`` of ``ohmdrive compare`` beside ``compare.json``.

    Parameters
    ----------
    folder
        The output folder.
    rows
        The rows of ``compare.json``.
    base
        The base scenario file.
    description
        How the cases vary the base.
    command
        The command line.

    Returns
    -------
    Path
        The report's path.
    """
    from ohmdrive.webreport.reports import compare_report

    text = " ".join(description.split())
    path = folder / REPORT
    write_text_atomic(path, compare_report(rows, base.read_text(encoding="utf-8"), base.stem,
                                           text, command))
    return path


def write_sweep_report(folder: Path, table: Path, spec: SweepSpec, summary: Sequence[str],
                       command: str) -> Path:
    """Write ``report.html`` of ``ohmdrive sweep`` beside ``results.parquet``.

    Parameters
    ----------
    folder
        The output folder.
    table
        The sweep table (Parquet).
    spec
        The sweep.
    summary
        The summary lines the command printed.
    command
        The command line.

    Returns
    -------
    Path
        The report's path.
    """
    import pandas as pd

    from ohmdrive.webreport.reports import sweep_report

    df = pd.read_parquet(table)
    base = Path(spec.base_source)
    base_text = base.read_text(encoding="utf-8") if base.is_file() else None
    sweep_text = Path(spec.source).read_text(encoding="utf-8")
    path = folder / REPORT
    write_text_atomic(path, sweep_report(df, spec.name, sweep_text, base_text,
                                         spec.controllers, [a.key for a in spec.axes],
                                         spec.plot_axes, summary, command))
    return path
