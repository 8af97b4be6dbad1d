"""Friction-observer compensation + PD + gravity (Canudas de Wit et al. 1995 style), from y only."""

from __future__ import annotations

import numpy as np

from ..models.plant import Plant
from .base import Controller, core_class, core_value, per_joint, plant_and_limit
from .registry import (
    ALPHA_RATIO,
    OMEGA,
    TF,
    ZETA,
    ControllerKind,
    SearchSpace,
    gain,
    joint_inertia,
    limit,
    listed,
    modal_gains,
    register_kind,
)


class FrictionObserverPD(Controller):
    """PD + gravity with the friction estimated by an observer and fed forward
    (C++: ``cpp/include/nlhinf/control/friction_observer.hpp``).

    The observer is the model's own friction (Dahl or LuGre) driven by the estimated velocity
    v̂ (a filtered derivative of y, ``v̂ = (y − y_f)(1 − e^{−h/T_f})/h`` with the lag state y_f
    started at y(0): no kick, and exact for a ramp) with Canudas de Wit's
    correction ``b = −K_o (y − q_d)``:

    ``ŝ' = friction rate(v̂, ŝ) + b``,  ``F̂ = friction torque(v̂, ŝ, ŝ')``,
    ``τ = clip(G(y) + Kp (q_d − y) − Kd v̂ + F̂, ±torque_limit)``.

    For Dahl ŝ is F̂d [N m] and F̂ = fv v̂ + F̂d; for LuGre ŝ is ẑ [rad] and F̂ = σ0 ẑ + σ1 ŝ' + σ2 v̂.
    At rest the correction integrates the measured error into F̂, so ``ko > 0`` gives integral
    action; ``ko = 0`` is the open observer. Between samples ŝ advances by the exact exponential
    update with v̂ held (stable for stiff LuGre bristles). ŝ(0) = 0.

    Parameters
    ----------
    model : Plant
        The nominal plant: its arm gives G, its friction model is the observer.
    q_d : array_like, shape (n,)
        Set point [rad].
    kp, kd : float or array_like of shape (n,)
        Proportional [N m/rad] and derivative [N m s/rad] gains, ≥ 0.
    tf : float or array_like of shape (n,)
        Time constant of the derivative filter [s], > 0. Default 0.01.
    ko : float or array_like of shape (n,)
        Observer correction gain, ≥ 0 [N m/(rad s)]: the correction enters as a friction force rate for
        both models. Default 0.
    torque_limit : None, float or array_like of shape (n,)
        |τ_i| ≤ limit_i [N m] (inf: none). Default: the model's torque limit.

    Raises
    ------
    ParameterError
        A gain < 0, tf not > 0 or a bad limit (the message names it).
    TypeError
        model not a Plant, or a non-numeric argument.

    Examples
    --------
    >>> import nlhinf
    >>> plant = nlhinf.Plant(torque_limit=40.0)
    >>> fo = nlhinf.FrictionObserverPD(plant, (0.1, 0.3), kp=(900, 60), kd=(90, 6), ko=50.0)
    >>> tau = fo.step(y=(0.0, 0.0), dt=1e-3)
    """

    def __init__(self, model: Plant, q_d, kp, kd, tf=0.01, ko=0.0, torque_limit=None):
        n, limit = plant_and_limit(model, torque_limit)
        core = core_class(model, "FrictionObserverPD")(
            nominal=model._core,
            q_d=q_d,
            kp=per_joint(kp, "kp", n),
            kd=per_joint(kd, "kd", n),
            tf=per_joint(tf, "tf", n),
            ko=per_joint(ko, "ko", n),
            torque_limit=limit,
        )
        super().__init__(core, model)

    def estimate(self, state=None, y=None, dt=1e-3):
        """(v̂, F̂): the velocity and friction torque estimates the controller uses at y.

        Parameters
        ----------
        state : array_like, shape (2n,), optional
            (y_f, ŝ); default: the current state. For a run, a row of
            ``result.controller_state``: the estimate applied from that sample on.
        y : array_like, shape (n,), optional
            Measured position; default: the filter state y_f (then v̂ = 0).
        dt : float
            Controller period [s], > 0 (v̂ = (y − y_f)(1 − e^{−dt/T_f})/dt).
        """
        state = self.state if state is None else state
        y = np.asarray(state, dtype=float)[: self.model.dof] if y is None else y
        return self._core.estimate(state, y, dt)

    kp = core_value("kp")

    kd = core_value("kd")

    tf = core_value("tf")

    ko = core_value("ko")

    torque_limit = core_value("torque_limit")

    def __repr__(self) -> str:
        return (
            f"FrictionObserverPD(kp={self.kp.tolist()}, kd={self.kd.tolist()}, tf={self.tf.tolist()}, "
            f"ko={self.ko.tolist()}, friction={type(self.model.friction).__name__}, q_d={self.q_d.tolist()})"
        )


# --- its kind in the controller registry ---------------------------------------------------------


def _build(plant, q_d, p) -> FrictionObserverPD:
    return FrictionObserverPD(
        plant, q_d, kp=p["kp"], kd=p["kd"], tf=p["tf"], ko=p["ko"], torque_limit=p["torque_limit"]
    )


