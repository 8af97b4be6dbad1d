"""nlhinf: nonlinear H∞ output-feedback regulators for manipulators with Dahl friction.

The synthesis (linearization, Riccati equations (13)–(14), γ-iteration) runs on scipy; the
regulator (33)–(34) and the closed-loop simulation run in the C++ core ``nlhinf._core``.
"""

from .errors import (DivergenceError, GammaRangeError, GammaTooSmallError, InfeasibleProblemError,
                     ParameterError, SynthesisError)
from .params import PAPER_Q_DESIRED, ArmParams, FrictionParams, PlantParams
from .regulator import Regulator
from .scenario import Scenario, ScenarioError, load_scenario, paper_case
from .simulation import SimulationResult, simulate
from .batch import BatchResult, simulate_batch
from .linearization import LinearModel, linearize
from .synthesis import Design, GammaSearch, gamma_iteration, residuals_of, synthesize

__version__ = "0.1.0"

__all__ = [
    "ArmParams", "FrictionParams", "PlantParams", "PAPER_Q_DESIRED",
    "Regulator", "simulate", "SimulationResult", "simulate_batch", "BatchResult",
    "linearize", "LinearModel", "synthesize", "Design", "gamma_iteration", "GammaSearch", "residuals_of",
    "Scenario", "ScenarioError", "load_scenario", "paper_case",
    "ParameterError", "SynthesisError", "InfeasibleProblemError", "GammaTooSmallError", "GammaRangeError",
    "DivergenceError",
]
