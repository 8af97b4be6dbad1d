"""The Riccati equations (13) and (14) of the paper, solved and verified (formulation §6).

Both are instances of one "game" algebraic Riccati equation

    Aᵀ X + X A + Q + X (γ⁻² Bw Bwᵀ − Bu Buᵀ) X = 0,   A + (γ⁻² Bw Bwᵀ − Bu Buᵀ) X Hurwitz,

(13): A = A1, Bw = B1, Bu = B2, Q = C1ᵀC1 + εI, X = P (condition C1);
(14): A = Aεᵀ, Bw = P B2, Bu = C2ᵀ, Q = B1B1ᵀ + εI, X = Z (condition C2), Aε = A1 + γ⁻²B1B1ᵀP.

How it is solved, and why not with ``scipy.linalg.solve_continuous_are``
-----------------------------------------------------------------------
The stabilizing solution is computed from the stable invariant subspace of the Hamiltonian

    H = [[A, R], [−Q, −Aᵀ]],   R = γ⁻² Bw Bwᵀ − Bu Buᵀ,

by an ordered real Schur form of H after a symplectic diagonal scaling (a change of state
units, so badly scaled plants stay accurate): if the first n Schur vectors [U1; U2] span the
stable subspace, X = U2 U1⁻¹. It is then refined by Newton steps (a Lyapunov solve each)
and verified. scipy's solver (same subspace method, on the extended pencil with the same
kind of symplectic balancing) would accept the indefinite R = diag(−γ²I, I), but (i) it
reports failure only as a ``LinAlgError`` — U1 singular to working precision, or U1ᴴU2
asymmetric by more than 10 %, its loose proxy for eigenvalues near the imaginary axis —
with no measure of how close the case was, (ii) it symmetrizes its answer, which hides the
asymmetry that betrays an ill-conditioned U1, and (iii) R carries γ² explicitly, badly scaled
for very large γ. Computing H ourselves gives each failure its own reason and number:
imaginary-axis eigenvalues (relative distance to the axis), a stable subspace that is not a
graph (cond U1: X → ∞), a residual that is too large, a closed loop that is not Hurwitz, or a
solution that is not positive (semi)definite. The tests cross-check the answers against
scipy's solver.

Every step is a finite dense LAPACK computation on a 2n × 2n matrix: it cannot hang.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.linalg as sla

from .. import _validate as check

#: Eigenvalues of H with |Re λ| ≤ AXIS_TOL·‖H‖ count as on the imaginary axis.
AXIS_TOL = 1e-11
#: U1 with cond(U1) above this is singular: the stable subspace is not a graph, X = ∞.
GRAPH_COND_MAX = 1e12
#: Largest accepted residual relative to the size of the terms of the equation,
#: ‖F(X)‖_F / (‖Q‖_F + 2‖A‖_F‖X‖_F + ‖R‖_F‖X‖_F²) (a backward-error measure: rounding alone
#: makes it ~1e-16). The residual relative to ‖Q‖ alone is reported too; it cannot be small
#: when ‖X‖ ≫ ‖Q‖ (badly scaled plants), however accurate X is.
RESIDUAL_TOL = 1e-10
#: The closed loop is Hurwitz when max Re λ < −HURWITZ_TOL·max(1, ‖A_cl‖).
HURWITZ_TOL = 1e-12
#: X > 0 when λ_min > DEFINITE_TOL·‖·‖; X ≥ 0 when λ_min ≥ −SEMIDEFINITE_TOL·‖·‖ (eigenvalues
#: of the scaled X̃ = TXT, see solve_game_are).
DEFINITE_TOL = 1e-13
SEMIDEFINITE_TOL = 1e-10
#: At most this many Newton refinement steps.
NEWTON_STEPS = 3


@dataclass(frozen=True, eq=False)
class RiccatiSolution:
    """A verified solution of (13) or (14), or the reason there is none.

    Attributes
    ----------
    equation : str
        ``"(13)"`` or ``"(14)"``.
    condition : str
        ``"C1"`` or ``"C2"``: the condition of formulation §6 this equation belongs to.
    ok : bool
        True when every check passed.
    reason : str or None
        Why the condition fails (None when ``ok``).
    X : numpy.ndarray or None
        The (symmetrized) solution, None when none could be formed.
    residual : float
        ‖F(X)‖_F / ‖Q‖_F, F the left-hand side of the equation (nan without X).
    scaled_residual : float
        ‖F(X)‖_F / (‖Q‖_F + 2‖A‖_F‖X‖_F + ‖R‖_F‖X‖_F²), the one that is checked (nan without X).
    asymmetry : float
        ‖X − Xᵀ‖_F / ‖X‖_F of the unsymmetrized subspace solution (nan without X).
    min_eig, max_eig : float
        Extreme eigenvalues of X (nan without X).
    closed_loop : numpy.ndarray or None
        The matrix that C1 / C2 requires to be Hurwitz: A1 + (γ⁻²B1B1ᵀ − B2B2ᵀ)P for (13),
        Aε − Z(C2ᵀC2 − γ⁻²PB2B2ᵀP) for (14).
    closed_loop_eigenvalues : numpy.ndarray
        Its eigenvalues (empty without X).
    hamiltonian_eigenvalues : numpy.ndarray
        Eigenvalues of the Hamiltonian H.
    axis_gap : float
        min |Re λ(H)| / ‖H‖_1: relative distance of the spectrum of H to the imaginary axis.
    cond_U1 : float
        Condition number of U1 (inf if singular). Grows without bound as γ ↓ γ* when X blows up.
    newton_steps : int
        Newton refinement steps that were accepted.
    """

    equation: str
    condition: str
    ok: bool
    reason: str | None
    X: np.ndarray | None
    residual: float
    scaled_residual: float
    asymmetry: float
    min_eig: float
    max_eig: float
    closed_loop: np.ndarray | None
    closed_loop_eigenvalues: np.ndarray
    hamiltonian_eigenvalues: np.ndarray
    axis_gap: float
    cond_U1: float
    newton_steps: int

    @property
    def cond_X(self) -> float:
        """λ_max / λ_min of X (inf when X is singular or not definite; nan without X)."""
        if self.X is None:
            return math.nan
        return self.max_eig / self.min_eig if self.min_eig > 0.0 else math.inf

    @property
    def stability_margin(self) -> float:
        """−max Re λ of the closed loop (> 0 when Hurwitz; nan without X)."""
        if self.closed_loop_eigenvalues.size == 0:
            return math.nan
        return float(-np.max(self.closed_loop_eigenvalues.real))


def riccati_residual(A, R, Q, X) -> np.ndarray:
    """Left-hand side F(X) = AᵀX + XA + Q + XRX of the game Riccati equation.

    Parameters
    ----------
    A, R, Q, X : array_like, shape (n, n)
        R and Q symmetric.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        F(X) (zero at a solution).
    """
    A, R, Q, X = (_matrix(m, name) for m, name in ((A, "A"), (R, "R"), (Q, "Q"), (X, "X")))
    return _residual(A, R, Q, X)


def _residual(A, R, Q, X) -> np.ndarray:
    """F(X) of the solver's own float64 matrices: no checks, the same C-ordered operands (so the
    same rounding) as :func:`riccati_residual`; a non-finite X gives a non-finite F, not an error."""
    A, R, Q, X = (np.ascontiguousarray(m) for m in (A, R, Q, X))
    return A.T @ X + X @ A + Q + X @ R @ X


def _matrix(value, name: str) -> np.ndarray:
    """A finite real float64 matrix (complex, bool and object values refused, by name)."""
    return np.atleast_2d(check.array(value, name))


def _rel_residual(A, R, Q, X, F=None) -> float:
    """‖F(X)‖_F / ‖Q‖_F (F: F(X) when the caller has it)."""
    qn = np.linalg.norm(Q)
    res = np.linalg.norm(_residual(A, R, Q, X) if F is None else F)
    return float(res / qn) if qn > 0.0 else float(res)


def _scaled_residual(A, R, Q, X, F=None) -> float:
    """‖F(X)‖_F / (‖Q‖_F + 2‖A‖_F‖X‖_F + ‖R‖_F‖X‖_F²): the residual relative to its terms."""
    xn = np.linalg.norm(X)
    denom = np.linalg.norm(Q) + 2.0 * np.linalg.norm(A) * xn + np.linalg.norm(R) * xn * xn
    res = np.linalg.norm(_residual(A, R, Q, X) if F is None else F)
    return float(res / denom) if denom > 0.0 else float(res)


def _newton(A, R, Q, X, measure):
    """At most NEWTON_STEPS Newton steps on F(X) = 0, each kept only if it halves ``measure``."""
    F = _residual(A, R, Q, X)
    res = measure(A, R, Q, X, F)
    steps = 0
    for _ in range(NEWTON_STEPS):
        if res < 1e-16:
            break
        acl = A + R @ X
        try:  # an overflowing acl or a failed solve ends the refinement (X is verified after it)
            if np.max(np.linalg.eigvals(acl).real) >= 0.0:
                break
            delta = sla.solve_continuous_lyapunov(acl.T, -F)
        except (np.linalg.LinAlgError, ValueError):
            break
        X_new = X + 0.5 * (delta + delta.T)
        F_new = _residual(A, R, Q, X_new)
        res_new = measure(A, R, Q, X_new, F_new)
        if not (np.all(np.isfinite(X_new)) and res_new < 0.5 * res):
            break
        X, F, res, steps = X_new, F_new, res_new, steps + 1
    return X, steps


def solve_game_are(
    A, Bw, Bu, Q, gamma: float, *, definite: bool, equation: str = "(13)", condition: str = "C1", name: str = "X"
) -> RiccatiSolution:
    """Stabilizing solution of AᵀX + XA + Q + X(γ⁻²BwBwᵀ − BuBuᵀ)X = 0, verified.

    Parameters
    ----------
    A : array_like, shape (n, n)
    Bw : array_like, shape (n, mw)
        The disturbance-side input (enters with +γ⁻²).
    Bu : array_like, shape (n, mu)
        The control-side input (enters with −1).
    Q : array_like, shape (n, n)
        Symmetric constant term.
    gamma : float
        γ > 0.
    definite : bool
        Require X > 0 (True) or only X ≥ 0 (False).
    equation, condition, name : str, optional
        Labels used in the result and in the failure reasons.

    Returns
    -------
    RiccatiSolution
        ``ok`` is True only if X exists, its residual relative to the size of the terms is
        below :data:`RESIDUAL_TOL`, the closed loop A + (γ⁻²BwBwᵀ − BuBuᵀ)X is Hurwitz and X is
        positive (semi)definite. Otherwise ``reason`` says which check failed first.

    Raises
    ------
    ParameterError
        If γ ≤ 0 or not finite, or a matrix is not finite or has the wrong shape.
    """
    gamma = check.positive(gamma, "gamma")
    with np.errstate(all="ignore"):  # overflow at extreme data: checked and reported as a reason
        return _solve_game_are(A, Bw, Bu, Q, gamma, definite, equation, condition, name)


@dataclass(frozen=True, eq=False)
class _Solve:
    """What every record of one solve shares: its labels and, once computed, the Hamiltonian's
    spectrum and its relative distance to the imaginary axis."""

    equation: str
    condition: str
    name: str
    gamma: float
    hamiltonian_eigenvalues: np.ndarray = field(default_factory=lambda: np.array([], dtype=complex))
    axis_gap: float = math.nan

    def failed(self, reason: str, X=None, **kw) -> RiccatiSolution:
        """A record with ok False; what was not computed is nan, empty or inf (cond U1)."""
        nan = math.nan
        fields: dict[str, Any] = dict(
            residual=nan,
            scaled_residual=nan,
            asymmetry=nan,
            min_eig=nan,
            max_eig=nan,
            closed_loop=None,
            closed_loop_eigenvalues=np.array([], dtype=complex),
            cond_U1=math.inf,
            newton_steps=0,
        )
        fields.update(kw)
        return RiccatiSolution(
            self.equation,
            self.condition,
            False,
            f"{self.condition}: {reason}",
            X,
            hamiltonian_eigenvalues=self.hamiltonian_eigenvalues,
            axis_gap=self.axis_gap,
            **fields,
        )

    def unrepresentable(self) -> RiccatiSolution:
        """γ⁻²BwBwᵀ or the scaling overflowed: no LAPACK call on inf."""
        return self.failed(
            f"the Hamiltonian of {self.equation} is not representable in floating point "
            f"at γ = {self.gamma:.3g} (its entries overflow)"
        )


def _solve_game_are(A, Bw, Bu, Q, gamma, definite, equation, condition, name) -> RiccatiSolution:
    """solve_game_are's stages: the checked data, the scaled Hamiltonian and its spectrum, the
    stable subspace, the Newton refinement and the verification; the first that fails names why."""
    A, R, Q = _game_data(A, Bw, Bu, Q, gamma)
    solve = _Solve(equation, condition, name, gamma)
    scaled = _scaled_hamiltonian(A, R, Q)
    if scaled is None:
        return solve.unrepresentable()
    t, At, Rt, Qt, Ht = scaled
    ham_eigs = np.linalg.eigvals(Ht)  # similar to H
    h_norm = max(np.linalg.norm(Ht, 1), np.finfo(float).tiny)
    solve = replace(solve, hamiltonian_eigenvalues=ham_eigs, axis_gap=float(np.min(np.abs(ham_eigs.real)) / h_norm))
    subspace = _stable_subspace(Ht, solve)
    if isinstance(subspace, RiccatiSolution):
        return subspace
    Xt, asym, cond_u1 = subspace
    # Newton refinement, (Â + R̂X)ᵀ Δ + Δ (Â + R̂X) = −F̂(X), first in the scaled coordinates
    # (measured by the residual relative to its terms), then in the original ones (measured by
    # the residual relative to ‖Q‖, the one reported); a step is kept only if it halves the
    # measure, so refinement never makes X worse.
    Xt, steps_t = _newton(At, Rt, Qt, Xt, _scaled_residual)
    X, steps = _newton(A, R, Q, Xt / t[:, None] / t[None, :], _rel_residual)
    return _verified(A, R, Q, X, t, definite, solve, asymmetry=asym, cond_U1=cond_u1, newton_steps=steps + steps_t)


def _game_data(A, Bw, Bu, Q, gamma):
    """(A, R, Q) checked, R = γ⁻²BwBwᵀ − BuBuᵀ symmetrized (the arguments named when refused)."""
    A = _matrix(A, "A")
    n = A.shape[0]
    A = check.array(A, "A", (n, n))
    Bw = _matrix(Bw, "Bw")
    Bu = _matrix(Bu, "Bu")
    Bw = check.array(Bw, "Bw", (n, Bw.shape[-1]))
    Bu = check.array(Bu, "Bu", (n, Bu.shape[-1]))
    Q = check.symmetric_matrix(Q, "Q", n)
    R = Bw @ Bw.T / gamma**2 - Bu @ Bu.T
    return A, 0.5 * (R + R.T), Q


def _hamiltonian(A, R, Q) -> np.ndarray:
    """H = [[A, R], [−Q, −Aᵀ]]."""
    n = A.shape[0]
    H = np.empty((2 * n, 2 * n))
    H[:n, :n], H[:n, n:], H[n:, :n], H[n:, n:] = A, R, -Q, -A.T
    return H


def _scaled_hamiltonian(A, R, Q):
    """(t, Ã, R̃, Q̃, H̃) of the symplectic diagonal scaling, or None when H or H̃ overflows.

    x = T x̃ (powers of 2, so exact): H̃ = diag(T⁻¹, T) H diag(T, T⁻¹) is the Hamiltonian of
    Ã = T⁻¹AT, R̃ = T⁻¹RT⁻¹, Q̃ = TQT, and X = T⁻¹ X̃ T⁻¹. T is the geometric mean of the two
    halves of LAPACK's (non-symplectic) balancing of H."""
    H = _hamiltonian(A, R, Q)
    if not np.all(np.isfinite(H)):
        return None
    n = A.shape[0]
    _, (s, _) = sla.matrix_balance(H, permute=False, separate=True)
    t = np.exp2(np.round(0.5 * (np.log2(s[:n]) - np.log2(s[n:]))))
    At = A * t[None, :] / t[:, None]
    Rt = R / t[:, None] / t[None, :]
    Qt = Q * t[:, None] * t[None, :]
    Ht = _hamiltonian(At, Rt, Qt)
    return None if not np.all(np.isfinite(Ht)) else (t, At, Rt, Qt, Ht)


