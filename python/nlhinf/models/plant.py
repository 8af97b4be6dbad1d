"""The plant: an arm, its friction and its actuator limits (formulation §1–§2).

A :class:`Plant` is the model every other piece refers to: the synthesis problem, the
controllers' models, the simulated "true" plant. Its C++ twin (``plant._core``) is the class of
``nlhinf._core`` for this arm and friction model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .. import _core
from .. import _validate as check
from ..errors import ParameterError
from ._core_model import CoreBacked
from .arm import TwoLinkArm
from .friction import DahlFriction, FrictionModel, friction_models
from .urdf import UrdfArm, finite_or_none

_ARMS = (TwoLinkArm, UrdfArm)


def core_classes(arm, friction) -> dict:
    """The C++ classes of the arm's module (nlhinf._core, or nlhinf._urdf for a URDF arm) for this
    friction model: ``{"Plant": ..., "HinfRegulator": ..., "FrictionObserverPD": ...}`` (only
    ``"Plant"`` for a model without a friction state)."""
    module = getattr(arm, "core_module", None) or _core
    return module.family(friction._core)


@dataclass(frozen=True)
class Plant(CoreBacked):
    """An arm with friction and actuator limits; the paper's 2-DOF arm with Dahl friction by default.

    Parameters
    ----------
    arm : TwoLinkArm or UrdfArm
        The rigid-body dynamics.
    friction : DahlFriction, LuGreFriction or another model of :func:`~nlhinf.models.friction.friction_models`
        Per-joint friction with as many joints as the arm.
    torque_limit : None, float or array_like of shape (n,)
        |τ_i| ≤ torque_limit_i [N m], each > 0 (inf: none). None: no limit, except for a
        :class:`UrdfArm`, whose URDF effort limits are the default. Applied to every
        controller's torque in simulation.

    Raises
    ------
    TypeError
        If arm or friction is not one of the models.
    ParameterError
        If the joint counts differ or a limit is not > 0.
    """

    arm: TwoLinkArm | UrdfArm = field(default_factory=TwoLinkArm)
    friction: FrictionModel = field(default_factory=DahlFriction)
    torque_limit: tuple | None = None

    def __post_init__(self):
        if not isinstance(self.arm, _ARMS):
            raise TypeError(f"arm={self.arm!r}: must be an arm model (TwoLinkArm, UrdfArm)")
        if not isinstance(self.friction, FrictionModel):
            known = ", ".join(cls.__name__ for cls in friction_models().values())
            raise TypeError(f"friction={self.friction!r}: must be a friction model ({known})")
        if self.friction.dof != self.arm.dof:
            raise ParameterError(
                "friction", f"<{self.friction.dof} joints>", f"must have as many joints as the arm ({self.arm.dof})"
            )
        if isinstance(self.torque_limit, (int, float, np.floating, np.integer)) and not isinstance(
            self.torque_limit, bool
        ):
            object.__setattr__(self, "torque_limit", (self.torque_limit,) * self.arm.dof)
        if self.torque_limit is None and isinstance(self.arm, UrdfArm):  # the URDF's <limit effort>
            object.__setattr__(self, "torque_limit", finite_or_none(self.arm.effort_limit))
        self._attach_core()  # the core checks the limits (shape, > 0, inf allowed)
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", tuple(self._core.torque_limit.tolist()))

    def _make_core(self):
        core_class = core_classes(self.arm, self.friction)["Plant"]
        return core_class(arm=self.arm._core, friction=self.friction._core, torque_limit=self.torque_limit)

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return self.arm.dof

    @property
    def joint_names(self) -> tuple:
        return self.arm.joint_names

    @property
    def limits(self) -> np.ndarray:
        """The torque limits as an (n,) array (inf where none)."""
        return np.full(self.dof, math.inf) if self.torque_limit is None else np.array(self.torque_limit)

    # --- dynamics (C++) ----------------------------------------------------------------
    @check.finite_result
    def rhs(self, q_d, x, tau, w) -> np.ndarray:
        """ẋ of x = (e, v, s) at target q_d for the absolute torque tau and w = (w0, w1, w2)."""
        return self._core.rhs(q_d, x, tau, w)

    @check.finite_result
    def step(self, q_d, x, tau, w, dt) -> np.ndarray:
        """x after one plant step of dt (RK4; the split exponential step for stiff friction)."""
        return self._core.step(q_d, x, tau, w, dt)

    @check.finite_result
    def stored_energy(self, q_d, x) -> float:
        """T + U + the friction state's storage."""
        return self._core.stored_energy(q_d, x)

    # --- parameter variations -----------------------------------------------------------
    def coefficients(self) -> dict[str, float]:
        """Every plant coefficient by name (``arm.m11`` … ``friction.fc[1]``); limits are not coefficients."""
        if isinstance(self.arm, UrdfArm):
            out = self.arm.coefficients()  # one inertia scale per joint body
        else:
            out = {f"arm.{f.name}": getattr(self.arm, f.name) for f in fields(self.arm)}
        for f in fields(self.friction):
            for i, value in enumerate(getattr(self.friction, f.name)):
                out[f"friction.{f.name}[{i}]"] = value
        return out

    def scaled(self, factors) -> Plant:
        """This plant with every coefficient multiplied by a factor.

        Parameters
        ----------
        factors : float or mapping
            One factor for all coefficients (``1.05`` is +5 %), or a mapping from the names of
            :meth:`coefficients` to factors (missing names keep factor 1). Each factor > 0.

        Raises
        ------
        ParameterError
            For an unknown name, a factor that is not > 0, or a result the models refuse.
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
        return self.with_coefficients({k: v * table[k] for k, v in self.coefficients().items()})

    def with_coefficients(self, values: dict) -> Plant:
        """This plant with some coefficients (names of :meth:`coefficients`) set to ``values``, the
        others kept: the one place that maps coefficient names to the arm's and the friction's
        fields (a URDF arm's through :meth:`UrdfArm.with_coefficients`).

        Raises
        ------
        ParameterError
            For an unknown name, or a result the models refuse.
        """
        current = self.coefficients()
        unknown = set(values) - set(current)
        if unknown:
            raise ParameterError("values", sorted(unknown), f"unknown coefficient names; known: {list(current)}")
        table = {**current, **values}
        arm: TwoLinkArm | UrdfArm
        if isinstance(self.arm, UrdfArm):
            arm = self.arm.with_coefficients({k: table[k] for k in self.arm.coefficients()})
        else:
            arm = replace(self.arm, **{f.name: table[f"arm.{f.name}"] for f in fields(self.arm)})
        friction = replace(
            self.friction,
            **{
                f.name: tuple(table[f"friction.{f.name}[{i}]"] for i in range(len(getattr(self.friction, f.name))))
                for f in fields(self.friction)
            },
        )
        return replace(self, arm=arm, friction=friction)

    def varied(self, kind: str = "+5%", seed: int | None = None, fraction: float = 0.05) -> Plant:
        """A parameter variation of the paper's kind (formulation §8).

        Parameters
        ----------
        kind : {"+5%", "-5%", "random"}
            Every coefficient multiplied by ``1 + fraction``, by ``1 - fraction``, or each by a
            factor drawn uniformly in ``[1 - fraction, 1 + fraction]`` from
            ``numpy.random.default_rng(seed)``.
        seed : int, optional
            Seed ≥ 0 of the random variation (required for ``"random"`` so runs repeat).
        fraction : float
            Size of the variation in [0, 1), 0.05 by default.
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
                raise ParameterError("seed", seed, "a random variation needs an integer seed >= 0")
            seed = check.integer(seed, "seed", minimum=0)
            names = list(self.coefficients())
            draws = np.random.default_rng(seed).uniform(1.0 - fraction, 1.0 + fraction, size=len(names))
            return self.scaled(dict(zip(names, draws.tolist())))
        raise ParameterError("kind", kind, 'must be "+5%", "-5%" or "random"')


PAPER_Q_DESIRED = (0.1, 0.3)  # target position of the paper's study [rad]
