"""H∞ synthesis: the problem and its weights, its linearization, the Riccati equations (13)–(14), γ-iteration."""

from .closed_loop import implemented_closed_loop, linear_regulator
from .hinf import Design, GammaSearch, GammaTrial, closed_loop_matrix, gamma_iteration, residuals_of, synthesize
from .linearization import LinearModel, linearize
from .problem import Problem
from .weighted import weighted_design
from .weights import JointWeights, Weights

__all__ = [
    "Problem",
    "Weights",
    "JointWeights",
    "LinearModel",
    "linearize",
    "Design",
    "GammaSearch",
    "GammaTrial",
    "gamma_iteration",
    "synthesize",
    "residuals_of",
    "closed_loop_matrix",
    "implemented_closed_loop",
    "linear_regulator",
    "weighted_design",
]
