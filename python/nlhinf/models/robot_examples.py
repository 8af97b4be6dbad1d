"""Built-in real arms with realistic friction: the true plant, and the model the designs use.

``robot_example("panda")`` is the Franka Emika Panda of example-robot-data (fingers locked) with,
per joint, the sigmoid friction identified on the real robot (Gaz, Cognetti, Oliva, Robuffo
Giordano, De Luca, IEEE RA-L 2019) as its *true* friction; ``robot_example("ur5")`` the UR5 with
friction of the same order per joint size (:data:`UR5_FRICTION_ASSUMPTION`). Each carries a
Dahl model fitted to the true friction (:func:`fit_dahl`): the designs use that model and never
see the true form. ``docs/robots.md`` documents the fits and their residuals.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.optimize import lsq_linear

from .. import _validate as check
from ..errors import ParameterError
from .friction import DahlFriction, SigmoidFriction
from .plant import Plant
from .static_friction import sigmoid
from .urdf import UrdfArm

#: The Panda's friction per joint 1…7 (Gaz et al. RA-L 2019, Table of the sigmoid model).
PANDA_SIGMOID = {
    "phi1": (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489),
    "phi2": (5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336),
    "phi3": (0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526),
}

#: How the UR5's friction is chosen (no identification of it is published with this model).
UR5_FRICTION_ASSUMPTION = (
    "The UR5 has no published identification here, so each joint takes the sigmoid of the Panda's "
    "joints of its size class (large: Panda joints 1-4, 87 N m; small: joints 5-7, 12 N m): phi2 is "
    "the class mean, phi3 = 0 (the Panda's offsets are asymmetries of one robot, not a property of "
    "the size), and phi1, the Coulomb span, is the class mean scaled by the ratio of rated torques "
    "(UR5 150 N m / 87 N m for shoulder_pan, shoulder_lift, elbow; 28 N m / 12 N m for the wrists): "
    "friction assumed proportional to the gearbox's rated torque."
)

_LARGE, _SMALL = slice(0, 4), slice(4, 7)
_PANDA_LARGE_EFFORT, _PANDA_SMALL_EFFORT = 87.0, 12.0


def ur5_sigmoid(effort) -> dict:
    """The UR5's sigmoid parameters from its six effort limits (see :data:`UR5_FRICTION_ASSUMPTION`)."""
    effort = np.asarray(effort, dtype=float)
    phi1 = np.asarray(PANDA_SIGMOID["phi1"])
    phi2 = np.asarray(PANDA_SIGMOID["phi2"])
    large = effort >= 0.5 * (effort.max() + effort.min())  # the UR5: 150 N m joints vs 28 N m joints
    level = np.where(large, phi1[_LARGE].mean() / _PANDA_LARGE_EFFORT, phi1[_SMALL].mean() / _PANDA_SMALL_EFFORT)
    return {
        "phi1": tuple(float(x) for x in level * effort),
        "phi2": tuple(float(x) for x in np.where(large, phi2[_LARGE].mean(), phi2[_SMALL].mean())),
        "phi3": (0.0,) * len(effort),
    }


@dataclass(frozen=True)
class DahlFit:
    """A Dahl model fitted to a stateless friction curve, with its residuals (per joint).

    Attributes
    ----------
    model : DahlFriction
        The fitted model (fv, σ1, FC per joint).
    v_max : np.ndarray
        [rad/s] the velocity range ±v_max of the steady-state fit (the joint's velocity limit).
    steady_rms, steady_max : np.ndarray
        [N m] rms and max |FC sign(v) + fv v − F_true(v)| over that range.
    dynamic_rms : np.ndarray
        [N m] rms of F_Dahl(t) − F_true(v(t)) over the σ1 fit's velocity sweep.
    true_level : np.ndarray
        [N m] max |F_true| over the range (the scale of the residuals).
    """

    model: DahlFriction
    v_max: np.ndarray
    steady_rms: np.ndarray
    steady_max: np.ndarray
    dynamic_rms: np.ndarray
    true_level: np.ndarray


