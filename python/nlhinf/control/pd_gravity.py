"""PD + gravity compensation from the measured position: the simplest sensible baseline."""

from __future__ import annotations

from ..models.plant import Plant
from .base import Controller, core_class, core_value, per_joint, plant_and_limit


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
