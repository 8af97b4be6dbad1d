"""Diagnosis before any Riccati equation: is the synthesis model stabilizable and detectable?

A PBH test of (A1, B2) and (C2, A1) of the synthesis model, the augmented one (with σ) under
integral action: an uncontrollable or undetectable mode on or right of the imaginary axis makes
every γ fail (γ* = ∞). It is reported at once as
:class:`~nlhinf.errors.InfeasibleProblemError` naming the modes — for the literal friction plant
(v̄ = 0) the conserved quantity (Dahl: F − σ1(q − q_d)) and the remedy v̄ > 0 (formulation §4).
"""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleProblemError
from .linearization import LinearModel

#: Relative tolerance of the PBH rank test: σ_min([A − λI, B]) ≤ PBH_TOL·‖[A, B]‖₂ is rank loss.
PBH_TOL = 1e-9
#: Modes with Re λ ≥ −AXIS_TOL·max(1, ‖A‖₂) count as not stable in the PBH test.
AXIS_TOL = 1e-9


#: Eigenvalues closer than this (relative to max(1, ‖A‖₂)) are one multiple eigenvalue for the PBH
#: test (a defective one, e.g. the Dahl modes chained to the integrators, is computed only to
#: about √eps).
CLUSTER_TOL = 1e-6


def _rank_deficient_modes(A: np.ndarray, B: np.ndarray, *, dual: bool) -> list[tuple[complex, np.ndarray]]:
    """Not-stable eigenvalues λ of A at which [A − λI, B] (or [A − λI; B] if dual) loses rank.

    A multiple eigenvalue is tested once, and as many modes are reported as the rank drops.
    Returns (λ, vector) pairs: the left null vectors of [A − λI, B], or the right null vectors
    of [A − λI; C].
    """
    n = A.shape[0]
    a_norm = float(np.linalg.norm(A, 2))
    scale = max(float(np.linalg.norm(np.vstack([A, B]) if dual else np.hstack([A, B]), 2)), np.finfo(float).tiny)
    candidates = [
        lam for lam in np.linalg.eigvals(A) if not (lam.real < -AXIS_TOL * max(1.0, a_norm) or lam.imag < 0.0)
    ]
    clusters: list[list[complex]] = []
    for lam in candidates:
        for c in clusters:
            if abs(lam - c[0]) <= CLUSTER_TOL * max(1.0, a_norm):
                c.append(lam)
                break
        else:
            clusters.append([lam])
    out = []
    for c in clusters:
        lam = complex(np.mean(c))
        if abs(lam.imag) <= CLUSTER_TOL * max(1.0, a_norm):
            lam = complex(lam.real, 0.0)
        M = A - lam * np.eye(n)
        M = np.vstack([M, B]) if dual else np.hstack([M, B])
        u, s, vh = np.linalg.svd(M)
        deficient = int(np.sum(s[:n] <= PBH_TOL * scale))
        for k in range(n - deficient, n):
            vec = vh[k].conj() if dual else u[:, k].conj()
            out.append((lam, vec))
    return out


def _unit(M: np.ndarray, axis: int) -> np.ndarray:
    """M with its nonzero columns (axis=0) or rows (axis=1) scaled to unit 2-norm."""
    norms = np.linalg.norm(M, axis=axis, keepdims=True)
    return M / np.where(norms > 0.0, norms, 1.0)


def _describe(vec: np.ndarray, labels) -> str:
    vec = vec / vec[np.argmax(np.abs(vec))]
    terms = [
        f"{c.real:+.3g}·{lab}" if abs(c.imag) < 1e-12 else f"({c:.3g})·{lab}"
        for c, lab in zip(vec, labels)
        if abs(c) > 1e-8
    ]
    return " ".join(terms)


def _conserved_friction_joints(model: LinearModel) -> list[int]:
    """Joints i for which ℓ = [−k_i e_i, 0, e_i], k = ∂ṡ/∂v (σ1 for Dahl), has ℓA1 = 0 and ℓB2 = 0
    (formulation §4)."""
    n = model.dof
    joints = []
    scale = max(float(np.linalg.norm(model.A1, 2)), 1.0)
    for i in range(n):
        sigma = model.friction_rate_v[i]
        ell = np.zeros(model.nx)  # (e, v, s) and, with integral action, a zero σ block
        ell[i] = -sigma
        ell[2 * n + i] = 1.0
        if np.linalg.norm(ell @ model.A1) <= PBH_TOL * scale * np.linalg.norm(ell) and np.linalg.norm(
            ell @ model.B2
        ) <= PBH_TOL * scale * np.linalg.norm(ell):
            joints.append(i)
    return joints


