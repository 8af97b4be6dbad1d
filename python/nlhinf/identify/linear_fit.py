"""Weighted linear least squares of τ on stacked columns, with the covariance of the estimate.

The rows are (sample k, joint j), weighted by 1/σ_j (each joint's own noise level, estimated from
a first fit's residual), so a big joint's larger residual does not swamp a wrist's. The
covariance is the Jacobian one, σ² (AᵀWA)⁻¹ with σ² the weighted residual variance: exact for
white noise; for coloured noise (a real arm's unmodelled dynamics) it is optimistic, which the
report says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg


@dataclass(frozen=True)
class LinearFit:
    """x̂ = argmin Σ_kj ((τ_kj − (A x)_kj) / σ_j)², its covariance and the scaled conditioning.

    Attributes
    ----------
    x : ndarray, shape (p,)
    covariance : ndarray, shape (p, p)
    information : ndarray, shape (p, p)
        AᵀWA / s²: the inverse covariance (for later constrained fits).
    condition : float
        Condition number of the weighted A with unit-norm columns.
    """

    x: np.ndarray
    covariance: np.ndarray
    information: np.ndarray
    condition: float

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))


def scaled_condition(A: np.ndarray) -> float:
    """Condition number of A (rows × columns) after scaling its columns to unit norm (∞ for a zero column)."""
    norms = np.linalg.norm(A, axis=0)
    if np.any(norms == 0.0):
        return float("inf")
    As = A / norms
    eig = linalg.eigvalsh(As.T @ As)  # p × p: cheap for a long log
    return float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")


def solve(A: np.ndarray, tau: np.ndarray, sigma: np.ndarray) -> LinearFit:
    """Fit ``A`` of shape (N, n, p) to ``tau`` (N, n) with joint noise levels ``sigma`` (n,).

    By the normal equations of the column-scaled problem (p × p: the log's N·n rows enter once,
    in one matrix product); the pipeline refuses a scaled condition number above 1e4
    (MAX_CONDITION), so squaring it (1e8) leaves about 8 significant digits in float64."""
    N, n, p = A.shape
    w = 1.0 / sigma
    Aw = (A * w[None, :, None]).reshape(N * n, p)
    yw = (tau * w[None, :]).reshape(N * n)
    norms = np.linalg.norm(Aw, axis=0)
    norms[norms == 0.0] = 1.0
    As = Aw / norms
    G = As.T @ As
    eig = linalg.eigvalsh(G)
    condition = float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")
    G_inv = linalg.pinvh(G)
    xs = G_inv @ (As.T @ yw)
    x = xs / norms
    dof = max(N * n - p, 1)
    s2 = float(np.sum((yw - Aw @ x) ** 2) / dof)
    covariance = s2 * G_inv / np.outer(norms, norms)
    information = G * np.outer(norms, norms) / s2
    return LinearFit(x, covariance, information, condition)
