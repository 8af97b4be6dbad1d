"""The H∞ controller kinds of the registry (:mod:`nlhinf.control.registry`).

- ``hinf``: the paper's regulator (33)–(34) of the scenario's ``[design]`` table (ρ, γ or γ/γ*,
  ε, v̄, the weights); its ``[controller]`` keys are the regulator's options. Not tuned.
- ``hinf_paper``: the paper's unit-weight problem at ρ, ε, v̄ and γ = gamma_ratio·γ* (γ* from
  γ-iteration at each design); ξ(0) = 0, no torque limit of its own. Tuned over ρ, ε, v̄, γ/γ*.
- ``hinf_weighted``: :func:`nlhinf.weighted_regulator` with the weights W_u, W_e, W_v, W_i on z
  and W_n, W_f on w; W_d = 1 N m and γ = 2γ* fixed (measured on the paper's arm: W_d from 0.1 to
  1 changes τ by < 0.02 N m, γ/γ* from 1.2 to 5 by < 0.015 N m over a 6 s case-2 run); ê(0) =
  y(0) − q_d, the exact integrator with conditional-integration anti-windup, the actuator limit
  as its torque limit (its observer driven by the clipped torque), no friction compensation,
  ε = 1e-4 (:data:`WEIGHTED_FIXED`: γ within 10× of the implemented loop's gain, issue #19) and
  v̄ = 0.05 rad/s as in the paper; built for its controller period. Tuned over the six weights in the ranges of
  :data:`nlhinf.design.weighted.BOUNDS` (log scales, W_v linear on [0, 10] so that W_v = 0 is in), a point
  scaled per joint by the arm and the period (:func:`arm_scaled_weights`; the identity on the paper's arm
  at 1 ms). Its ``[controller]`` weights are one number or one per joint.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError
from .hinf import DEFAULT_PERIOD, HinfRegulator
from .registry import (
    ControllerKind,
    Parameter,
    SearchSpace,
    choice,
    flag,
    gain,
    limit,
    listed,
    number,
    register_kind,
)

# --- hinf: the scenario's design ----------------------------------------------------------------


def _build_hinf(plant, q_d, p):
    design = p.get("design")
    if design is None:
        raise ParameterError("design", None, 'type = "hinf" is built from the [design] table: give design=Design')
    return HinfRegulator(
        design,
        initial_estimate=p["initial_estimate"],
        friction_compensation=p["friction_compensation"],
        torque_limit=p["torque_limit"],
        anti_windup=p["anti_windup"],
        period=p.get("period"),  # given by a scenario: its dt·control_every
    )


def _describe_hinf(c) -> dict:
    return {
        "gamma": float(c.gamma),
        "initial_estimate": c.initial_estimate,
        "friction_compensation": bool(c.friction_compensation),
        "anti_windup": bool(c.anti_windup),
        "torque_limit": c.torque_limit.tolist(),
    }


register_kind(
    ControllerKind(
        name="hinf",
        label="H∞ (the [design] table)",
        keys=(
            choice(
                "initial_estimate",
                ("zero", "measurement"),
                "zero",
                "ξ(0) = 0 (the paper's) or ê(0) = y(0) − q_d",
            ),
            flag("friction_compensation", False, "add the observer's F(v̂, ŝ) to τ"),
            flag("anti_windup", True, "conditional integration while clipped"),
            limit(),
        ),
        build=_build_hinf,
        describe=_describe_hinf,
        needs_design=True,
        hinf=True,
        periodic=True,
        doc="the paper's nonlinear H∞ regulator (33)-(34) designed from the [design] table on the nominal plant",
    )
)


# --- hinf_paper: the paper's weights, γ relative to γ* -------------------------------------------

_PAPER_KEYS = ("rho", "eps", "v_bar", "gamma_ratio")


def _paper_problem(plant, q_d, p):
    from ..design.problem import Problem

    if not p["gamma_ratio"] > 1.0:
        raise ParameterError("gamma_ratio", p["gamma_ratio"], "must be > 1 (γ above γ*)")
    return Problem(plant, q_d, rho=p["rho"], eps=p["eps"], v_bar=p["v_bar"])


def _build_paper(plant, q_d, p):
    problem = _paper_problem(plant, q_d, p)
    search = problem.gamma_iteration(rtol=1e-3)
    return HinfRegulator(search.design(search.gamma_star * p["gamma_ratio"]))  # on the search's linearization


def _describe_paper(c) -> dict:
    return {"gamma": float(c.gamma)}


def _describe_paper_point(point, c) -> dict:
    return {**listed(point), "gamma": float(c.gamma), "gamma_star": float(c.gamma / point["gamma_ratio"])}


register_kind(
    ControllerKind(
        name="hinf_paper",
        label="H∞ (paper's weights)",
        keys=(
            number("rho", doc="ρ of z = [u; ρ e]"),
            number("eps", doc="ε of (13)-(14)"),
            number("v_bar", doc="leak speed v̄ [rad/s] (formulation §5)"),
            number("gamma_ratio", doc="γ/γ* (> 1)"),
        ),
        build=_build_paper,
        describe=_describe_paper,
        search=SearchSpace(
            label="H∞ (paper's weights)",
            parameters=(
                Parameter("rho", 0.1, 1e4, doc="ρ of z = [u; ρ e]"),
                Parameter("eps", 1e-3, 1.0, doc="ε of (13)-(14)"),
                Parameter("v_bar", 1e-3, 1.0, unit="rad/s", doc="leak speed v̄ (formulation §5)"),
                Parameter("gamma_ratio", 1.01, 10.0, doc="γ/γ*"),
            ),
            params=lambda point, plant, q_d: dict(point),
            describe=_describe_paper_point,
            contender="H∞ tuned (paper's weights)",
            short="H∞ tuned\n(paper's w.)",
            doc="nlhinf.HinfRegulator of Problem(plant, q_d, ρ, ε, v̄) at γ = ratio·γ*: the paper's unit input "
            "weights, ξ(0) = 0, no torque limit of its own.",
        ),
        hinf=True,
        state_size=lambda plant, q_d, p: 3 * _paper_problem(plant, q_d, p).plant.dof,
        doc="the paper's unit-weight H∞ problem at rho, eps, v_bar and gamma = gamma_ratio·gamma*",
    )
)


# --- hinf_weighted: the weighted design with integral action -------------------------------------

#: What the weighted H∞ family does not search (see the module docstring).
WEIGHTED_FIXED: dict[str, Any] = {
    "torque": 1.0,
    "gamma_factor": 2.0,
    "initial_estimate": "measurement",
    "friction_compensation": False,
    # ε of (13)-(14): with the paper's 0.8, γ was ≈ 300× the implemented loop's peak gain on the
    # same channels (γ falls like √ε, the gain does not move); 1e-4 gives 3.9× at the same weights
    # and 7.1× for the design re-tuned with it (docs/tuning_and_compare.md, issue #19)
    "eps": 1e-4,
    "v_bar": 0.05,
}
#: γ-iteration tolerance of the weighted family's candidates (γ = 2 γ*: γ* need not be sharper).
WEIGHTED_RTOL = 1e-3
_WEIGHTS = ("u", "e", "v", "i", "noise", "friction")


def weighted_regulator(
    plant_or_problem,
    q_d=None,
    params=None,
    *,
    initial_estimate: str = "measurement",
    friction_compensation: bool = False,
    torque_limit=None,
    integrator: str = "exponential",
    **design_options,
):
    """:func:`~nlhinf.design.weighted.weighted_design` wrapped in an :class:`~nlhinf.HinfRegulator` (initial estimate at
    the measurement by default; torque_limit None: the plant's), built for the design's ``period``
    (default 1 ms) with the exponential integrator (``integrator="rk4"``: RK4 at that period)."""
    from ..design.weighted import weighted_design

    design = weighted_design(plant_or_problem, q_d, params, **design_options)
    period = design_options.get("period", DEFAULT_PERIOD)
    return HinfRegulator(
        design,
        initial_estimate=initial_estimate,
        friction_compensation=friction_compensation,
        torque_limit=torque_limit,
        integrator=integrator,
        period=period,
    )


def _weights_of(p) -> dict:
    return {**{k: p[k] for k in _WEIGHTS}, "torque": p["torque"], "gamma_factor": p["gamma_factor"]}


def _build_weighted(plant, q_d, p):
    f = WEIGHTED_FIXED
    return weighted_regulator(
        plant,
        q_d,
        _weights_of(p),
        initial_estimate=f["initial_estimate"],
        friction_compensation=f["friction_compensation"],
        torque_limit=p["torque_limit"],
        eps=f["eps"],
        v_bar=f["v_bar"],
        rtol=WEIGHTED_RTOL,
        period=p.get("period") or DEFAULT_PERIOD,  # built for its controller period (formulation §11)
    )


def _weighted_state_size(plant, q_d, p) -> int:
    from ..design.problem import Problem
    from ..design.weights import Weights

    w = _weights_of(p)
    gamma_factor = w.pop("gamma_factor")
    if not gamma_factor >= 1.001:
        raise ParameterError("gamma_factor", gamma_factor, "must be >= 1.001 (γ above γ*)")
    problem = Problem(plant, q_d, eps=WEIGHTED_FIXED["eps"], v_bar=WEIGHTED_FIXED["v_bar"], weights=Weights(**w))
    return (4 if problem.joint_weights.integral else 3) * plant.dof


def _describe_weighted(c) -> dict:
    d = c.design
    return {
        "gamma": float(c.gamma),
        "regulator_speed": float(d.regulator_speed),
        "torque_limit": c.torque_limit.tolist(),
        "anti_windup": bool(c.anti_windup),
        "delta": float(d.model.weights.delta),
    }


def _describe_weighted_point(point, c) -> dict:
    d = c.design
    return {
        **listed(point),
        **dict(WEIGHTED_FIXED),
        "gamma": float(c.gamma),
        "gamma_star": float(c.gamma / WEIGHTED_FIXED["gamma_factor"]),
        "regulator_speed": float(d.regulator_speed),
        "torque_limit": c.torque_limit.tolist(),
        "anti_windup": bool(c.anti_windup),
        "delta": float(d.model.weights.delta),
        "joint_weights": {k: v for k, v in d.model.weights.as_dict().items() if k != "delta"},  # as scaled
    }


#: The free-joint inertias [kg m²] (at 1 ms) for which :data:`nlhinf.design.weighted.BOUNDS` were
#: measured: the paper's arm, 1/(M⁻¹)_ii = 7.24 and 0.46 at q_d = (0.1, 0.3) (7.19–7.87 and
#: 0.455–0.612 over its reach), rounded outward. A joint in this range takes the weights as they are.
REFERENCE_INERTIA = (0.4, 8.0)
#: The controller period [s] at which BOUNDS were measured.
REFERENCE_PERIOD = DEFAULT_PERIOD


def arm_scaled_weights(point, inertia, period: float = REFERENCE_PERIOD) -> dict:
    """The weighted family's per-joint weights at a point of its box, scaled by the arm.

    A point of the box means the weights on a *reference joint*: one of inertia m_r inside
    :data:`REFERENCE_INERTIA` at the period :data:`REFERENCE_PERIOD` (where BOUNDS were measured).
    Joint i, of inertia m_i (the family passes
    :func:`~nlhinf.control.registry.free_joint_inertia`, 1/(M⁻¹)_ii at q_d: the inertia its
    torque meets with the other joints free), at the period T gets the weights that give it the
    reference joint's response slowed by c = T/T_ref: with t = c t_r, e(t) = e_r(t_r), its
    torques are k_i times the reference joint's, k_i = m_i / (m_r c²), m_r = clip(m_i/c²,
    REFERENCE_INERTIA). For the joint's linear double integrator m ë = u + W_d w1 (friction
    state s = k s_r) the cost ∫|z|² dt and the disturbance energy then both scale by c (γ*
    unchanged) exactly when

        W_u → W_u / k,  W_d → W_d k,  W_f → W_f k / c,  W_v → W_v c,  W_i → W_i / c,  W_e, W_n as they are,

    so the closed loop's modes in units of 1/T (what the period limits) are the reference joint's.
    Coupling, gravity and the friction model's own constants (σ1, FC, v̄, ε) are not scaled: the
    invariance is the linear joint's, a scale for the search box, not a claim about the arm.
    The identity for c = 1 and every m_i in REFERENCE_INERTIA (the paper's arm at 1 ms).

    Parameters
    ----------
    point : mapping
        The family's weights u, e, v, i, noise, friction and the fixed torque (W_d).
    inertia : array_like (n,)
        The joints' inertias [kg m²], > 0 (the family passes 1/(M⁻¹)_ii at q_d).
    period : float
        The controller period [s], > 0.

    Returns
    -------
    dict
        The same keys; a weight that differs between joints is a tuple of n floats, else the given float.
    """
    m = np.asarray(inertia, dtype=float)
    c = float(period) / REFERENCE_PERIOD
    k = m / (np.clip(m / c**2, *REFERENCE_INERTIA) * c**2)
    factors = {"u": 1.0 / k, "torque": k, "friction": k / c, "v": np.full_like(k, c), "i": np.full_like(k, 1.0 / c)}
    out = dict(point)
    for name, f in factors.items():
        if np.all(f == 1.0):
            continue  # exactly the reference joint: the weight as given (the paper's arm at 1 ms)
        out[name] = tuple(float(x) for x in float(point[name]) * f)
    return out


def _weighted_at(point, plant, q_d, period: float = DEFAULT_PERIOD) -> dict:
    """The weighted kind's params at a point of its box: the weights scaled by the arm
    (:func:`arm_scaled_weights` on the free-joint inertias at q_d and the period), the actuator
    limit as its own."""
    from .registry import free_joint_inertia

    point = {**point, "torque": WEIGHTED_FIXED["torque"]}
    weights = arm_scaled_weights(point, free_joint_inertia(plant, q_d), period)
    return {**weights, "torque_limit": plant.limits}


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


def _weighted_keys():
    from ..design.weighted import DEFAULT_PARAMETERS

    return tuple(
        gain(k, DEFAULT_PARAMETERS[k], f"weight {k}, one or one per joint (default {DEFAULT_PARAMETERS[k]:g})")
        for k in _WEIGHTS
    ) + (
        gain("torque", WEIGHTED_FIXED["torque"], "W_d [N m], one or one per joint"),
        number("gamma_factor", WEIGHTED_FIXED["gamma_factor"], "γ/γ* (≥ 1.001)"),
        limit(),
    )


register_kind(
    ControllerKind(
        name="hinf_weighted",
        label="H∞ (weighted, integral action)",
        keys=_weighted_keys(),
        build=_build_weighted,
        describe=_describe_weighted,
        search=SearchSpace(
            label="H∞ (weighted, integral action)",
            parameters=_weighted_parameters(),
            params=_weighted_at,
            describe=_describe_weighted_point,
            fixed=dict(WEIGHTED_FIXED),
            contender="H∞ tuned (weighted, integral action)",
            short="H∞ tuned\n(weighted)",
            doc="nlhinf.weighted_regulator: weights W_u, W_e, W_v, W_i on z and W_n, W_f on w searched (W_d = 1, "
            "γ = 2γ* fixed), integral action, ê(0) = y(0) − q_d, the actuator limit with anti-windup.",
        ),
        hinf=True,
        periodic=True,
        state_size=_weighted_state_size,
        doc="nlhinf.weighted_regulator of the weights u, e, v, i, noise, friction (torque, gamma_factor)",
    )
)
