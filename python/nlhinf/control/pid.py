"""PID with anti-windup from the measured position: the industrial baseline (issue #10)."""

from __future__ import annotations

import numpy as np

from ..models.plant import Plant
from .base import Controller, core_class, core_value, per_joint, per_joint_limit, plant_and_limit
from .registry import (
    ALPHA_RATIO,
    OMEGA,
    TF,
    ZETA,
    ControllerKind,
    Key,
    SearchSpace,
    choice,
    gain,
    joint_inertia,
    limit,
    listed,
    modal_gains,
    register_kind,
)


class PID(Controller):
    """PID with a filtered derivative, a torque limit with anti-windup and optional gravity
    compensation, from y only (C++: ``cpp/include/nlhinf/control/pid.hpp``).

    ``τ_u = g(y) + Kp (q_d − y) + I − Kd v̂``, ``τ = clip(τ_u, ±torque_limit)``, where v̂ is a
    filtered derivative of y, ``v̂ = (y − y_f)(1 − e^{−h/T_f})/h`` with the lag
    ``y_f ← y + (y_f − y) e^{−h/T_f}`` (the filtered backward difference: → ``s/(T_f s + 1)`` for
    small h/T_f, exact for a ramp; y_f starts at y(0): no derivative kick), and I the integral term
    [N m] of the measured error ``q_d − y``, advanced once per controller period h:

    - ``"back_calculation"``: ``I ← I + h Ki e + (1 − exp(−h/tt)) (τ − τ_u)``;
    - ``"conditional"``: ``I ← I + h Ki e`` except while the joint is saturated and integrating
      would push it further into the limit;
    - ``"none"``: ``I ← I + h Ki e`` (winds up).

    With a constant sensor bias w0 the joint settles at ``q_d − w0``: the floor of any output
    feedback.

    Parameters
    ----------
    model : Plant
        The plant model (its arm gives G).
    q_d : array_like, shape (n,)
        Set point [rad].
    kp, ki, kd : float or array_like of shape (n,)
        Proportional [N m/rad], integral [N m/(rad s)] and derivative [N m s/rad] gains, ≥ 0.
    tf : float or array_like of shape (n,)
        Time constant of the derivative filter [s], > 0. Default 0.01.
    torque_limit : None, float or array_like of shape (n,)
        |τ_i| ≤ limit_i [N m] (inf: none). Default: the model's torque limit.
    anti_windup : {"back_calculation", "conditional", "none"}
        How the integrator is kept bounded at the torque limit. Default back-calculation.
    tt : None, float or array_like of shape (n,)
        Tracking time constant of back-calculation [s], > 0 (inf: off). Default 0.1.
    gravity : {"measured", "target", "none"}
        Gravity compensation G(y), the constant G(q_d), or none (the integrator then has to
        supply the holding torque). Default "measured".

    Raises
    ------
    ParameterError
        A gain < 0, tf or tt not > 0, a bad limit, or an unknown anti_windup/gravity name.
    TypeError
        model not a Plant, or a non-numeric argument.

    Examples
    --------
    >>> import nlhinf
    >>> plant = nlhinf.Plant(torque_limit=40.0)
    >>> pid = nlhinf.PID(plant, (0.1, 0.3), kp=(900, 60), ki=(3000, 200), kd=(90, 6))
    >>> tau = pid.step(y=(0.0, 0.0), dt=1e-3)
    """

    def __init__(
        self,
        model: Plant,
        q_d,
        kp,
        ki,
        kd,
        tf=0.01,
        torque_limit=None,
        anti_windup: str = "back_calculation",
        tt=0.1,
        gravity: str = "measured",
    ):
        n, limit = plant_and_limit(model, torque_limit)
        core = core_class(model, "PID", with_friction=False)(
            arm=model.arm._core,
            q_d=q_d,
            kp=per_joint(kp, "kp", n),
            ki=per_joint(ki, "ki", n),
            kd=per_joint(kd, "kd", n),
            tf=per_joint(tf, "tf", n),
            torque_limit=limit,
            anti_windup=anti_windup,
            tt=per_joint_limit(np.inf if tt is None else tt, "tt", n),
            gravity=gravity,
        )
        super().__init__(core, model)

    kp = core_value("kp")

    ki = core_value("ki")

    kd = core_value("kd")

    tf = core_value("tf")

    tt = core_value("tt")

    torque_limit = core_value("torque_limit")

    @property
    def anti_windup(self) -> str:
        return self._core.anti_windup

    @property
    def gravity(self) -> str:
        return self._core.gravity

    @property
    def integral(self) -> np.ndarray:
        """The integral term I [N m] (the last n state entries)."""
        return self.state[self.model.dof :]

    def __repr__(self) -> str:
        return (
            f"PID(kp={self.kp.tolist()}, ki={self.ki.tolist()}, kd={self.kd.tolist()}, tf={self.tf.tolist()}, "
            f"anti_windup={self.anti_windup!r}, gravity={self.gravity!r}, q_d={self.q_d.tolist()})"
        )


