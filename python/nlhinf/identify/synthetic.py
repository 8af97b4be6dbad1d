"""Synthetic joint logs with known parameters: what the identification is tested and benchmarked on.

The arm follows an exciting trajectory, a finite Fourier series per joint (Swevers et al. 1997;
:mod:`.excitation`), with random coefficients scaled to the joint's range and velocity limit, or
one given (an optimized one from :func:`~.excitation.exciting_trajectory`). The torque is the
**inverse dynamics** of the true plant along it: τ = M(q) q̈ + C(q, q̇) q̇ + G(q) + F, with M, C, G
from nlhinf's C++ core (``arm.mass``, ``arm.bias``) and F from the true friction model driven by
the true velocity (LuGre and Dahl by the C++ models' own step, ``advance``/``evaluate``; the
static ones from :mod:`nlhinf.models.static_friction`). Then what a real log has:

- sample times ``k h + jitter``, the jitter uniform in ±``jitter`` (time stamps are the true
  sample instants, as a joint-state log's header stamps);
- positions with Gaussian encoder noise ``q_noise`` then quantized to ``q_quantum``;
- torques with Gaussian noise ``tau_noise`` and a constant sensor offset per joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..models.friction import LuGreFriction
from ..models.static_friction import coulomb_viscous, sigmoid
from .excitation import REACH, SPEED, FourierTrajectory, Limits, scaled
from .log import JointLog


@dataclass(frozen=True)
class StaticFriction:
    """A static friction truth for synthetic logs: ``"coulomb-viscous"`` (fc, fv) or ``"sigmoid"``
    (phi1, phi2, phi3, fv), each a tuple per joint."""

    model: str
    params: dict = field(default_factory=dict)

    def torque(self, v):
        p = {k: np.asarray(x, dtype=float) for k, x in self.params.items()}
        return coulomb_viscous(v, **p) if self.model == "coulomb-viscous" else sigmoid(v, **p)


@dataclass(frozen=True)
class SyntheticLog:
    """A synthetic log and its truth.

    Attributes
    ----------
    log : JointLog
    arm : the true arm (its inertial parameters are the truth)
    friction : the true friction model
    offset : ndarray, shape (n,)
        The torque sensor's offset [N m].
    tau_noise : float
        Standard deviation of the torque noise [N m]: the held-out residual's floor.
    """

    log: JointLog
    arm: object
    friction: object
    offset: np.ndarray
    tau_noise: float


def fourier_trajectory(arm, duration: float, rng, harmonics: int = 5, base_frequency: float = 0.2):
    """A random Fourier series (:class:`~.excitation.FourierTrajectory`) within the arm's limits:
    35 % of each joint's range (at most ±1.2 rad), peak speed ≤ half the velocity limit and
    ≤ 2 rad/s (no acceleration bound)."""
    n = arm.dof
    ell = np.arange(1, harmonics + 1)
    a = rng.normal(size=(n, harmonics)) / ell
    b = rng.normal(size=(n, harmonics)) / ell
    own = Limits.of(arm, reach_fraction=0.7, speed_fraction=0.5, acceleration=np.inf)
    limits = Limits(own.center, np.minimum(own.reach, REACH), np.minimum(own.speed, SPEED), own.acceleration)
    return scaled(a, b, base_frequency, limits)


def _friction_torque(friction, t, v):
    """F along the true velocity at (non-uniform) times t, by the model's own step."""
    if isinstance(friction, StaticFriction):
        return friction.torque(v)
    n = v.shape[1]
    zero = np.zeros(n)
    if isinstance(friction, LuGreFriction):
        s = (
            np.sign(v[0])
            * (
                np.array(friction.fc)
                + (np.array(friction.fs) - np.array(friction.fc)) * np.exp(-((v[0] / np.array(friction.vs)) ** 2))
            )
            / np.array(friction.sigma0)
        )
    else:
        s = np.sign(v[0]) * np.array(friction.fc)
    out = np.empty_like(v)
    for k in range(t.size):
        out[k] = friction.evaluate(v[k], s, zero)[1]
        if k + 1 < t.size:
            h = t[k + 1] - t[k]
            if isinstance(friction, LuGreFriction):
                s = friction.advance(v[k], v[k + 1], zero, h, s)
            else:  # Dahl: RK2 at the mid-point velocity on 4 sub-steps (its stiffness σ1|v|/FC ≪ 1/h)
                for sub in range(4):
                    vm = v[k] + (v[k + 1] - v[k]) * (sub + 0.5) / 4
                    s_half = s + 0.125 * h * friction.evaluate(vm, s, zero)[0]
                    s = s + 0.25 * h * friction.evaluate(vm, s_half, zero)[0]
    return out


