"""Running sweeps: table contents, kill-and-resume, backend equality (Dask LocalCluster)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ohmdrive.metrics import METRIC_NAMES, compute_metrics
from ohmdrive.scenario import build_closed_loop
from ohmdrive.sim import simulate
from ohmdrive.sweep import load_sweep, run_sweep
from ohmdrive.sweep.runner import chunk_path


def test_table_rows_and_values(small_spec: Path, tmp_path: Path) -> None:
    spec = load_sweep(small_spec)
    table = pq.read_table(run_sweep(spec, tmp_path / "out", threads=2)).to_pandas()
    assert len(table) == 12 * 2
    assert list(table["scenario"]) == [i for i in range(12) for _ in range(2)]
    assert list(table["controller"][:2]) == ["backstepping", "rbf-ftc"]
    for col in ("fault.p", "fault.d", "fault.t", "vehicle.vx", "controller.k1",
                "simulation.duration", "rms_error", "max_error", "rms_error_after_fault",
                "peak_steer", "peak_steer_cmd", "peak_steer_rate", "failed", "failure",
                "fail_time"):
        assert col in table.columns
    # Row 9 (scenario 4, rbf-ftc) equals the single simulator's metrics.
    row = table.iloc[9]
    values = spec.axis_values(4)
    assert (row["scenario"], row["controller"]) == (4, "rbf-ftc")
    assert row["fault.p"] == values["fault.p"] and row["fault.t"] == values["fault.t"]
    s = spec.build(values, "rbf-ftc")
    expected = compute_metrics(simulate(build_closed_loop(s), s.duration, s.dt), s.settle_time)
    assert expected["diverged"] is bool(row["failure"] == "diverged")
    for name in METRIC_NAMES:
        assert row[name] == pytest.approx(expected[name], rel=1e-9)
    # failures: flag and reason agree
    assert (table["failed"] == (table["failure"] != "")).all()
    # requested traces, decimated: 3 s / 1 ms / 50 + 1 samples
    for ctrl in spec.controllers:
        tr = pq.read_table(tmp_path / "out" / "traces" / f"scenario-000004-{ctrl}.parquet")
        assert tr.num_rows == 3000 // 50 + 1


def _sweep_cmd(spec: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "ohmdrive.cli", "sweep", str(spec), "--out", str(out),
            "--quiet", "--no-plots"]


def test_killed_sweep_resumes_to_the_same_table(small_spec: Path, tmp_path: Path) -> None:
    # 12 chunks of one scenario: slow enough to be killed between chunks.
    text = small_spec.read_text().replace("chunk_size = 3", "chunk_size = 1")
    spec_file = tmp_path / "one.toml"
    spec_file.write_text(text)
    spec = load_sweep(spec_file)
    reference = pq.read_table(run_sweep(spec, tmp_path / "ref", threads=1))
    out = tmp_path / "killed"
    proc = subprocess.Popen(_sweep_cmd(spec_file, out), env={**os.environ})
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        done = sum(chunk_path(out, k).exists() for k in range(spec.n_chunks))
        if done >= 2:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = sum(chunk_path(out, k).exists() for k in range(spec.n_chunks))
    assert 2 <= done < spec.n_chunks, "the kill must land mid-sweep"
    assert not (out / "results.parquet").exists()
    subprocess.run(_sweep_cmd(spec_file, out), check=True, env={**os.environ})
    resumed = pq.read_table(out / "results.parquet")
    assert resumed.equals(reference)
    pairs = list(zip(resumed["scenario"].to_pylist(), resumed["controller"].to_pylist(),
                     strict=True))
    assert len(pairs) == len(set(pairs)) == spec.n_scenarios * len(spec.controllers)
    assert not list(out.rglob("*.tmp"))


def test_dask_local_cluster_gives_the_same_table(small_spec: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    spec = load_sweep(small_spec)
    local = pq.read_table(run_sweep(spec, tmp_path / "local", threads=2))
    dask = pq.read_table(run_sweep(spec, tmp_path / "dask", workers=2))
    assert dask.equals(local)
    assert np.isfinite(dask["rms_error"].to_numpy()).all()


def test_cli_writes_table_and_plots(small_spec: Path, tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    from ohmdrive.cli import main

    out = tmp_path / "cli"
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("backstepping: 12 runs")
    for name in ("results.parquet", "heatmap-backstepping.png", "heatmap-rbf-ftc.png",
                 "error-distribution.png"):
        assert (out / name).stat().st_size > 0
    # rerun: everything is done, nothing recomputed, same table
    before = pq.read_table(out / "results.parquet")
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert pq.read_table(out / "results.parquet").equals(before)


def test_failure_outline_follows_cell_edges() -> None:
    from ohmdrive.plots.sweep import _outline

    mask = np.array([[True, False], [True, True]])  # rows: y, columns: x
    edges = np.array([0.0, 1.0, 2.0])
    segs = {tuple(map(tuple, s)) for s in _outline(mask, edges, edges)}
    # an L of three cells has a perimeter of 8 unit edges
    assert len(segs) == 8
    assert ((1.0, 0.0), (1.0, 1.0)) in segs  # between the failed (0,0) and the free (0,1)
    assert ((0.0, 0.0), (0.0, 1.0)) in segs  # the border


def test_random_axes_are_binned_for_the_heat_map() -> None:
    from ohmdrive.plots.sweep import _cells

    grid = np.repeat([0.5, 0.75, 1.0], 4)
    cells, values = _cells(grid)
    assert list(values) == [0.5, 0.75, 1.0] and (cells == grid).all()
    rnd = np.linspace(0.0, 1.0, 101)
    cells, values = _cells(rnd)
    assert len(values) == 20 and values[0] == pytest.approx(0.025)
    assert cells[0] == values[0] and cells[-1] == values[-1]  # the ends fall in the end bins
    assert set(np.unique(cells)) <= set(values)


def test_heat_map_marks_exactly_the_failed_cells_on_a_constructed_frame() -> None:
    """Most cells fail (as in small-speed-gain's rbf-ftc): the hatch covers exactly the
    failed cells, never the healthy 1e-4 m ones, and the outline is the boundary of the
    union of the failed cells (shapely), drawn unclipped above the frame."""
    import pandas as pd
    from matplotlib.collections import LineCollection
    from shapely.geometry import LineString, box
    from shapely.ops import unary_union

    from ohmdrive.plots.sweep import heatmap_figure

    xs, ys = [10.0, 20.0, 30.0], [2.0, 4.0, 6.0, 8.0]
    healthy = {(10.0, 2.0), (10.0, 4.0), (20.0, 4.0), (10.0, 8.0)}
    rows = [{"controller": "rbf-ftc", "vx": x, "k1": y,
             "rms_error": 1e-4 if (x, y) in healthy else (np.nan if x == 30.0 else 5.0),
             "failed": (x, y) not in healthy} for x in xs for y in ys]
    fig = heatmap_figure(pd.DataFrame(rows), "rbf-ftc", "vx", "k1")
    ax = fig.axes[0]
    hatched = {(p.get_x() + p.get_width() / 2, p.get_y() + p.get_height() / 2)
               for p in ax.patches if p.get_gid() == "failed-cell"}
    failed = {(x, y) for x in xs for y in ys if (x, y) not in healthy}
    assert {(round(a, 9), round(b, 9)) for a, b in hatched} == failed
    (outline,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert outline.get_clip_on() is False and outline.get_zorder() > ax.spines["left"].zorder
    region = unary_union([box(x - 5, y - 1, x + 5, y + 1) for x, y in failed])
    segs = [LineString(s) for s in outline.get_segments()]
    assert all(region.boundary.buffer(1e-9).contains(s) for s in segs)
    assert sum(s.length for s in segs) == pytest.approx(region.boundary.length, rel=1e-12)


def test_example_sweep_with_the_realistic_tuning_fails_nowhere(tmp_path: Path) -> None:
    """sweeps/small-speed-gain.toml (docs/sweep.md): with the recommended configuration
    (preview 0.2 s, anti-windup "both") 0 of 24 rbf-ftc runs fail (16 of 24 with the paper's
    laws), median RMS error of the CG 6.44 mm."""
    import pandas as pd

    from ohmdrive.sweep import load_sweep
    from ohmdrive.sweep.runner import run_sweep

    spec = load_sweep(Path(__file__).resolve().parents[2] / "sweeps" / "small-speed-gain.toml")
    df = pd.read_parquet(run_sweep(spec, tmp_path / "out", threads=2))
    ftc = df[df["controller"] == "rbf-ftc"]
    assert len(ftc) == 24 and int(ftc["failed"].sum()) == 0
    assert int(df[df["controller"] == "backstepping"]["failed"].sum()) == 0
    assert float(ftc["rms_error"].median()) == pytest.approx(6.442e-3, rel=0.01)
    assert float(ftc["rms_error"].max()) == pytest.approx(2.292e-2, rel=0.01)
