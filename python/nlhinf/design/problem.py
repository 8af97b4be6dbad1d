"""The synthesis problem: one object that designs, regulators and reports refer to.

A :class:`Problem` holds the plant the design is for, the target q_d and the weights of the
H∞ problem: ρ in the paper's z = [u; ρ (q − q_d)] (28) or, in general, the :class:`Weights` on
both sides (formulation §10), ε of (13)–(14) and the joint speed v̄ of the describing-function
leak that makes the problem well posed (formulation §5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _validate as check
from ..errors import ParameterError
from ..models.plant import PAPER_Q_DESIRED, Plant
from .weights import JointWeights, Weights

#: ρ of the paper's study (1.45): the default error weight.
PAPER_RHO = 1.45

#: Largest accepted ρ and v̄: beyond it ρ² (in C1ᵀC1) or the leak are not representable sensibly.
WEIGHT_MAX = 1e100


@dataclass(frozen=True, eq=False)
class Problem:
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

    plant: Plant
    q_d: tuple
    rho: float | None = None
    eps: float = 0.8
    v_bar: float | tuple = 0.05
    weights: Weights | None = None
    joint_weights: JointWeights = field(init=False)  # set by __post_init__ (W_e resolved)

    def __post_init__(self):
        if not isinstance(self.plant, Plant):
            raise TypeError(f"plant={self.plant!r}: must be a Plant")
        if not self.plant.friction.has_state:  # nothing for the regulator to observe or the leak to act on
            raise ParameterError(
                "plant.friction",
                type(self.plant.friction).__name__,
                "the H∞ design needs a friction model with a state (Dahl, LuGre): design on a Dahl or LuGre "
                "model fitted to this plant",
            )
        n = self.plant.dof
        object.__setattr__(self, "q_d", tuple(check.vector(self.q_d, "q_d", n).tolist()))
        weights = Weights() if self.weights is None else self.weights
        if not isinstance(weights, Weights):
            raise TypeError(f"weights={weights!r}: must be a Weights (nlhinf.Weights)")
        rho: float | None
        if self.rho is not None or weights.e is None:
            rho = PAPER_RHO if self.rho is None else check.positive(self.rho, "rho")
            if rho > WEIGHT_MAX:
                raise ParameterError("rho", rho, f"must be <= {WEIGHT_MAX:g} (ρ² must be representable)")
            if weights.e is not None:
                raise ParameterError("rho", rho, "the error weight is given twice: give rho or weights.e, not both")
        joint = weights.resolve(n, rho if weights.e is None else None)
        if weights.e is not None:
            rho = float(joint.e[0]) if np.all(joint.e == joint.e[0]) and joint.e[0] > 0.0 else None
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "weights", weights)
        object.__setattr__(self, "joint_weights", joint)
        object.__setattr__(self, "eps", check.nonnegative(self.eps, "eps"))
        v_bar: float | tuple
        if check.ndim(self.v_bar) == 0:
            v_bar = check.nonnegative(self.v_bar, "v_bar")
            if v_bar > WEIGHT_MAX:
                raise ParameterError("v_bar", v_bar, f"must be <= {WEIGHT_MAX:g}")
        else:
            per_joint = tuple(check.nonnegative_vector(self.v_bar, "v_bar", n).tolist())
            if max(per_joint) > WEIGHT_MAX:
                raise ParameterError("v_bar", per_joint, f"every entry must be <= {WEIGHT_MAX:g}")
            v_bar = per_joint
        object.__setattr__(self, "v_bar", v_bar)

    @classmethod
    def paper(cls) -> Problem:
        """The paper's study: its plant, q_d = (0.1, 0.3), ρ = 1.45, ε = 0.8, v̄ = 0.05 rad/s."""
        return cls(Plant(), PAPER_Q_DESIRED)

    @property
    def dof(self) -> int:
        return self.plant.dof

    @property
    def v_bar_vector(self) -> np.ndarray:
        """v̄ as one entry per joint."""
        return np.full(self.dof, self.v_bar) if np.ndim(self.v_bar) == 0 else np.array(self.v_bar)

    def linearize(self):
        """The synthesis model (formulation §3, §5); see :func:`nlhinf.linearize`."""
        from .linearization import linearize

        return linearize(self)

    def gamma_iteration(self, gamma_range=None, rtol: float = 1e-4, max_iter: int = 100):
        """γ* by bisection; see :func:`nlhinf.gamma_iteration`."""
        from .hinf import gamma_iteration

        return gamma_iteration(self, gamma_range=gamma_range, rtol=rtol, max_iter=max_iter)

    def synthesize(self, gamma: float):
        """The verified design at γ; see :func:`nlhinf.synthesize`."""
        from .hinf import synthesize

        return synthesize(self, gamma)

    @property
    def paper_form(self) -> bool:
        """The paper's problem: z = [u; ρ e], unit disturbance weights, no integrator."""
        return self.joint_weights.paper_form

    @property
    def integral(self) -> bool:
        """Integral action (some W_i > 0): the synthesis state carries σ = ∫(q − q_d) dt."""
        return self.joint_weights.integral

    def with_weights(self, weights: Weights) -> Problem:
        """The same plant, target, ε and v̄ with other weights."""
        return Problem(
            self.plant,
            self.q_d,
            eps=self.eps,
            v_bar=self.v_bar,
            weights=weights,
            rho=None if weights.e is not None else self.rho,
        )

    def __repr__(self) -> str:
        rho = "None" if self.rho is None else f"{self.rho:g}"
        extra = "" if self.paper_form else f", weights={self.joint_weights!r}"
        return (
            f"Problem(plant={type(self.plant.arm).__name__}+{type(self.plant.friction).__name__}, q_d={self.q_d}, "
            f"rho={rho}, eps={self.eps:g}, v_bar={self.v_bar}{extra})"
        )
