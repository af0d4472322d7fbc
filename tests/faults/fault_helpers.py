"""Small inline scenarios for the fault tests (2 s runs)."""

from __future__ import annotations

from typing import Any

from ohmdrive.scenario import Scenario, build_closed_loop, parse_scenario
from ohmdrive.sim import SimulationResult, simulate


def scenario(faults: list[dict[str, Any]], model: str = "paper",
             controller: str = "backstepping", duration: float = 2.0,
             **extra: Any) -> dict[str, Any]:
    """A sine-tracking scenario with ``[[faults]]`` ``faults``."""
    data: dict[str, Any] = {
        "name": "f", "vehicle": {"model": model, "vx": 10.0},
        "reference": {"kind": "sine", "amplitude": 1.0, "omega": 1.0},
        "controller": {"kind": controller, "k1": 5.0, "k2": 10.0},
        "simulation": {"duration": duration, "dt": 1e-3},
        "faults": faults,
    }
    data.update(extra)
    return data


def run(data: dict[str, Any]) -> tuple[Scenario, SimulationResult]:
    """Parse and simulate."""
    s = parse_scenario(data)
    return s, simulate(build_closed_loop(s), s.duration, s.dt)
