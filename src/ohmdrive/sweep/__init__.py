"""Fault campaigns: sweep specs, chunked resumable runs (in-process or Dask), Parquet tables."""

from ohmdrive.sweep.runner import compute_chunk, run_sweep
from ohmdrive.sweep.spec import Axis, SweepSpec, load_sweep, parse_sweep

__all__ = ["Axis", "SweepSpec", "compute_chunk", "load_sweep", "parse_sweep", "run_sweep"]
