"""Linear ADRC (Gao 2003) from the measured position: the practical competitor against friction."""

from __future__ import annotations

import numpy as np

from ..models.plant import Plant
from .base import Controller, core_class, core_value, per_joint, plant_and_limit
from .registry import ControllerKind, Parameter, SearchSpace, gain, limit, listed, register_kind


class ADRC(Controller):
    """Linear active disturbance rejection control per joint, from y only
    (C++: ``cpp/include/nlhinf/control/adrc.hpp``).

    Per joint the model is ``q̈ = f + b0 u`` with ``u = τ − G(y)``, ``b0 = 1/M_ii(q_d)`` of the
    nominal arm and f the total disturbance (friction, coupling, model error, w). An extended-state
    observer of order 3 with its three poles at −ω_o (gains 3ω_o, 3ω_o², ω_o³) estimates
    ``(q, q̇, f)`` as ``(ẑ1, ẑ2, ẑ3)``, and

    ``τ = clip((kp (q_d − ẑ1) − kd ẑ2 − ẑ3)/b0 + G(y), ±torque_limit)``, ``kp = ω_c²``, ``kd = 2ω_c``,

    so that with ẑ3 = f the loop is the ideal ``q̈ = kp (q_d − q) − kd q̇``, poles (s + ω_c)².
    The gravity feed-forward is G(y), the nominal arm's gravity at the measured position (as PD +
    gravity and the PID use it): the observer then only has to estimate what the model lacks.
    Anti-windup: the observer is driven by the applied, clipped torque (τ − G(y)), so ẑ3 keeps
    tracking the true f while a joint is saturated and stays bounded. The observer is advanced
    by its exact zero-order-hold discretization over the controller period (computed at the first
    step of a period): stable for every ω_o·dt.

    Parameters
    ----------
    model : Plant
        The plant model (its arm gives M(q_d) and G).
    q_d : array_like, shape (n,)
        Set point [rad].
    omega_o : float or array_like of shape (n,)
        Observer bandwidth ω_o [rad/s], > 0 (typically 3 to 10 times ω_c).
    omega_c : float or array_like of shape (n,)
        Controller bandwidth ω_c [rad/s], > 0.
    torque_limit : None, float or array_like of shape (n,)
        |τ_i| ≤ limit_i [N m] (inf: none). Default: the model's torque limit.

    Raises
    ------
    ParameterError
        omega_o or omega_c not > 0, a bad limit or q_d.
    TypeError
        model not a Plant, or a non-numeric argument.

    Examples
    --------
    >>> import nlhinf
    >>> adrc = nlhinf.ADRC(nlhinf.Plant(torque_limit=40.0), (0.1, 0.3), omega_o=100.0, omega_c=20.0)
    >>> tau = adrc.step(y=(0.0, 0.0), dt=1e-3)
    """

    def __init__(self, model: Plant, q_d, omega_o, omega_c, torque_limit=None):
        n, lim = plant_and_limit(model, torque_limit)
        core = core_class(model, "ADRC", with_friction=False)(
            arm=model.arm._core,
            q_d=q_d,
            omega_o=per_joint(omega_o, "omega_o", n),
            omega_c=per_joint(omega_c, "omega_c", n),
            torque_limit=lim,
        )
        super().__init__(core, model)

    omega_o = core_value("omega_o", "Observer bandwidth ω_o [rad/s] per joint.")

    omega_c = core_value("omega_c", "Controller bandwidth ω_c [rad/s] per joint.")

    b0 = core_value("b0", "Input gain b0 = 1/M_ii(q_d) of the nominal arm per joint.")

    torque_limit = core_value("torque_limit")

    @property
    def equilibrium_state(self) -> np.ndarray:
        """At rest at q_d on the nominal plant: ẑ1 = q_d, ẑ2 = 0 and ẑ3 = f = 0 (τ = G(q_d))."""
        n = self.model.dof
        return np.concatenate([self.q_d, np.zeros(2 * n)])

    def __repr__(self) -> str:
        return (
            f"ADRC(omega_o={self.omega_o.tolist()}, omega_c={self.omega_c.tolist()}, "
            f"torque_limit={self.torque_limit.tolist()}, q_d={self.q_d.tolist()})"
        )


# --- its kind in the controller registry ---------------------------------------------------------


def _build(plant, q_d, p) -> ADRC:
    return ADRC(plant, q_d, omega_o=p["omega_o"], omega_c=p["omega_c"], torque_limit=p["torque_limit"])


def _describe(c: ADRC) -> dict:
    return listed({"omega_o": c.omega_o, "omega_c": c.omega_c, "b0": c.b0})


def _at(point, plant, q_d) -> dict:
    omega_c = point["omega_c"]
    return {"omega_c": omega_c, "omega_o": point["observer_ratio"] * omega_c, "torque_limit": plant.limits}


register_kind(
    ControllerKind(
        name="adrc",
        label="linear ADRC",
        keys=(
            gain("omega_o", doc="[rad/s] observer bandwidth per joint or one for all"),
            gain("omega_c", doc="[rad/s] controller bandwidth"),
            limit(),
        ),
        build=_build,
        describe=_describe,
        search=SearchSpace(
            label="linear ADRC",
            # ω_c as the other baselines' ω; ω_o/ω_c from 2 to 20 (the usual 3-10 inside): at the
            # box's corner ω_o = 1600 rad/s, ω_o·dt = 1.6 at 1 ms, within the exact ESO's range.
            parameters=(
                Parameter("omega_c", 2.0, 80.0, unit="rad/s", doc="controller bandwidth ω_c"),
                Parameter("observer_ratio", 2.0, 20.0, doc="ω_o/ω_c"),
            ),
            params=_at,
            describe=lambda point, c: {**_describe(c), **listed(point)},
            contender="linear ADRC tuned",
            short="ADRC",
            doc="nlhinf.ADRC: ESO of order 3 with poles at −ω_o, PD at ω_c on the estimates, G(y) fed forward, "
            "the ESO driven by the clipped torque.",
        ),
        doc="linear ADRC (Gao 2003): omega_o, omega_c per joint or one for all",
    )
)
