"""Friction models per joint: :class:`DahlFriction` (the paper's) and :class:`LuGreFriction`.

Both have one state per joint (Dahl: the friction force Fd; LuGre: the bristle deflection z),
evaluated by the C++ core, and for synthesis their linear blocks at rest with the
describing-function leak at a joint speed v̄ (formulation §5), :meth:`linear_blocks`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _core
from .. import _validate as check
from ._core_model import CoreBacked


def _tuple(values) -> tuple:
    return tuple(float(v) for v in values)


class _Friction(CoreBacked):
    state_name: ClassVar[str]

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
class DahlFriction(_Friction):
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

    core_key: ClassVar[str] = "Dahl"
    state_name: ClassVar[str] = "F"
    fv: tuple = (1.0, 1.2)
    sigma1: tuple = (1.0, 1.0)
    fc: tuple = (5.0, 1.0)

    def __post_init__(self):
        self._attach_core()
        for name in ("fv", "sigma1", "fc"):
            object.__setattr__(self, name, _tuple(getattr(self._core, name)))

    def _make_core(self):
        return _core.DahlFriction(fv=self.fv, sigma1=self.sigma1, fc=self.fc)


@dataclass(frozen=True)
class LuGreFriction(_Friction):
    """LuGre friction per joint (Canudas de Wit, Olsson, Åström, Lischinsky 1995).

    ``ż = q̇ − σ0 |q̇| z / g(q̇) + w2/σ0``, ``g(v) = FC + (FS − FC) exp(−(v/vs)²)``,
    ``F = σ0 z + σ1 ż + σ2 q̇``. The disturbance w2 is a friction force rate [N m/s], as for Dahl.
    Realistic bristles (σ0 up to 1e5) are stiff: the plant advances z with an exponential update at each
    step's mid-point velocity (see ``cpp/include/nlhinf/friction/lugre.hpp``), stable and accurate at dt = 1 ms.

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

    core_key: ClassVar[str] = "LuGre"
    state_name: ClassVar[str] = "z"
    sigma0: tuple = (1e5, 1e5)
    sigma1: tuple = (316.0, 316.0)
    sigma2: tuple = (1.0, 1.2)
    fc: tuple = (5.0, 1.0)
    fs: tuple = (6.0, 1.5)
    vs: tuple = (0.01, 0.01)

    def __post_init__(self):
        self._attach_core()
        for name in ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs"):
            object.__setattr__(self, name, _tuple(getattr(self._core, name)))

    def _make_core(self):
        return _core.LuGreFriction(
            sigma0=self.sigma0, sigma1=self.sigma1, sigma2=self.sigma2, fc=self.fc, fs=self.fs, vs=self.vs
        )

    def advance(self, v0, v1, w2, h, z) -> np.ndarray:
        """z after a time h of a step whose velocity goes from v0 to v1: the exponential update at
        the mid-point velocity (see ``cpp/include/nlhinf/friction/lugre.hpp``)."""
        return self._core.advance(v0, v1, w2, h, z)