def synthetic_log(
    arm,
    friction,
    *,
    duration: float = 20.0,
    rate: float = 1000.0,
    q_noise: float = 1e-4,
    q_quantum: float = 2.0 * np.pi / 2**20,
    tau_noise: float = 0.2,
    jitter: float = 1e-4,
    offset=None,
    dq_noise: float | None = None,
    seed: int = 0,
    harmonics: int = 5,
    base_frequency: float = 0.2,
    trajectory: FourierTrajectory | None = None,
) -> SyntheticLog:
    """A joint log of ``arm`` with ``friction``, by inverse dynamics along a Fourier trajectory.

    Parameters
    ----------
    arm : TwoLinkArm or UrdfArm
        The true arm.
    friction : DahlFriction, LuGreFriction or StaticFriction
        The true friction.
    duration, rate : float
        Length [s] and nominal sampling rate [Hz].
    q_noise, q_quantum : float
        Encoder noise standard deviation and quantization step [rad] (quantum 0: none).
    tau_noise : float
        Torque noise standard deviation [N m].
    jitter : float
        Half-width [s] of the uniform time-stamp jitter (< half a step).
    offset : array_like, optional
        Torque sensor offset per joint [N m]; default alternating ±0.3.
    dq_noise : float, optional
        With a value, the log also holds velocities: the true q̇ plus Gaussian noise of this
        standard deviation [rad/s].
    seed : int
        Seed of the trajectory and the noise.
    harmonics, base_frequency : int, float
        The random Fourier series' harmonics and base frequency [Hz].
    trajectory : FourierTrajectory, optional
        The trajectory to follow instead of a random one (e.g. the ``trajectory`` of
        :func:`~.excitation.exciting_trajectory`).

    Returns
    -------
    SyntheticLog
    """
    rng = np.random.default_rng(seed)
    n = arm.dof
    random = fourier_trajectory(arm, duration, rng, harmonics, base_frequency)  # drawn anyway: same noise
    trajectory = random if trajectory is None else trajectory
    h = 1.0 / rate
    steps = int(round(duration * rate)) + 1
    t = np.arange(steps) * h + rng.uniform(-jitter, jitter, steps)
    q, dq, ddq = trajectory(t)
    rigid = np.array([arm.mass(q[k]) @ ddq[k] + arm.bias(q[k], dq[k]) for k in range(steps)])
    tau_true = rigid + _friction_torque(friction, t, dq)
    offset = np.where(np.arange(n) % 2 == 0, 0.3, -0.3) if offset is None else np.asarray(offset, dtype=float)
    q_meas = q + rng.normal(0.0, q_noise, q.shape)
    if q_quantum > 0:
        q_meas = np.round(q_meas / q_quantum) * q_quantum
    tau_meas = tau_true + offset + rng.normal(0.0, tau_noise, tau_true.shape)
    dq_meas = None if dq_noise is None else dq + rng.normal(0.0, dq_noise, dq.shape)
    log = JointLog(t=t, q=q_meas, tau=tau_meas, dq=dq_meas, joints=tuple(arm.joint_names), source="synthetic")
    return SyntheticLog(log=log, arm=arm, friction=friction, offset=offset, tau_noise=tau_noise)