#: Velocity samples of the steady-state fit per side (uniform in v on (0, v_max]).
FIT_POINTS = 2001
#: The σ1 fit's sweep: v(t) = v_max (t/T) sin(2π t / period), T = SWEEP_PERIODS · period.
SWEEP_PERIOD, SWEEP_PERIODS, SWEEP_SAMPLES = 1.0, 4, 4000


def dahl_response(v, dt, sigma1, fc, f0=0.0):
    """The Dahl state Fd along velocity histories (exact between samples for piecewise-constant v).

    With the sign of v fixed over a sample, Ḟd = σ1 v (1 − sgn(v) Fd/FC) is linear in the
    displacement x = ∫v: Fd → sgn(v) FC + (Fd − sgn(v) FC) e^{−σ1 |Δx| / FC}.

    Parameters
    ----------
    v : array_like, shape (samples,) or (samples, n)
        Velocities [rad/s], held over each sample of length dt [s].
    sigma1, fc : array_like
        Broadcast against v's sample shape (``()`` or ``(n,)``), or with a trailing axis of
        σ1 candidates (``(n, k)``) [N m/rad], [N m].

    Returns
    -------
    numpy.ndarray, shape (samples,) + the broadcast shape of v[0], sigma1 and fc
    """
    v = np.asarray(v, dtype=float)
    sigma1, fc = np.asarray(sigma1, dtype=float), np.asarray(fc, dtype=float)
    if sigma1.ndim > v.ndim - 1:  # candidates on a trailing axis
        v = v[..., None]
    shape = np.broadcast_shapes(v.shape[1:], sigma1.shape, fc.shape)
    out = np.empty((len(v),) + shape)
    f = np.full(shape, float(f0))
    decay = np.exp(-sigma1 * np.abs(v) * dt / fc)
    target = np.sign(v) * fc
    for k in range(len(v)):
        out[k] = f
        f = target[k] + (f - target[k]) * decay[k]
    return out


#: Largest |λ|·dt of the Dahl state's own decay σ1 |q̇| / FC at the velocity limit: the fitted
#: model must run at the 1 ms period (RK4's real-axis limit is 2.79; the H∞ regulators and the
#: friction observer integrate their Dahl model at their period).
DAHL_SPEED_LIMIT = 1.0


