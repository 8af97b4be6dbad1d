"""Exciting trajectories: what to run on the robot so that its log pins down what identify fits.

The trajectory is a finite Fourier series per joint (Swevers, Ganseman, Tükel, De Schutter and
Van Brussel, IEEE Trans. Robot. Autom. 1997), periodic with the base frequency ω:

    q_i(t) = q0_i + Σ_{l=1..L} (a_il / (l ω)) sin(l ω t) − (b_il / (l ω)) cos(l ω t),

each joint scaled to the largest amplitude its limits allow (position range, velocity, a stated
acceleration), so every coefficient vector is a feasible trajectory and the search is unconstrained;
q̇ and q̈ vanish at every whole period, so a log of whole periods starts and ends at rest.

:func:`exciting_trajectory` chooses the coefficients by the **Cramér–Rao bound** of the linear fit
:func:`~nlhinf.identify` makes (the rigid body's base parameters, one torque offset, Coulomb and
viscous friction per joint) under white torque noise of a stated size: the 95 % half-width of each
base parameter relative to its size in the prior (the URDF the user has), and as the criterion a
smooth maximum of those over the parameters the prior does not give as ≈ 0. No unbiased estimator
has a narrower interval, so the bound also says what a log of that length and noise cannot pin
down whatever the estimator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from ..errors import ParameterError
from .filtering import CUTOFF, EDGE_TRIM
from .rigid_body import base_parameters

#: Without limits in the arm (the built-in 2-DOF arm): ±REACH rad about 0 and SPEED rad/s.
REACH, SPEED = 1.2, 2.0
#: A base parameter whose prior size is below this fraction of the largest is "≈ 0": it has no
#: relative interval (a product of inertia the URDF gives as zero).
NEGLIGIBLE = 1e-3
#: Sharpness of the smooth maximum of the log relative half-widths (k in log Σ exp(k x) / k).
SHARPNESS = 8.0
#: The criterion of a trajectory that leaves a base parameter unexcited (log of a huge ratio).
UNEXCITED = 1e3


@dataclass(frozen=True)
class FourierTrajectory:
    """q(t), q̇(t), q̈(t) of the Fourier series above.

    Attributes
    ----------
    a, b : ndarray, shape (n, L)
        Coefficients [rad/s] of the velocity's cosine and sine terms.
    offset : ndarray, shape (n,)
        q0 [rad].
    base_frequency : float
        ω / 2π [Hz]; the trajectory repeats every 1 / base_frequency seconds.
    """

    a: np.ndarray
    b: np.ndarray
    offset: np.ndarray
    base_frequency: float

    @property
    def period(self) -> float:
        return 1.0 / self.base_frequency

    def __call__(self, t):
        """(q, q̇, q̈) at times t, each of shape (len(t), n)."""
        w = 2.0 * np.pi * self.base_frequency
        ell = np.arange(1, self.a.shape[1] + 1)
        t = np.atleast_1d(np.asarray(t, dtype=float))[:, None, None]
        s, c = np.sin(ell * w * t), np.cos(ell * w * t)
        q = np.sum(self.a / (ell * w) * s - self.b / (ell * w) * c, axis=2) + self.offset
        dq = np.sum(self.a * c + self.b * s, axis=2)
        ddq = np.sum(ell * w * (self.b * c - self.a * s), axis=2)
        return q, dq, ddq


@dataclass(frozen=True)
class Limits:
    """Where each joint may go: centre ± reach [rad], |q̇| ≤ speed, |q̈| ≤ acceleration."""

    center: np.ndarray
    reach: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def of(cls, arm, reach_fraction: float, speed_fraction: float, acceleration) -> Limits:
        """The arm's own limits (URDF position range and velocity), a fraction of each; without
        limits ±REACH rad about 0 and SPEED rad/s."""
        n = arm.dof
        lo = np.asarray(getattr(arm, "lower_limit", np.full(n, -np.inf)), dtype=float)
        hi = np.asarray(getattr(arm, "upper_limit", np.full(n, np.inf)), dtype=float)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        center = np.where(bounded, 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0)), 0.0)
        reach = np.where(bounded, np.minimum(0.5 * reach_fraction * np.where(bounded, hi - lo, 0.0), np.pi), REACH)
        vlim = np.asarray(getattr(arm, "velocity_limit", np.full(n, np.inf)), dtype=float)
        speed = np.where(np.isfinite(vlim), speed_fraction * vlim, SPEED)
        return cls(center, reach, speed, np.broadcast_to(np.asarray(acceleration, dtype=float), (n,)).copy())


def at_rest_at_period_starts(a, b):
    """(a, b) changed in their last cosine and first sine coefficient so that q̇ = Σ a_l = 0 and
    q̈ = ω Σ l b_l = 0 at t = 0 (and so at every whole period): the robot starts and ends the log
    at rest (Swevers et al.'s boundary conditions). Scaling keeps both."""
    ell = np.arange(1, a.shape[1] + 1)
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    a[:, -1] -= a.sum(axis=1)
    b[:, 0] -= (ell * b).sum(axis=1)
    return a, b


def scaled(a, b, base_frequency: float, limits: Limits, grid: int = 2000) -> FourierTrajectory:
    """The trajectory of coefficients (a, b) scaled per joint to the largest amplitude within
    ``limits`` (measured on ``grid`` points of one period), centred in each joint's range."""
    raw = FourierTrajectory(a, b, np.zeros(a.shape[0]), base_frequency)
    q, dq, ddq = raw(np.linspace(0.0, raw.period, grid, endpoint=False))
    q0 = q.mean(axis=0)
    peak = [np.max(np.abs(x), axis=0) for x in (q - q0, dq, ddq)]
    with np.errstate(divide="ignore"):
        s = np.minimum.reduce([limits.reach / peak[0], limits.speed / peak[1], limits.acceleration / peak[2]])
    s = np.where(np.isfinite(s), s, 0.0)
    return FourierTrajectory(a * s[:, None], b * s[:, None], limits.center - q0 * s, base_frequency)


@dataclass(frozen=True)
class ExcitingTrajectory:
    """The result of :func:`exciting_trajectory`.

    Attributes
    ----------
    trajectory : FourierTrajectory
    names : tuple of str
        The base parameters (as identify names them).
    prior : ndarray
        Their values in the prior arm.
    half_width : ndarray
        The Cramér–Rao 95 % half-width of each [the parameter's unit], for a fit on the log's
        ``fit_window`` (start, end) [s] at ``rate`` (identify's: edge trims and hold-out removed)
        with white torque noise ``tau_noise``; ``relative`` divides it by |prior| (NaN where the
        prior gives ≈ 0).
    initial_half_width : ndarray
        The same for the best random trajectory the search started from.
    """

    trajectory: FourierTrajectory
    names: tuple
    prior: np.ndarray
    half_width: np.ndarray
    initial_half_width: np.ndarray
    fit_window: tuple
    rate: float
    tau_noise: float

    @property
    def relative(self) -> np.ndarray:
        return _relative(self.half_width, self.prior)

    @property
    def initial_relative(self) -> np.ndarray:
        return _relative(self.initial_half_width, self.prior)


def _relative(half_width, prior):
    sized = np.abs(prior) > NEGLIGIBLE * np.max(np.abs(prior))
    return np.where(sized, half_width / np.where(sized, np.abs(prior), 1.0), np.nan)


def cramer_rao_half_width(
    model, base, trajectory, window: tuple, rate: float, tau_noise: float, points: int = 400
) -> np.ndarray:
    """95 % half-widths of the base parameters fitted with an offset, Coulomb and viscous friction
    per joint on the time ``window`` (start, end) [s] of ``trajectory`` sampled at ``rate`` with
    white torque noise ``tau_noise``: 1.96 σ √((AᵀA)⁻¹)_ii, AᵀA from ``points`` evenly spread
    samples scaled to the window's. Infinite where the columns are dependent."""
    start, end = window
    q, dq, ddq = trajectory(np.linspace(start, end, points, endpoint=False))
    n = q.shape[1]
    eye = np.broadcast_to(np.eye(n), (points, n, n))
    A = np.concatenate(
        [base.columns(model.regressor(q, dq, ddq)), eye, eye * np.sign(dq)[:, None, :], eye * dq[:, None, :]], axis=2
    ).reshape(points * n, -1)
    norm = np.linalg.norm(A, axis=0)
    if np.any(norm == 0):
        return np.full(base.count, np.inf)
    try:
        inverse_factor = np.linalg.inv(np.linalg.cholesky((A / norm).T @ (A / norm)))
    except np.linalg.LinAlgError:
        return np.full(base.count, np.inf)
    # diag((AᵀA)⁻¹) = column sums of L⁻¹ squared (AᵀA = L Lᵀ), undoing the column scaling
    samples = (end - start) * rate
    variance = np.sum(inverse_factor**2, axis=0)[: base.count] / norm[: base.count] ** 2 * points / samples
    return 1.96 * tau_noise * np.sqrt(variance)


def exciting_trajectory(
    arm,
    *,
    duration: float = 20.0,
    rate: float = 1000.0,
    tau_noise: float = 0.2,
    holdout: float | None = None,
    harmonics: int = 6,
    base_frequency: float = 0.2,
    reach_fraction: float = 0.7,
    speed_fraction: float = 0.8,
    acceleration=15.0,
    restarts: int = 4,
    iterations: int = 40,
    seed: int = 0,
) -> ExcitingTrajectory:
    """A Fourier trajectory of ``arm`` (the prior: the URDF or the 2-DOF arm the user has) that
    minimizes the largest relative Cramér–Rao half-width of its base parameters.

    Parameters
    ----------
    arm : TwoLinkArm or UrdfArm
        The prior; its limits bound the trajectory.
    duration, rate : float
        The log the trajectory is for: length [s] and sampling rate [Hz].
    tau_noise : float
        Expected torque noise standard deviation [N m] (the bound scales with it).
    holdout : float, optional
        The fraction at the log's end that identify will hold out (its default): the bound is
        that of the fit on the rest.
    harmonics, base_frequency : int, float
        L and ω / 2π [Hz] of the series.
    reach_fraction, speed_fraction : float
        Fractions in (0, 1] of each joint's position range and velocity limit it may use.
    acceleration : float or array_like
        Largest |q̈| per joint [rad/s²] (URDFs do not state one).
    restarts, iterations : int
        Random starting points drawn (the best is optimized) and L-BFGS iterations.
    seed : int

    Returns
    -------
    ExcitingTrajectory
    """
    _check(duration, rate, tau_noise, harmonics, base_frequency, reach_fraction, speed_fraction, acceleration)
    _check_search(restarts, iterations)
    holdout = _checked_holdout(holdout)
    from .pipeline import regressor_model

    model = regressor_model(arm)
    base = base_parameters(model)
    prior = base.of(model.nominal())
    limits = Limits.of(arm, reach_fraction, speed_fraction, _checked_acceleration(arm, acceleration))
    fit = _fit_window(duration, holdout)
    n, L = arm.dof, harmonics

    def trajectory_of(x):
        x = x.reshape(2, n, L)
        a, b = at_rest_at_period_starts(x[0], x[1])
        return scaled(a, b, base_frequency, limits)

    def criterion(x):
        rel = _relative(cramer_rao_half_width(model, base, trajectory_of(x), fit, rate, tau_noise), prior)
        rel = rel[~np.isnan(rel)]
        if not np.all(np.isfinite(rel)):
            return UNEXCITED
        return float(special.logsumexp(SHARPNESS * np.log(rel)) / SHARPNESS)

    x0, x = _best_coefficients(criterion, n, L, restarts, iterations, seed)
    return ExcitingTrajectory(
        trajectory=trajectory_of(x),
        names=base.names,
        prior=prior,
        half_width=cramer_rao_half_width(model, base, trajectory_of(x), fit, rate, tau_noise),
        initial_half_width=cramer_rao_half_width(model, base, trajectory_of(x0), fit, rate, tau_noise),
        fit_window=fit,
        rate=rate,
        tau_noise=tau_noise,
    )


def _check_search(restarts, iterations) -> None:
    for key, value in (("restarts", restarts), ("iterations", iterations)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 10_000:
            raise ParameterError(key, value, "must be an integer in [1, 10000]")


def _checked_acceleration(arm, acceleration):
    if np.ndim(acceleration) == 1 and np.size(acceleration) != arm.dof:
        raise ParameterError("acceleration", acceleration, f"must be one number or one per joint ({arm.dof})")
    return acceleration


def _checked_holdout(holdout) -> float:
    """The fraction identify holds out: given, or identify's default."""
    from .pipeline import HOLDOUT

    holdout = HOLDOUT if holdout is None else holdout
    if isinstance(holdout, bool) or not isinstance(holdout, (int, float)) or not 0 <= holdout < 1:
        raise ParameterError("holdout", holdout, "must be a fraction in [0, 1)")
    return holdout


def _fit_window(duration: float, holdout: float) -> tuple[float, float]:
    """identify's fit part [s]: the log without its filter's edge trims, less the held-out end."""
    trim = EDGE_TRIM / CUTOFF
    if duration <= 2 * trim:
        raise ParameterError("duration", duration, f"must exceed identify's two edge trims of {trim:g} s")
    return (trim, trim + (1.0 - holdout) * (duration - 2 * trim))


def _best_coefficients(criterion, n: int, harmonics: int, restarts: int, iterations: int, seed: int):
    """(start, optimum) of the series' coefficients: the best of ``restarts`` random starts (the
    l-th harmonic's drawn with spread 1/l), then L-BFGS from it; the start where the search did
    not improve on it."""
    ell = np.arange(1, harmonics + 1)
    rng = np.random.default_rng(seed)
    starts = [(rng.normal(size=(2, n, harmonics)) / ell).ravel() for _ in range(restarts)]
    f0, i0 = min((criterion(x), i) for i, x in enumerate(starts))
    x0 = starts[i0]
    found = optimize.minimize(criterion, x0, method="L-BFGS-B", options={"maxiter": iterations})
    return x0, (found.x if found.fun <= f0 else x0)


def _check(duration, rate, tau_noise, harmonics, base_frequency, reach_fraction, speed_fraction, acceleration):
    def positive(key, value):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < np.inf:
            raise ParameterError(key, value, "must be a finite number > 0")

    for key, value in (("duration", duration), ("rate", rate), ("tau_noise", tau_noise)):
        positive(key, value)
    positive("base_frequency", base_frequency)
    if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) or not 1 <= harmonics <= 50:
        raise ParameterError("harmonics", harmonics, "must be an integer in [1, 50]")
    for key, value in (("reach_fraction", reach_fraction), ("speed_fraction", speed_fraction)):
        positive(key, value)
        if value > 1:
            raise ParameterError(key, value, "must be in (0, 1]")
    a = np.asarray(acceleration, dtype=float) if not isinstance(acceleration, (str, bool)) else np.array([np.nan])
    if a.ndim > 1 or not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise ParameterError("acceleration", acceleration, "must be a finite number > 0, or one per joint")
    periods = duration * base_frequency
    if abs(periods - round(periods)) > 1e-9 * max(periods, 1.0) or round(periods) < 1:
        raise ParameterError(
            "duration",
            duration,
            f"must be a whole number of periods 1/base_frequency = {1 / base_frequency:g} s (so that the log "
            "ends at rest, as it starts)",
        )
    if duration * rate < 10 * harmonics:
        raise ParameterError("duration", duration, f"too short for {harmonics} harmonics at rate = {rate:g} Hz")