def _stable_subspace(Ht, solve: _Solve):
    """(X̃ = U2 U1⁻¹ symmetrized, its asymmetry before, cond U1) from the ordered real Schur form
    of H̃, the stable block first; or the failed record (eigenvalues at the axis, a stable
    subspace of the wrong size or not a graph)."""
    n, gap, equation, name = Ht.shape[0] // 2, solve.axis_gap, solve.equation, solve.name
    if gap <= AXIS_TOL:
        return solve.failed(
            f"the Hamiltonian of {equation} has eigenvalues on the imaginary axis "
            f"(min |Re λ| / ‖H‖ = {gap:.2e}); no stabilizing {name} exists"
        )
    try:
        _, V, sdim = sla.schur(Ht, output="real", sort="lhp")
    except (np.linalg.LinAlgError, ValueError) as exc:  # reordering failed: eigenvalues at the axis
        return solve.failed(
            f"the ordered Schur form of the Hamiltonian of {equation} failed ({exc}; "
            f"min |Re λ| / ‖H‖ = {gap:.2e}): eigenvalues at the imaginary axis to working precision"
        )
    if sdim != n:
        return solve.failed(
            f"the Hamiltonian of {equation} has {sdim} stable eigenvalues, not {n} "
            f"(min |Re λ| / ‖H‖ = {gap:.2e}); no stabilizing {name} exists"
        )
    U1, U2 = V[:n, :n], V[n:, :n]
    cond_u1 = float(np.linalg.cond(U1))
    if not math.isfinite(cond_u1) or cond_u1 > GRAPH_COND_MAX:
        return solve.failed(
            f"the stable invariant subspace of {equation} is not a graph "
            f"(cond U1 = {cond_u1:.2e}): {name} is unbounded (γ at or below γ*)",
            cond_U1=cond_u1,
        )
    Xt = np.linalg.solve(U1.T, U2.T).T
    x_norm = np.linalg.norm(Xt)
    asym = float(np.linalg.norm(Xt - Xt.T) / x_norm) if x_norm > 0 else 0.0
    return 0.5 * (Xt + Xt.T), asym, cond_u1


