"""Run a sweep in resumable, atomically written chunks; in-process or on Dask.

Output folder layout::

    DIR/sweep.json                     manifest: spec digest, sizes (written first)
    DIR/chunks/chunk-000012.parquet    one per chunk, written atomically when it completes
    DIR/traces/scenario-000007-rbf-ftc.parquet   requested traces (before their chunk file)
    DIR/results.parquet                all chunks in order, written at the end

A chunk exists completely or not at all, so a killed run started again with the same
command skips the finished chunks and computes the rest; the final table is the same as that
of an uninterrupted run. A folder whose manifest has another digest is refused.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ohmdrive.errors import OhmdriveError, OutputError, ScenarioError
from ohmdrive.outputs import ensure_writable_dir, write_bytes_atomic, write_text_atomic
from ohmdrive.scenario import Scenario
from ohmdrive.sim.batch import (
    BATCH_METRICS,
    DIAGNOSIS_METRICS,
    check_batchable,
    default_threads,
    failure_reason,
    simulate_batch,
)
from ohmdrive.sweep.spec import SweepSpec, spec_from_payload

MANIFEST = "sweep.json"
RESULTS = "results.parquet"
SCHEDULER_TIMEOUT = 5.0  # s, to reach an existing Dask scheduler
Progress = Callable[[int, float], None]  # (runs done now, scenario-steps done now)


def _flatten(data: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _flatten(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(data, list):
        yield prefix, json.dumps(data)
    else:
        yield prefix, data


def compute_chunk(payload: dict[str, Any], k: int, threads: int | None = None
                  ) -> tuple[bytes, dict[str, bytes], float]:
    """Simulate chunk ``k`` of a sweep (a pure function of its arguments: runs anywhere).

    Parameters
    ----------
    payload
        The sweep (:meth:`SweepSpec.payload`).
    k
        Chunk number.
    threads
        Threads of the batch kernel (default: all).

    Returns
    -------
    table : bytes
        The chunk's rows as a Parquet file: ``scenario``, ``controller``, every axis, every
        other scenario input (dotted keys), the metrics, ``failed``, ``failure``,
        ``fail_time``; scenario-major, controllers in the spec's order.
    traces : dict of str to bytes
        Parquet files of the requested traces in this chunk, by file name.
    steps : float
        Scenario-steps integrated.
    """
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    spec = spec_from_payload(payload)
    draws = spec.random_values() if spec.random_axes else None
    ids = list(spec.chunk_range(k))
    scenarios: list[Scenario] = []
    rows: list[dict[str, Any]] = []
    trace_idx: list[int] = []
    for i in ids:
        values = spec.axis_values(i, draws)
        for ctrl in spec.controllers:
            s = spec.build(values, ctrl)
            if i in spec.trace_scenarios:
                trace_idx.append(len(scenarios))
            scenarios.append(s)
            data = spec.scenario_data(values, ctrl)
            inputs = {key: v for key, v in _flatten(data)
                      if key not in values and key != "controller.kind"}
            axis = {key: json.dumps(v) if isinstance(v, list | dict) else v
                    for key, v in values.items()}  # an array axis value as JSON text
            rows.append({"scenario": i, "controller": ctrl, **axis, **inputs})
    res = simulate_batch(scenarios, bounds=spec.failure, traces=trace_idx,
                         trace_every=spec.trace_every, threads=threads or 1)
    df = pd.DataFrame(rows)
    for name in BATCH_METRICS:
        df[name] = res.metrics[name]
    if any(s.diagnosis is not None for s in scenarios):  # [diagnosis]: the monitor's report
        for name in DIAGNOSIS_METRICS:
            # a label or null: typed as text even in a chunk that isolates nothing, so
            # that the chunks' tables merge
            df[name] = (pd.Series(res.isolated(), dtype="string") if name == "isolated"
                        else res.metrics[name])
    df["failed"] = res.failed
    df["failure"] = res.reasons()
    df["fail_time"] = res.fail_time
    table = pa.Table.from_pandas(df, preserve_index=False)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    traces = {}
    for j in trace_idx:
        tdf = res.traces[j]
        name = f"scenario-{rows[j]['scenario']:06d}-{rows[j]['controller']}.parquet"
        tb = io.BytesIO()
        pq.write_table(pa.Table.from_pandas(tdf, preserve_index=False), tb)
        traces[name] = tb.getvalue()
    steps = float(sum(round(s.duration / s.dt) for s in scenarios))
    return buf.getvalue(), traces, steps


def validate_runs(spec: SweepSpec) -> None:
    """Check that every run of the sweep is a valid scenario the batch runner accepts.

    Parameters
    ----------
    spec
        The sweep.

    Raises
    ------
    ScenarioError
        Naming the sweep file, the run's axis values and what is wrong.
    """
    draws = spec.random_values() if spec.random_axes else None
    for i in range(spec.n_scenarios):
        values = spec.axis_values(i, draws)
        for ctrl in spec.controllers:
            scenario = spec.build(values, ctrl)
            try:
                check_batchable(scenario)
            except OhmdriveError as exc:
                where = ", ".join(f"{k}={v!r}" for k, v in values.items())
                raise ScenarioError(f"scenario {i} ({where}, controller={ctrl!r}) cannot run: "
                                    f"{exc.key + ': ' if exc.key else ''}{exc.message}",
                                    key="axes", file=spec.source) from None


def chunk_path(out: Path, k: int) -> Path:
    """File of chunk ``k``.

    Parameters
    ----------
    out
        The sweep folder.
    k
        Chunk number.
    """
    return out / "chunks" / f"chunk-{k:06d}.parquet"


def _prepare(spec: SweepSpec, out: Path) -> list[int]:
    """Check or write the manifest; return the chunks still to do."""
    folder = ensure_writable_dir(out)
    manifest = folder / MANIFEST
    digest = spec.digest()
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError):
            raise OutputError("holds an unreadable sweep manifest: use another --out folder",
                              file=str(manifest)) from None
        if old.get("digest") != digest:
            if old.get("name") != spec.name:
                raise OutputError(f"holds the results of another sweep ({old.get('name')!r});"
                                  " use another --out folder", file=str(folder))
            raise OutputError(f"the sweep spec {spec.source} changed since the partial run in "
                              "this folder: use another --out folder or delete this one",
                              file=str(folder))
    else:
        if (folder / "chunks").exists() or (folder / RESULTS).exists():
            raise OutputError("holds sweep results without a manifest: use another --out "
                              "folder", file=str(folder))
        write_text_atomic(manifest, json.dumps({
            "format": 1, "name": spec.name, "digest": digest, "spec": spec.source,
            "scenarios": spec.n_scenarios, "controllers": list(spec.controllers),
            "chunk_size": spec.chunk_size, "chunks": spec.n_chunks}, indent=2) + "\n")
    (folder / "chunks").mkdir(exist_ok=True)
    if spec.trace_scenarios:
        (folder / "traces").mkdir(exist_ok=True)
    return [k for k in range(spec.n_chunks) if not chunk_path(folder, k).exists()]


def _store(out: Path, k: int, table: bytes, traces: dict[str, bytes]) -> None:
    for name, data in traces.items():
        write_bytes_atomic(out / "traces" / name, data)
    write_bytes_atomic(chunk_path(out, k), table)  # last: marks the chunk complete


def _dask_client(workers: int | None, scheduler: str | None) -> Any:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise OhmdriveError("needs the optional Dask extra: pip install 'ohmdrive[dask]'",
                            key="--scheduler" if scheduler else "--workers") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT}s")  # type: ignore[no-untyped-call]
        except Exception as exc:  # OSError, TimeoutError, ValueError for a bad address
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise OhmdriveError(f"cannot reach the Dask scheduler at {scheduler!r} within "
                                f"{SCHEDULER_TIMEOUT:g} s ({reason})",
                                key="--scheduler") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1,  # type: ignore[no-untyped-call]
                           processes=True, dashboard_address=None)
    return Client(cluster)  # type: ignore[no-untyped-call]


def run_sweep(spec: SweepSpec, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, threads: int | None = None,
              progress: Progress | None = None,
              on_start: Callable[[int, int], None] | None = None) -> Path:
    """Run (or resume) a sweep and write ``out/results.parquet``.

    Parameters
    ----------
    spec
        The validated sweep.
    out
        Output folder (see the module docstring).
    workers
        Run the chunks on a Dask ``LocalCluster`` of this many worker processes.
    scheduler
        Run the chunks on an existing Dask cluster (address of its scheduler).
    threads
        Threads of the in-process runner (default: the CPUs available).
    progress
        Called as chunks complete with the runs and scenario-steps they held.
    on_start
        Called once with (runs in the sweep, runs already done) before any work.

    Returns
    -------
    Path
        The results table.

    Raises
    ------
    OhmdriveError
        The folder holds another sweep, the scheduler cannot be reached, Dask is missing.
    """
    folder = Path(out)
    validate_runs(spec)  # every run, before anything is written: no partial output
    todo = _prepare(spec, folder)
    n_ctrl = len(spec.controllers)
    if on_start is not None:
        done = sum(len(spec.chunk_range(k)) for k in range(spec.n_chunks) if k not in todo)
        on_start(spec.n_scenarios * n_ctrl, done * n_ctrl)
    payload = spec.payload()
    if todo and (workers is not None or scheduler is not None):
        client = _dask_client(workers, scheduler)
        try:
            from dask.distributed import as_completed

            futures = {client.submit(compute_chunk, payload, k, 1, pure=False): k
                       for k in todo}
            for fut in as_completed(futures):  # type: ignore[no-untyped-call]
                k = futures[fut]
                table, traces, steps = fut.result()
                _store(folder, k, table, traces)
                if progress is not None:
                    progress(len(spec.chunk_range(k)) * n_ctrl, steps)
        finally:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None and workers is not None:
                cluster.close()
    else:
        n_threads = threads or default_threads()
        for k in todo:
            table, traces, steps = compute_chunk(payload, k, n_threads)
            _store(folder, k, table, traces)
            if progress is not None:
                progress(len(spec.chunk_range(k)) * n_ctrl, steps)
    return _assemble(spec, folder)


def _assemble(spec: SweepSpec, folder: Path) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(chunk_path(folder, k)) for k in range(spec.n_chunks)]
    table = pa.concat_tables(tables)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    target = folder / RESULTS
    write_bytes_atomic(target, buf.getvalue())
    return target


def summary(table_path: str | Path, controllers: Sequence[str]) -> list[str]:
    """One line per controller: runs, failures, median and worst RMS error.

    Parameters
    ----------
    table_path
        The sweep table (Parquet).
    controllers
        The controllers, in order.
    """
    import pandas as pd

    df = pd.read_parquet(table_path)
    lines = []
    for ctrl in controllers:
        d = df[df["controller"] == ctrl]
        rms = d["rms_error"].to_numpy(dtype=float)
        ok = np.isfinite(rms)
        med = float(np.median(rms[ok])) if ok.any() else math.nan
        worst = float(np.max(rms[ok])) if ok.any() else math.nan
        reasons = d.loc[d["failed"], "failure"].value_counts().to_dict()
        lines.append(f"{ctrl}: {len(d)} runs, {int(d['failed'].sum())} failed "
                     f"({', '.join(f'{k} {v}' for k, v in reasons.items()) or 'none'}), "
                     f"rms_error median {med:.4g} m, max {worst:.4g} m")
    return lines


def timed(fn: Callable[[], Path]) -> tuple[Path, float]:
    """Run ``fn`` and return its result and wall time [s].

    Parameters
    ----------
    fn
        The function to time.
    """
    t0 = time.perf_counter()
    result = fn()
    return result, time.perf_counter() - t0


__all__ = ["compute_chunk", "failure_reason", "run_sweep", "summary"]
