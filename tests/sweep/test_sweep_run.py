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
