"""Plain-numpy oracle of the weighted H∞ regulator with integral action, friction compensation and
torque limits (formulation §10; the regulator of cpp/include/nlhinf/control/hinf_regulator.hpp).

Written from the equations, not from the C++ code: g1 and g2 are built as matrices, the observer's
drift is the nominal plant driven by the applied torque, M⁻¹ is applied with numpy.linalg.solve.
The arm, the Dahl friction, the plant and RK4 are the paper oracle's (``reference.py``). Nothing
here imports nlhinf. Dahl friction only (the paper's arm); n = 2 joints.

The regulator (ξ = (ê, v̂, F̂) or (ê, v̂, F̂, σ)):

    s    = P ξ
    u    = −W_u⁻² g2(ξ)ᵀ s                                   g2 = [0; M⁻¹; 0; 0]
    τ_c  = G(q_d) + u  (+ F(v̂, F̂) with friction compensation)
    τ_a  = clip(τ_c, −τ_max, τ_max)
    ξ̇_p  = f(ξ_p, τ_a) + γ⁻² [g̃1 g̃1ᵀ s]_p + Z[:3n, :n] W_n⁻² (y − q_d − ê)
                                                              g̃1 = g1 diag(W_n, W_d, W_f)
    σ̇_j  = y_j − q_d,j, or 0 when σ_j is frozen: some joint i has τ_c,i ≠ τ_a,i and
           (τ_c,i − τ_a,i)·(∂u_i/∂σ_j)·(y_j − q_d,j) > 0, ∂u/∂σ = −W_u⁻² M⁻¹ P[v, σ]

f(ξ_p, τ) is the nominal plant's rhs (deviation coordinates) at the absolute torque τ, w = 0.
"""

from __future__ import annotations

import numpy as np

from . import reference as ref

N = ref.N_JOINTS


def _weights(weights) -> dict:
    """The input-side weights as arrays: u, noise, torque, friction (default 1)."""
    out = {}
    for key in ("u", "noise", "torque", "friction"):
        value = 1.0 if weights is None else weights.get(key, 1.0)
        out[key] = np.broadcast_to(np.asarray(value, dtype=float), (N,)).copy()
    return out


def g1_matrix(nominal, q_d, e_hat, integral: bool) -> np.ndarray:
    """g1(ξ) for w = (w0, w1, w2[, w3]): [[0,0,0],[0,M⁻¹,0],[0,0,I]] (+ a zero σ row and w3 columns)."""
    n = N
    Minv = np.linalg.solve(ref.mass_matrix(nominal.arm, np.asarray(q_d) + e_hat), np.eye(n))
    rows, cols = (4 * n, 4 * n) if integral else (3 * n, 3 * n)
    g1 = np.zeros((rows, cols))
    g1[n : 2 * n, n : 2 * n] = Minv
    g1[2 * n : 3 * n, 2 * n : 3 * n] = np.eye(n)
    return g1


def g2_matrix(nominal, q_d, e_hat, integral: bool) -> np.ndarray:
    """g2(ξ) = [0; M⁻¹; 0] (+ a zero σ row)."""
    n = N
    rows = 4 * n if integral else 3 * n
    g2 = np.zeros((rows, n))
    g2[n : 2 * n] = np.linalg.solve(ref.mass_matrix(nominal.arm, np.asarray(q_d) + e_hat), np.eye(n))
    return g2


