"""Controller families the tuner searches: a family maps a point of its parameter box to a
controller built on the nominal plant.

Every family is searched by the same optimizer with the same budget against the same spec
(:func:`nlhinf.tune`), so the only differences are the controllers' structures. The baselines
share one parametrization, so that none is handed a better-scaled search space than another: per
joint, the gains place the poles of the joint's linearized loop on its inertia M_ii(q_d)
(nominal model),

    PD + gravity:  s² + 2ζω s + ω²                         Kp = M ω²,  Kd = 2ζω M
    PID (and the friction observer's integral action):
                   (s + α)(s² + 2ζω s + ω²)                Kp = M (ω² + 2ζωα),  Kd = M (α + 2ζω),
                                                           Ki = M α ω²

with the derivative filter's T_f a parameter too. ω, ζ and T_f are searched on log scales, α/ω
on [0, 1] linearly, so that α = 0 (no integral action: PD + gravity, or the open observer) is in
the PID and friction-observer families. The H∞ family of the paper (``hinf_paper``)
searches its weights: ρ of z = [u; ρ e], ε of (13)–(14), the leak speed v̄ and γ/γ* (γ* from
γ-iteration at each candidate).

The weighted H∞ family (``hinf_weighted``, :func:`nlhinf.weighted_regulator`) searches the six
weights that shape the response, in the ranges of :data:`nlhinf.design.weighted.BOUNDS`:
W_u, W_e, W_i, W_n, W_f on log scales and W_v linearly on [0, 10] (so that W_v = 0, no velocity
rows in z, is in the family), scaled per joint by the arm (below). Two parameters are fixed
because they barely change the closed loop (measured on the paper's arm: W_d from 0.1 to 1
changes τ by < 0.02 N m, γ/γ* from 1.2 to 5 by < 0.015 N m over a 6 s case-2 run): W_d = 1 N m
(the paper's unit weight) and γ = 2 γ*.
The structure is the weighted design's own: ê(0) = y(0) − q_d (initial estimate at the
measurement), the exact integrator with conditional-integration anti-windup, the actuator
limit as the regulator's torque limit (its observer driven by the clipped torque), no friction
compensation (outside the H∞ argument), ε = 1e-4 (so that γ is within 10× of the implemented
loop's gain; the paper's 0.8 makes it ≈ 300×) and v̄ = 0.05 rad/s as in the paper, built for the
spec's controller period.

Two boxes are scaled by the arm (issue #20), both the identity on the paper's arm at 1 ms: the
weighted H∞ family's weights per joint by the free-joint inertia 1/(M⁻¹)_ii at q_d and the
period (:func:`nlhinf.control.hinf_kinds.arm_scaled_weights`: a point is the weights of a
reference joint of the paper's arm, at 1 ms), and the friction observer's ω per joint raised
above its observer's own at-rest spring (:func:`nlhinf.control.friction_observer.joint_omegas`).

The built-in families are the controller kinds with a search space in the controller registry
(:mod:`nlhinf.control.registry`; each kind's search space sits next to its controller), so a
scenario's ``[controller] type``, the tuner's family and compare's contender are one name. A
family that is not a controller kind (an experiment) is still one definition::

    register_family(Family(
        name="hinf_weighted", label="weighted H∞",
        parameters=(Parameter("w_n", 1e-4, 1e-2, unit="rad"), ...),
        build=lambda p, ctx: MyRegulator(my_synthesis(ctx.plant, ctx.q_d, **p)),
        describe=lambda p, ctrl: {...}))   # JSON-ready gains for the report (optional)

``build`` receives the parameters by name and a :class:`DesignContext`; it may raise a
:class:`~nlhinf.SynthesisError` (or ParameterError) for a point where no design exists, which
the tuner counts as a failed candidate.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, MutableMapping
from dataclasses import dataclass, field

import numpy as np

from ..control.base import Controller
from ..control.hinf import DEFAULT_PERIOD
from ..control.hinf_kinds import WEIGHTED_FIXED, WEIGHTED_RTOL
from ..control.registry import KINDS, ControllerKind, Parameter, joint_inertia
from ..control.registry import modal_gains as _modal_gains
from ..errors import ParameterError
from ..models.plant import Plant

__all__ = [
    "Parameter",
    "DesignContext",
    "Family",
    "FAMILIES",
    "register_family",
    "get_family",
    "modal_gains",
    "family_of",
    "WEIGHTED_FIXED",
    "WEIGHTED_RTOL",
]


@dataclass(frozen=True)
class DesignContext:
    """What a family builds on: the nominal plant (with the actuator limit), the set point and the
    controller period [s] the design runs at (a spec's dt·control_every, formulation §11)."""

    plant: Plant
    q_d: tuple
    period: float = DEFAULT_PERIOD

    @property
    def torque_limit(self) -> np.ndarray:
        return self.plant.limits

    @property
    def inertia(self) -> np.ndarray:
        """diag M(q_d) of the nominal arm [kg m²]."""
        return joint_inertia(self.plant, self.q_d)


@dataclass(frozen=True)
class Family:
    """A controller structure and its searched parameters (see the module docstring)."""

    name: str
    label: str
    parameters: tuple
    build: Callable[[dict, DesignContext], Controller]
    describe: Callable[[dict, Controller], dict] | None = None
    doc: str = ""
    fixed: dict = field(default_factory=dict)

    @property
    def dim(self) -> int:
        return len(self.parameters)

    def params_at(self, u) -> dict:
        """The parameters at a point u of the unit box [0, 1]^dim."""
        return {p.name: p.value(x) for p, x in zip(self.parameters, u)}

    def make(self, params: dict, ctx: DesignContext) -> Controller:
        """The controller for these parameters (names checked)."""
        names = {p.name for p in self.parameters}
        if set(params) != names:
            raise ParameterError("params", sorted(params), f"family {self.name!r} needs exactly {sorted(names)}")
        return self.build(dict(params), ctx)

    def gains(self, params: dict, controller: Controller) -> dict:
        """JSON-ready gains of a built controller (the family's describe, else the parameters)."""
        return self.describe(params, controller) if self.describe else dict(params)


@dataclass(frozen=True)
class _KindBuild:
    """A kind's family build, by the kind's name (picklable: tuner workers look the kind up)."""

    kind: str

    def __call__(self, p: dict, ctx: DesignContext) -> Controller:
        kind = KINDS[self.kind]
        assert kind.search is not None
        if kind.periodic:  # a design built for its period (formulation §11), its box scaled by it
            params = {**kind.search.params(p, ctx.plant, tuple(ctx.q_d), period=ctx.period), "period": ctx.period}
        else:
            params = kind.search.params(p, ctx.plant, tuple(ctx.q_d))
        return kind.make(ctx.plant, ctx.q_d, params)


@dataclass(frozen=True)
class _KindDescribe:
    """A kind's family describe, by the kind's name (picklable)."""

    kind: str

    def __call__(self, p: dict, controller: Controller) -> dict:
        search = KINDS[self.kind].search
        assert search is not None and search.describe is not None
        return search.describe(p, controller)


def family_of(kind: ControllerKind) -> Family:
    """The tuner's family of a registered controller kind with a search space."""
    space = kind.search
    if space is None:
        raise ParameterError("family", kind.name, "this controller kind has no tuning search space")
    return Family(
        name=kind.name,
        label=space.label,
        parameters=space.parameters,
        build=_KindBuild(kind.name),
        describe=_KindDescribe(kind.name) if space.describe is not None else None,
        doc=space.doc,
        fixed=dict(space.fixed),
    )


#: Families registered here that are not controller kinds (register_family).
_EXTRA: dict[str, Family] = {}


class _Families(MutableMapping):
    """FAMILIES: the registry's tunable kinds (always current) and the families registered here."""

    def _current(self) -> dict:
        out = {name: family_of(kind) for name, kind in KINDS.items() if kind.search is not None}
        out.update(_EXTRA)
        return out

    def __getitem__(self, name) -> Family:
        return self._current()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._current())

    def __len__(self) -> int:
        return len(self._current())

    def __setitem__(self, name, family) -> None:
        _EXTRA[name] = family

    def __delitem__(self, name) -> None:
        del _EXTRA[name]

    def __repr__(self) -> str:
        return repr(self._current())


FAMILIES: MutableMapping[str, Family] = _Families()


def register_family(family: Family) -> Family:
    """Make a family known by name to :func:`nlhinf.tune`, spec files and ``nlhinf tune`` (a
    controller kind's family comes from its search space: :func:`nlhinf.control.register_kind`)."""
    if not isinstance(family, Family):
        raise TypeError(f"family={family!r}: must be a Family")
    _EXTRA[family.name] = family
    return family


def get_family(family) -> Family:
    """A Family by name (or the Family itself); ParameterError naming ``family`` otherwise."""
    if isinstance(family, Family):
        return family
    if isinstance(family, str) and family in FAMILIES:
        return FAMILIES[family]
    raise ParameterError("family", family, f"unknown controller family; known: {sorted(FAMILIES)}")


def modal_gains(ctx: DesignContext, omega: float, zeta: float, alpha: float = 0.0) -> dict:
    """Per-joint gains placing (s + α)(s² + 2ζωs + ω²) on the inertia diag M(q_d) (module docstring)."""
    return _modal_gains(ctx.inertia, omega, zeta, alpha)
