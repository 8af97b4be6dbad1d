"""``nlhinf.identify``: rigid-body and friction parameters from a joint log.

The steps (each in its module): read and check the log (:mod:`.log`), q̇ and q̈ by zero-phase
filtering (:mod:`.filtering`), split it into a fit part (the first ``1 − holdout``) and a held-out
part (the rest), then for each model — the rigid body alone and with each friction model — fit
on the first part and measure the residual on both:

- rigid body: with ``inertia=True`` its base parameters (:mod:`.rigid_body`), else the arm's
  own (the URDF's or the 2-DOF arm's) as given; plus a constant torque-sensor offset per joint;
- ``coulomb-viscous``: linear, fitted with the rigid body in one weighted least squares;
- ``sigmoid``, ``dahl``, ``lugre``: started from the Coulomb-viscous fit, fitted to its residual
  (:mod:`.friction_fit`); then, ROUNDS times, one linear fit of the rigid body, the offsets, the
  friction torque's amplitude κ per joint (which its amplitude parameters scale exactly) and its
  viscous coefficient, and the friction's shape again on the new residual from where it was.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..models.arm import TwoLinkArm
from ..models.urdf import UrdfArm
from . import friction_fit
from .filtering import CUTOFF, Derivatives, derivatives
from .linear_fit import LinearFit, scaled_condition, solve
from .log import GAP_FACTOR, MAX_BYTES, LogError, read_log
from .rigid_body import BaseParameters, TwoLinkRegressor, UrdfRegressor, base_parameters

FRICTION_MODELS = ("coulomb-viscous", "sigmoid", "dahl", "lugre")
BUILTIN_ROBOTS = ("two-link", "ur5", "panda")
#: Largest condition number of the scaled regressor accepted as exciting (see check_excitation).
MAX_CONDITION = 1e4
#: A log needs at least this many torque samples per fitted linear parameter.
MIN_SAMPLES_PER_PARAMETER = 20
ROUNDS = 3
#: The fraction of a log held out for validation (its end).
HOLDOUT = 0.3
#: Speed [rad/s] below which a joint counts as at rest for the Coulomb column's sign.
MIN_SPEED = 1e-6


def resolve_robot(robot):
    """An arm from a built-in name (``two-link``, ``ur5``, ``panda``), a URDF path or
    ``example-robot-data:<name>``, or an arm object."""
    if isinstance(robot, (TwoLinkArm, UrdfArm)):
        return robot
    if not isinstance(robot, str) or not robot:
        raise ParameterError("robot", robot, f"must be one of {', '.join(BUILTIN_ROBOTS)}, a URDF path or an arm")
    if robot == "two-link":
        return TwoLinkArm()
    if robot in ("ur5", "panda"):
        return UrdfArm.example(robot)
    return UrdfArm.from_urdf(robot)


def regressor_model(arm):
    return TwoLinkRegressor(arm) if isinstance(arm, TwoLinkArm) else UrdfRegressor(arm)


@dataclass
class ModelFit:
    """One model's fit: parameters, intervals and residuals.

    Attributes
    ----------
    name : str
        ``rigid``, or a friction model's name.
    linear : LinearFit
        The last linear fit (base parameters if any, offsets, linear friction columns).
    friction : friction_fit.FrictionFit or None
    predicted : ndarray, shape (N, n)
        Predicted torque on the whole (trimmed) log.
    rms_fit, rms_held : ndarray, shape (n,)
        Residual rms per joint on the fit and held-out parts.
    """

    name: str
    linear: LinearFit
    columns: tuple
    friction: friction_fit.FrictionFit | None
    predicted: np.ndarray
    rms_fit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rms_held: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class IdentifyResult:
    """What :func:`identify` found. ``models`` maps a model name to its :class:`ModelFit`;
    ``best`` is the model with the smallest held-out rms (summed over joints)."""

    arm: Any  # TwoLinkArm or UrdfArm
    regressor: Any  # TwoLinkRegressor or UrdfRegressor
    base: BaseParameters | None
    data: Derivatives
    split: int
    models: dict
    condition: float
    warnings: list
    inertia: bool
    #: URDF arm with inertia: the physically consistent fit (nlhinf.identify.inertia) of the best
    #: model's base parameters, and the residual rms (fit, held-out) with it in their place.
    consistent: object = None
    consistent_rms: tuple = ()

    @property
    def best(self) -> str:
        return min(self.models, key=lambda k: float(np.sum(self.models[k].rms_held ** 2)))

    def base_estimate(self, model: str | None = None):
        """(β̂, 95 % half-widths) of the base parameters in ``model`` (default: the best), or None."""
        if self.base is None:
            return None
        fit = self.models[model or self.best].linear
        r = self.base.count
        return fit.x[:r], friction_fit.Z95 * fit.std[:r]

    def offsets(self, model: str | None = None) -> np.ndarray:
        fit = self.models[model or self.best]
        i = fit.columns.index("offset[0]")
        return fit.linear.x[i : i + self.arm.dof]


def _linear_columns(rigid, base, d: Derivatives, extra: dict):
    """Stacked columns (N, n, p) and their names: the base regressor ``rigid`` (N, n, r) when the
    base parameters are fitted (else None), one offset per joint, then ``extra`` (name → (N, n)
    column per joint, placed in its joint's row)."""
    N, n = d.q.shape
    names: list = []
    parts = []
    if rigid is not None:
        parts.append(rigid)
        names += list(base.names)
    eye = np.broadcast_to(np.eye(n), (N, n, n))
    parts.append(eye)
    names += [f"offset[{j}]" for j in range(n)]
    for label, col in extra.items():
        parts.append(eye * col[:, None, :])
        names += [f"{label}[{j}]" for j in range(n)]
    return np.concatenate(parts, axis=2), tuple(names)


def identify(
    log,
    robot="two-link",
    *,
    friction=FRICTION_MODELS,
    inertia: bool = False,
    cutoff: float = CUTOFF,
    holdout: float = HOLDOUT,
    max_condition: float = MAX_CONDITION,
    max_bytes: int = MAX_BYTES,
    gap_factor: float = GAP_FACTOR,
) -> IdentifyResult:
    """Identify an arm's friction (and with ``inertia`` its inertial base parameters) from a log.

    Parameters
    ----------
    log : str, os.PathLike, mapping or JointLog
        A CSV or Parquet joint log (columns ``t``, ``q_<joint>``, optional ``dq_<joint>``,
        ``tau_<joint>``; see :mod:`nlhinf.identify.log`), named arrays, or a JointLog.
    robot : str or arm
        ``"two-link"`` (the paper's 2-DOF arm), ``"ur5"``, ``"panda"``, a URDF path,
        ``"example-robot-data:<name>"``, or a TwoLinkArm / UrdfArm.
    friction : sequence of str
        Friction models to fit, from ``coulomb-viscous``, ``sigmoid``, ``dahl``, ``lugre``
        (``coulomb-viscous`` is always fitted: it starts the others).
    inertia : bool
        Also fit the rigid body's base parameters (else the arm's own are used).
    cutoff : float
        Cut-off [Hz] of the derivative filter (:mod:`nlhinf.identify.filtering`).
    holdout : float
        Fraction at the end of the log held out for validation, in [0.1, 0.5].
    max_condition : float
        Largest accepted condition number of the scaled regressor of the Coulomb-viscous model.
    max_bytes, gap_factor
        See :func:`nlhinf.identify.log.read_log`.

    Returns
    -------
    IdentifyResult

    Raises
    ------
    LogError
        A bad log (see :mod:`nlhinf.identify.log`), or one that does not excite the parameters.
    ParameterError
        A bad argument.
    """
    friction = _checked_options(friction, holdout, max_condition)
    arm = resolve_robot(robot)
    model = regressor_model(arm)
    jl = read_log(log, arm.joint_names, max_bytes=max_bytes, gap_factor=gap_factor)
    d = derivatives(jl, cutoff)
    split = int(round((1.0 - holdout) * d.q.shape[0]))
    fit_part = slice(0, split)
    base = base_parameters(model) if inertia else None
    rigid, rigid_known = _rigid_body(model, base, d)
    tau = d.tau if rigid_known is None else d.tau - rigid_known
    columns = functools.partial(_linear_columns, rigid, base, d)

    # the Coulomb-viscous model: one linear fit, and the excitation check on its columns
    # sign(q̇) with a dead band: a joint at rest (q̇ at rounding level) has no Coulomb column
    A_cv, names_cv = columns({"fc": np.sign(d.dq) * (np.abs(d.dq) > MIN_SPEED), "fv": d.dq})
    condition = _check_excitation(A_cv, split, jl.source, max_condition, inertia)
    cv, sigma = _weighted_fit(A_cv[fit_part], tau[fit_part])
    A_rb, names_rb = columns({})
    fit_rb = solve(A_rb[fit_part], tau[fit_part], sigma)
    models = {
        "rigid": ModelFit("rigid", fit_rb, names_rb, None, A_rb @ fit_rb.x),
        "coulomb-viscous": ModelFit("coulomb-viscous", cv, names_cv, None, A_cv @ cv.x),
    }
    start = _friction_start(A_cv, names_cv, cv, tau, A_rb.shape[2])
    for name in (f for f in FRICTION_MODELS[1:] if f in friction):
        models[name] = _dynamic_friction_fit(name, columns, A_rb, tau, d, split, sigma, start)
    _residuals(models, tau, split, rigid_known)
    warnings: list = []
    result = IdentifyResult(arm, model, base, d, split, models, condition, warnings, inertia)
    warnings.extend(_identifiability_warnings(result))
    if inertia:
        _physical_inertias(result, A_rb, tau)
    return result


def _checked_options(friction, holdout, max_condition) -> tuple:
    """identify's friction models as a tuple, and its holdout and max_condition checked."""
    friction = (friction,) if isinstance(friction, str) else tuple(friction)
    for f in friction:
        if f not in FRICTION_MODELS:
            raise ParameterError("friction", f, f"must be one of {', '.join(FRICTION_MODELS)}")
    if not (isinstance(holdout, (int, float)) and 0.1 <= holdout <= 0.5):
        raise ParameterError("holdout", holdout, "must be a fraction in [0.1, 0.5]")
    if not (isinstance(max_condition, (int, float)) and max_condition > 1):
        raise ParameterError("max_condition", max_condition, "must be a number > 1")
    return friction


def _rigid_body(model, base: BaseParameters | None, d: Derivatives):
    """(base regressor columns (N, n, r) or None, torque of the arm's own rigid body (N, n) or
    None): the first when the base parameters are fitted, the second when they are not."""
    Y = model.regressor(d.q, d.dq, d.ddq)  # once: Pinocchio's regressor costs ~0.1 ms a sample
    rigid = base.columns(Y) if base is not None else None
    known = None if base is not None else np.einsum("knp,p->kn", Y, model.nominal())
    return rigid, known


def _check_excitation(A: np.ndarray, split: int, source, max_condition: float, inertia: bool) -> float:
    """The condition number of the scaled Coulomb-viscous regressor on the fit part, or a LogError
    if the fit part has too few samples for its parameters or the regressor is ill-conditioned."""
    n, p = A.shape[1], A.shape[2]
    if split * n < MIN_SAMPLES_PER_PARAMETER * p:
        raise LogError(
            "log",
            source,
            f"has {split * n} torque samples in its fit part; {MIN_SAMPLES_PER_PARAMETER} per parameter "
            f"({MIN_SAMPLES_PER_PARAMETER * p} for {p} parameters) are needed",
        )
    condition = scaled_condition(A[:split].reshape(split * n, p))
    if not condition <= max_condition:
        raise LogError(
            "log",
            source,
            f"is not exciting enough: the condition number of the scaled regressor (rigid body"
            f"{' base parameters' if inertia else ''}, offsets, Coulomb and viscous friction) is {condition:.3g} > "
            f"max_condition = {max_condition:.3g}; move every joint through both directions with varied speed "
            "and acceleration",
        )
    return condition


def _weighted_fit(A: np.ndarray, tau: np.ndarray) -> tuple[LinearFit, np.ndarray]:
    """The least-squares fit weighted by each joint's residual rms (from an unweighted first fit),
    and those weights σ (N m; the other models' fits use them too)."""
    sigma = np.ones(tau.shape[1])
    fit = solve(A, tau, sigma)
    sigma = np.sqrt(np.mean((tau - A @ fit.x) ** 2, axis=0)) + 1e-12
    return solve(A, tau, sigma), sigma


def _friction_start(A_cv: np.ndarray, names_cv: tuple, cv: LinearFit, tau: np.ndarray, p_rb: int):
    """Where the dynamic friction fits start: the Coulomb-viscous fit's Coulomb and viscous
    coefficients per joint and the residual of its rigid body and offsets (the friction torque)."""
    n = tau.shape[1]
    fc0 = cv.x[names_cv.index("fc[0]") :][:n]
    fv0 = cv.x[names_cv.index("fv[0]") :][:n]
    return fc0, fv0, tau - A_cv[..., :p_rb] @ cv.x[:p_rb]


def _dynamic_friction_fit(name: str, columns, A_rb, tau, d: Derivatives, split: int, sigma, start) -> ModelFit:
    """One friction model fitted from the Coulomb-viscous start: its shape on the residual, then
    ROUNDS times the linear fit with the rigid body and the shape again (module docstring)."""
    fc0, fv0, r_cv = start
    v, fit_part, n, p_rb = d.dq, slice(0, split), tau.shape[1], A_rb.shape[2]
    steps, steps_fit = np.diff(d.t), np.diff(d.t[fit_part])
    fitter = friction_fit.FITS[name]
    ff = fitter(v[fit_part], steps_fit, r_cv[fit_part], fc0, fv0)
    for round_ in range(ROUNDS):
        # the rigid body, offsets, the friction's amplitude κ and its viscous coefficient in one
        # linear fit (they are correlated: fitting them apart would bias the rigid body)
        A, names = columns({"kappa": ff.nonviscous(v, steps), "viscous": v})
        lin = solve(A[fit_part], tau[fit_part], sigma)
        kappa, visc = lin.x[p_rb : p_rb + n], lin.x[p_rb + n : p_rb + 2 * n]
        ff = ff.rescaled(kappa, visc, friction_fit.Z95 * lin.std[p_rb + n : p_rb + 2 * n])
        if round_ + 1 < ROUNDS:  # the shape again, on the new residual, from where it is
            r = tau - A_rb @ lin.x[:p_rb]
            ff = fitter(v[fit_part], steps_fit, r[fit_part], fc0, fv0, start=ff.values)
    return ModelFit(name, lin, names, ff, A @ lin.x)


def _residuals(models: dict, tau: np.ndarray, split: int, rigid_known) -> None:
    """Each model's residual rms on the fit and held-out parts; its predicted torque with the arm's
    own rigid body added back when that was not fitted."""
    for m in models.values():
        res = tau - m.predicted
        m.rms_fit = np.sqrt(np.mean(res[:split] ** 2, axis=0))
        m.rms_held = np.sqrt(np.mean(res[split:] ** 2, axis=0))
        if rigid_known is not None:
            m.predicted = m.predicted + rigid_known


def _physical_inertias(result: IdentifyResult, A_rb: np.ndarray, tau: np.ndarray) -> None:
    """With identified inertias: a URDF arm's physically consistent fit (:func:`_consistent`), a
    warning if the 2-DOF arm's identified parameters are not those of a physical arm."""
    if isinstance(result.arm, UrdfArm):
        _consistent(result, A_rb, tau)
        return
    try:
        result.regressor.arm_of(result.base_estimate()[0])
    except ParameterError as exc:
        result.warnings.append(f"the identified 2-DOF arm is not physical: {exc}")


#: Deviation [standard deviations of β̂] of a physically consistent base parameter that is reported.
CONSISTENCY_SIGMAS = 3.0


def _consistent(result: IdentifyResult, A_rb: np.ndarray, tau: np.ndarray) -> None:
    """The physically consistent inertias of the best model (nlhinf.identify.inertia), their
    residuals, and warnings where consistency moved a base parameter beyond its noise."""
    from .inertia import consistent_parameters

    best = result.models[result.best]
    assert result.base is not None  # with inertia
    r = result.base.count
    cov = best.linear.covariance[:r, :r]  # marginal: the offsets and friction estimated with β
    fit = consistent_parameters(result.base.map(), best.linear.x[:r], cov, result.regressor.nominal())
    predicted = best.predicted + A_rb[..., :r] @ (fit.beta - best.linear.x[:r])
    res = tau - predicted
    result.consistent = fit
    result.consistent_rms = (
        np.sqrt(np.mean(res[: result.split] ** 2, axis=0)),
        np.sqrt(np.mean(res[result.split :] ** 2, axis=0)),
    )
    for name, z in zip(result.base.names, fit.deviation):
        if abs(z) > CONSISTENCY_SIGMAS:
            result.warnings.append(
                f"physical consistency moved base parameter {name} by {z:.3g} standard deviations: the unconstrained "
                "estimate is not that of real bodies (a longer or richer log, or unmodelled dynamics)"
            )


#: A parameter whose 95 % interval is wider than this fraction of its value is reported as not identifiable.
WIDE = 0.5


def _identifiability_warnings(result: IdentifyResult) -> list:
    out = []
    for m in result.models.values():
        x, half = m.linear.x, friction_fit.Z95 * m.linear.std
        for name, value, h in zip(m.columns, x, half):
            if name.startswith("offset"):
                continue
            if not np.isfinite(h) or h > WIDE * abs(value):
                out.append(f"{m.name}: {name} = {value:.4g} ± {h:.3g} (95 %): not identifiable from this log")
        if m.friction is not None:
            f = m.friction
            for j, joint in enumerate(result.arm.joint_names):
                for p, pname in enumerate(f.names):
                    value, lo, hi = f.values[j, p], f.low[j, p], f.high[j, p]
                    if not (np.isfinite(lo) and np.isfinite(hi)) or (hi - lo) > 2 * WIDE * abs(value):
                        out.append(
                            f"{m.name}: {pname}[{joint}] = {value:.4g}, 95 % interval [{lo:.4g}, {hi:.4g}]: "
                            "not identifiable from this log"
                        )
    return out
