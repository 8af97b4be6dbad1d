"""The nonlinear H∞ regulator (33)–(34) as a controller backed by the C++ core."""

from __future__ import annotations

import numpy as np

from ..design.hinf import Design
from ..models.plant import Plant
from .base import Controller, core_class


class HinfRegulator(Controller):
    """Observer-based nonlinear H∞ output feedback (paper (33)–(34), formulation §7).

    ``ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1g1ᵀ − g2g2ᵀ] P ξ + Z C2ᵀ (y − q_d − ê)``, ``u = −g2(ξ)ᵀ P ξ``,
    ``τ = G(q_d) + u``. ξ = (ê, v̂, ŝ) starts at 0 (the paper's choice). The observer carries
    the design's nominal plant, friction included.

    Parameters
    ----------
    design : Design
        A verified synthesis result (:func:`nlhinf.synthesize`): P, Z, γ and, through its
        problem, the nominal plant and q_d.

    Examples
    --------
    >>> import nlhinf
    >>> design = nlhinf.Problem.paper().synthesize(gamma=350.0)
    >>> reg = nlhinf.HinfRegulator(design)
    >>> tau = reg.step(y=(0.0, 0.0), dt=1e-3)   # τ_k = G(q_d) + u(ξ_k), then ξ advances
    """

    def __init__(self, design: Design):
        if not isinstance(design, Design):
            raise TypeError(f"design={design!r}: must be a Design (nlhinf.synthesize); "
                            "for given matrices use HinfRegulator.from_matrices")
        self.design = design
        self.rho = design.rho
        super().__init__(_make(design.plant, design.P, design.Z, design.gamma, design.q_d), design.plant)

    @classmethod
    def from_matrices(cls, model: Plant, q_d, P, Z, gamma: float) -> "HinfRegulator":
        """A regulator from given P, Z (3n × 3n, symmetric) and γ > 0 on a nominal ``model``
        (no verification that P, Z solve (13)–(14))."""
        if not isinstance(model, Plant):
            raise TypeError(f"model={model!r}: must be a Plant")
        obj = cls.__new__(cls)
        obj.design = None
        Controller.__init__(obj, _make(model, P, Z, gamma, q_d), model)
        return obj

    def rhs(self, xi, y) -> np.ndarray:
        """ξ̇ of (33) for the measured absolute position y."""
        return self._core.rhs(xi, y)

    def control(self, xi=None) -> np.ndarray:
        """u = −g2(ξ)ᵀPξ (34) at ξ (default: the current state)."""
        return self._core.control(self._core.state if xi is None else xi)

    @property
    def P(self) -> np.ndarray:
        return self._core.P

    @property
    def Z(self) -> np.ndarray:
        return self._core.Z

    @property
    def gamma(self) -> float:
        return self._core.gamma

    def __repr__(self) -> str:
        return f"HinfRegulator(gamma={self.gamma:g}, q_d={self.q_d.tolist()})"


def _make(model: Plant, P, Z, gamma, q_d):
    return core_class(model, "HinfRegulator")(nominal=model._core, P=P, Z=Z, gamma=gamma, q_d=q_d)
