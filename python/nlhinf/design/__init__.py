"""H∞ synthesis: the problem, its linearization, the Riccati equations (13)–(14), γ-iteration."""

from .hinf import Design, GammaSearch, GammaTrial, closed_loop_matrix, gamma_iteration, residuals_of, synthesize
from .linearization import LinearModel, linearize
from .problem import Problem

__all__ = ["Problem", "LinearModel", "linearize", "Design", "GammaSearch", "GammaTrial", "gamma_iteration",
           "synthesize", "residuals_of", "closed_loop_matrix"]
