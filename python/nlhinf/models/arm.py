"""Arms: the rigid-body part of the plant. :class:`TwoLinkArm` is the paper's (formulation §1).

An arm offers, at joint positions ``q`` and velocities ``v`` (each of shape ``(dof,)``):
``mass(q)``, ``coriolis(q, v)``, ``bias(q, v)`` (= C(q, v) v + G(q)), ``gravity(q)``,
``gravity_jacobian(q)`` and ``potential_energy(q)``, computed by the C++ core.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .. import _core
from ._core_model import CoreArm


@dataclass(frozen=True)
class TwoLinkArm(CoreArm):
    """Inertia and gravity coefficients of the paper's 2-DOF arm (vertical plane).

    ``M(q) = [[m11 + 2 b cos q2, m12 + b cos q2], [m12 + b cos q2, m22]]``,
    ``C(q, q̇) = b sin q2 [[-q̇2, -(q̇1 + q̇2)], [q̇1, 0]]`` (the Christoffel matrix of M, so a
    parameter variation keeps the model physical), ``G(q) = [g1 sin q1 + g2 sin(q1 + q2), g2 sin(q1 + q2)]``.

    The paper's arm is not a rigid serial chain (its constant part of M12, 0.76, exceeds M22, 0.62);
    the equations are used as printed.

    Parameters
    ----------
    m11, m12, m22 : float
        Constant parts of the inertia matrix [kg m²].
    b : float
        Coupling coefficient: M11 carries 2 b cos q2, M12 carries b cos q2 [kg m²].
    g1, g2 : float
        Gravity coefficients [N m].

    Raises
    ------
    ParameterError
        If M(q) is not positive definite for every q (checked at both extremes of cos q2, where
        det M is smallest) or a coefficient is not finite.
    TypeError
        If a coefficient is not a real number.
    """

    dof: ClassVar[int] = 2
    m11: float = 8.77
    m12: float = 0.76
    m22: float = 0.62
    b: float = 0.51
    g1: float = 74.48
    g2: float = 6.174

    def __post_init__(self):
        self._attach_core()
        for name in ("m11", "m12", "m22", "b", "g1", "g2"):
            object.__setattr__(self, name, getattr(self._core, name))

    def _make_core(self):
        return _core.TwoLinkArm(m11=self.m11, m12=self.m12, m22=self.m22, b=self.b, g1=self.g1, g2=self.g2)

    @property
    def joint_names(self) -> tuple:
        """Names of the joints (used in labels: q1, q2, ...)."""
        return ("1", "2")
