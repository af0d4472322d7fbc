"""Simulations of the shipped scenarios, cached for the test session (each costs ~1-2 s)."""

from __future__ import annotations

from functools import cache
from typing import Any

from ohmdrive.report import Run, run_scenario, scenario_path
from ohmdrive.scenario import load_scenario


@cache
def cached_run(name: str, **overrides: Any) -> Run:
    """Simulate a shipped scenario once per session for the given overrides."""
    return run_scenario(load_scenario(scenario_path(name), dict(overrides)))


def run(name: str, **overrides: Any) -> Run:
    """``cached_run`` with dotted override keys written as ``fault__p``."""
    return cached_run(name, **{k.replace("__", "."): v for k, v in overrides.items()})
