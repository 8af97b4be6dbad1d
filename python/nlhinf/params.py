"""Parameter sets of the plant (formulation §1). Defaults are the paper's 2-DOF arm.

The arm is written with six coefficients so that a parameter variation keeps the model
physical: C stays the Christoffel matrix of M because both use the same ``b``.

    M(q) = [[m11 + 2 b cos q2, m12 + b cos q2], [m12 + b cos q2, m22]]
    C(q, q̇) = b sin q2 [[-q̇2, -(q̇1 + q̇2)], [q̇1, 0]]
    G(q) = [g1 sin q1 + g2 sin(q1 + q2), g2 sin(q1 + q2)]
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import ClassVar

import numpy as np

from . import _validate as check
from .errors import ParameterError


@dataclass(frozen=True)
class ArmParams:
    """Inertia and gravity coefficients of the paper's 2-DOF arm (vertical plane).

    Parameters
    ----------
    m11, m12, m22 : float
        Constant parts of the inertia matrix [kg m²].
    b : float
        Coupling coefficient: M11 carries 2 b cos q2, M12 carries b cos q2 [kg m²].
    g1, g2 : float
        Gravity coefficients [N m].
    """

    dof: ClassVar[int] = 2
    m11: float = 8.77
    m12: float = 0.76
    m22: float = 0.62
    b: float = 0.51
    g1: float = 74.48
    g2: float = 6.174

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, check.real_scalar(getattr(self, f.name), f"arm.{f.name}"))
        for name in ("m11", "m22"):
            check.positive(getattr(self, name), f"arm.{name}")
        # M(q) > 0 for every q: M22 > 0 and det M(q) > 0 at both extremes cos q2 = ±1
        # (det is a concave quadratic in cos q2, so its minimum over [-1, 1] is at an end).
        for c in (-1.0, 1.0):
            m11 = self.m11 + 2.0 * self.b * c
            m12 = self.m12 + self.b * c
            if m11 <= 0.0 or m11 * self.m22 - m12 * m12 <= 0.0:
                raise ParameterError("arm", self, f"M(q) must be positive definite for all q; fails at cos q2 = {c:+.0f}")

    def as_array(self) -> np.ndarray:
        """Coefficients in the order the C++ core expects: (m11, m12, m22, b, g1, g2)."""
        return np.array([self.m11, self.m12, self.m22, self.b, self.g1, self.g2])


@dataclass(frozen=True)
class FrictionParams:
    """Viscous + Dahl friction per joint (formulation §1, paper (23)–(26)).

    Parameters
    ----------
    fv : array_like, shape (n,)
        Viscous coefficients [N m s/rad], each ≥ 0.
    sigma1 : array_like, shape (n,)
        Dahl stiffness [N m/rad], each > 0.
    fc : array_like, shape (n,)
        Coulomb levels F_C [N m], each > 0.
    """

    fv: tuple = (1.0, 1.2)
    sigma1: tuple = (1.0, 1.0)
    fc: tuple = (5.0, 1.0)

    def __post_init__(self):
        n = len(np.atleast_1d(np.asarray(self.fv, dtype=object)))
        object.__setattr__(self, "fv", tuple(check.nonnegative_vector(self.fv, "friction.fv", n).tolist()))
        object.__setattr__(self, "sigma1", tuple(check.positive_vector(self.sigma1, "friction.sigma1", n).tolist()))
        object.__setattr__(self, "fc", tuple(check.positive_vector(self.fc, "friction.fc", n).tolist()))

    @property
    def dof(self) -> int:
        return len(self.fv)


@dataclass(frozen=True)
class PlantParams:
    """A whole plant: the arm and its friction. The paper's values by default."""

    arm: ArmParams = field(default_factory=ArmParams)
    friction: FrictionParams = field(default_factory=FrictionParams)

    def __post_init__(self):
        if not isinstance(self.arm, ArmParams):
            raise TypeError(f"arm={self.arm!r}: must be an ArmParams")
        if not isinstance(self.friction, FrictionParams):
            raise TypeError(f"friction={self.friction!r}: must be a FrictionParams")
        if self.friction.dof != self.arm.dof:
            raise ParameterError("friction", self.friction, f"must have {self.arm.dof} joints like the arm")

    @property
    def dof(self) -> int:
        return self.arm.dof

    def coefficients(self) -> dict[str, float]:
        """Every plant coefficient by name (``arm.m11`` … ``friction.fc[1]``)."""
        out = {f"arm.{f.name}": getattr(self.arm, f.name) for f in fields(self.arm)}
        for f in fields(self.friction):
            for i, value in enumerate(getattr(self.friction, f.name)):
                out[f"friction.{f.name}[{i}]"] = value
        return out

    def scaled(self, factors) -> "PlantParams":
        """This plant with every coefficient multiplied by a factor.

        Parameters
        ----------
        factors : float or mapping
            One factor for all coefficients (``1.05`` is +5 %), or a mapping from the names of
            :meth:`coefficients` to factors (missing names keep factor 1).
        """
        names = list(self.coefficients())
        if isinstance(factors, dict):
            unknown = set(factors) - set(names)
            if unknown:
                raise ParameterError("factors", sorted(unknown), f"unknown coefficient names; known: {names}")
            table = {k: check.positive(factors.get(k, 1.0), f"factors[{k!r}]") for k in names}
        else:
            f = check.positive(factors, "factors")
            table = dict.fromkeys(names, f)
        arm = replace(self.arm, **{f.name: getattr(self.arm, f.name) * table[f"arm.{f.name}"] for f in fields(self.arm)})
        fr = {}
        for f in fields(self.friction):
            fr[f.name] = tuple(v * table[f"friction.{f.name}[{i}]"] for i, v in enumerate(getattr(self.friction, f.name)))
        return PlantParams(arm, FrictionParams(**fr))

    def varied(self, kind: str = "+5%", seed: int | None = None, fraction: float = 0.05) -> "PlantParams":
        """A parameter variation of the paper's kind (formulation §8).

        Parameters
        ----------
        kind : {"+5%", "-5%", "random"}
            Every coefficient up by ``fraction``, down by it, or each one drawn uniformly in
            ``[1 - fraction, 1 + fraction]`` from ``numpy.random.default_rng(seed)``.
        seed : int, optional
            Seed of the random variation (required for ``"random"`` so runs repeat).
        fraction : float
            Size of the variation, 0.05 by default.
        """
        fraction = check.nonnegative(fraction, "fraction")
        if fraction >= 1.0:
            raise ParameterError("fraction", fraction, "must be < 1")
        if kind in ("+5%", "plus"):
            return self.scaled(1.0 + fraction)
        if kind in ("-5%", "minus"):
            return self.scaled(1.0 - fraction)
        if kind == "random":
            if seed is None:
                raise ParameterError("seed", seed, "a random variation needs an integer seed")
            rng = np.random.default_rng(seed)
            names = list(self.coefficients())
            draws = rng.uniform(1.0 - fraction, 1.0 + fraction, size=len(names))
            return self.scaled(dict(zip(names, draws.tolist())))
        raise ParameterError("kind", kind, 'must be "+5%", "-5%" or "random"')


PAPER_Q_DESIRED = (0.1, 0.3)  # target position of the paper's study [rad]