def fit_dahl(true: SigmoidFriction, v_max, dt: float = 1e-3) -> DahlFit:
    """Fit a Dahl model (fv, σ1, FC per joint) to a sigmoid friction by least squares.

    FC and fv: the steady-state curve FC sign(v) + fv v against the true curve on a uniform grid of
    ±v_max (linear least squares, FC ≥ 1e-3 N m and fv ≥ 0). σ1 (which sets how fast Fd reaches
    ±FC after a reversal; the steady state does not see it): least squares of F_Dahl(t) against
    F_true(v(t)) along a growing sine sweep of velocity up to ±v_max (a grid in log10 σ1 over
    [1, σ1_max] N m/rad at 1/100 of the range, refined 100-fold around its best point), with
    σ1_max = DAHL_SPEED_LIMIT · FC / (v_max · dt): the Dahl state's decay σ1 |q̇| / FC at the
    velocity limit stays within one step of ``dt`` (a stiffer fit diverges in the designs'
    observers at their period; unbounded, the sweep asks for σ1 up to ~2300 N m/rad).

    Parameters
    ----------
    true : SigmoidFriction
        The true friction.
    v_max : array_like, shape (n,)
        [rad/s] each joint's velocity range (> 0, finite).
    dt : float
        [s] the period the model must run at (> 0).
    """
    n = true.dof
    v_max = np.asarray(v_max, dtype=float).reshape(-1)
    if v_max.shape != (n,) or not np.all(np.isfinite(v_max)) or not np.all(v_max > 0):
        raise ParameterError("v_max", v_max, f"must be {n} finite velocities > 0 (one per joint)")
    dt = check.positive(dt, "dt")
    p1, p2, p3, fv_true = (np.asarray(getattr(true, k), dtype=float) for k in ("phi1", "phi2", "phi3", "fv"))
    fc, fv = np.empty(n), np.empty(n)
    s_rms, s_max, level = np.empty(n), np.empty(n), np.empty(n)
    for j in range(n):
        side = np.linspace(v_max[j] / FIT_POINTS, v_max[j], FIT_POINTS)
        v = np.concatenate([-side[::-1], side])
        f_true = sigmoid(v, p1[j], p2[j], p3[j], fv_true[j])
        basis = np.column_stack([np.sign(v), v])
        sol = lsq_linear(basis, f_true, bounds=([1e-3, 0.0], [np.inf, np.inf]))
        fc[j], fv[j] = sol.x
        r = basis @ sol.x - f_true
        s_rms[j], s_max[j], level[j] = np.sqrt(np.mean(r**2)), np.max(np.abs(r)), np.max(np.abs(f_true))

    t = np.linspace(0.0, SWEEP_PERIODS * SWEEP_PERIOD, SWEEP_SAMPLES, endpoint=False)
    h = t[1] - t[0]  # the sweep's sample
    vs = v_max * ((t / t[-1]) * np.sin(2.0 * np.pi * t / SWEEP_PERIOD))[:, None]  # (samples, n)
    f_sweep = sigmoid(vs, p1, p2, p3, fv_true) - fv * vs  # what the Dahl state must supply
    # per joint, a coarse then a fine grid in log10 σ1 (deterministic; every joint and candidate at once)
    top = np.log10(np.maximum(DAHL_SPEED_LIMIT * fc / (v_max * dt), 1.0))
    grid = np.linspace(0.0, 1.0, 101)[None, :] * top[:, None]
    for _ in range(2):
        cost = np.mean((dahl_response(vs, h, 10.0**grid, fc[:, None]) - f_sweep[..., None]) ** 2, axis=0)
        k = np.argmin(cost, axis=1)
        centre = grid[np.arange(n), k]
        width = grid[:, 1] - grid[:, 0]
        best = cost[np.arange(n), k]
        grid = np.minimum(centre[:, None] + np.linspace(-1.0, 1.0, 101) * width[:, None], top[:, None])
    sigma1, d_rms = 10.0**centre, np.sqrt(best)
    model = DahlFriction(fv=tuple(fv.tolist()), sigma1=tuple(sigma1.tolist()), fc=tuple(fc.tolist()))
    return DahlFit(model, v_max, s_rms, s_max, d_rms, level)


@dataclass(frozen=True)
class RobotExample:
    """A built-in real arm: the true plant, the design model, and the fit between them.

    Attributes
    ----------
    name : str
        ``"panda"`` or ``"ur5"``.
    plant : Plant
        The true plant: the URDF arm with its sigmoid friction and the URDF's effort limits.
    model : Plant
        The same arm with the fitted Dahl friction: what every design is built on.
    fit : DahlFit
        The fit of ``model``'s friction to ``plant``'s.
    """

    name: str
    plant: Plant
    model: Plant
    fit: DahlFit


ROBOTS = ("panda", "ur5")


def robot_example(name: str) -> RobotExample:
    """The Panda (7 joints) or the UR5 (6) with realistic friction; see the module docstring.

    Parameters
    ----------
    name : {"panda", "ur5"}
        The robot.
    """
    if not isinstance(name, str) or name not in ROBOTS:
        raise ParameterError("name", name, f"must be one of {', '.join(map(repr, ROBOTS))}")
    return _robot_example(name)


@cache
def _robot_example(name: str) -> RobotExample:  # the fit takes ~1 s: once per robot and process
    arm = UrdfArm.example(name)
    params = dict(PANDA_SIGMOID) if name == "panda" else ur5_sigmoid(arm.effort_limit)
    true = SigmoidFriction(**params)
    fit = fit_dahl(true, arm.velocity_limit)
    limit = tuple(arm.effort_limit.tolist())
    return RobotExample(name, Plant(arm, true, limit), Plant(arm, fit.model, limit), fit)
