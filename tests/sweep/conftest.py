"""Shared helpers of the sweep tests: small sweep files written into tmp folders."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "paper-sine-fault.toml"

SMALL = f"""
[sweep]
name = "small"
base = "{BASE.as_posix()}"
controllers = ["backstepping", "rbf-ftc"]
chunk_size = 3

[set]
"simulation.duration" = 3.0

[axes]
"fault.p" = {{min = 0.5, max = 1.0, num = 3}}
"fault.d" = {{values = [0.0, 0.4]}}
"fault.t" = {{min = 2.5, max = 2.9, random = "uniform"}}

[traces]
scenarios = [4]
every = 50
"""


@pytest.fixture
def small_spec(tmp_path: Path) -> Path:
    """A 12-scenario sweep (3 p x 2 d x 2 random t) with both controllers, 3 s runs."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL.replace('chunk_size = 3', 'chunk_size = 3\nsamples = 2\nseed = 5'))
    return path