def _describe(c: FrictionObserverPD) -> dict:
    return {"kp": c.kp, "kd": c.kd, "tf": c.tf, "ko": c.ko}


#: Kp ≥ REST_STIFFNESS_FACTOR · the observer's at-rest stiffness on every joint (see :func:`joint_omegas`).
REST_STIFFNESS_FACTOR = 2.0
#: The largest ω·T the floor raises a joint to (T = 1 ms: the kind is not built for a period).
OMEGA_PERIOD_LIMIT = 0.2
#: The controller period [s] of that limit.
FLOOR_PERIOD = 1e-3
#: [rad] a spring whose range FC/k is below this (the specs' 1e-4 rad rms sensor noise) is left alone.
SPRING_RANGE_MIN = 1e-4


def joint_omegas(omega: float, inertia, friction) -> np.ndarray:
    """The friction-observer family's ω per joint: the searched ω, raised where the joint's PD
    would be softer than the observer's own spring.

    At rest the observer integrates the estimated velocity into its friction state (Dahl: ŝ' =
    σ1 v̂; LuGre: ẑ' = v̂), so F̂ acts as a spring of stiffness k = (∂F/∂s)(∂ṡ/∂v) (Dahl: σ1; LuGre:
    σ0) fed forward with the sign that *pushes* away from where the joint stopped, over a range
    FC/k, then latched at ±FC. A plant with that friction model cancels it with its own bristles;
    a plant whose friction has no such state (the Panda's identified sigmoid) does not: the joint
    at rest sees Kp − k. Measured on the Panda (M_77 = 0.0067 kg m², σ1 = 88 N m/rad), no point
    of the shared box had Kp_7 = M_77 ω² ≥ k; joint 7 was left up to 0.08 rad off (≈ FC/Kp) or in
    a limit cycle, and no run came to rest. Hence ω_i = max(ω, √(REST_STIFFNESS_FACTOR k_i / M_ii))
    where the spring matters and the floor is within the sampled loop's reach: its range FC/k is
    at least SPRING_RANGE_MIN (a stiff LuGre model, σ0 = 1e5, has FC/σ0 ≈ 5e-5 rad: measured on the
    paper's LuGre arm, raising joint 1 to its 143 rad/s floor made that loop diverge) and the floor
    ω·T ≤ OMEGA_PERIOD_LIMIT at 1 ms. On the paper's arm (Dahl σ1 = 1, M_ii ≥ 0.62) the floor is
    below the box's ω ≥ 2 rad/s: the identity.

    Parameters
    ----------
    omega : float
        The searched ω [rad/s].
    inertia : array_like (n,)
        diag M(q_d) of the nominal arm [kg m²].
    friction : DahlFriction or LuGreFriction
        The nominal plant's friction model (the observer's).

    Returns
    -------
    numpy.ndarray (n,)
    """
    blocks = friction.linear_blocks(0.0)
    stiffness = np.asarray(blocks["torque_s"], dtype=float) * np.asarray(blocks["rate_v"], dtype=float)
    floor = np.sqrt(REST_STIFFNESS_FACTOR * stiffness / np.asarray(inertia, dtype=float))
    matters = np.asarray(friction.fc, dtype=float) >= SPRING_RANGE_MIN * stiffness
    reachable = floor * FLOOR_PERIOD <= OMEGA_PERIOD_LIMIT
    return np.where(matters & reachable, np.maximum(float(omega), floor), float(omega))


def _at(point, plant, q_d) -> dict:
    m = joint_inertia(plant, q_d)
    omega = joint_omegas(point["omega"], m, plant.friction)
    g = modal_gains(m, omega, point["zeta"], point["alpha_ratio"] * omega)
    # the observer's correction integrates e into F̂ = (∂F/∂s) ŝ at rest: ko = Ki / (∂F/∂s)
    dF_ds = np.asarray(plant.friction.linear_blocks(0.0)["torque_s"], dtype=float)
    return {"kp": g["kp"], "kd": g["kd"], "tf": point["tf"], "ko": g["ki"] / dF_ds, "torque_limit": plant.limits}


register_kind(
    ControllerKind(
        name="friction_observer",
        label="friction observer + PD",
        keys=(
            gain("kp", doc="[N m/rad] per joint or one for all"),
            gain("kd", doc="[N m s/rad]"),
            gain("tf", 0.01, "[s] derivative filter"),
            gain("ko", 0.0, "observer correction gain (0: open observer)"),
            limit(),
        ),
        build=_build,
        describe=lambda c: listed(_describe(c)),
        search=SearchSpace(
            label="friction observer + PD",
            parameters=(OMEGA, ZETA, ALPHA_RATIO, TF),
            params=_at,
            describe=lambda point, c: listed({**_describe(c), **point}),
            contender="friction observer + PD tuned",
            short="friction obs.\n+ PD",
            doc="nlhinf.FrictionObserverPD: the nominal friction model as observer, F̂ fed forward, ko = Ki/(∂F/∂s).",
        ),
        doc="the nominal friction model as observer with F-hat fed forward, plus PD + gravity compensation",
    )
)
