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
rows in z, is in the family). Two parameters are fixed because they barely change the closed
loop (measured on the paper's arm: W_d from 0.1 to 1 changes τ by < 0.02 N m, γ/γ* from 1.2 to 5
by < 0.015 N m over a 6 s case-2 run): W_d = 1 N m (the paper's unit weight) and γ = 2 γ*.
The structure is the weighted design's own: ê(0) = y(0) − q_d (initial estimate at the
measurement), the exact integrator with conditional-integration anti-windup, the actuator
limit as the regulator's torque limit (its observer driven by the clipped torque), no friction
compensation (outside the H∞ argument), ε = 0.8 and v̄ = 0.05 rad/s as in the paper.

Adding a family is one definition::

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

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.base import Controller
from ..control.friction_observer import FrictionObserverPD
from ..control.hinf import HinfRegulator
from ..control.pd_gravity import PDGravity
from ..control.pid import PID
from ..errors import ParameterError
from ..models.plant import Plant


@dataclass(frozen=True)
class Parameter:
    """One searched parameter: its box [low, high], searched on a log scale unless ``log=False``."""

    name: str
    low: float
    high: float
    log: bool = True
    unit: str = ""
    doc: str = ""

    def __post_init__(self):
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ParameterError(f"{self.name}.low/high", (self.low, self.high), "must be finite with low < high")
        if self.log and self.low <= 0:
            raise ParameterError(f"{self.name}.low", self.low, "must be > 0 on a log scale")

    def value(self, u: float) -> float:
        """The parameter at the unit-box coordinate u ∈ [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))

    def unit_of(self, value: float) -> float:
        """The unit-box coordinate of a value (clipped to the box)."""
        if self.log:
            u = (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        else:
            u = (value - self.low) / (self.high - self.low)
        return min(max(u, 0.0), 1.0)


@dataclass(frozen=True)
class DesignContext:
    """What a family builds on: the nominal plant (with the actuator limit) and the set point."""

    plant: Plant
    q_d: tuple

    @property
    def torque_limit(self) -> np.ndarray:
        return self.plant.limits

    @property
    def inertia(self) -> np.ndarray:
        """diag M(q_d) of the nominal arm [kg m²]."""
        return np.diag(np.asarray(self.plant.arm.mass(np.asarray(self.q_d, dtype=float))))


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


FAMILIES: dict[str, Family] = {}


def register_family(family: Family) -> Family:
    """Make a family known by name to :func:`nlhinf.tune`, spec files and ``nlhinf tune``."""
    if not isinstance(family, Family):
        raise TypeError(f"family={family!r}: must be a Family")
    FAMILIES[family.name] = family
    return family


def get_family(family) -> Family:
    """A Family by name (or the Family itself); ParameterError naming ``family`` otherwise."""
    if isinstance(family, Family):
        return family
    if isinstance(family, str) and family in FAMILIES:
        return FAMILIES[family]
    raise ParameterError("family", family, f"unknown controller family; known: {sorted(FAMILIES)}")


# ------------------------------------------------------------------------------ the families


def modal_gains(ctx: DesignContext, omega: float, zeta: float, alpha: float = 0.0) -> dict:
    """Per-joint gains placing (s + α)(s² + 2ζωs + ω²) on the inertia diag M(q_d) (module docstring)."""
    m = ctx.inertia
    return {
        "kp": m * (omega**2 + 2 * zeta * omega * alpha),
        "kd": m * (alpha + 2 * zeta * omega),
        "ki": m * alpha * omega**2,
    }


_OMEGA = Parameter("omega", 2.0, 80.0, unit="rad/s", doc="closed-loop natural frequency per joint")
_ZETA = Parameter("zeta", 0.3, 3.0, doc="damping ratio")
_ALPHA = Parameter(
    "alpha_ratio",
    0.0,
    1.0,
    log=False,
    doc="integral pole α as a fraction of ω (0: no integral action, so PD is in the family)",
)
_TF = Parameter("tf", 5e-4, 0.03, unit="s", doc="time constant of the derivative filter")


def _listed(d: dict) -> dict:
    return {k: (np.asarray(v).tolist() if np.ndim(v) else float(v)) for k, v in d.items()}


def _build_pd(p, ctx):
    g = modal_gains(ctx, p["omega"], p["zeta"])
    return PDGravity(ctx.plant, ctx.q_d, kp=g["kp"], kd=g["kd"], tf=p["tf"], torque_limit=ctx.torque_limit)


def _build_pid(p, ctx):
    g = modal_gains(ctx, p["omega"], p["zeta"], p["alpha_ratio"] * p["omega"])
    # Åström–Hägglund: T_t = √(T_i T_d) = √(Kd/Ki); no integral (Ki = 0): no back-calculation (inf)
    tt = np.sqrt(np.divide(g["kd"], g["ki"], out=np.full_like(g["kd"], np.inf), where=g["ki"] > 0))
    return PID(
        ctx.plant,
        ctx.q_d,
        kp=g["kp"],
        ki=g["ki"],
        kd=g["kd"],
        tf=p["tf"],
        torque_limit=ctx.torque_limit,
        anti_windup="back_calculation",
        tt=tt,
        gravity="measured",
    )


def _build_fo(p, ctx):
    g = modal_gains(ctx, p["omega"], p["zeta"], p["alpha_ratio"] * p["omega"])
    # the observer's correction integrates e into F̂ = (∂F/∂s) ŝ at rest: ko = Ki / (∂F/∂s)
    dF_ds = np.asarray(ctx.plant.friction.linear_blocks(0.0)["torque_s"], dtype=float)
    return FrictionObserverPD(
        ctx.plant, ctx.q_d, kp=g["kp"], kd=g["kd"], tf=p["tf"], ko=g["ki"] / dF_ds, torque_limit=ctx.torque_limit
    )


def _describe_pd(p, c):
    return _listed({"kp": c.kp, "kd": c.kd, "tf": c.tf, **p})


def _describe_pid(p, c):
    return _listed({"kp": c.kp, "ki": c.ki, "kd": c.kd, "tf": c.tf, "tt": c.tt, **p}) | {
        "anti_windup": c.anti_windup,
        "gravity": c.gravity,
    }


def _describe_fo(p, c):
    return _listed({"kp": c.kp, "kd": c.kd, "tf": c.tf, "ko": c.ko, **p})


def _build_hinf(p, ctx):
    from ..design.problem import Problem

    problem = Problem(ctx.plant, ctx.q_d, rho=p["rho"], eps=p["eps"], v_bar=p["v_bar"])
    search = problem.gamma_iteration(rtol=1e-3)
    return HinfRegulator(problem.synthesize(search.gamma_star * p["gamma_ratio"]))


def _describe_hinf(p, c):
    return {**_listed(p), "gamma": float(c.gamma), "gamma_star": float(c.gamma / p["gamma_ratio"])}


#: What the weighted H∞ family does not search (see the module docstring).
WEIGHTED_FIXED: dict[str, Any] = {
    "torque": 1.0,
    "gamma_factor": 2.0,
    "initial_estimate": "measurement",
    "friction_compensation": False,
    "eps": 0.8,
    "v_bar": 0.05,
}
#: γ-iteration tolerance of the weighted family's candidates (γ = 2 γ*: γ* need not be sharper).
WEIGHTED_RTOL = 1e-3


def _weighted_parameters():
    from ..design.weighted import BOUNDS

    docs = {
        "u": ("", "W_u: z_u = W_u u (smaller: more gain)"),
        "e": ("1/rad", "W_e: z_e = W_e (q − q_d)"),
        "v": ("s/rad", "W_v: z_v = W_v q̇ (damping; 0: no velocity rows), searched linearly"),
        "i": ("1/(rad s)", "W_i: z_i = W_i ∫(q − q_d) dt (integral action)"),
        "noise": ("rad", "W_n: y = q + W_n w0 (observer speed against noise)"),
        "friction": ("", "W_f: friction-state disturbance W_f w2 (speed of the friction estimate)"),
    }
    return tuple(Parameter(k, *BOUNDS[k], log=(k != "v"), unit=docs[k][0], doc=docs[k][1]) for k in docs)


def _build_weighted(p, ctx):
    from ..design.weighted import weighted_regulator

    f = WEIGHTED_FIXED
    params = {**p, "torque": f["torque"], "gamma_factor": f["gamma_factor"]}
    return weighted_regulator(
        ctx.plant,
        ctx.q_d,
        params,
        initial_estimate=f["initial_estimate"],
        friction_compensation=f["friction_compensation"],
        torque_limit=ctx.torque_limit,
        eps=f["eps"],
        v_bar=f["v_bar"],
        rtol=WEIGHTED_RTOL,
    )


def _describe_weighted(p, c):
    d = c.design
    return {
        **_listed(p),
        **{k: v for k, v in WEIGHTED_FIXED.items()},
        "gamma": float(c.gamma),
        "gamma_star": float(c.gamma / WEIGHTED_FIXED["gamma_factor"]),
        "regulator_speed": float(d.regulator_speed),
        "torque_limit": c.torque_limit.tolist(),
        "anti_windup": bool(c.anti_windup),
        "delta": float(d.model.weights.delta),
    }


register_family(
    Family(
        name="pd_gravity",
        label="PD + gravity",
        parameters=(_OMEGA, _ZETA, _TF),
        build=_build_pd,
        describe=_describe_pd,
        doc="τ = G(y) + Kp(q_d − y) − Kd v̂, clipped to the actuator limit (nlhinf.PDGravity).",
    )
)
register_family(
    Family(
        name="pid",
        label="PID (anti-windup)",
        parameters=(_OMEGA, _ZETA, _ALPHA, _TF),
        build=_build_pid,
        describe=_describe_pid,
        doc="nlhinf.PID with G(y), back-calculation with T_t = √(Kd/Ki), clipped to the actuator limit.",
    )
)
register_family(
    Family(
        name="friction_observer",
        label="friction observer + PD",
        parameters=(_OMEGA, _ZETA, _ALPHA, _TF),
        build=_build_fo,
        describe=_describe_fo,
        doc="nlhinf.FrictionObserverPD: the nominal friction model as observer, F̂ fed forward, ko = Ki/(∂F/∂s).",
    )
)
register_family(
    Family(
        name="hinf_paper",
        label="H∞ (paper's weights)",
        parameters=(
            Parameter("rho", 0.1, 1e4, doc="ρ of z = [u; ρ e]"),
            Parameter("eps", 1e-3, 1.0, doc="ε of (13)-(14)"),
            Parameter("v_bar", 1e-3, 1.0, unit="rad/s", doc="leak speed v̄ (formulation §5)"),
            Parameter("gamma_ratio", 1.01, 10.0, doc="γ/γ*"),
        ),
        build=_build_hinf,
        describe=_describe_hinf,
        doc="nlhinf.HinfRegulator of Problem(plant, q_d, ρ, ε, v̄) at γ = ratio·γ*: the paper's unit input "
        "weights, ξ(0) = 0, no torque limit of its own.",
    )
)
register_family(
    Family(
        name="hinf_weighted",
        label="H∞ (weighted, integral action)",
        parameters=_weighted_parameters(),
        build=_build_weighted,
        describe=_describe_weighted,
        fixed=dict(WEIGHTED_FIXED),
        doc="nlhinf.weighted_regulator: weights W_u, W_e, W_v, W_i on z and W_n, W_f on w searched (W_d = 1, "
        "γ = 2γ* fixed), integral action, ê(0) = y(0) − q_d, the actuator limit with anti-windup.",
    )
)