def _conserved_quantity_lines(model: LinearModel) -> list[str]:
    """The message's lines on a conserved friction quantity (the literal plant, v̄ = 0), and the remedy."""
    joints = _conserved_friction_joints(model)
    if not joints:
        return []
    lines = []
    names = ", ".join(str(i + 1) for i in joints)
    s = model.problem.plant.friction.state_name
    if s == "F":  # Dahl: the paper's words
        generic = "F_i − σ1_i·(q_i − q_d,i) (F - sigma1*(q - q_d))"
        quantities = ", ".join(f"F{i + 1} − σ1_{i + 1}·(q{i + 1} − q_d,{i + 1})" for i in joints)
        kind, ell = "Dahl 'spring'", "[−σ1, 0, I]"
    else:
        generic = f"{s}_i − k_i·(q_i − q_d,i), k = ∂{s}̇/∂q̇"
        quantities = ", ".join(f"{s}{i + 1} − {model.friction_rate_v[i]:g}·(q{i + 1} − q_d,{i + 1})" for i in joints)
        kind, ell = "friction state", "[−k, 0, I]"
    lines.append(
        f"  These are the linearized {kind} of joint(s) {names}: the quantity "
        f"{generic}, here {quantities}, is conserved "
        f"whatever u does (ℓA1 = 0 and ℓB2 = 0 for ℓ = {ell}), and w2 drives it. "
        "The Hamiltonian of (13) keeps eigenvalues on the imaginary axis for every γ "
        "(formulation §4)."
    )
    tiny = [i for i in joints if model.leak[i] > 0.0]
    note = ""
    if tiny:
        note = (
            " The leak given here, Λ = "
            + ", ".join(f"{model.leak[i]:.3g}" for i in tiny)
            + " 1/s, is numerically zero: choose a larger v_bar (γ* grows like 1/v_bar)."
        )
    lines.append(
        "  Remedy: v_bar > 0, the describing-function leak Λ of formulation §5 (Dahl: σ1·v̄·FC⁻¹) "
        "(default v_bar = 0.05 rad/s); v_bar = 0 is the literal paper, which is infeasible." + note
    )
    return lines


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
    # Controllability and detectability do not depend on how inputs and outputs are scaled:
    # test with unit-norm columns of B2 and rows of C2, so that a weight (1/W_n, 1/δ, 1/W_u) does
    # not set the rank tolerance.
    unc = _rank_deficient_modes(model.A1, _unit(model.B2, axis=0), dual=False)
    und = _rank_deficient_modes(model.A1, _unit(model.C2, axis=1), dual=True)
    if not unc and not und:
        return
    lines = [
        "No γ > 0 satisfies C1 and C2 (γ* = ∞): the synthesis model is not "
        + ("stabilizable" if unc else "")
        + (" and not " if unc and und else "")
        + ("detectable" if und else "")
        + "."
    ]
    scale = max(1.0, float(np.linalg.norm(model.A1, 2)))
    for lam, vec in unc:
        lines.append(
            f"  uncontrollable mode at s = {_fmt(lam, scale)}: left null vector of "
            f"[A1 − sI, B2] = {_describe(vec, model.state_labels)}"
        )
    for lam, vec in und:
        lines.append(
            f"  undetectable mode at s = {_fmt(lam, scale)}: right null vector of "
            f"[A1 − sI; C2] = {_describe(vec, model.state_labels)}"
        )
    lines.append(
        f"  (PBH test: σ_min ≤ {PBH_TOL:g}·‖·‖₂ at eigenvalues with Re s ≥ "
        f"−{AXIS_TOL:g}·max(1, ‖A1‖₂); such a mode is not stabilizable/detectable at "
        "working precision.)"
    )
    lines += _conserved_quantity_lines(model) if unc else []
    raise InfeasibleProblemError("\n".join(lines), modes=[lam for lam, _ in unc + und])


def _fmt(lam: complex, scale: float) -> str:
    """An eigenvalue for a message; parts below rounding level (1e-14·scale) print as 0."""
    tiny = 1e-14 * scale
    re = 0.0 if abs(lam.real) <= tiny else lam.real
    if abs(lam.imag) <= tiny:
        return f"{re:.3g}"
    return f"{re:.3g} ± {abs(lam.imag):.3g}j"