def _verified(A, R, Q, X, t, definite: bool, solve: _Solve, **subspace) -> RiccatiSolution:
    """The record of the refined X: finite, its residual relative to its terms within
    RESIDUAL_TOL, its closed loop Hurwitz, X positive (semi)definite; the first that fails names why.
    ``subspace``: asymmetry, cond_U1 and newton_steps, carried into the record."""
    equation, condition, name = solve.equation, solve.condition, solve.name
    if not np.all(np.isfinite(X)):
        return solve.failed(f"{name} is not finite", cond_U1=subspace["cond_U1"], newton_steps=subspace["newton_steps"])
    acl = A + R @ X
    cl_eigs = np.linalg.eigvals(acl)
    x_eigs = np.linalg.eigvalsh(X)
    F = _residual(A, R, Q, X)
    res, sres = _rel_residual(A, R, Q, X, F), _scaled_residual(A, R, Q, X, F)
    info = dict(
        residual=res,
        scaled_residual=sres,
        asymmetry=subspace["asymmetry"],
        min_eig=float(x_eigs[0]),
        max_eig=float(x_eigs[-1]),
        closed_loop=acl,
        closed_loop_eigenvalues=cl_eigs,
        cond_U1=subspace["cond_U1"],
        newton_steps=subspace["newton_steps"],
    )
    if sres > RESIDUAL_TOL:
        return solve.failed(
            f"the residual of {equation} is {sres:.2e} relative to the size of its terms "
            f"(> {RESIDUAL_TOL:g}; {res:.2e} relative to ‖Q‖; cond U1 = {subspace['cond_U1']:.2e})",
            X,
            **info,
        )
    max_re = float(np.max(cl_eigs.real))
    if max_re >= -HURWITZ_TOL * max(1.0, float(np.linalg.norm(acl * t[None, :] / t[:, None], 1))):
        return solve.failed(
            f"the closed-loop matrix of {condition} is not Hurwitz (max Re λ = {max_re:.3e})", X, **info
        )
    # Definiteness is tested on X̃ = TXT (congruent to X, so the same inertia, but better
    # conditioned when the plant is badly scaled); the reported eigenvalues are those of X.
    xt_eigs = np.linalg.eigvalsh(X * t[:, None] * t[None, :])
    xt_max = max(abs(xt_eigs[0]), abs(xt_eigs[-1]))
    if definite and not xt_eigs[0] > DEFINITE_TOL * xt_max:
        return solve.failed(
            f"{name} is not positive definite (λ_min = {x_eigs[0]:.3e}, λ_max = {x_eigs[-1]:.3e})", X, **info
        )
    if not definite and xt_eigs[0] < -SEMIDEFINITE_TOL * xt_max:
        return solve.failed(
            f"{name} is not positive semidefinite (λ_min = {x_eigs[0]:.3e}, λ_max = {x_eigs[-1]:.3e})", X, **info
        )
    return RiccatiSolution(
        equation,
        condition,
        True,
        None,
        X,
        hamiltonian_eigenvalues=solve.hamiltonian_eigenvalues,
        axis_gap=solve.axis_gap,
        **info,
    )


