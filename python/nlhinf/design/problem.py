"""The synthesis problem: one object that designs, regulators and reports refer to.

A :class:`Problem` holds the plant the design is for, the target q_d and the weights of the
paper's H∞ problem: ρ in z = [u; ρ (q − q_d)] (28), ε of (13)–(14) and the joint speed v̄ of the
describing-function leak that makes the problem well posed (formulation §5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..errors import ParameterError
from ..models.plant import PAPER_Q_DESIRED, Plant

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
        Weight of the position error in z = [u; ρ e]; in (0, 1e100]. Default 1.45 (the paper's).
    eps : float, optional
        ε ≥ 0 of (13)–(14). Default 0.8 (the paper's).
    v_bar : float or array_like of shape (n,), optional
        Joint speed [rad/s] of the describing-function leak Λ of the friction model, ≥ 0.
        Default 0.05. 0 is the literal paper, for which no γ works (formulation §4).

    Examples
    --------
    >>> import nlhinf
    >>> problem = nlhinf.Problem(nlhinf.Plant(), q_d=(0.1, 0.3))
    >>> problem.gamma_iteration().gamma_star      # doctest: +SKIP
    89.50...
    """

    plant: Plant
    q_d: tuple
    rho: float = 1.45
    eps: float = 0.8
    v_bar: float | tuple = 0.05

    def __post_init__(self):
        if not isinstance(self.plant, Plant):
            raise TypeError(f"plant={self.plant!r}: must be a Plant")
        n = self.plant.dof
        object.__setattr__(self, "q_d", tuple(check.vector(self.q_d, "q_d", n).tolist()))
        rho = check.positive(self.rho, "rho")
        if rho > WEIGHT_MAX:
            raise ParameterError("rho", rho, f"must be <= {WEIGHT_MAX:g} (ρ² must be representable)")
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "eps", check.nonnegative(self.eps, "eps"))
        if check.ndim(self.v_bar) == 0:
            v_bar = check.nonnegative(self.v_bar, "v_bar")
            if v_bar > WEIGHT_MAX:
                raise ParameterError("v_bar", v_bar, f"must be <= {WEIGHT_MAX:g}")
        else:
            v_bar = tuple(check.nonnegative_vector(self.v_bar, "v_bar", n).tolist())
            if max(v_bar) > WEIGHT_MAX:
                raise ParameterError("v_bar", v_bar, f"every entry must be <= {WEIGHT_MAX:g}")
        object.__setattr__(self, "v_bar", v_bar)

    @classmethod
    def paper(cls) -> "Problem":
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

    def __repr__(self) -> str:
        return (f"Problem(plant={type(self.plant.arm).__name__}+{type(self.plant.friction).__name__}, q_d={self.q_d}, "
                f"rho={self.rho:g}, eps={self.eps:g}, v_bar={self.v_bar})")
