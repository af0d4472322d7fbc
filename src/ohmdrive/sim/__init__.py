"""Closed-loop simulation with named signals."""

from ohmdrive.sim.result import SimulationResult
from ohmdrive.sim.simulate import ClosedLoop, simulate

__all__ = ["ClosedLoop", "SimulationResult", "simulate"]
