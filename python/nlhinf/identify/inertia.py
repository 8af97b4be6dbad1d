"""Physically consistent inertial parameters of a URDF arm from its identified base parameters.

The log fixes only the base parameters β = B θ (:mod:`.rigid_body`), estimated by least
squares with covariance C (:mod:`.linear_fit`). The full parameters θ (10 per body) are

    min_φ  (B θ(φ) − β̂)ᵀ C⁻¹ (B θ(φ) − β̂)  +  Σ_i ((θ_i(φ) − θ0_i) / s_i)²,

a penalized fit toward the URDF's θ0 (s_i: 10 × the body's mass for m, 10 × mass × 0.1 m for
the first moments, 10 × mass × (0.1 m)² for the inertias: weak, it decides what the data leave
free and barely pulls where consistency binds), over a parametrization in which every body is
physically consistent: the log-Cholesky parametrization of the pseudo-inertia (Rucker &
Wensing, "Smooth parameterization of rigid-body inertia", 2022), J = U Uᵀ with U upper
triangular with a positive (exponential) diagonal,

    J = [[Σ, m c], [m cᵀ, m]],   Σ = ½ tr(Ī) 𝟙 − Ī   (Ī: the inertia at the joint frame),

so J ≻ 0: a positive mass and a rotational inertia that a real density can have (positive,
triangle inequality). It starts from the least change of θ0 that has exactly β̂; when every
body of that is physical it is the answer (data term 0). Otherwise the fit runs from the
URDF's bodies and gives the nearest consistent parameters in C⁻¹'s metric;
:func:`consistent_parameters` reports how far each base parameter moved, in its standard
deviations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

#: Characteristic length [m] of the prior's scales for first moments and inertias.
LENGTH = 0.1
#: The prior's standard deviation in units of those scales: weak (10 × the body's own size), so
#: that it decides only what the data leave free and barely pulls where consistency binds.
PRIOR_SPREAD = 10.0
#: Evaluations of the constrained fit (each costs ~1 ms; 60 parameters converge well before).
MAX_NFEV = 400
#: Bound on the log-diagonal of a body's Cholesky factor (√kg, √(kg m²) in SI: e^{±25} is far
#: beyond any arm's body, and keeps a wild Levenberg–Marquardt trial step finite).
LOG_BOUND = 25.0
_TRIU = np.triu_indices(4, 1)


def pseudo_inertia(theta10: np.ndarray) -> np.ndarray:
    """J of 10 parameters in Pinocchio's order (m, mc, Ixx, Ixy, Iyy, Ixz, Iyz, Izz at the frame)."""
    m, h = theta10[0], theta10[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = theta10[4:]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def parameters_of(J: np.ndarray) -> np.ndarray:
    """The 10 parameters of a pseudo-inertia J (the inverse of :func:`pseudo_inertia`)."""
    sigma = J[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array(
        [J[3, 3], *J[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2]]
    )


def _theta_batch(phi: np.ndarray) -> np.ndarray:
    """θ of log-Cholesky parameters φ of shape (..., 10 n), every leading index at once."""
    lead = phi.shape[:-1]
    body = phi.reshape(lead + (-1, 10))
    U = np.zeros(body.shape[:-1] + (4, 4))
    U[..., np.arange(4), np.arange(4)] = np.exp(np.clip(body[..., :4], -LOG_BOUND, LOG_BOUND))
    U[..., _TRIU[0], _TRIU[1]] = body[..., 4:]
    J = U @ np.swapaxes(U, -1, -2)
    sigma = J[..., :3, :3]
    tr = np.trace(sigma, axis1=-2, axis2=-1)
    inertia = tr[..., None, None] * np.eye(3) - sigma
    theta = np.stack(
        [
            J[..., 3, 3],
            J[..., 0, 3],
            J[..., 1, 3],
            J[..., 2, 3],
            inertia[..., 0, 0],
            inertia[..., 0, 1],
            inertia[..., 1, 1],
            inertia[..., 0, 2],
            inertia[..., 1, 2],
            inertia[..., 2, 2],
        ],
        axis=-1,
    )
    return theta.reshape(lead + (-1,))


def _theta_of(phi: np.ndarray) -> np.ndarray:
    return _theta_batch(phi)


def _phi_of(theta: np.ndarray) -> np.ndarray:
    out = []
    flip = np.eye(4)[::-1]
    for body in theta.reshape(-1, 10):
        J = pseudo_inertia(body)
        # a URDF body at the boundary (a point mass, a rod): nudged inside by 1e-6 of its size
        J = J + 1e-6 * max(np.trace(J), 1e-9) * np.eye(4)
        w, V = np.linalg.eigh(J)
        J = (V * np.maximum(w, 1e-12 * max(w.max(), 1e-12))) @ V.T
        U = flip @ np.linalg.cholesky(flip @ J @ flip) @ flip  # upper triangular, J = U Uᵀ
        out.append(np.concatenate([np.log(np.diag(U)), U[_TRIU]]))
    return np.concatenate(out)


@dataclass(frozen=True)
class ConsistentInertia:
    """The physically consistent fit.

    Attributes
    ----------
    theta : ndarray, shape (10 n,)
        Full parameters, every body physically consistent.
    beta : ndarray, shape (r,)
        Their base parameters B θ.
    deviation : ndarray, shape (r,)
        (B θ − β̂) / σ(β̂): how far consistency moved each base parameter, in its standard deviations.
    method : str
        ``"least change"`` (that of β̂ was physical) or ``"log-Cholesky fit"``.
    """

    theta: np.ndarray
    beta: np.ndarray
    deviation: np.ndarray
    method: str


def _physical(theta10: np.ndarray) -> bool:
    """A body's pseudo-inertia is positive definite (mass > 0, inertia at the centre of mass
    positive and within the triangle inequality)."""
    return bool(np.linalg.eigvalsh(pseudo_inertia(theta10))[0] > 0)


def _prior_scale(theta0: np.ndarray) -> np.ndarray:
    out = []
    for body in theta0.reshape(-1, 10):
        m = max(abs(body[0]), 1e-3)
        out.append(PRIOR_SPREAD * np.r_[m, np.full(3, m * LENGTH), np.full(6, m * LENGTH**2)])
    return np.concatenate(out)


def consistent_parameters(
    B: np.ndarray, beta_hat: np.ndarray, covariance: np.ndarray, theta0: np.ndarray
) -> ConsistentInertia:
    """The penalized, physically consistent fit of the module docstring.

    Parameters
    ----------
    B : ndarray, shape (r, 10 n)
        β = B θ.
    beta_hat : ndarray, shape (r,)
        Unconstrained estimate of β.
    covariance : ndarray, shape (r, r)
        Its covariance (the other parameters of the fit, offsets and friction, estimated with it).
    theta0 : ndarray, shape (10 n,)
        The URDF's parameters (the prior).
    """
    # the data term's root, from the correlation matrix (the covariance's entries span many
    # orders of magnitude: kg against kg m²): rootᵀ root = covariance⁻¹
    std = np.sqrt(np.clip(np.diag(covariance), 1e-300, None))
    w, V = np.linalg.eigh(covariance / np.outer(std, std))
    root = (V / np.sqrt(np.clip(w, 1e-15 * w.max(), None))).T / std[None, :]
    scale = _prior_scale(theta0)

    linear = np.vstack([root @ B, np.diag(1.0 / scale)])  # the residual is linear in θ

    def residual(phi):
        theta = _theta_of(phi)
        return np.concatenate([root @ (B @ theta - beta_hat), (theta - theta0) / scale])

    def jacobian(phi):
        # dθ/dφ by central differences, every parameter's pair in one batched evaluation
        step = 1e-6
        E = step * np.eye(phi.size)
        D = (_theta_batch(phi + E) - _theta_batch(phi - E)).T / (2 * step)
        return linear @ D

    # the start: the least change of θ0 with exactly β̂ (in the prior's metric); when every body
    # of it is physical, it is the answer (data term 0, penalty minimal on the null space of B)
    BD = B * scale[None, :]
    theta = theta0 + scale * (np.linalg.pinv(BD) @ (beta_hat - B @ theta0))
    method = "least change"
    if not all(_physical(body) for body in theta.reshape(-1, 10)):
        method = "log-Cholesky fit"
        # else from the URDF's bodies (physical), within the parametrization that keeps them so
        sol = optimize.least_squares(
            residual, _phi_of(theta0), jac=jacobian, method="lm", x_scale="jac", max_nfev=MAX_NFEV
        )
        theta = _theta_of(sol.x)
    beta = B @ theta
    return ConsistentInertia(theta, beta, (beta - beta_hat) / std, method)