def solve_state_feedback_are(A1, B1, B2, C1, gamma: float, eps: float) -> RiccatiSolution:
    """Solve (13): P A1 + A1ᵀP + C1ᵀC1 + P[γ⁻²B1B1ᵀ − B2B2ᵀ]P + εI = 0, and check C1.

    Parameters
    ----------
    A1 : array_like, shape (n, n)
    B1 : array_like, shape (n, r)
        Disturbance input matrix.
    B2 : array_like, shape (n, m)
        Control input matrix.
    C1 : array_like, shape (l, n)
        Performance output matrix.
    gamma : float
        γ > 0.
    eps : float
        ε ≥ 0. With ε > 0 the solution must be positive definite, with ε = 0 semidefinite.

    Returns
    -------
    RiccatiSolution
        Its ``X`` is P; ``closed_loop`` is A1 + (γ⁻²B1B1ᵀ − B2B2ᵀ)P.

    Raises
    ------
    ParameterError
        If γ ≤ 0, ε < 0, or an argument is not finite (the message names it).
    """
    gamma = check.positive(gamma, "gamma")
    eps = check.nonnegative(eps, "eps")
    A1 = _matrix(A1, "A1")
    C1 = _matrix(C1, "C1")
    with np.errstate(all="ignore"):  # an overflowing Q is refused by name in solve_game_are
        Q = C1.T @ C1 + eps * np.eye(A1.shape[0])
    return solve_game_are(
        A1,
        _matrix(B1, "B1"),
        _matrix(B2, "B2"),
        Q,
        gamma,
        definite=eps > 0.0,
        equation="(13)",
        condition="C1",
        name="P",
    )


