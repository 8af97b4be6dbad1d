"""Simulation: the C++ closed loop for one run or a batch, and its one result type."""

from .implementation import Implementation
from .result import SimulationResult
from .simulate import simulate, simulate_batch

__all__ = ["Implementation", "SimulationResult", "simulate", "simulate_batch"]
