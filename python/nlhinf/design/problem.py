"""The synthesis problem: one object that designs, regulators and reports refer to.

A :class:`Problem` holds the plant the design is for, the target q_d and the weights of the
H∞ problem: ρ in the paper's z = [u; ρ (q − q_d)] (28) or, in general, the :class:`Weights` on
both sides (formulation §10), ε of (13)–(14) and the joint speed v̄ of the describing-function
leak that makes the problem well posed (formulation §5). Its values and their checks are in
:mod:`nlhinf.design.problem_data`; here the design's calls on them.
"""

from __future__ import annotations

from dataclasses import dataclass

from .hinf import Design, GammaSearch, gamma_iteration, synthesize
from .linearization import LinearModel, linearize
from .problem_data import PAPER_RHO, WEIGHT_MAX, ProblemData

__all__ = ["PAPER_RHO", "WEIGHT_MAX", "Problem"]


@dataclass(frozen=True, eq=False, repr=False)
class Problem(ProblemData):
    """The H∞ regulation problem at a target (formulation §2–§6).

    Parameters
    ----------
    plant : Plant
        The plant designed for (the controller's nominal model).
    q_d : array_like, shape (n,)
        Target joint positions [rad], finite.
    rho : float, optional
        Weight of the position error in z = [u; ρ e]; in (0, 1e100]. Default 1.45 (the paper's),
        unless ``weights.e`` is given (then leave rho out: the error weight is given once).
    eps : float, optional
        ε ≥ 0 of (13)–(14). Default 0.8 (the paper's).
    v_bar : float or array_like of shape (n,), optional
        Joint speed [rad/s] of the describing-function leak Λ of the friction model, ≥ 0.
        Default 0.05. 0 is the literal paper, for which no γ works (formulation §4).
    weights : Weights, optional
        The general problem's weights (performance output, disturbance inputs, integral action;
        formulation §10). Default: the paper's, ``Weights()`` with W_e = ρ.

    Attributes
    ----------
    rho : float or None
        The error weight when it is one number for every joint (ρ of the paper), else None.
    joint_weights : JointWeights
        The weights per joint, W_e resolved.

    Raises
    ------
    ParameterError
        A value out of range, a weight of the wrong length, or ρ given twice (rho and weights.e).
    TypeError
        plant not a Plant, weights not a Weights.

    Examples
    --------
    >>> import nlhinf
    >>> problem = nlhinf.Problem(nlhinf.Plant(), q_d=(0.1, 0.3))
    >>> round(problem.gamma_iteration().gamma_star, 1)
    89.5
    """

    def linearize(self) -> LinearModel:
        """The synthesis model (formulation §3, §5); see :func:`nlhinf.linearize`."""
        return linearize(self)

    def gamma_iteration(self, gamma_range=None, rtol: float = 1e-4, max_iter: int = 100) -> GammaSearch:
        """γ* by bisection; see :func:`nlhinf.gamma_iteration`."""
        return gamma_iteration(self, gamma_range=gamma_range, rtol=rtol, max_iter=max_iter)

    def synthesize(self, gamma: float) -> Design:
        """The verified design at γ; see :func:`nlhinf.synthesize`."""
        return synthesize(self, gamma)