def solve_observer_are(A1, B1, B2, C2, P, gamma: float, eps: float) -> RiccatiSolution:
    """Solve (14): AεZ + ZAεᵀ + B1B1ᵀ + Z[γ⁻²PB2B2ᵀP − C2ᵀC2]Z + εI = 0, and check C2.

    Aε = A1 + γ⁻²B1B1ᵀP.

    Parameters
    ----------
    A1, B1, B2 : array_like
        As in :func:`solve_state_feedback_are`.
    C2 : array_like, shape (p, n)
        Measurement matrix.
    P : array_like, shape (n, n)
        The solution of (13) (any symmetric matrix is accepted).
    gamma : float
        γ > 0.
    eps : float
        ε ≥ 0. With ε > 0 the solution must be positive definite, with ε = 0 semidefinite.

    Returns
    -------
    RiccatiSolution
        Its ``X`` is Z; ``closed_loop`` is Aε − Z(C2ᵀC2 − γ⁻²PB2B2ᵀP).

    Raises
    ------
    ParameterError
        If γ ≤ 0, ε < 0, or an argument is not finite (the message names it).
    """
    gamma = check.positive(gamma, "gamma")
    eps = check.nonnegative(eps, "eps")
    A1 = _matrix(A1, "A1")
    n = A1.shape[0]
    B1 = _matrix(B1, "B1")
    B2 = _matrix(B2, "B2")
    C2 = _matrix(C2, "C2")
    P = check.symmetric_matrix(P, "P", n)
    with np.errstate(all="ignore"):  # overflow: a Hamiltonian that is not representable, reported so
        a_eps = A1 + B1 @ B1.T @ P / gamma**2
        Q = B1 @ B1.T + eps * np.eye(n)
    sol = solve_game_are(a_eps.T, P @ B2, C2.T, Q, gamma, definite=eps > 0.0, equation="(14)", condition="C2", name="Z")
    if sol.closed_loop is None:
        return sol
    # The game form's closed loop is (Aε − Z(C2ᵀC2 − γ⁻²PB2B2ᵀP))ᵀ: report the C2 matrix itself.
    return RiccatiSolution(**{**sol.__dict__, "closed_loop": sol.closed_loop.T})
