"""The H∞ problem's data and its checks, without the design methods.

:class:`ProblemData` holds what :class:`~nlhinf.Problem` holds (plant, target, weights, ε, v̄) and
checks it; :class:`~nlhinf.Problem` (``design/problem.py``) adds the calls into the design. The
modules that take a problem (linearization, synthesis) read it here, so they do not import the
facade that calls them (no import circle).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from .. import _validate as check
from ..errors import ParameterError
from ..models.plant import PAPER_Q_DESIRED, Plant
from .weights import JointWeights, Weights

#: ρ of the paper's study (1.45): the default error weight.
PAPER_RHO = 1.45

#: Largest accepted ρ and v̄: beyond it ρ² (in C1ᵀC1) or the leak are not representable sensibly.
WEIGHT_MAX = 1e100

#: The class of the problem at hand (Problem): what paper() and with_weights() return.
SameProblem = TypeVar("SameProblem", bound="ProblemData")


def checked_rho(rho) -> float:
    """ρ of z = [u; ρ e], checked: > 0, and ρ² representable."""
    rho = check.positive(rho, "rho")
    if rho > WEIGHT_MAX:
        raise ParameterError("rho", rho, f"must be <= {WEIGHT_MAX:g} (ρ² must be representable)")
    return rho


@dataclass(frozen=True, eq=False)
class ProblemData:
    """The values of an H∞ regulation problem, checked; see :class:`~nlhinf.Problem` (the class to use)."""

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
            rho = PAPER_RHO if self.rho is None else checked_rho(self.rho)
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
    def paper(cls: type[SameProblem]) -> SameProblem:
        """The paper's study: its plant, q_d = (0.1, 0.3), ρ = 1.45, ε = 0.8, v̄ = 0.05 rad/s."""
        return cls(Plant(), PAPER_Q_DESIRED)

    @property
    def dof(self) -> int:
        return self.plant.dof

    @property
    def v_bar_vector(self) -> np.ndarray:
        """v̄ as one entry per joint."""
        return np.full(self.dof, self.v_bar) if np.ndim(self.v_bar) == 0 else np.array(self.v_bar)

    @property
    def paper_form(self) -> bool:
        """The paper's problem: z = [u; ρ e], unit disturbance weights, no integrator."""
        return self.joint_weights.paper_form

    @property
    def integral(self) -> bool:
        """Integral action (some W_i > 0): the synthesis state carries σ = ∫(q − q_d) dt."""
        return self.joint_weights.integral

    def with_weights(self: SameProblem, weights: Weights) -> SameProblem:
        """The same plant, target, ε and v̄ with other weights."""
        return type(self)(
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
