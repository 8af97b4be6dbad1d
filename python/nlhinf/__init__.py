"""nlhinf: nonlinear H∞ output-feedback regulators for manipulators with Dahl friction."""

from .errors import (DivergenceError, GammaTooSmallError, InfeasibleProblemError,
                     ParameterError, SynthesisError)
from .params import PAPER_Q_DESIRED, ArmParams, FrictionParams, PlantParams

__all__ = [
    "ArmParams", "FrictionParams", "PlantParams", "PAPER_Q_DESIRED",
    "ParameterError", "SynthesisError", "InfeasibleProblemError", "GammaTooSmallError",
    "DivergenceError",
]
