"""The nonlinear H∞ regulator (33)–(34) as a real-time object backed by the C++ core."""

from __future__ import annotations

import numpy as np

from . import _validate as check
from .core import core_plant
from .params import PlantParams


class Regulator:
    """Observer-based nonlinear H∞ output feedback for the 2-DOF arm (paper (33)–(34)).

    ``ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1g1ᵀ − g2g2ᵀ] P ξ + Z C2ᵀ (y − q_d − ê)``, ``u = −g2(ξ)ᵀ P ξ``,
    ``τ = G(q_d) + u`` (formulation §7). The regulator state starts at ξ = 0.

    Parameters
    ----------
    design : Design, optional
        A synthesis result (:func:`nlhinf.synthesize`); supplies P, Z, gamma, q_d, rho and the
        nominal plant. Keyword arguments given as well override its fields.
    P, Z : array_like, shape (6, 6)
        Symmetric solutions of (13) and (14).
    gamma : float
        Attenuation level γ > 0.
    q_d : array_like, shape (2,)
        Target joint position [rad].
    nominal : PlantParams, optional
        The controller's model (the paper's arm by default).
    rho : float
        Weight of the position in z = [u; ρ e] (only used to report z). Default 1.45.

    Raises
    ------
    ValueError
        A matrix of the wrong shape, not finite or not symmetric; γ or ρ not > 0.

    Examples
    --------
    >>> import numpy as np, nlhinf
    >>> reg = nlhinf.Regulator(P=np.eye(6), Z=np.eye(6), gamma=350.0, q_d=(0.1, 0.3))
    >>> u = reg.step(y=(0.0, 0.0), dt=1e-3)   # u(ξ_k), then ξ advances one RK4 step
    """

    def __init__(self, design=None, *, P=None, Z=None, gamma=None, q_d=None, nominal=None, rho=None):
        if design is not None:
            P = design.P if P is None else P
            Z = design.Z if Z is None else Z
            gamma = design.gamma if gamma is None else gamma
            q_d = design.q_d if q_d is None else q_d
            nominal = design.plant if nominal is None else nominal
            rho = design.rho if rho is None else rho
        for name, value in (("P", P), ("Z", Z), ("gamma", gamma), ("q_d", q_d)):
            if value is None:
                raise TypeError(f"Regulator: {name} is required (pass a design or {name}=...)")
        nominal = PlantParams() if nominal is None else nominal
        if not isinstance(nominal, PlantParams):
            raise TypeError(f"nominal={nominal!r}: must be a PlantParams")
        self.nominal = nominal
        self.design = design
        self._core = _make_core(nominal, P, Z, gamma, q_d, 1.45 if rho is None else rho)

    @classmethod
    def _from_core(cls, core, nominal, design=None) -> "Regulator":
        obj = cls.__new__(cls)
        obj.nominal, obj.design, obj._core = nominal, design, core
        return obj

    # --- real-time use -------------------------------------------------------------------
    def step(self, y, dt) -> np.ndarray:
        """Sampled-data step at a sample instant: return u(ξ_k), then advance ξ by one RK4 step.

        Parameters
        ----------
        y : array_like, shape (2,)
            Measured absolute joint position q + w0 [rad], held over the step.
        dt : float
            Controller period [s], > 0.

        Returns
        -------
        numpy.ndarray, shape (2,)
            The control u to hold until the next sample; the torque is :meth:`torque` (u).
        """
        return self._core.step(y, dt)

    def control(self, xi=None) -> np.ndarray:
        """u = −g2(ξ)ᵀPξ (34) at ξ (default: the current state)."""
        return self._core.control(self._core.state if xi is None else xi)

    def rhs(self, xi, y) -> np.ndarray:
        """ξ̇ of (33) for the measured absolute position y."""
        return self._core.rhs(xi, y)

    def torque(self, u) -> np.ndarray:
        """Applied torque τ = G(q_d) + u (27) with the nominal gravity."""
        return self._core.torque(u)

    def reset(self, xi0=None) -> None:
        """Set ξ (default 0)."""
        self._core.reset(xi0)

    def copy(self) -> "Regulator":
        """An independent regulator with the same design and current state."""
        return Regulator._from_core(self._core.copy(), self.nominal, self.design)

    @property
    def state(self) -> np.ndarray:
        """ξ = (ê, v̂, F̂), shape (6,)."""
        return self._core.state

    @property
    def P(self) -> np.ndarray:
        return self._core.P

    @property
    def Z(self) -> np.ndarray:
        return self._core.Z

    @property
    def gamma(self) -> float:
        return self._core.gamma

    @property
    def rho(self) -> float:
        return self._core.rho

    @property
    def q_d(self) -> np.ndarray:
        return self._core.q_d

    def __repr__(self) -> str:
        return f"Regulator(gamma={self.gamma:g}, q_d={self.q_d.tolist()}, rho={self.rho:g})"


def _make_core(nominal, P, Z, gamma, q_d, rho):
    from . import _core

    n = nominal.dof
    P = check.symmetric_matrix(P, "P", 3 * n)
    Z = check.symmetric_matrix(Z, "Z", 3 * n)
    return _core.TwoLinkRegulator(core_plant(nominal), P, Z, check.positive(gamma, "gamma"),
                                  check.vector(q_d, "q_d", n), check.positive(rho, "rho"))
