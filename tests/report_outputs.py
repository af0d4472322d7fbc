"""The folders ``reproduce``, ``compare`` (reduced), a small sweep and ``simulate`` write,
made once per test session (``reports`` fixture in conftest.py) for the report tests."""

from __future__ import annotations

from pathlib import Path

from ohmdrive.cli import main
from ohmdrive.compare import Case, cases, compare

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
#: A reduced comparison: two controllers, one plant and speed, every fault, a short
#: sensitivity study (the full matrix takes a minute; the report code is the same).
COMPARE_CONTROLLERS = ("rbf-ftc", "backstepping")

SMALL_SWEEP = f"""
[sweep]
name = "report-small"
base = "{(SCEN / 'paper-sine-fault.toml').as_posix()}"
controllers = ["backstepping", "rbf-ftc"]
chunk_size = 6
samples = 2
seed = 5

[set]
"simulation.duration" = 3.0

[axes]
"fault.p" = {{min = 0.5, max = 1.0, num = 3}}
"fault.d" = {{values = [0.0, 0.4]}}
"fault.t" = {{min = 2.5, max = 2.9, random = "uniform"}}
"""


def reduced_cases() -> list[Case]:
    """The comparison cases of the reduced compare run."""
    keep = []
    for c in cases():
        if c.controller not in COMPARE_CONTROLLERS:
            continue
        if c.study == "matrix" and c.plant == "linear" and c.vx == 10.0:
            keep.append(c)
        elif c.study != "matrix" and (c.p in (1.0, 0.3) and c.d in (0.0, 0.05)):
            keep.append(c)
    return keep


def make_reports(root: Path) -> dict[str, Path]:
    """Run the commands into ``root``; return their output folders by name."""
    out = {"reproduce": root / "reproduce", "compare": root / "compare",
           "sweep": root / "sweep", "simulate": root / "simulate"}
    assert main(["reproduce", "--out", str(out["reproduce"]), "--quiet"]) == 0
    compare(out["compare"], 2, None, "ohmdrive compare (reduced, tests/report_outputs.py)",
            reduced_cases())
    spec = root / "small-sweep.toml"
    spec.write_text(SMALL_SWEEP)
    assert main(["sweep", str(spec), "--out", str(out["sweep"]), "--quiet"]) == 0
    assert main(["simulate", str(SCEN / "lane-change-fault.toml"), "--out",
                 str(out["simulate"]), "--set", "fault.p=0.5", "--quiet"]) == 0
    return out
