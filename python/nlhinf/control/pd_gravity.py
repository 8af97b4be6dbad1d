"""PD + gravity compensation from the measured position: the simplest sensible baseline."""

from __future__ import annotations

from ..models.plant import Plant
from .base import Controller, core_class, core_value, per_joint, plant_and_limit
from .registry import (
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


class PDGravity(Controller):
    """PD + gravity compensation (Takegaki–Arimoto) from y only.

    ``τ = G(y) + Kp (q_d − y) − Kd v̂``, with v̂ the filtered derivative ``s/(T_f s + 1)`` of y
    whose state starts at y(0) (no derivative kick), clipped to ±torque_limit.

    Parameters
    ----------
    model : Plant
        The plant model (its arm gives G).
    q_d : array_like, shape (n,)
        Set point [rad].
    kp, kd : float or array_like of shape (n,)
        Proportional [N m/rad] and derivative [N m s/rad] gains, ≥ 0.
    tf : float or array_like of shape (n,)
        Time constant of the derivative filter [s], > 0. Default 0.01.
    torque_limit : None, float or array_like of shape (n,)
        |τ_i| ≤ limit_i (inf: none). Default: the model's torque limit.
    """

    def __init__(self, model: Plant, q_d, kp, kd, tf=0.01, torque_limit=None):
        n, limit = plant_and_limit(model, torque_limit)
        core = core_class(model, "PDGravity", with_friction=False)(
            arm=model.arm._core,
            q_d=q_d,
            kp=per_joint(kp, "kp", n),
            kd=per_joint(kd, "kd", n),
            tf=per_joint(tf, "tf", n),
            torque_limit=limit,
        )
        super().__init__(core, model)

    kp = core_value("kp")

    kd = core_value("kd")

    tf = core_value("tf")

    torque_limit = core_value("torque_limit")

    def __repr__(self) -> str:
        return (
            f"PDGravity(kp={self.kp.tolist()}, kd={self.kd.tolist()}, tf={self.tf.tolist()}, q_d={self.q_d.tolist()})"
        )


# --- its kind in the controller registry ---------------------------------------------------------


def _build(plant, q_d, p) -> PDGravity:
    return PDGravity(plant, q_d, kp=p["kp"], kd=p["kd"], tf=p["tf"], torque_limit=p["torque_limit"])


def _describe(c: PDGravity) -> dict:
    return {"kp": c.kp, "kd": c.kd, "tf": c.tf}


def _at(point, plant, q_d) -> dict:
    g = modal_gains(joint_inertia(plant, q_d), point["omega"], point["zeta"])
    return {"kp": g["kp"], "kd": g["kd"], "tf": point["tf"], "torque_limit": plant.limits}


register_kind(
    ControllerKind(
        name="pd_gravity",
        label="PD + gravity",
        keys=(
            gain("kp", doc="[N m/rad] per joint or one for all"),
            gain("kd", doc="[N m s/rad]"),
            gain("tf", 0.01, "[s] derivative filter"),
            limit(),
        ),
        build=_build,
        describe=lambda c: listed(_describe(c)),
        search=SearchSpace(
            label="PD + gravity",
            parameters=(OMEGA, ZETA, TF),
            params=_at,
            describe=lambda point, c: listed({**_describe(c), **point}),
            contender="PD + gravity tuned",
            short="PD + G",
            doc="τ = G(y) + Kp(q_d − y) − Kd v̂, clipped to the actuator limit (nlhinf.PDGravity).",
        ),
        doc="PD + gravity compensation from y (kp, kd per joint or one for all; tf the derivative filter, 0.01 s)",
    )
)
