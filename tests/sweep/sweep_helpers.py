"""Sweep files shared by the sweep tests."""

from __future__ import annotations

from pathlib import Path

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