# --- its kind in the controller registry ---------------------------------------------------------


def _build(plant, q_d, p) -> PID:
    return PID(
        plant,
        q_d,
        kp=p["kp"],
        ki=p["ki"],
        kd=p["kd"],
        tf=p["tf"],
        torque_limit=p["torque_limit"],
        anti_windup=p["anti_windup"],
        tt=p["tt"],
        gravity=p["gravity"],
    )


def _describe(c: PID) -> dict:
    return {"kp": c.kp, "ki": c.ki, "kd": c.kd, "tf": c.tf, "tt": c.tt}


def _at(point, plant, q_d) -> dict:
    g = modal_gains(joint_inertia(plant, q_d), point["omega"], point["zeta"], point["alpha_ratio"] * point["omega"])
    # Åström–Hägglund: T_t = √(T_i T_d) = √(Kd/Ki); no integral (Ki = 0): no back-calculation (inf)
    tt = np.sqrt(np.divide(g["kd"], g["ki"], out=np.full_like(g["kd"], np.inf), where=g["ki"] > 0))
    return {
        "kp": g["kp"],
        "ki": g["ki"],
        "kd": g["kd"],
        "tf": point["tf"],
        "torque_limit": plant.limits,
        "anti_windup": "back_calculation",
        "tt": tt,
        "gravity": "measured",
    }


register_kind(
    ControllerKind(
        name="pid",
        label="PID (anti-windup)",
        keys=(
            gain("kp", doc="[N m/rad] per joint or one for all"),
            gain("ki", doc="[N m/(rad s)]"),
            gain("kd", doc="[N m s/rad]"),
            gain("tf", 0.01, "[s] derivative filter"),
            limit(),
            choice(
                "anti_windup",
                ("back_calculation", "conditional", "none"),
                "back_calculation",
                "back-calculation with time constant tt, conditional integration, or none",
            ),
            Key("tt", "limit", 0.1, doc="[s] back-calculation tracking time constant (inf: off)"),
            choice("gravity", ("measured", "target", "none"), "measured", "G(y), G(q_d) or none"),
        ),
        build=_build,
        describe=lambda c: listed(_describe(c)) | {"anti_windup": c.anti_windup, "gravity": c.gravity},
        search=SearchSpace(
            label="PID (anti-windup)",
            parameters=(OMEGA, ZETA, ALPHA_RATIO, TF),
            params=_at,
            describe=lambda point, c: (
                listed({**_describe(c), **point}) | {"anti_windup": c.anti_windup, "gravity": c.gravity}
            ),
            contender="PID tuned",
            short="PID",
            doc="nlhinf.PID with G(y), back-calculation with T_t = √(Kd/Ki), clipped to the actuator limit.",
        ),
        doc="PID with a filtered derivative, anti-windup and gravity compensation from y",
    )
)