def regulator_rhs(
    nominal, q_d, P, Z, gamma, xi, y, *, weights=None, torque_limit=None, friction_compensation=False, anti_windup=True
):
    """(ξ̇, τ_a) of the regulator at ξ for the measured absolute position y (module docstring)."""
    n = N
    q_d = np.asarray(q_d, dtype=float)
    P = np.asarray(P, dtype=float)
    Z = np.asarray(Z, dtype=float)
    xi = np.asarray(xi, dtype=float)
    y = np.asarray(y, dtype=float)
    integral = xi.size == 4 * n
    w = _weights(weights)
    limit = np.full(n, np.inf) if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (n,))
    e_hat, v_hat, F_hat = xi[:n], xi[n : 2 * n], xi[2 * n : 3 * n]

    s = P @ xi
    g2 = g2_matrix(nominal, q_d, e_hat, integral)
    u = -(g2.T @ s) / w["u"] ** 2  # (34), weighted
    tau_c = ref.gravity(nominal.arm, q_d) + u
    if friction_compensation:
        tau_c = tau_c + ref.friction_torque(nominal.friction, v_hat, F_hat)
    tau_a = np.clip(tau_c, -limit, limit)

    g1w = g1_matrix(nominal, q_d, e_hat, integral) @ np.diag(
        np.concatenate([w["noise"], w["torque"], w["friction"]] + ([np.ones(n)] if integral else []))
    )
    worst = (g1w @ g1w.T @ s) / gamma**2  # γ⁻² g̃1 g̃1ᵀ P ξ
    drift = ref.plant_rhs(nominal, q_d, xi[: 3 * n], tau_a, np.zeros(3 * n))  # f(ξ) + g2 (τ_a − G(q_d))
    gain = Z[: 3 * n, :n] / w["noise"][None, :] ** 2
    xi_dot_p = drift + worst[: 3 * n] + gain @ (y - q_d - e_hat)
    if not integral:
        return xi_dot_p, tau_a
    err = y - q_d
    sigma_dot = err.copy()
    excess = tau_c - tau_a
    if anti_windup and np.any(excess != 0.0):
        M = ref.mass_matrix(nominal.arm, q_d + e_hat)
        du_dsigma = -np.linalg.solve(M, P[n : 2 * n, 3 * n : 4 * n]) / w["u"][:, None] ** 2
        for j in range(n):
            if any(excess[i] != 0.0 and excess[i] * du_dsigma[i, j] * err[j] > 0.0 for i in range(n)):
                sigma_dot[j] = 0.0
    return np.concatenate([xi_dot_p, sigma_dot]), tau_a


def regulator_step(nominal, q_d, P, Z, gamma, xi, y, dt, **options):
    """(τ_a(ξ_k), ξ_{k+1}): the torque at ξ_k, then one RK4 step of ξ with y held."""
    _, tau = regulator_rhs(nominal, q_d, P, Z, gamma, xi, y, **options)
    xi_next = ref.rk4_step(lambda s: regulator_rhs(nominal, q_d, P, Z, gamma, s, y, **options)[0], xi, dt)
    return tau, xi_next


def simulate(
    plant,
    nominal,
    q_d,
    P,
    Z,
    gamma,
    x0,
    dt,
    steps,
    *,
    xi0=None,
    initial_estimate="zero",
    plant_limit=None,
    disturbance=None,
    **options,
) -> dict:
    """Sampled-data loop as the C++ simulator runs it (control every plant step): at t_k,
    y = q_d + e + w0; τ_k = τ_a(ξ_k) and ξ advances; the plant applies τ_k clipped to
    ``plant_limit`` for one RK4 step with w held. Returns t, x, xi (state that made τ_k), tau."""
    n = N
    q_d = np.asarray(q_d, dtype=float)
    x = np.asarray(x0, dtype=float).copy()
    nxi = np.asarray(P).shape[0]
    dist = (
        np.zeros((steps, 3 * n))
        if disturbance is None
        else np.broadcast_to(np.asarray(disturbance, float), (steps, 3 * n))
    )
    lim = np.full(n, np.inf) if plant_limit is None else np.broadcast_to(np.asarray(plant_limit, float), (n,))
    out = dict(
        t=np.arange(steps + 1) * dt,
        x=np.zeros((steps + 1, 3 * n)),
        xi=np.zeros((steps + 1, nxi)),
        tau=np.zeros((steps + 1, n)),
    )
    xi = None if xi0 is None else np.asarray(xi0, dtype=float).copy()
    w = np.zeros(3 * n)
    for k in range(steps + 1):
        if k < steps:
            w = dist[k]
        y = q_d + x[:n] + w[:n]
        if xi is None:
            xi = np.zeros(nxi)
            if initial_estimate == "measurement":
                xi[:n] = y - q_d
        out["xi"][k] = xi
        tau, xi = regulator_step(nominal, q_d, P, Z, gamma, xi, y, dt, **options)
        tau = np.clip(tau, -lim, lim)
        out["x"][k] = x
        out["tau"][k] = tau
        if k < steps:
            x = ref.rk4_step(lambda s, tau=tau, w=w: ref.plant_rhs(plant, q_d, s, tau, w), x, dt)
    return out
