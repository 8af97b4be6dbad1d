"""Friction models per joint: :class:`DahlFriction` (the paper's), :class:`LuGreFriction` and the
stateless :class:`SigmoidFriction`.

Each is evaluated by the C++ core (``cpp/include/nlhinf/friction/``, one class per model of the
core's list ``friction/models.hpp``) and offers for synthesis its linear blocks at rest with the
describing-function leak at a joint speed v̄ (formulation §5), :meth:`linear_blocks`. Dahl and
LuGre have one state per joint (Dahl: the friction force Fd; LuGre: the bristle deflection z);
the sigmoid has none (its n state slots of the plant stay 0, labelled "unused").

Every model is a frozen dataclass whose fields are the C++ model's parameters, in its order, and
is listed by :func:`friction_models` under its scenario name (``[friction] model = "dahl"``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from .. import _core
from .. import _validate as check
from ._core_model import CoreBacked


def _tuple(values) -> tuple:
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class FrictionModel(CoreBacked):
    """Base of the friction models: the C++ twin made from the fields, the fields read back."""

    #: The model's class in nlhinf._core (its parameters are this dataclass's fields).
    core_type: ClassVar[type]
    #: ``[friction] model = ...`` in scenario files.
    scenario_name: ClassVar[str]
    #: Label of the friction state ("F" for Dahl's Fd, "z" for LuGre).
    state_name: ClassVar[str]
    #: False for a stateless model: its n state slots stay 0; designs that need a friction state refuse it.
    has_state: ClassVar[bool] = True
    #: True for stiff bristles (LuGre): the core sub-steps and updates their state exponentially (C++ ``stiff``).
    stiff: ClassVar[bool] = False

    _registry: ClassVar[dict[str, type[FrictionModel]]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        FrictionModel._registry[cls.scenario_name] = cls

    def __post_init__(self):
        self._attach_core()
        for name in self.parameters():
            object.__setattr__(self, name, _tuple(getattr(self._core, name)))

    def _make_core(self):
        return self.core_type(**{name: getattr(self, name) for name in self.parameters()})

    @classmethod
    def parameters(cls) -> tuple[str, ...]:
        """The parameter names (the dataclass fields), each one value per joint."""
        return tuple(f.name for f in fields(cls))

    @property
    def dof(self) -> int:
        return self._core.dof

    @check.finite_result
    def evaluate(self, v, s, w2):
        """(ṡ, F): the rate of the friction state and the friction torque at v, s, w2."""
        return self._core.evaluate(v, s, w2)

    def linear_blocks(self, v_bar) -> dict:
        """Diagonals of the linearization at rest with the leak at v̄ (formulation §5).

        ``ṡ ≈ rate_v·v + rate_s·s + rate_w2·w2`` and ``F ≈ torque_v·v + torque_s·s + torque_w2·w2``;
        ``rate_s = −Λ``, the describing-function leak. ``v_bar`` is a float or one per joint, ≥ 0.
        """
        if check.ndim(v_bar) == 0:  # one speed for every joint: a real number (not bool, not complex)
            v_bar = np.full(self.dof, check.real_scalar(v_bar, "v_bar"))
        return self._core.linear_blocks(v_bar)

    @check.finite_result
    def stored_energy(self, s) -> float:
        """The storage of the friction state (Dahl: Σ s²/2σ1; LuGre: Σ σ0 z²/2)."""
        return self._core.stored_energy(s)


@dataclass(frozen=True)
class DahlFriction(FrictionModel):
    """Viscous + Dahl friction per joint (formulation §1, paper (23)–(26)): the paper's values by default.

    ``F = fv q̇ + Fd``, ``Ḟd = σ1 q̇ − σ1 |q̇| Fd / FC + w2``.

    Parameters
    ----------
    fv : array_like, shape (n,)
        Viscous coefficients [N m s/rad], each ≥ 0.
    sigma1 : array_like, shape (n,)
        Dahl stiffness [N m/rad], each > 0.
    fc : array_like, shape (n,)
        Coulomb levels F_C [N m], each > 0.
    """

    core_type: ClassVar[type] = _core.DahlFriction
    scenario_name: ClassVar[str] = "dahl"
    state_name: ClassVar[str] = "F"
    fv: tuple = (1.0, 1.2)
    sigma1: tuple = (1.0, 1.0)
    fc: tuple = (5.0, 1.0)


@dataclass(frozen=True)
class LuGreFriction(FrictionModel):
    """LuGre friction per joint (Canudas de Wit, Olsson, Åström, Lischinsky 1995).

    ``ż = q̇ − σ0 |q̇| z / g(q̇) + w2/σ0``, ``g(v) = FC + (FS − FC) exp(−(v/vs)²)``,
    ``F = σ0 z + σ1 ż + σ2 q̇``. The disturbance w2 is a friction force rate [N m/s], as for Dahl.
    Realistic bristles (σ0 = 1e5 … 1e8) are stiff: the plant advances z of a sliding joint with an exponential
    update at each step's mid-point velocity (see ``cpp/include/nlhinf/friction/lugre.hpp``) and sub-steps
    while joints stick (their bristle spring, √(σ0/m)), stable and accurate at dt = 1 ms.

    Parameters
    ----------
    sigma0 : array_like, shape (n,)
        Bristle stiffness [N m/rad], > 0.
    sigma1 : array_like, shape (n,)
        Bristle damping [N m s/rad], ≥ 0.
    sigma2 : array_like, shape (n,)
        Viscous coefficient [N m s/rad], ≥ 0.
    fc, fs : array_like, shape (n,)
        Coulomb and static friction levels [N m], 0 < fc ≤ fs.
    vs : array_like, shape (n,)
        Stribeck velocity [rad/s], > 0.
    """

    core_type: ClassVar[type] = _core.LuGreFriction
    scenario_name: ClassVar[str] = "lugre"
    state_name: ClassVar[str] = "z"
    stiff: ClassVar[bool] = True
    sigma0: tuple = (1e5, 1e5)
    sigma1: tuple = (316.0, 316.0)
    sigma2: tuple = (1.0, 1.2)
    fc: tuple = (5.0, 1.0)
    fs: tuple = (6.0, 1.5)
    vs: tuple = (0.01, 0.01)

    def advance(self, v0, v1, w2, h, z) -> np.ndarray:
        """z after a time h of a step whose velocity goes from v0 to v1: the exponential update at
        the mid-point velocity (see ``cpp/include/nlhinf/friction/lugre.hpp``)."""
        return self._core.advance(v0, v1, w2, h, z)


@dataclass(frozen=True)
class SigmoidFriction(FrictionModel):
    """Smooth Coulomb–viscous sigmoid friction per joint, stateless (Gaz et al., RA-L 2019).

    ``F = φ1/(1 + e^{−φ2 (q̇ + φ3)}) − φ1/(1 + e^{−φ2 φ3}) + fv q̇``: zero at rest, increasing in q̇
    (so F q̇ ≥ 0). Identified on a Franka Emika Panda; the defaults are its joints 1 and 2. The
    model has no friction state: the plant keeps its n friction-state slots (the layout x = (e, v, s)
    of every plant) at 0, labelled ``unused``, and w2 enters nothing. An H∞ :class:`~nlhinf.Problem`
    and :class:`~nlhinf.FrictionObserverPD` need a friction state and refuse this model as their
    model: design on a Dahl or LuGre model fitted to the plant (the true form stays unknown to them),
    and simulate that design on the sigmoid plant.

    Parameters
    ----------
    phi1 : array_like, shape (n,)
        Level [N m], each ≥ 0 (the Coulomb span between q̇ → −∞ and q̇ → +∞).
    phi2 : array_like, shape (n,)
        Steepness [s/rad], each > 0.
    phi3 : array_like, shape (n,)
        Velocity offset [rad/s], finite.
    fv : array_like, shape (n,), optional
        Viscous coefficients [N m s/rad], each ≥ 0; default 0 for every joint.
    """

    core_type: ClassVar[type] = _core.SigmoidFriction
    scenario_name: ClassVar[str] = "sigmoid"
    state_name: ClassVar[str] = "unused"
    has_state: ClassVar[bool] = False
    phi1: tuple = (0.54615, 0.87224)
    phi2: tuple = (5.1181, 9.0657)
    phi3: tuple = (0.039533, 0.025882)
    fv: tuple | None = None

    def __post_init__(self):
        if self.fv is None:  # no viscous part: one 0 per joint of phi1 (the core checks phi1 itself)
            object.__setattr__(self, "fv", (0.0,) * len(np.atleast_1d(np.asarray(self.phi1, dtype=object))))
        super().__post_init__()


def friction_models() -> dict[str, type[FrictionModel]]:
    """Every friction model by its scenario name (``"dahl"``, ``"lugre"``, ...), in definition order."""
    return dict(FrictionModel._registry)
