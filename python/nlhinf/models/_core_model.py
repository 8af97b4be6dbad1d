"""The habit shared by the model dataclasses: each holds its C++ twin, made (and so validated by
the core's own rules) when the dataclass is made, and rebuilt after unpickling."""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import _validate as check

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


class CoreBacked:
    """Mixin for frozen dataclasses whose ``_make_core()`` builds the C++ object.

    The dataclass fields are the values the C++ object accepted, read back from it, so the
    Python and C++ sides cannot disagree.
    """

    # The C++ twin, set per instance by _attach_core. A bare annotation on this plain (non-dataclass)
    # mixin, so it is not a field of the dataclasses that inherit it.
    _core: Any

    def _attach_core(self) -> None:
        object.__setattr__(self, "_core", self._make_core())

    def _make_core(self):  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_core", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._attach_core()

    def values(self) -> dict:
        """The fields by name."""
        return {f.name: getattr(self, f.name) for f in fields(cast("DataclassInstance", self))}  # every subclass is one


class CoreArm(CoreBacked):
    """Mixin of the arm classes: the rigid-body terms, computed by the C++ arm (n joints)."""

    @check.finite_result
    def mass(self, q) -> np.ndarray:
        """M(q), (n, n), symmetric positive definite."""
        return self._core.mass(q)

    @check.finite_result
    def coriolis(self, q, v) -> np.ndarray:
        """C(q, v), (n, n); Ṁ − 2C is skew-symmetric."""
        return self._core.coriolis(q, v)

    @check.finite_result
    def bias(self, q, v) -> np.ndarray:
        """C(q, v) v + G(q), (n,)."""
        return self._core.bias(q, v)

    @check.finite_result
    def gravity(self, q) -> np.ndarray:
        """G(q), (n,)."""
        return self._core.gravity(q)

    def gravity_jacobian(self, q) -> np.ndarray:
        """∂G/∂q (q), (n, n)."""
        return self._core.gravity_jacobian(q)

    @check.finite_result
    def potential_energy(self, q) -> float:
        """U(q) [J] with ∂U/∂q = G(q)."""
        return self._core.potential_energy(q)
