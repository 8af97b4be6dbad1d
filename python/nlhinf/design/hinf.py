"""H∞ synthesis on a :class:`~nlhinf.Problem`: conditions C1/C2, γ-iteration (formulation §4–§6).

``synthesize`` solves (13) and (14) on the synthesis model of the problem at one γ and returns
a verified :class:`Design`. ``gamma_iteration`` finds γ* = inf{γ : C1 and C2 hold} by bisection
on log γ. Both first run the PBH diagnosis (:mod:`nlhinf.design.diagnosis`), which reports an
infeasible problem in milliseconds instead of searching γ.

The bisection assumes, as the standard theory guarantees at ε = 0, that the set of γ for
which C1 and C2 hold is an interval [γ*, ∞); the history of every γ tried is returned so the
assumption can be inspected.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .. import _validate as check
from ..errors import GammaRangeError, GammaTooSmallError, ParameterError, SynthesisError
from .diagnosis import check_stabilizability_detectability
from .linearization import LinearModel, linearize
from .problem_data import ProblemData
from .riccati import RiccatiSolution, riccati_residual, solve_observer_are, solve_state_feedback_are

if TYPE_CHECKING:  # the facade, which calls this module: named for the types only
    from .problem import Problem

#: Default search range of γ when none is given: start at GAMMA_START and grow or shrink by
#: GAMMA_STEP within [GAMMA_MIN, GAMMA_MAX].
GAMMA_START = 1.0
GAMMA_STEP = 10.0
GAMMA_MIN = 1e-8
GAMMA_MAX = 1e8
#: The γ any function accepts: γ⁻² and γ² must be representable (and far from under/overflow).
GAMMA_BOUNDS = (1e-100, 1e100)


class GammaTrial(NamedTuple):
    """One γ of a γ-iteration: whether C1 and C2 held, and if not which one failed and why."""

    gamma: float
    passed: bool
    condition: str | None
    reason: str | None


@dataclass(frozen=True, eq=False)
class Design:
    """A verified H∞ design at one γ (formulation §6): the pair (P_ε, Z_ε) and everything checked.

    ``P, Z = design`` unpacks the two Riccati solutions. The problem data (plant, q_d, ρ, ε, v̄)
    is the design's :attr:`problem`, not a copy.

    Attributes
    ----------
    model : LinearModel
        The synthesis model (with the leak); ``model.problem`` is the problem.
    P, Z : numpy.ndarray, shape (3n, 3n) (4n × 4n with integral action)
        Solutions of (13) and (14), state order ``model.state_labels``.
    gamma : float
        γ.
    residual_P, residual_Z : float
        ‖lhs‖_F / ‖Q‖_F of (13) and (14).
    state_feedback_gain : numpy.ndarray, shape (n, 3n) (n × 4n with integral action)
        −W_u⁻¹ B2ᵀP with the standard-form B2 = g2 W_u⁻¹: u = −W_u⁻² g2ᵀP ξ at the linearization
        (−B2ᵀP for the paper's weights).
    observer_gain : numpy.ndarray, shape (3n, n) (4n × 2n with integral action)
        Z C2ᵀ, on the scaled measurement ỹ − C2 ξ of the standard form (y − q_d − ê for the
        paper's weights).
    closed_loop_eigenvalues : numpy.ndarray, shape (6n,)
        Eigenvalues of the synthesis model in feedback with the linearized observer-controller
        (states x, ξ).
    closed_loop_eigenvalues_literal : numpy.ndarray, shape (6n,)
        The same with the leak-free A1 in plant and observer (the linearization of the true
        regulator loop, formulation §7): it keeps n eigenvalues at 0, the conserved friction
        quantity (Dahl: F − σ1 e).
    implemented_eigenvalues : numpy.ndarray
        Eigenvalues of the synthesis model in feedback with the regulator as implemented (its
        exact integrator in place of the estimate; :mod:`nlhinf.design.closed_loop`). Without
        integral action they are ``closed_loop_eigenvalues``.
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

    model: LinearModel
    P: np.ndarray
    Z: np.ndarray
    gamma: float
    residual_P: float
    residual_Z: float
    state_feedback_gain: np.ndarray
    observer_gain: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    closed_loop_eigenvalues_literal: np.ndarray
    implemented_eigenvalues: np.ndarray
    c1_eigenvalues: np.ndarray
    c2_eigenvalues: np.ndarray
    conditioning: dict
    riccati_P: RiccatiSolution
    riccati_Z: RiccatiSolution

    def __iter__(self):
        yield self.P
        yield self.Z

    @property
    def problem(self) -> Problem:
        return self.model.problem

    @property
    def weights(self):
        """The problem's weights per joint (:class:`~nlhinf.design.weights.JointWeights`)."""
        return self.model.weights

    @property
    def integral(self) -> bool:
        return self.model.integral

    def implemented_closed_loop(self, literal: bool = False):
        """The linear plant with the regulator as implemented (exact integrator);
        see :func:`nlhinf.design.closed_loop.implemented_closed_loop`."""
        from .closed_loop import implemented_closed_loop

        return implemented_closed_loop(self, literal)

    @property
    def regulator_speed(self) -> float:
        """Largest |λ| [1/s] of the regulator as implemented, linearized at ξ = 0 (synthesis
        model): its RK4 step at the controller period T is stable only for about
        T · regulator_speed < 2.8 (RK4's real-axis limit); keep it below ~2."""
        from .closed_loop import linear_regulator

        return float(np.max(np.abs(np.linalg.eigvals(linear_regulator(self).A))))

    @property
    def plant(self):
        return self.problem.plant

    @property
    def q_d(self) -> tuple:
        return self.problem.q_d

    @property
    def rho(self) -> float | None:
        return self.problem.rho

    @property
    def eps(self) -> float:
        return self.problem.eps

    @property
    def v_bar(self):
        return self.problem.v_bar


@dataclass(frozen=True, eq=False)
class GammaSearch:
    """Result of :func:`gamma_iteration`.

    Attributes
    ----------
    model : LinearModel
        The synthesis model searched; ``model.problem`` is the problem.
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
    """

    model: LinearModel
    gamma_star: float
    gamma_lower: float | None
    failed_condition: str | None
    rtol: float
    converged: bool
    iterations: int
    history: tuple

    @property
    def problem(self) -> Problem:
        return self.model.problem

    def design(self, gamma: float) -> Design:
        """The design at a chosen γ (normally ≥ ``gamma_star``); see :func:`synthesize`."""
        return _design(self.model, checked_gamma(gamma))


# -------------------------------------------------------------------------- one γ: C1 and C2


def _conditions(model: LinearModel, gamma: float):
    """Solve (13) and, if C1 holds, (14). Returns (sol13, sol14 or None).

    Near γ* the Newton refinement's Lyapunov solves may meet eigenvalue pairs that nearly cancel;
    scipy then warns. The trial's own checks decide (and say) whether γ passes, so the warning
    carries nothing the caller needs and is not let out.
    """
    eps = model.problem.eps
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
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


def checked_gamma(value, name: str = "gamma") -> float:
    """γ as a float, or a ParameterError: finite, > 0 and within GAMMA_BOUNDS."""
    value = check.positive(value, name)
    lo, hi = GAMMA_BOUNDS
    if not lo <= value <= hi:
        raise ParameterError(name, value, f"must be in [{lo:g}, {hi:g}] (γ² and γ⁻² must be representable)")
    return value


def _rtol(value) -> float:
    value = check.positive(value, "rtol")
    if value >= 1.0:
        raise ParameterError("rtol", value, "must be < 1")
    if value < 1e-12:
        raise ParameterError("rtol", value, "must be >= 1e-12 (below rounding, bisection cannot converge)")
    return value


def _problem(problem: Problem) -> Problem:
    if not isinstance(problem, ProblemData):
        raise TypeError(f"problem={problem!r}: must be a Problem")
    return problem


def gamma_iteration(problem: Problem, gamma_range=None, rtol: float = 1e-4, max_iter: int = 100) -> GammaSearch:
    """γ* = inf{γ : C1 and C2 hold} by bisection on log γ (formulation §6).

    Parameters
    ----------
    problem : Problem
        Plant, target and weights (ρ, ε, v̄).
    gamma_range : (float, float), optional
        Search range (lo, hi), 0 < lo < hi, as in MATLAB's ``hinfsyn``. Without it the search
        starts at γ = 1 and steps by factors of 10 within [1e-8, 1e8] to bracket γ*.
    rtol : float, optional
        Relative tolerance: stop when γ_pass / γ_fail − 1 ≤ rtol. In [1e-12, 1); default 1e-4.
    max_iter : int, optional
        Bound on the bisection steps (the bracketing is bounded by the range), ≥ 1. Default
        100. If it is reached first, the result has ``converged = False``.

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
    problem = _problem(problem)
    rtol = _rtol(rtol)
    max_iter = check.integer(max_iter, "max_iter", minimum=1, maximum=10_000)
    if gamma_range is not None:
        lo, hi = check.vector(gamma_range, "gamma_range", 2).tolist()
        if not 0.0 < lo < hi:
            raise ParameterError("gamma_range", gamma_range, "must be (lo, hi) with 0 < lo < hi")
        checked_gamma(lo, "gamma_range[0]")
        checked_gamma(hi, "gamma_range[1]")
        gamma_range = (lo, hi)
    return _search(linearize(problem), gamma_range, rtol, max_iter)


def _bracket_from_start(evaluate, history: list) -> tuple[float, GammaTrial | None]:
    """(a passing γ, the failing trial just below it) found from GAMMA_START: down by GAMMA_STEP
    while γ passes, up while it fails. None for the trial: γ passes down to GAMMA_MIN."""
    first = evaluate(GAMMA_START)
    if first.passed:
        g_pass = g = GAMMA_START
        while True:
            g /= GAMMA_STEP
            if g < GAMMA_MIN:
                return g_pass, None
            t = evaluate(g)
            if not t.passed:
                return g_pass, t
            g_pass = g
    fail, g = first, GAMMA_START
    while True:
        g *= GAMMA_STEP
        if g > GAMMA_MAX:
            raise GammaRangeError(
                f"C1/C2 still fail at γ = {fail.gamma:.3g} (searched up to {GAMMA_MAX:g}): "
                f"{fail.reason}. The problem is feasible in theory (the PBH test passed) but "
                "γ* is beyond the search range: a mode is nearly uncontrollable or "
                "undetectable (e.g. a very small v_bar).",
                (GAMMA_MIN, GAMMA_MAX),
                fail.condition,
                history,
            )
        t = evaluate(g)
        if t.passed:
            return g, fail
        fail = t


def _search(model, gamma_range, rtol, max_iter) -> GammaSearch:
    check_stabilizability_detectability(model)
    history: list[GammaTrial] = []

    def evaluate(g):
        trial = _trial(g, *_conditions(model, g))
        history.append(trial)
        return trial

    def result(g_pass, fail_trial, converged, iterations):
        return GammaSearch(
            model=model,
            gamma_star=g_pass,
            gamma_lower=None if fail_trial is None else fail_trial.gamma,
            failed_condition=None if fail_trial is None else fail_trial.condition,
            rtol=rtol,
            converged=converged,
            iterations=iterations,
            history=tuple(history),
        )

    # Bracket: a failing γ below a passing γ.
    if gamma_range is not None:
        lo, hi = gamma_range
        top = evaluate(hi)
        if not top.passed:
            raise GammaRangeError(
                f"C1/C2 fail at the top of gamma_range, γ = {hi:.6g}: {top.reason}. "
                "Widen gamma_range (γ* > its upper end).",
                (lo, hi),
                top.condition,
                history,
            )
        bottom = evaluate(lo)
        if bottom.passed:
            return result(lo, None, True, 0)
        g_pass, fail = hi, bottom
    else:
        g_pass, below = _bracket_from_start(evaluate, history)
        if below is None:  # passes down to GAMMA_MIN
            return result(g_pass, None, True, 0)
        fail = below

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


# ---------------------------------------------------------------------------------- the design


def closed_loop_matrix(A, B1, B2, C2, P, Z, gamma) -> np.ndarray:
    """Plant ẋ = A x + B2 u, y = C2 x with ξ̇ = Aξ + (γ⁻²B1B1ᵀ − B2B2ᵀ)Pξ + ZC2ᵀ(y − C2ξ), u = −B2ᵀPξ."""
    L = Z @ C2.T
    obs = A + (B1 @ B1.T / gamma**2 - B2 @ B2.T) @ P - L @ C2
    return np.block([[A, -B2 @ B2.T @ P], [L @ C2, obs]])


def residuals_of(P, Z, model: LinearModel, gamma: float) -> tuple[float, float]:
    """Relative residuals of (13) and (14) for given P and Z (e.g. the paper's printed values).

    Parameters
    ----------
    P, Z : array_like, shape (3n, 3n)
        Candidate solutions in the state order of ``model.state_labels``.
    model : LinearModel
        The synthesis model (its problem gives ε).
    gamma : float
        γ > 0.

    Returns
    -------
    (float, float)
        ‖lhs(13)‖_F / ‖C1ᵀC1 + εI‖_F and ‖lhs(14)‖_F / ‖B1B1ᵀ + εI‖_F.

    Raises
    ------
    ParameterError
        For a bad γ, or a P, Z of the wrong shape, not finite or not symmetric.
    """
    gamma = checked_gamma(gamma)
    eps = model.problem.eps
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
    return (float(np.linalg.norm(r13) / np.linalg.norm(q13)), float(np.linalg.norm(r14) / np.linalg.norm(q14)))


def synthesize(problem: Problem, gamma: float) -> Design:
    """The H∞ design (P_ε, Z_ε) at one γ, verified (formulation §5–§6).

    Parameters
    ----------
    problem : Problem
        Plant, target and weights (ρ, ε, v̄). With ε > 0, P and Z must be positive definite.
    gamma : float
        γ in [1e-100, 1e100]; must exceed γ*.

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
    problem = _problem(problem)
    return _design(linearize(problem), checked_gamma(gamma))


def _design(model: LinearModel, gamma: float) -> Design:
    check_stabilizability_detectability(model)
    s13, s14 = _conditions(model, gamma)
    trial = _trial(gamma, s13, s14)
    if not trial.passed:
        assert trial.condition is not None  # a failed trial names the condition that failed
        try:
            search = _search(model, None, 1e-4, 100)
        except GammaRangeError as exc:
            raise GammaTooSmallError(
                f"γ = {gamma:.6g} is too small: {trial.reason}. γ* is beyond the search range ({exc})",
                gamma,
                trial.condition,
                math.inf,
            ) from None
        if gamma <= search.gamma_star:
            raise GammaTooSmallError(
                f"γ = {gamma:.6g} ≤ γ* ≈ {search.gamma_star:.6g} (relative tolerance "
                f"{search.rtol:g}; condition {search.failed_condition} fails below it): at this γ "
                f"{trial.reason}. Choose γ > {search.gamma_star:.6g}.",
                gamma,
                trial.condition,
                search.gamma_star,
            )
        raise SynthesisError(
            f"γ = {gamma:.6g} is above the γ* ≈ {search.gamma_star:.6g} found by bisection, yet "
            f"{trial.reason}. This is a numerical failure (or the feasible γ set is not an "
            "interval); see the history of gamma_iteration."
        )

    A, B1, B2, C2 = model.A1, model.B1, model.B2, model.C2
    P, Z = s13.X, s14.X
    for a in (P, Z):
        a.setflags(write=False)
    cl = np.linalg.eigvals(closed_loop_matrix(A, B1, B2, C2, P, Z, gamma))
    cl_lit = np.linalg.eigvals(closed_loop_matrix(model.A1_literal, model.B1_literal, B2, C2, P, Z, gamma))
    implemented = cl
    if model.integral:
        from .closed_loop import implemented_matrix

        implemented = np.linalg.eigvals(implemented_matrix(model, P, Z, gamma))
        scale = max(1.0, float(np.max(np.abs(implemented))))
        if np.max(implemented.real) >= -1e-9 * scale:
            raise SynthesisError(
                f"γ = {gamma:.6g}: the design passes C1 and C2, but the regulator as implemented (the exact "
                f"integral in place of its estimate, the δ → 0 limit) does not stabilize the synthesis model "
                f"(max Re λ = {np.max(implemented.real):.3e}). Choose a smaller weights.delta or another γ."
            )
    conditioning = dict(
        cond_P=s13.cond_X,
        cond_Z=s14.cond_X,
        cond_U1_P=s13.cond_U1,
        cond_U1_Z=s14.cond_U1,
        axis_gap_P=s13.axis_gap,
        axis_gap_Z=s14.axis_gap,
        margin_C1=s13.stability_margin,
        margin_C2=s14.stability_margin,
        asymmetry_P=s13.asymmetry,
        asymmetry_Z=s14.asymmetry,
    )
    return Design(
        model=model,
        P=P,
        Z=Z,
        gamma=gamma,
        residual_P=s13.residual,
        residual_Z=s14.residual,
        state_feedback_gain=-(B2.T @ P) / model.weights.u[:, None],
        observer_gain=Z @ C2.T,
        closed_loop_eigenvalues=cl,
        closed_loop_eigenvalues_literal=cl_lit,
        implemented_eigenvalues=implemented,
        c1_eigenvalues=s13.closed_loop_eigenvalues,
        c2_eigenvalues=s14.closed_loop_eigenvalues,
        conditioning=conditioning,
        riccati_P=s13,
        riccati_Z=s14,
    )
