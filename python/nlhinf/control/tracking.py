"""Point-to-point moves: a minimum-jerk reference from q0 to q_d, timed within the arm's limits,
and the wrapper that makes any regulator about q_d track it (``cpp/include/nlhinf/control/tracking.hpp``).

A regulator designed about q_d (the H∞ regulator linearized at q_d, PD + gravity, PID, ...) keeps
its design; the wrapper feeds it ``y − r(t) + q_d``, so it regulates the tracking error q − r(t)
as if it were the error about q_d, and adds the model's inverse dynamics along r(t) as feed-forward.
When the move ends (t ≥ T) the loop is the regulator's own, at its own linearization point q_d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..errors import ParameterError
from ..models.friction import DahlFriction, LuGreFriction
from ..models.plant import Plant
from .base import Controller, core_class, plant_and_limit

#: Peak velocity of the minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵: max ṡ = 15/8 (at τ = 1/2).
PEAK_SPEED = 15.0 / 8.0


def minimum_jerk(q0, q_d, duration, t):
    """r, ṙ, r̈ of the minimum-jerk move from q0 to q_d over ``duration`` at the times t (numpy).

    Returns arrays of shape (len(t), n).
    """
    q0, q_d = np.asarray(q0, dtype=float), np.asarray(q_d, dtype=float)
    tau = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)[:, None]
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau**2) / duration**2
    step = q_d - q0
    return q0 + step * s, step * ds, step * dds


@dataclass(frozen=True)
class Move:
    """A point-to-point move: from q0 to q_d along a minimum-jerk profile over ``duration`` seconds.

    Attributes
    ----------
    q0, q_d : tuple
        Start and target [rad], n each.
    duration : float
        [s] the move's length T (> 0); r(t) = q_d for t ≥ T.
    """

    q0: tuple
    q_d: tuple
    duration: float

    def __post_init__(self):
        q0 = check.array(self.q0, "q0").ravel()
        q_d = check.vector(self.q_d, "q_d", q0.size)
        object.__setattr__(self, "q0", tuple(q0.tolist()))
        object.__setattr__(self, "q_d", tuple(q_d.tolist()))
        d = check.real_scalar(self.duration, "duration")
        if not (d > 0 and math.isfinite(d)):
            raise ParameterError("duration", self.duration, "must be a finite time > 0 [s]")
        object.__setattr__(self, "duration", float(d))

    def at(self, t):
        """r, ṙ, r̈ at the times t, arrays of shape (len(t), n)."""
        return minimum_jerk(self.q0, self.q_d, self.duration, np.atleast_1d(t))

    def feedforward(self, model: Plant, t, friction: bool = True) -> np.ndarray:
        """τ_ff(t) − G(q_d) + G(q_d) = M(r) r̈ + C(r, ṙ) ṙ + G(r) (+ the model friction's steady
        state): the torque the model needs along the move, shape (len(t), n)."""
        r, dr, ddr = self.at(t)
        fv, fc = steady_friction(model) if friction else (np.zeros(model.dof), np.zeros(model.dof))
        arm = model.arm
        return np.array(
            [
                arm.mass(r[k]) @ ddr[k]
                + arm.coriolis(r[k], dr[k]) @ dr[k]
                + arm.gravity(r[k])
                + fv * dr[k]
                + fc * np.sign(dr[k])
                for k in range(len(r))
            ]
        )

    @classmethod
    def timed(cls, model: Plant, q0, q_d, *, velocity_fraction=0.5, torque_fraction=0.5, samples=201) -> Move:
        """The shortest minimum-jerk move whose peak speed is at most ``velocity_fraction`` of each
        joint's velocity limit and whose feed-forward torque (:meth:`feedforward`, the model's
        friction included) stays within ``torque_fraction`` of its torque limit.

        The speed rule gives T ≥ (15/8)|q_d − q0|/(fraction · v_max) per joint in closed form; the
        torque rule is then checked on ``samples`` points of the move and T grown by 5 % until it
        holds (the rest is headroom for the feedback). A joint without a limit imposes nothing.
        """
        n = model.dof
        q0 = check.vector(q0, "q0", n)
        q_d = check.vector(q_d, "q_d", n)
        for name, f in (("velocity_fraction", velocity_fraction), ("torque_fraction", torque_fraction)):
            if not (isinstance(f, (int, float)) and not isinstance(f, bool) and 0 < f <= 1):
                raise ParameterError(name, f, "must be a number in (0, 1]")
        v_lim = np.asarray(getattr(model.arm, "velocity_limit", np.full(n, np.inf)), dtype=float)
        step = np.abs(q_d - q0)
        with np.errstate(divide="ignore", invalid="ignore"):
            per_joint = np.where(np.isfinite(v_lim) & (step > 0), PEAK_SPEED * step / (velocity_fraction * v_lim), 0.0)
        duration = max(float(per_joint.max(initial=0.0)), 1e-3)
        limit = model.limits
        for _ in range(200):
            move = cls(tuple(q0), tuple(q_d), duration)
            t = np.linspace(0.0, duration, samples)
            tau = np.abs(move.feedforward(model, t))
            if np.all(tau <= torque_fraction * limit):
                return move
            duration *= 1.05
        raise ParameterError(
            "q_d",
            q_d,
            f"the model cannot hold the move within {torque_fraction:g} of its torque limits at any speed "
            "(gravity alone exceeds them along the move)",
        )


def steady_friction(model: Plant) -> tuple[np.ndarray, np.ndarray]:
    """(fv, FC) of the model friction's steady state at a constant sliding velocity: Dahl
    fv q̇ + FC sign q̇; LuGre σ2 q̇ + FC sign q̇ (past its Stribeck hump). A model without a
    Coulomb level (the sigmoid) gives zeros: no friction feed-forward."""
    fr = model.friction
    zero = np.zeros(model.dof)
    if isinstance(fr, DahlFriction):
        return np.asarray(fr.fv, dtype=float), np.asarray(fr.fc, dtype=float)
    if isinstance(fr, LuGreFriction):
        return np.asarray(fr.sigma2, dtype=float), np.asarray(fr.fc, dtype=float)
    return zero, zero


class Tracking(Controller):
    """A regulator about q_d tracking a :class:`Move` (``tracking.hpp`` has the law).

    Parameters
    ----------
    controller : Controller
        The regulator, built on ``model`` with target ``move.q_d`` (any kind of the registry).
    move : Move
        The move; its q_d must be the controller's.
    feedforward : bool
        Add the model's inverse dynamics along r(t) (default True).
    friction_feedforward : bool
        Include the model friction's steady state in it (default False: only for kinds whose
        model has the friction, :data:`FRICTION_MODEL_KINDS`).
    torque_limit : None, float or array_like of shape (n,)
        |τ_i| ≤ limit_i of the sum. Default: the model's.
    """

    def __init__(
        self, controller: Controller, move: Move, *, feedforward=True, friction_feedforward=False, torque_limit=None
    ):
        if not isinstance(controller, Controller) or isinstance(controller, Tracking):
            raise TypeError(
                f"controller={controller!r}: must be a regulator (HinfRegulator, PDGravity, ...), not a Tracking"
            )
        if not isinstance(move, Move):
            raise TypeError(f"move={move!r}: must be a nlhinf.Move")
        for name, flag in (("feedforward", feedforward), ("friction_feedforward", friction_feedforward)):
            if not isinstance(flag, (bool, np.bool_)):
                raise TypeError(f"{name}={flag!r}: must be True or False")
        model = controller.model
        n, limit = plant_and_limit(model, torque_limit)
        if len(move.q_d) != n or not np.array_equal(np.asarray(move.q_d), controller.q_d):
            raise ParameterError(
                "move.q_d", move.q_d, f"must be the controller's target q_d = {tuple(controller.q_d.tolist())}"
            )
        fv, fc = steady_friction(model) if friction_feedforward else (np.zeros(n), np.zeros(n))
        core = core_class(model, "Tracking", with_friction=False)(
            controller=controller._core,
            arm=model.arm._core,
            q0=np.asarray(move.q0),
            duration=move.duration,
            feedforward=bool(feedforward),
            fv=fv,
            fc=fc,
            torque_limit=limit,
        )
        super().__init__(core, model)
        self.inner = controller
        self.move = move
        self.rho = controller.rho
        self._flags = (bool(feedforward), bool(friction_feedforward), torque_limit)

    @property
    def period(self):
        """The inner controller's control period (None: any)."""
        return getattr(self.inner, "period", None)

    @property
    def rk4_dt_limit(self) -> float:
        """The inner controller's RK4 period limit (inf: none)."""
        return getattr(self.inner, "rk4_dt_limit", math.inf)

    def at_period(self, period) -> Tracking:
        """The same tracking of the inner controller re-built for ``period``."""
        ff, fff, limit = self._flags
        inner = self.inner.at_period(period)  # type: ignore[attr-defined]  # only a controller with a period
        return Tracking(inner, self.move, feedforward=ff, friction_feedforward=fff, torque_limit=limit)

    @property
    def equilibrium_state(self) -> np.ndarray:
        """The inner controller's rest state at q_d, and the clock past the move."""
        return np.append(self.inner.equilibrium_state, self.move.duration)


def tracking(controller: Controller, move: Move) -> Controller:
    """``controller`` tracking ``move`` with the feed-forward of its family's model: the rigid
    body for every controller (each is built on the model's arm), plus the friction's steady
    state for those whose model has the friction (the H∞ regulators, the friction observer)."""
    if isinstance(controller, Tracking):
        return controller
    from .friction_observer import FrictionObserverPD
    from .hinf import HinfRegulator

    return Tracking(controller, move, friction_feedforward=isinstance(controller, (HinfRegulator, FrictionObserverPD)))
