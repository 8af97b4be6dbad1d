"""Friction parameters from the residual torque r = τ − τ_rb − offset, one joint at a time.

- Static models are fitted to r as functions of the filtered velocity: Coulomb + viscous is
  linear (it is fitted with the rigid body, :mod:`.pipeline`); the sigmoid by nonlinear least
  squares started from the Coulomb level (φ1 = 2 FC, φ3 = 0).
- Dynamic models (Dahl, LuGre) by **simulation error**: the friction state is simulated along
  the measured (filtered) velocity by :mod:`.dynamic_friction` and the parameters minimize
  Σ (r − F_sim)²; the bristle parameters (σ0, σ1 of LuGre, σ1 of Dahl) are set by how F
  switches at each velocity reversal (stick and breakaway). LuGre is started from its steady
  state fitted to the sliding samples and a grid over σ0.

Every joint is an independent problem; all joints and all finite-difference perturbations are
evaluated in one pass over time (parameters with trailing axes, see :mod:`.dynamic_friction`).
Positive parameters are fitted as logarithms (bounded), so they stay positive; their intervals
are exp(log p ± 1.96 σ), the Jacobian-based 95 % interval in log space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..models.static_friction import lugre_steady_state, sigmoid
from .dynamic_friction import dahl_torque, lugre_torque

Z95 = 1.959963984540054
#: Finite-difference step in the fitted coordinates (log p for a positive p).
FD_STEP = 1e-5


@dataclass(frozen=True)
class FrictionFit:
    """Fitted friction parameters per joint with 95 % intervals.

    Attributes
    ----------
    model : str
        ``sigmoid``, ``dahl`` or ``lugre``.
    names : tuple of str
        Parameter names (the nlhinf model's keyword names where there is one).
    values, low, high : ndarray, shape (n, P)
    """

    model: str
    names: tuple
    values: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def torque(self, v, h, values=None):
        """The friction torque along velocity samples v (N, n) at steps h (a number or N − 1)."""
        return _EVALUATE[self.model](v, h, self.values if values is None else values)

    def nonviscous(self, v, h):
        """The torque without its viscous term: the part a common amplitude κ scales exactly."""
        values = self.values.copy()
        values[:, VISCOUS[self.model]] = 0.0
        return self.torque(v, h, values)

    def rescaled(self, kappa, viscous, viscous_half) -> FrictionFit:
        """This fit with its non-viscous torque scaled by κ (per joint) and the viscous
        coefficient set: the model's amplitude parameters times κ scale that torque exactly
        (LuGre: σ0, σ1, FC, FS leave z unchanged; Dahl: σ1, FC; the sigmoid: φ1)."""
        values, low, high = self.values.copy(), self.low.copy(), self.high.copy()
        for p in SCALED[self.model]:
            values[:, p] *= kappa
            low[:, p] *= kappa
            high[:, p] *= kappa
        k = VISCOUS[self.model]
        values[:, k], low[:, k], high[:, k] = viscous, viscous - viscous_half, viscous + viscous_half
        return FrictionFit(self.model, self.names, values, low, high)


@dataclass(frozen=True)
class _Coordinates:
    """Which of a model's parameters are fitted as logarithms, and their bounds in fitted coordinates."""

    log: tuple
    lower: tuple
    upper: tuple

    def natural(self, u):
        u = np.asarray(u, dtype=float)
        out = u.copy()
        for p, is_log in enumerate(self.log):
            if is_log:
                out[:, p] = np.exp(u[:, p])
        return out

    def fitted(self, x):
        x = np.asarray(x, dtype=float)
        out = x.copy()
        for p, is_log in enumerate(self.log):
            if is_log:
                out[:, p] = np.log(x[:, p])
        return np.clip(out, np.array(self.lower) + 1e-9, np.array(self.upper) - 1e-9)


#: Levenberg–Marquardt iterations of the friction fits (each: one pass for the Jacobian, one for
#: the step), and the relative gain in cost below which a joint's fit is done.
ITERATIONS = 40
RTOL = 1e-8


def _fit(model_torque, coords: _Coordinates, x0: np.ndarray, r: np.ndarray):
    """Minimize Σ_k (r_kj − F_kj(x_j) − c_j)² for every joint j at once by Levenberg–Marquardt,
    each joint with its own damping (the joints are independent problems); steps are clipped to
    the bounds of the fitted coordinates. The constant c_j (the residual of the torque offset)
    is fitted with x_j, so a parameter that trades against the offset (the sigmoid's φ3) can move
    and its interval says so.

    ``model_torque(X)`` takes natural parameters of shape (n, P, K) and returns F (N, n, K)."""
    n, P = x0.shape
    N = r.shape[0]
    lower, upper = np.array(coords.lower), np.array(coords.upper)

    def forward(u):
        return model_torque(coords.natural(u)[:, :, None])[:, :, 0]

    def derivative(u, F0):  # (N, n, P + 1): the parameters', then the constant's (1)
        U = np.repeat(u[:, :, None], P, axis=2)
        U[:, np.arange(P), np.arange(P)] += FD_STEP
        X = np.stack([coords.natural(U[:, :, k]) for k in range(P)], axis=2)
        dF = (model_torque(X) - F0[:, :, None]) / FD_STEP
        return np.concatenate([dF, np.ones((N, n, 1))], axis=2)

    u = coords.fitted(x0)
    c = np.zeros(n)
    F = forward(u)
    cost = np.sum((r - F - c) ** 2, axis=0)
    damping = np.full(n, 1e-3)
    converged = np.zeros(n, dtype=bool)
    eye = np.eye(P + 1)
    for _ in range(ITERATIONS):
        dF = derivative(u, F)
        JtJ = np.einsum("knp,knq->npq", dF, dF)
        g = np.einsum("knp,kn->np", dF, r - F - c)
        diag = np.einsum("npp->np", JtJ) + 1e-300
        A = JtJ + damping[:, None, None] * np.einsum("np,pq->npq", diag, eye)
        step = np.linalg.solve(A, g[:, :, None])[:, :, 0]
        trial = np.clip(u + step[:, :P], lower + 1e-9, upper - 1e-9)
        c_trial = c + step[:, P]
        F_trial = forward(trial)
        cost_trial = np.sum((r - F_trial - c_trial) ** 2, axis=0)
        better = cost_trial < cost
        u = np.where(better[:, None], trial, u)
        c = np.where(better, c_trial, c)
        F = np.where(better[None, :], F_trial, F)
        improvement = np.where(better, (cost - cost_trial) / np.maximum(cost, 1e-300), 0.0)
        cost = np.where(better, cost_trial, cost)
        damping = np.where(better, np.maximum(damping / 3.0, 1e-9), damping * 4.0)
        # a joint is done when an accepted step gains < 1e-8 of its cost, or no step is accepted
        converged |= (better & (improvement < RTOL)) | (damping > 1e6)
        if np.all(converged):
            break
    dF = derivative(u, F)
    std = np.zeros((n, P))
    for j in range(n):
        Jj = dF[:, j, :]
        s2 = float(cost[j] / max(N - P - 1, 1))
        cov = s2 * np.linalg.pinv(Jj.T @ Jj)
        std[j] = np.sqrt(np.clip(np.diag(cov)[:P], 0.0, None))
    values = coords.natural(u)
    low, high = values.copy(), values.copy()
    for p, is_log in enumerate(coords.log):
        if is_log:
            low[:, p] = np.exp(np.maximum(u[:, p] - Z95 * std[:, p], -700.0))
            high[:, p] = np.exp(np.minimum(u[:, p] + Z95 * std[:, p], 700.0))
        else:
            low[:, p], high[:, p] = u[:, p] - Z95 * std[:, p], u[:, p] + Z95 * std[:, p]
    return values, low, high


# ------------------------------------------------------------------------------- the models

SIGMOID_NAMES = ("phi1", "phi2", "phi3", "fv")
DAHL_NAMES = ("fv", "sigma1", "fc")
LUGRE_NAMES = ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")
#: Index of each model's viscous coefficient, and of the parameters a torque amplitude scales.
VISCOUS = {"sigmoid": 3, "dahl": 0, "lugre": 2}
SCALED = {"sigmoid": (0,), "dahl": (1, 2), "lugre": (0, 1, 3, 4)}
_EVALUATE = {
    "sigmoid": lambda v, h, p: sigmoid(v, p[:, 0], p[:, 1], p[:, 2], p[:, 3]),
    "dahl": lambda v, h, p: dahl_torque(v, h, p[:, 0], p[:, 1], p[:, 2]),
    "lugre": lambda v, h, p: lugre_torque(v, h, p[:, 0], p[:, 1], p[:, 2], p[:, 3], p[:, 4], p[:, 5]),
}


def fit_sigmoid(v: np.ndarray, h, r: np.ndarray, fc0: np.ndarray, fv0: np.ndarray, start=None) -> FrictionFit:
    """The sigmoid τ_f = φ1/(1+e^{−φ2(q̇+φ3)}) − φ1/(1+e^{−φ2 φ3}) + fv q̇ on residual r (N, n),
    from ``start`` (values (n, 4)) or from the Coulomb level (φ1 = 2 FC, φ2 = 100 s/rad, φ3 = 0)."""
    coords = _Coordinates(
        log=(True, True, False, False),
        lower=(np.log(1e-4), np.log(1e-1), -1.0, -1e3),
        upper=(np.log(1e4), np.log(1e5), 1.0, 1e3),
    )

    def torque_p(X):
        return sigmoid(v[:, :, None], X[None, :, 0], X[None, :, 1], X[None, :, 2], X[None, :, 3])

    if start is None:
        start = np.column_stack([2 * np.maximum(np.abs(fc0), 1e-3), np.full(fc0.size, 100.0), np.zeros(fc0.size), fv0])
    values, low, high = _fit(torque_p, coords, start, r)
    return FrictionFit("sigmoid", SIGMOID_NAMES, values, low, high)


def fit_dahl(v: np.ndarray, h, r: np.ndarray, fc0: np.ndarray, fv0: np.ndarray, start=None) -> FrictionFit:
    """Viscous + Dahl (fv, σ1, FC) by simulation error along velocity v (N, n) at steps h (a
    number or N − 1 steps), from ``start`` or from the Coulomb-viscous fit and a grid over σ1."""
    coords = _Coordinates(
        log=(False, True, True), lower=(-1e3, np.log(1e-2), np.log(1e-4)), upper=(1e3, np.log(1e8), np.log(1e4))
    )

    def torque_p(X):
        return dahl_torque(v, h, X[:, 0], X[:, 1], X[:, 2])

    if start is None:
        fc0 = np.maximum(np.abs(fc0), 1e-3)
        grid = np.logspace(1, 6, 11)  # σ1 [N m/rad]: the best by simulation error starts the fit
        n = fc0.size
        F = dahl_torque(
            v, h, np.repeat(fv0[:, None], grid.size, 1), np.tile(grid, (n, 1)), np.repeat(fc0[:, None], grid.size, 1)
        )
        best = grid[np.argmin(np.sum((r[:, :, None] - F) ** 2, axis=0), axis=1)]
        start = np.column_stack([fv0, best, fc0])
    values, low, high = _fit(torque_p, coords, start, r)
    return FrictionFit("dahl", DAHL_NAMES, values, low, high)


def _lugre_start(v, h, r, fc0, fv0):
    """A LuGre start: its steady state fitted to the sliding samples (|q̇| above 5 % of its
    rms): FC, FS, vs, σ2; then σ0 from a grid by simulation error (σ1 = 2 √σ0)."""
    n = fc0.size
    fc0 = np.maximum(np.abs(fc0), 1e-3)
    sliding = np.abs(v) > 0.05 * np.sqrt(np.mean(v**2, axis=0))
    rows = []
    for j in range(n):
        vj, rj = v[sliding[:, j], j], r[sliding[:, j], j]

        def res(u, vj=vj, rj=rj):
            fc, dfs, vs, s2 = np.exp(u[0]), np.exp(u[1]), np.exp(u[2]), u[3]
            return rj - lugre_steady_state(vj, fc, fc + dfs, vs, s2)

        u0 = np.array([np.log(fc0[j]), np.log(0.2 * fc0[j]), np.log(0.02), fv0[j]])
        bounds = ([np.log(1e-4), np.log(1e-6), np.log(1e-3), -1e3], [np.log(1e4), np.log(1e4), np.log(10.0), 1e3])
        rows.append(optimize.least_squares(res, u0, bounds=bounds, method="dogbox").x)
    steady = np.array(rows)
    fc, dfs, vs, s2 = np.exp(steady[:, 0]), np.exp(steady[:, 1]), np.exp(steady[:, 2]), steady[:, 3]
    grid = np.logspace(2, 7, 11)
    k = grid.size

    def cols(a):
        return np.repeat(np.asarray(a, dtype=float)[:, None], k, 1)

    F = lugre_torque(
        v, h, np.tile(grid, (n, 1)), np.tile(2 * np.sqrt(grid), (n, 1)), cols(s2), cols(fc), cols(fc + dfs), cols(vs)
    )
    sigma0 = grid[np.argmin(np.sum((r[:, :, None] - F) ** 2, axis=0), axis=1)]
    return np.column_stack([sigma0, 2 * np.sqrt(sigma0), s2, fc, fc + dfs, vs])


def fit_lugre(v: np.ndarray, h, r: np.ndarray, fc0: np.ndarray, fv0: np.ndarray, start=None) -> FrictionFit:
    """LuGre (σ0, σ1, σ2, FC, FS, vs) by simulation error along velocity v (N, n) at steps h (a
    number or N − 1 steps), from ``start`` (values (n, 6)) or from :func:`_lugre_start`.

    Fitted coordinates: log σ0, log σ1, σ2, log FC, log ((FS − FC)/FC) ≤ log 3, log vs ≥ log 1e-3
    (so FC ≤ FS ≤ 4 FC; a Stribeck bump narrower than 1 mrad/s is not seen at 1e-4 rad encoder
    noise and would trade FS against vs without bound)."""
    if start is None:
        start = _lugre_start(v, h, r, fc0, fv0)
    coords = _Coordinates(
        log=(True, True, False, True, True, True),
        lower=(np.log(1e1), np.log(1e-3), -1e3, np.log(1e-4), np.log(1e-4), np.log(1e-3)),
        upper=(np.log(1e8), np.log(1e6), 1e3, np.log(1e4), np.log(3.0), np.log(10.0)),
    )

    def torque_p(X):
        return lugre_torque(v, h, X[:, 0], X[:, 1], X[:, 2], X[:, 3], X[:, 3] * (1.0 + X[:, 4]), X[:, 5])

    x0 = start.copy()
    x0[:, 4] = np.clip(start[:, 4] / start[:, 3] - 1.0, 2e-4, 2.9)
    x0[:, 5] = np.clip(start[:, 5], 1.1e-3, 9.0)
    values, low, high = _fit(torque_p, coords, x0, r)
    # report FS itself: FS = FC (1 + ratio); its interval: FC's value times that of 1 + ratio
    out = values.copy()
    out[:, 4] = values[:, 3] * (1.0 + values[:, 4])
    low[:, 4], high[:, 4] = values[:, 3] * (1.0 + low[:, 4]), values[:, 3] * (1.0 + high[:, 4])
    return FrictionFit("lugre", LUGRE_NAMES, out, low, high)


FITS = {"sigmoid": fit_sigmoid, "dahl": fit_dahl, "lugre": fit_lugre}
