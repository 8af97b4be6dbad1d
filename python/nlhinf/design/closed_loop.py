"""The linearization of the regulator as implemented, and its closed loop with the linear plant.

The synthesis (13)–(14) designs a controller for the standard-form model of
:mod:`nlhinf.design.linearization`, which with integral action *estimates* σ from the fictitious
measurement σ + δ w3. The regulator (``HinfRegulator``) instead integrates the measured error
exactly and uses that σ (the δ → 0 limit): its σ-innovation is zero and only the y-columns of
the observer gain remain. Its linearization at ξ = 0 (unsaturated, no friction compensation) is

    ξ̇_p = A ξ_p + B2 ũ + γ⁻² [B1 B1ᵀ P ξ]_p + L (y − q_d − ê),   L = Z[:3n, :n] W_n⁻²
    σ̇   = y − q_d                                               (integral action only)
    u   = W_u⁻¹ ũ,   ũ = −B2ᵀ P ξ,                               ξ = (ξ_p, σ), ξ_p = (ê, v̂, ŝ)

(B1, B2 the standard-form matrices). Without integral action this is exactly the synthesis
controller. The closed loop with the linear plant ẋ = A x + B1 w + B2 ũ, y − q_d = e + W_n w0
maps the unit disturbances w = (w0, w1, w2) to z = [W_u u; W_e e; (W_v v); (W_i σ)], where the
σ of z is the regulator's integral (it integrates the measured error, noise included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class LinearRegulator:
    """The regulator linearized at ξ = 0: ξ̇ = A ξ + B (y − q_d), u = C ξ (physical units).

    Attributes
    ----------
    A : (nξ, nξ), B : (nξ, n), C : (n, nξ)
    state_labels : tuple of str
        ``xi_e1`` …, as the regulator's ``state_labels``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    state_labels: tuple


@dataclass(frozen=True, eq=False)
class ImplementedLoop:
    """ẋ = A x + B w, z = C x of the plant (x) with the implemented regulator (ξ), w = (w0, w1, w2)
    of unit size, z of the design. ``state_labels``, ``input_labels`` and ``output_labels`` name
    the signals."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    state_labels: tuple
    input_labels: tuple
    output_labels: tuple


class _Matrices:
    """What linear_regulator needs of a design, for a design still being verified."""

    def __init__(self, model, P, Z, gamma):
        self.model, self.P, self.Z, self.gamma = model, P, Z, gamma


def implemented_matrix(model, P, Z, gamma) -> np.ndarray:
    """The closed-loop matrix of :func:`implemented_closed_loop` on the synthesis model."""
    return implemented_closed_loop(_Matrices(model, P, Z, gamma)).A


def linear_regulator(design, literal: bool = False) -> LinearRegulator:
    """The implemented regulator linearized at ξ = 0 (see the module docstring).

    Parameters
    ----------
    design : Design
    literal : bool
        The observer's drift from the leak-free A1 (the regulator carries the true nonlinear
        friction model, formulation §7) instead of the synthesis model's A1 (with the leak).
    """
    m = design.model
    n, n3 = m.dof, 3 * m.dof
    nxi = m.nx
    A = np.array(m.A1_literal if literal else m.A1)[:n3, :n3]
    P, Z, g = design.P, design.Z, design.gamma
    B1, B2 = np.array(m.B1), np.array(m.B2)
    wt = m.weights
    K = -B2.T @ P  # ũ = K ξ
    L = Z[:n3, :n] / wt.noise[None, :] ** 2  # on y − q_d − ê
    Ak = np.zeros((nxi, nxi))
    Ak[:n3, :n3] = A
    Ak[:n3] += (B2 @ K)[:n3] + ((B1 @ B1.T @ P) / g**2)[:n3]
    Ak[:n3, :n] -= L
    Bk = np.zeros((nxi, n))
    Bk[:n3] = L
    if m.integral:
        Bk[n3:] = np.eye(n)
    Ck = K / wt.u[:, None]
    labels = tuple("xi_" + s for s in m.state_labels[:n3]) + tuple(
        f"xi_sigma{i}" for i in range(1, n + 1) if m.integral
    )
    return LinearRegulator(Ak, Bk, Ck, labels)


def implemented_closed_loop(design, literal: bool = False) -> ImplementedLoop:
    """The linear plant in feedback with :func:`linear_regulator`, from w = (w0, w1, w2) to z.

    Parameters
    ----------
    design : Design
    literal : bool
        Plant and observer drift from the leak-free A1 (the true linearization; it keeps the n
        eigenvalues at 0 of the conserved friction quantity, formulation §4) instead of the
        synthesis model.
    """
    m = design.model
    n, n3 = m.dof, 3 * m.dof
    wt = m.weights
    reg = linear_regulator(design, literal)
    nxi = reg.A.shape[0]
    A = np.array(m.A1_literal if literal else m.A1)[:n3, :n3]
    Bw = np.array(m.B1_literal if literal else m.B1)[:n3, :n3]  # unit (w0, w1, w2); w0 columns 0
    B2u = np.array(m.B2)[:n3] * wt.u[None, :]  # physical u
    Ce = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
    Dy = np.hstack([np.diag(wt.noise), np.zeros((n, 2 * n))])  # y − q_d = e + W_n w0
    Acl = np.block([[A, B2u @ reg.C], [reg.B @ Ce, reg.A]])
    Bcl = np.vstack([Bw, reg.B @ Dy])
    # z = C1 [x_p; σ] + D12 ũ with ũ = W_u u = W_u C_reg ξ
    C1 = np.array(m.C1)
    Ccl = np.zeros((C1.shape[0], n3 + nxi))
    Ccl[:, :n3] = C1[:, :n3]
    if m.integral:
        Ccl[:, n3 + n3 :] += C1[:, n3:]
    Ccl[:, n3:] += np.array(m.D12) @ (wt.u[:, None] * reg.C)
    states = tuple(m.state_labels[:n3]) + reg.state_labels
    return ImplementedLoop(Acl, Bcl, Ccl, states, tuple(m.disturbance_labels[:n3]), tuple(m.output_labels))
