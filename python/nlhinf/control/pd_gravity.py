"""PD + gravity compensation from the measured position: the simplest sensible baseline."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..models.plant import Plant
from .base import Controller, core_class


def per_joint(value, name: str, n: int):
    """A scalar for every joint or an array of n (the core checks the values)."""
    if check.ndim(value) == 0 and not isinstance(value, (str, bytes)) and value is not None:
        return np.full(n, check.real_scalar(value, name))
    return value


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
        if not isinstance(model, Plant):
            raise TypeError(f"model={model!r}: must be a Plant")
        n = model.dof
        limit = model.limits if torque_limit is None else per_joint(torque_limit, "torque_limit", n)
        core = core_class(model, "PDGravity", with_friction=False)(
            arm=model.arm._core,
            q_d=q_d,
            kp=per_joint(kp, "kp", n),
            kd=per_joint(kd, "kd", n),
            tf=per_joint(tf, "tf", n),
            torque_limit=limit,
        )
        super().__init__(core, model)

    @property
    def kp(self) -> np.ndarray:
        return self._core.kp

    @property
    def kd(self) -> np.ndarray:
        return self._core.kd

    @property
    def tf(self) -> np.ndarray:
        return self._core.tf

    @property
    def torque_limit(self) -> np.ndarray:
        return self._core.torque_limit

    def __repr__(self) -> str:
        return (
            f"PDGravity(kp={self.kp.tolist()}, kd={self.kd.tolist()}, tf={self.tf.tolist()}, q_d={self.q_d.tolist()})"
        )
