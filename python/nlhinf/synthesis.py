"""H∞ synthesis at the target: conditions C1/C2, γ-iteration and diagnosis (formulation §4–§6).

``synthesize`` solves (13) and (14) on the synthesis model of :func:`nlhinf.linearization.linearize`
at one γ and returns a verified :class:`Design`. ``gamma_iteration`` finds γ* = inf{γ : C1 and
C2 hold} by bisection on log γ. Both first run a PBH test of (A1, B2) and (C2, A1): an
uncontrollable or undetectable mode on or right of the imaginary axis makes every γ fail
(γ* = ∞), and that is reported at once as :class:`~nlhinf.errors.InfeasibleProblemError`
naming the modes — for the literal Dahl plant (v̄ = 0) the conserved quantity F − σ1(q − q_d)
and the remedy v̄ > 0.

The bisection assumes, as the standard theory guarantees at ε = 0, that the set of γ for
which C1 and C2 hold is an interval [γ*, ∞); the history of every γ tried is returned so the
assumption can be inspected.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import _validate as check
from .errors import (GammaRangeError, GammaTooSmallError, InfeasibleProblemError, ParameterError,
                     SynthesisError)
from .linearization import LinearModel, linearize
from .params import PlantParams
from .riccati import RiccatiSolution, riccati_residual, solve_observer_are, solve_state_feedback_are

#: Default search range of γ when none is given: start at GAMMA_START and grow or shrink by
#: GAMMA_STEP within [GAMMA_MIN, GAMMA_MAX].
GAMMA_START = 1.0
GAMMA_STEP = 10.0
GAMMA_MIN = 1e-8
GAMMA_MAX = 1e8
#: Relative tolerance of the PBH rank test: σ_min([A − λI, B]) ≤ PBH_TOL·‖[A, B]‖₂ is rank loss.
PBH_TOL = 1e-9
#: Modes with Re λ ≥ −AXIS_TOL·max(1, ‖A‖₂) count as not stable in the PBH test.
AXIS_TOL = 1e-9


class GammaTrial(NamedTuple):
    """One γ of a γ-iteration: whether C1 and C2 held, and if not which one failed and why."""

    gamma: float
    passed: bool
    condition: str | None
    reason: str | None


@dataclass(frozen=True, eq=False)
class Design:
    """A verified H∞ design at one γ (formulation §6): the pair (P_ε, Z_ε) and everything checked.

    ``P, Z = design`` unpacks the two Riccati solutions.

    Attributes
    ----------
    P, Z : numpy.ndarray, shape (3n, 3n)
        Solutions of (13) and (14), state order ``model.state_labels``.
    gamma, eps, rho : float
        γ, ε and the position weight ρ.
    v_bar : float or tuple of float
        Joint speed of the synthesis leak [rad/s].
    q_d : tuple of float
        Target [rad].
    plant : PlantParams
        The plant designed for.
    model : LinearModel
        The synthesis model (with the leak).
    residual_P, residual_Z : float
        ‖lhs‖_F / ‖Q‖_F of (13) and (14).
    state_feedback_gain : numpy.ndarray, shape (n, 3n)
        −B2ᵀP (u = −B2ᵀP ξ at the linearization).
    observer_gain : numpy.ndarray, shape (3n, n)
        Z C2ᵀ.
    closed_loop_eigenvalues : numpy.ndarray, shape (6n,)
        Eigenvalues of the synthesis model in feedback with the linearized observer-controller
        (states x, ξ).
    closed_loop_eigenvalues_literal : numpy.ndarray, shape (6n,)
        The same with the leak-free A1 in plant and observer (the linearization of the true
        regulator loop, formulation §7): it keeps n eigenvalues at 0, the conserved Dahl
        quantity F − σ1 e.
    c1_eigenvalues, c2_eigenvalues : numpy.ndarray, shape (3n,)
        Eigenvalues of the matrices that C1 and C2 require to be Hurwitz.
    conditioning : dict
        ``cond_P``, ``cond_Z`` (λmax/λmin), ``cond_U1_P``, ``cond_U1_Z`` (condition numbers of
        the stable-subspace bases; they grow without bound as γ ↓ γ*), ``axis_gap_P``,
        ``axis_gap_Z`` (relative distance of the Hamiltonian spectra to the imaginary axis),
        ``margin_C1``, ``margin_C2`` (−max Re λ), ``asymmetry_P``, ``asymmetry_Z``.
    riccati_P, riccati_Z : RiccatiSolution
        The full verification records of (13) and (14).
    """

    P: np.ndarray
    Z: np.ndarray
    gamma: float
    eps: float
    rho: float
    v_bar: object
    q_d: tuple
    plant: PlantParams
    model: LinearModel
    residual_P: float
    residual_Z: float
    state_feedback_gain: np.ndarray
    observer_gain: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    closed_loop_eigenvalues_literal: np.ndarray
    c1_eigenvalues: np.ndarray
    c2_eigenvalues: np.ndarray
    conditioning: dict
    riccati_P: RiccatiSolution
    riccati_Z: RiccatiSolution

    def __iter__(self):
        yield self.P
        yield self.Z


@dataclass(frozen=True, eq=False)
class GammaSearch:
    """Result of :func:`gamma_iteration`.

    Attributes
    ----------
    gamma_star : float
        The smallest γ found at which C1 and C2 hold (upper end of the final bracket).
    gamma_lower : float or None
        The largest γ found at which they fail (lower end of the bracket); None if they held
        at the lower end of a given range (then γ* ≤ ``gamma_star``).
    failed_condition : str or None
        The condition ("C1" or "C2") that failed at ``gamma_lower``.
    rtol : float
        Requested relative tolerance of γ*.
    converged : bool
        True when ``gamma_star / gamma_lower − 1 ≤ rtol`` (or the lower end of the range passed).
    iterations : int
        Bisection steps taken.
    history : tuple of GammaTrial
        Every γ tried, in order.
    plant, q_d, rho, eps, v_bar, model
        The problem data.
    """

    gamma_star: float
    gamma_lower: float | None
    failed_condition: str | None
    rtol: float
    converged: bool
    iterations: int
    history: tuple
    plant: PlantParams | None
    q_d: tuple
    rho: float
    eps: float
    v_bar: object
    model: LinearModel

    def design(self, gamma: float) -> Design:
        """The design at a chosen γ (normally ≥ ``gamma_star``).

        Parameters
        ----------
        gamma : float
            γ > 0.

        Returns
        -------
        Design

        Raises
        ------
        GammaTooSmallError
            If C1 or C2 fails at ``gamma``.
        ParameterError
            If ``gamma`` is not a finite positive number.
        """
        if self.plant is None:
            return synthesize_model(self.model, gamma, self.eps)
        return synthesize(self.plant, self.q_d, self.rho, gamma, self.eps, self.v_bar)


# ----------------------------------------------------------------------------------- diagnosis

def _rank_deficient_modes(A: np.ndarray, B: np.ndarray, *, dual: bool) -> list[tuple[complex, np.ndarray]]:
    """Not-stable eigenvalues λ of A at which [A − λI, B] (or [A − λI; B] if dual) loses rank.

    Returns (λ, vector) pairs: the left null vector of [A − λI, B], or the right null vector
    of [A − λI; C].
    """
    n = A.shape[0]
    a_norm = np.linalg.norm(A, 2)
    scale = max(np.linalg.norm(np.vstack([A, B]) if dual else np.hstack([A, B]), 2),
                np.finfo(float).tiny)
    out = []
    for lam in np.linalg.eigvals(A):
        if lam.real < -AXIS_TOL * max(1.0, a_norm) or (lam.imag < 0.0):
            continue  # stable, or the conjugate of one already tested
        M = A - lam * np.eye(n)
        M = np.vstack([M, B]) if dual else np.hstack([M, B])
        u, s, vh = np.linalg.svd(M)
        if s[n - 1] <= PBH_TOL * scale:
            vec = vh[n - 1].conj() if dual else u[:, n - 1].conj()
            out.append((complex(lam), vec))
    return out


def _describe(vec: np.ndarray, labels) -> str:
    vec = vec / vec[np.argmax(np.abs(vec))]
    terms = [f"{c.real:+.3g}·{lab}" if abs(c.imag) < 1e-12 else f"({c:.3g})·{lab}"
             for c, lab in zip(vec, labels) if abs(c) > 1e-8]
    return " ".join(terms)


def _dahl_conserved_joints(model: LinearModel) -> list[int]:
    """Joints i for which ℓ = [−σ1_i e_i, 0, e_i] has ℓA1 = 0 and ℓB2 = 0 (formulation §4)."""
    n = model.dof
    joints = []
    scale = max(np.linalg.norm(model.A1, 2), 1.0)
    for i in range(n):
        sigma = model.A1[2 * n + i, n + i]  # the σ1_i entry of the Dahl row
        ell = np.zeros(3 * n)
        ell[i] = -sigma
        ell[2 * n + i] = 1.0
        if (np.linalg.norm(ell @ model.A1) <= PBH_TOL * scale * np.linalg.norm(ell)
                and np.linalg.norm(ell @ model.B2) <= PBH_TOL * scale * np.linalg.norm(ell)):
            joints.append(i)
    return joints


def check_stabilizability_detectability(model: LinearModel) -> None:
    """PBH test of (A1, B2) and (C2, A1) of the synthesis model.

    Parameters
    ----------
    model : LinearModel
        The synthesis model.

    Returns
    -------
    None
        When (A1, B2) is stabilizable and (C2, A1) detectable.

    Raises
    ------
    InfeasibleProblemError
        Naming each uncontrollable or undetectable mode with Re λ ≥ 0 (to a relative
        tolerance), its eigenvalue and its left (right) null vector; for the literal Dahl
        plant (v̄ = 0) also the conserved quantity F_i − σ1_i·(q_i − q_d,i) and the remedy
        v_bar > 0. Its ``modes`` attribute lists the eigenvalues.
    """
    unc = _rank_deficient_modes(model.A1, model.B2, dual=False)
    und = _rank_deficient_modes(model.A1, model.C2, dual=True)
    if not unc and not und:
        return
    lines = ["No γ > 0 satisfies C1 and C2 (γ* = ∞): the synthesis model is not "
             + ("stabilizable" if unc else "") + (" and not " if unc and und else "")
             + ("detectable" if und else "") + "."]
    scale = max(1.0, np.linalg.norm(model.A1, 2))
    for lam, vec in unc:
        lines.append(f"  uncontrollable mode at s = {_fmt(lam, scale)}: left null vector of "
                     f"[A1 − sI, B2] = {_describe(vec, model.state_labels)}")
    for lam, vec in und:
        lines.append(f"  undetectable mode at s = {_fmt(lam, scale)}: right null vector of "
                     f"[A1 − sI; C2] = {_describe(vec, model.state_labels)}")
    lines.append(f"  (PBH test: σ_min ≤ {PBH_TOL:g}·‖·‖₂ at eigenvalues with Re s ≥ "
                 f"−{AXIS_TOL:g}·max(1, ‖A1‖₂); such a mode is not stabilizable/detectable at "
                 "working precision.)")
    joints = _dahl_conserved_joints(model) if unc else []
    if joints:
        names = ", ".join(str(i + 1) for i in joints)
        quantities = ", ".join(f"F{i + 1} − σ1_{i + 1}·(q{i + 1} − q_d,{i + 1})" for i in joints)
        lines.append(
            f"  These are the linearized Dahl 'spring' of joint(s) {names}: the quantity "
            f"F_i − σ1_i·(q_i − q_d,i) (F - sigma1*(q - q_d)), here {quantities}, is conserved "
            "whatever u does (ℓA1 = 0 and ℓB2 = 0 for ℓ = [−σ1, 0, I]), and w2 drives it. "
            "The Hamiltonian of (13) keeps eigenvalues on the imaginary axis for every γ "
            "(formulation §4).")
        tiny = [i for i in joints if model.leak[i] > 0.0]
        note = ""
        if tiny:
            note = (" The leak given here, Λ = " + ", ".join(f"{model.leak[i]:.3g}" for i in tiny)
                    + " 1/s, is numerically zero: choose a larger v_bar (γ* grows like 1/v_bar).")
        lines.append(
            "  Remedy: v_bar > 0, the describing-function leak Λ = σ1·v̄·FC⁻¹ of formulation §5 "
            "(default v_bar = 0.05 rad/s); v_bar = 0 is the literal paper, which is infeasible."
            + note)
    raise InfeasibleProblemError("\n".join(lines), modes=[lam for lam, _ in unc + und])


def _fmt(lam: complex, scale: float) -> str:
    """An eigenvalue for a message; parts below rounding level (1e-14·scale) print as 0."""
    tiny = 1e-14 * scale
    re = 0.0 if abs(lam.real) <= tiny else lam.real
    if abs(lam.imag) <= tiny:
        return f"{re:.3g}"
    return f"{re:.3g} ± {abs(lam.imag):.3g}j"


# -------------------------------------------------------------------------- one γ: C1 and C2

def _conditions(model: LinearModel, gamma: float, eps: float):
    """Solve (13) and, if C1 holds, (14). Returns (sol13, sol14 or None)."""
    s13 = solve_state_feedback_are(model.A1, model.B1, model.B2, model.C1, gamma, eps)
    if not s13.ok:
        return s13, None
    s14 = solve_observer_are(model.A1, model.B1, model.B2, model.C2, s13.X, gamma, eps)
    return s13, s14


def _trial(gamma, s13, s14) -> GammaTrial:
    for s in (s13, s14):
        if s is not None and not s.ok:
            return GammaTrial(gamma, False, s.condition, s.reason)
    return GammaTrial(gamma, True, None, None)


def _gamma(value, name: str = "gamma") -> float:
    return check.positive(value, name)


def _max_iter(value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"max_iter={value!r}: must be an integer")
    if value < 1:
        raise ParameterError("max_iter", value, "must be >= 1")
    return int(value)


def _rtol(value) -> float:
    value = check.positive(value, "rtol")
    if value >= 1.0:
        raise ParameterError("rtol", value, "must be < 1")
    return value


def gamma_iteration_model(model: LinearModel, eps: float, gamma_range=None, rtol: float = 1e-4,
                          max_iter: int = 100) -> GammaSearch:
    """γ-iteration on a given synthesis model; see :func:`gamma_iteration`.

    Parameters
    ----------
    model : LinearModel
        The synthesis model.
    eps : float
        ε ≥ 0.
    gamma_range : (float, float), optional
        Search range (lo, hi), 0 < lo < hi.
    rtol : float, optional
        Relative tolerance of γ*, in (0, 1). Default 1e-4.
    max_iter : int, optional
        Bound on the number of bisection steps. Default 100.

    Returns
    -------
    GammaSearch
        With ``plant`` None.

    Raises
    ------
    InfeasibleProblemError
        If (A1, B2) is not stabilizable or (C2, A1) not detectable.
    GammaRangeError
        If C1/C2 still fail at the top of the range.
    ParameterError
        For a bad ε, range, rtol or max_iter.
    """
    return _search(model, None, eps, gamma_range, rtol, max_iter)


def _search(model, plant, eps, gamma_range, rtol, max_iter) -> GammaSearch:
    eps = check.nonnegative(eps, "eps")
    rtol = _rtol(rtol)
    max_iter = _max_iter(max_iter)
    if gamma_range is not None:
        lo, hi = check.vector(gamma_range, "gamma_range", 2).tolist()
        if not 0.0 < lo < hi:
            raise ParameterError("gamma_range", gamma_range, "must be (lo, hi) with 0 < lo < hi")
    check_stabilizability_detectability(model)

    history: list[GammaTrial] = []

    def evaluate(g):
        trial = _trial(g, *_conditions(model, g, eps))
        history.append(trial)
        return trial

    def result(g_pass, fail_trial, converged, iterations):
        return GammaSearch(
            gamma_star=g_pass, gamma_lower=None if fail_trial is None else fail_trial.gamma,
            failed_condition=None if fail_trial is None else fail_trial.condition,
            rtol=rtol, converged=converged, iterations=iterations, history=tuple(history),
            plant=plant, q_d=model.q_d, rho=model.rho, eps=eps, v_bar=model.v_bar, model=model)

    # Bracket: a failing γ below a passing γ.
    if gamma_range is not None:
        top = evaluate(hi)
        if not top.passed:
            raise GammaRangeError(
                f"C1/C2 fail at the top of gamma_range, γ = {hi:.6g}: {top.reason}. "
                "Widen gamma_range (γ* > its upper end).", (lo, hi), top.condition, history)
        bottom = evaluate(lo)
        if bottom.passed:
            return result(lo, None, True, 0)
        g_pass, fail = hi, bottom
    else:
        first = evaluate(GAMMA_START)
        if first.passed:
            g_pass, fail = GAMMA_START, None
            g = GAMMA_START
            while fail is None:
                g /= GAMMA_STEP
                if g < GAMMA_MIN:
                    return result(g_pass, None, True, 0)
                t = evaluate(g)
                if t.passed:
                    g_pass = g
                else:
                    fail = t
        else:
            fail, g = first, GAMMA_START
            while True:
                g *= GAMMA_STEP
                if g > GAMMA_MAX:
                    raise GammaRangeError(
                        f"C1/C2 still fail at γ = {fail.gamma:.3g} (searched up to {GAMMA_MAX:g}): "
                        f"{fail.reason}. The problem is feasible in theory (the PBH test passed) but "
                        "γ* is beyond the search range: a mode is nearly uncontrollable or "
                        "undetectable (e.g. a very small v_bar).", (GAMMA_MIN, GAMMA_MAX),
                        fail.condition, history)
                t = evaluate(g)
                if t.passed:
                    g_pass = g
                    break
                fail = t

    # Bisection on log γ.
    iterations = 0
    while g_pass / fail.gamma - 1.0 > rtol and iterations < max_iter:
        g = math.sqrt(g_pass * fail.gamma)
        t = evaluate(g)
        iterations += 1
        if t.passed:
            g_pass = g
        else:
            fail = t
    return result(g_pass, fail, g_pass / fail.gamma - 1.0 <= rtol, iterations)


def gamma_iteration(plant: PlantParams, q_d, rho: float, eps: float, v_bar=0.05, gamma_range=None,
                    rtol: float = 1e-4, max_iter: int = 100) -> GammaSearch:
    """γ* = inf{γ : C1 and C2 hold} by bisection on log γ (formulation §6).

    Parameters
    ----------
    plant : PlantParams
        Arm and friction.
    q_d : array_like, shape (n,)
        Target [rad].
    rho : float
        Position weight ρ > 0.
    eps : float
        ε ≥ 0 of (13)–(14).
    v_bar : float or array_like, optional
        Joint speed [rad/s] of the synthesis leak, ≥ 0. Default 0.05; 0 is the literal paper
        and raises :class:`~nlhinf.errors.InfeasibleProblemError`.
    gamma_range : (float, float), optional
        Search range (lo, hi), 0 < lo < hi, as in MATLAB's ``hinfsyn``. Without it the search
        starts at γ = 1 and steps by factors of 10 within [1e-8, 1e8] to bracket γ*.
    rtol : float, optional
        Relative tolerance: stop when γ_pass / γ_fail − 1 ≤ rtol. In (0, 1); default 1e-4.
    max_iter : int, optional
        Bound on the bisection steps (the bracketing is bounded by the range). Default 100.
        If it is reached first, the result has ``converged = False``.

    Returns
    -------
    GammaSearch
        ``gamma_star``, the bracket, the history of every γ tried with the failing condition
        and reason, and ``design(gamma)`` to make a design.

    Raises
    ------
    InfeasibleProblemError
        If the synthesis model has an uncontrollable or undetectable mode with Re λ ≥ 0,
        so that no γ works (always for v_bar = 0). Raised before any Riccati equation is
        solved, in milliseconds.
    GammaRangeError
        If C1/C2 still fail at the top of the range.
    ParameterError
        For a bad argument (the message names it).
    """
    if not isinstance(plant, PlantParams):
        raise TypeError(f"plant={plant!r}: must be a PlantParams")
    eps = check.nonnegative(eps, "eps")
    model = linearize(plant, q_d, rho, v_bar)
    return _search(model, plant, eps, gamma_range, rtol, max_iter)


# ---------------------------------------------------------------------------------- the design

def closed_loop_matrix(A, B1, B2, C2, P, Z, gamma) -> np.ndarray:
    """Plant ẋ = A x + B2 u, y = C2 x with ξ̇ = Aξ + (γ⁻²B1B1ᵀ − B2B2ᵀ)Pξ + ZC2ᵀ(y − C2ξ), u = −B2ᵀPξ."""
    L = Z @ C2.T
    obs = A + (B1 @ B1.T / gamma**2 - B2 @ B2.T) @ P - L @ C2
    return np.block([[A, -B2 @ B2.T @ P], [L @ C2, obs]])


def residuals_of(P, Z, model: LinearModel, gamma: float, eps: float) -> tuple[float, float]:
    """Relative residuals of (13) and (14) for given P and Z (e.g. the paper's printed values).

    Parameters
    ----------
    P, Z : array_like, shape (3n, 3n)
        Candidate solutions in the state order of ``model.state_labels``.
    model : LinearModel
        The synthesis model.
    gamma : float
        γ > 0.
    eps : float
        ε ≥ 0.

    Returns
    -------
    (float, float)
        ‖lhs(13)‖_F / ‖C1ᵀC1 + εI‖_F and ‖lhs(14)‖_F / ‖B1B1ᵀ + εI‖_F.

    Raises
    ------
    ParameterError
        For a bad γ, ε, or a P, Z of the wrong shape, not finite or not symmetric.
    """
    gamma = _gamma(gamma)
    eps = check.nonnegative(eps, "eps")
    nx = model.nx
    P = check.symmetric_matrix(P, "P", nx, rtol=1e-6)
    Z = check.symmetric_matrix(Z, "Z", nx, rtol=1e-6)
    A, B1, B2, C1, C2 = model.A1, model.B1, model.B2, model.C1, model.C2
    eye = np.eye(nx)
    q13 = C1.T @ C1 + eps * eye
    r13 = riccati_residual(A, B1 @ B1.T / gamma**2 - B2 @ B2.T, q13, P)
    a_eps = A + B1 @ B1.T @ P / gamma**2
    q14 = B1 @ B1.T + eps * eye
    r14 = riccati_residual(a_eps.T, P @ B2 @ B2.T @ P / gamma**2 - C2.T @ C2, q14, Z)
    return (float(np.linalg.norm(r13) / np.linalg.norm(q13)),
            float(np.linalg.norm(r14) / np.linalg.norm(q14)))


def synthesize(plant: PlantParams, q_d, rho: float, gamma: float, eps: float, v_bar=0.05) -> Design:
    """The H∞ design (P_ε, Z_ε) at one γ, verified (formulation §5–§6).

    Parameters
    ----------
    plant : PlantParams
        Arm and friction.
    q_d : array_like, shape (n,)
        Target [rad].
    rho : float
        Position weight ρ > 0.
    gamma : float
        γ > 0; must exceed γ*.
    eps : float
        ε ≥ 0 of (13)–(14) (the paper: 0.8). With ε > 0, P and Z must be positive definite.
    v_bar : float or array_like, optional
        Joint speed [rad/s] of the synthesis leak, ≥ 0. Default 0.05.

    Returns
    -------
    Design
        P, Z, residuals, gains, closed-loop eigenvalues and conditioning. ``P, Z = design``.

    Raises
    ------
    InfeasibleProblemError
        If no γ can work (uncontrollable/undetectable mode; always for v_bar = 0).
    GammaTooSmallError
        If C1 or C2 fails at this γ because γ ≤ γ*; names the failing condition and γ*
        (computed by a γ-iteration to relative tolerance 1e-4).
    SynthesisError
        If a condition fails at a γ above the γ* found (a numerical failure; the message
        says which check failed).
    ParameterError
        For a bad argument (the message names it).
    """
    if not isinstance(plant, PlantParams):
        raise TypeError(f"plant={plant!r}: must be a PlantParams")
    gamma = _gamma(gamma)
    eps = check.nonnegative(eps, "eps")
    model = linearize(plant, q_d, rho, v_bar)
    return _design(model, plant, gamma, eps)


def synthesize_model(model: LinearModel, gamma: float, eps: float) -> Design:
    """:func:`synthesize` on a given synthesis model (``plant`` of the result is None).

    Parameters
    ----------
    model : LinearModel
        The synthesis model.
    gamma : float
        γ > 0.
    eps : float
        ε ≥ 0.

    Returns
    -------
    Design

    Raises
    ------
    InfeasibleProblemError, GammaTooSmallError, SynthesisError, ParameterError
        As :func:`synthesize`.
    """
    return _design(model, None, _gamma(gamma), check.nonnegative(eps, "eps"))


def _design(model: LinearModel, plant, gamma: float, eps: float) -> Design:
    check_stabilizability_detectability(model)
    s13, s14 = _conditions(model, gamma, eps)
    trial = _trial(gamma, s13, s14)
    if not trial.passed:
        try:
            search = _search(model, plant, eps, None, 1e-4, 100)
        except GammaRangeError as exc:
            raise GammaTooSmallError(
                f"γ = {gamma:.6g} is too small: {trial.reason}. γ* is beyond the search range "
                f"({exc})", gamma, trial.condition, math.inf) from None
        if gamma <= search.gamma_star:
            raise GammaTooSmallError(
                f"γ = {gamma:.6g} ≤ γ* ≈ {search.gamma_star:.6g} (relative tolerance "
                f"{search.rtol:g}; condition {search.failed_condition} fails below it): at this γ "
                f"{trial.reason}. Choose γ > {search.gamma_star:.6g}.",
                gamma, trial.condition, search.gamma_star)
        raise SynthesisError(
            f"γ = {gamma:.6g} is above the γ* ≈ {search.gamma_star:.6g} found by bisection, yet "
            f"{trial.reason}. This is a numerical failure (or the feasible γ set is not an "
            "interval); see the history of gamma_iteration.")

    A, B1, B2, C2 = model.A1, model.B1, model.B2, model.C2
    P, Z = s13.X, s14.X
    for a in (P, Z):
        a.setflags(write=False)
    cl = np.linalg.eigvals(closed_loop_matrix(A, B1, B2, C2, P, Z, gamma))
    cl_lit = np.linalg.eigvals(closed_loop_matrix(model.A1_literal, B1, B2, C2, P, Z, gamma))
    conditioning = dict(
        cond_P=s13.cond_X, cond_Z=s14.cond_X, cond_U1_P=s13.cond_U1, cond_U1_Z=s14.cond_U1,
        axis_gap_P=s13.axis_gap, axis_gap_Z=s14.axis_gap,
        margin_C1=s13.stability_margin, margin_C2=s14.stability_margin,
        asymmetry_P=s13.asymmetry, asymmetry_Z=s14.asymmetry)
    return Design(
        P=P, Z=Z, gamma=gamma, eps=eps, rho=model.rho, v_bar=model.v_bar, q_d=model.q_d,
        plant=plant, model=model, residual_P=s13.residual, residual_Z=s14.residual,
        state_feedback_gain=-B2.T @ P, observer_gain=Z @ C2.T,
        closed_loop_eigenvalues=cl, closed_loop_eigenvalues_literal=cl_lit,
        c1_eigenvalues=s13.closed_loop_eigenvalues, c2_eigenvalues=s14.closed_loop_eigenvalues,
        conditioning=conditioning, riccati_P=s13, riccati_Z=s14)
