"""Plain-numpy reference implementation: the oracle for parity tests against the C++ core.

Everything here is written straight from ``formulation.md`` (sections 1, 2, 7 and 8) and, for
what the formulation leaves to the core (LuGre friction, PD + gravity, the sampled-data loop),
from the definitions the task states, plainly and without shortcuts: clarity beats speed.
``M⁻¹`` is applied with :func:`numpy.linalg.solve` (or formed with it where a matrix g1, g2 is
wanted). The C++ core implements the same algorithms, so the two agree to round-off. Nothing
here imports nlhinf: models are duck-typed on their attribute names.

Conventions
-----------
* The arm has ``n = 2`` joints (``arm.m11, m12, m22, b, g1, g2``); the friction functions work
  for any ``n``. A friction model is LuGre when it has ``sigma0`` (``sigma0, sigma1, sigma2, fc,
  fs, vs``), else Dahl (``fv, sigma1, fc``). A plant has ``arm``, ``friction`` and optionally
  ``torque_limit`` (None or one limit per joint).
* Plant state ``x = (e, v, s)`` with ``e = q - q_d`` (deviation), ``v = q̇`` and the friction
  state ``s`` (Dahl: ``Fd``; LuGre: the bristle deflection ``z``), blocks of ``n``
  (formulation §2). Regulator state ``ξ = (ê, v̂, ŝ)`` likewise (§7).
* Disturbance ``w = (w0, w1, w2)``: ``w0`` is measurement noise, ``w1`` enters the torque
  balance, ``w2`` the friction state's rate.
* Inputs are array_like and converted with ``np.asarray(..., dtype=float)``; validation is
  light on purpose (the public entry points validate).

Equation numbers in comments are the paper's.
"""

from __future__ import annotations

import math

import numpy as np

from . import lugre

__all__ = [
    # arm
    "mass_matrix",
    "coriolis_matrix",
    "gravity",
    "gravity_jacobian",
    "potential_energy",
    "kinetic_energy",
    # friction
    "is_lugre",
    "friction_torque",
    "friction_rate",
    "friction_w2_torque",
    "friction_storage",
    "dahl_rate",
    "lugre",
    # plant
    "plant_rhs",
    "input_matrices",
    "rk4_step",
    "plant_rk4_step",
    "lugre_split_step",
    "plant_step",
    "storage",
    "torque_limits",
    "saturate",
    # controllers
    "regulator_control",
    "regulator_worst_case",
    "regulator_rhs",
    "regulator_step",
    "closed_loop_rhs",
    "pd_torque",
    "pd_filter_update",
    "HinfController",
    "PDGravityController",
    # closed loop
    "simulate",
]

N_JOINTS = 2  # the paper's arm


def _vec(value, size=None) -> np.ndarray:
    """``value`` as a 1-D float array (optionally checking its length)."""
    arr = np.asarray(value, dtype=float)
    if size is not None and arr.shape != (size,):
        raise ValueError(f"expected shape ({size},), got {arr.shape}")
    return arr


# --------------------------------------------------------------------------------------------
# Arm: inertia, Coriolis, gravity (formulation §1, paper (22))
# --------------------------------------------------------------------------------------------


def mass_matrix(arm, q) -> np.ndarray:
    """Inertia matrix ``M(q)`` of the 2-DOF arm.

    Parameters
    ----------
    arm : object with m11, m12, m22, b, g1, g2
        Arm coefficients.
    q : array_like, shape (2,)
        Absolute joint positions [rad].

    Returns
    -------
    numpy.ndarray, shape (2, 2)
        ``[[m11 + 2 b cos q2, m12 + b cos q2], [m12 + b cos q2, m22]]`` (symmetric, > 0).
    """
    q = _vec(q, N_JOINTS)
    c2 = np.cos(q[1])
    m11 = arm.m11 + 2.0 * arm.b * c2
    m12 = arm.m12 + arm.b * c2
    return np.array([[m11, m12], [m12, arm.m22]])


def coriolis_matrix(arm, q, v) -> np.ndarray:
    """Coriolis/centrifugal matrix ``C(q, q̇)`` (the Christoffel matrix of ``M``).

    Parameters
    ----------
    arm : object with m11, m12, m22, b, g1, g2
        Arm coefficients.
    q : array_like, shape (2,)
        Absolute joint positions [rad].
    v : array_like, shape (2,)
        Joint velocities [rad/s].

    Returns
    -------
    numpy.ndarray, shape (2, 2)
        ``b sin q2 [[-v2, -(v1 + v2)], [v1, 0]]``; ``Ṁ - 2C`` is skew-symmetric.
    """
    q = _vec(q, N_JOINTS)
    v = _vec(v, N_JOINTS)
    h = arm.b * np.sin(q[1])
    return np.array([[-h * v[1], -h * (v[0] + v[1])], [h * v[0], 0.0]])


def gravity(arm, q) -> np.ndarray:
    """Gravity torque ``G(q)``.

    Parameters
    ----------
    arm : object with m11, m12, m22, b, g1, g2
        Arm coefficients.
    q : array_like, shape (2,)
        Absolute joint positions [rad].

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``[g1 sin q1 + g2 sin(q1 + q2), g2 sin(q1 + q2)]`` [N m].
    """
    q = _vec(q, N_JOINTS)
    s12 = np.sin(q[0] + q[1])
    return np.array([arm.g1 * np.sin(q[0]) + arm.g2 * s12, arm.g2 * s12])


def gravity_jacobian(arm, q) -> np.ndarray:
    """Jacobian ``∂G/∂q`` of the gravity torque (``K_d`` of formulation §3 at ``q = q_d``).

    Parameters
    ----------
    arm : object with m11, m12, m22, b, g1, g2
        Arm coefficients.
    q : array_like, shape (2,)
        Absolute joint positions [rad].

    Returns
    -------
    numpy.ndarray, shape (2, 2)
        ``[[g1 cos q1 + g2 cos(q1+q2), g2 cos(q1+q2)], [g2 cos(q1+q2), g2 cos(q1+q2)]]``
        (symmetric: ``G`` is the gradient of :func:`potential_energy`).
    """
    q = _vec(q, N_JOINTS)
    c12 = arm.g2 * np.cos(q[0] + q[1])
    return np.array([[arm.g1 * np.cos(q[0]) + c12, c12], [c12, c12]])


def potential_energy(arm, q) -> float:
    """Gravitational potential ``U(q)`` with ``∂U/∂q = G(q)``.

    Parameters
    ----------
    arm : object with m11, m12, m22, b, g1, g2
        Arm coefficients.
    q : array_like, shape (2,)
        Absolute joint positions [rad].

    Returns
    -------
    float
        ``-g1 cos q1 - g2 cos(q1 + q2)`` [J] (minimum at the hanging position ``q = 0``).
    """
    q = _vec(q, N_JOINTS)
    return float(-arm.g1 * np.cos(q[0]) - arm.g2 * np.cos(q[0] + q[1]))


def kinetic_energy(arm, q, v) -> float:
    """Kinetic energy ``T = ½ vᵀ M(q) v``.

    Parameters
    ----------
    arm : object with m11, m12, m22, b, g1, g2
        Arm coefficients.
    q : array_like, shape (2,)
        Absolute joint positions [rad].
    v : array_like, shape (2,)
        Joint velocities [rad/s].

    Returns
    -------
    float
        ``T`` [J].
    """
    v = _vec(v, N_JOINTS)
    return float(0.5 * v @ mass_matrix(arm, q) @ v)


# --------------------------------------------------------------------------------------------
# Friction: viscous + Dahl (paper (23)–(26)) or LuGre (oracle/lugre.py); any number of joints
# --------------------------------------------------------------------------------------------


def is_lugre(friction) -> bool:
    """True for a LuGre model (it has a bristle stiffness ``sigma0``), False for Dahl."""
    return hasattr(friction, "sigma0")


def dahl_rate(friction, v, Fd, w2) -> np.ndarray:
    """Time derivative of the Dahl state (paper (24), (26)).

    Parameters
    ----------
    friction : object with fv, sigma1, fc
        Dahl friction coefficients of ``n`` joints.
    v, Fd, w2 : array_like, shape (n,)
        Joint velocities [rad/s], Dahl state [N m], disturbance on the Dahl state [N m/s].

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``σ1 v - σ1 |v| / FC · Fd + w2`` (elementwise; ``σ1``, ``FC`` diagonal).
    """
    n = len(friction.fv)
    v, Fd, w2 = _vec(v, n), _vec(Fd, n), _vec(w2, n)
    sigma1 = np.asarray(friction.sigma1, dtype=float)
    fc = np.asarray(friction.fc, dtype=float)
    return sigma1 * v - sigma1 * np.abs(v) / fc * Fd + w2  # (24), (26)


def friction_rate(friction, v, s, w2) -> np.ndarray:
    """ṡ: the Dahl rate (26) or the LuGre bristle rate ż = v − σ0|v|z/g(v) + w2."""
    if is_lugre(friction):
        return lugre.bristle_rate(friction, v, s, w2)
    return dahl_rate(friction, v, s, w2)


def friction_torque(friction, v, s, w2=None) -> np.ndarray:
    """Total friction torque F.

    Dahl: ``fv q̇ + Fd`` (paper (23), (25)), independent of w2. LuGre: ``σ0 z + σ1 ż + σ2 q̇``
    with ż from :func:`friction_rate` (so w2 enters through σ1 ż). ``w2`` defaults to 0.
    """
    v = _vec(v)
    s = _vec(s, v.size)
    w2 = np.zeros(v.size) if w2 is None else _vec(w2, v.size)
    if is_lugre(friction):
        return lugre.torque(friction, v, s, w2)
    fv = np.asarray(friction.fv, dtype=float)
    return fv * v + s  # (23), (25)


def friction_w2_torque(friction) -> np.ndarray:
    """D = ∂F/∂w2 per joint: σ1 for LuGre (F contains σ1 ż and ż contains w2), 0 for Dahl."""
    if is_lugre(friction):
        return lugre.w2_torque(friction)
    return np.zeros(len(friction.fv))


def friction_storage(friction, s) -> float:
    """Energy stored in the friction state: Dahl Σ Fd²/(2σ1) (its "spring"), LuGre Σ σ0 z²/2."""
    s = _vec(s)
    if is_lugre(friction):
        return lugre.storage(friction, s)
    return float(np.sum(s**2 / (2.0 * np.asarray(friction.sigma1, dtype=float))))


# --------------------------------------------------------------------------------------------
# Plant in deviation coordinates (formulation §2)
# --------------------------------------------------------------------------------------------


def _blocks(x, n):
    return x[0:n], x[n : 2 * n], x[2 * n : 3 * n]


def plant_rhs(plant, q_d, x, tau, w) -> np.ndarray:
    """Right-hand side of the plant in deviation coordinates ``x = (e, v, s)``.

    Parameters
    ----------
    plant : object with arm, friction
        Plant coefficients.
    q_d : array_like, shape (2,)
        Target position [rad]; the absolute position is ``q = q_d + e``.
    x : array_like, shape (6,)
        State ``(e, v, s)``.
    tau : array_like, shape (2,)
        Applied joint torque [N m] (in closed loop ``τ = G_nominal(q_d) + u``, paper (27)); no
        torque limit is applied here (the simulator clips, see :func:`saturate`).
    w : array_like, shape (6,) or (3, 2)
        Disturbance ``(w0, w1, w2)``; ``w0`` (measurement noise) is not used here.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(ė, v̇, ṡ)`` with ``ė = v``, ``v̇ = M(q)⁻¹ (τ + w1 - C(q, v) v - G(q) - F(v, s, w2))``,
        ``ṡ`` from :func:`friction_rate`.
    """
    n = N_JOINTS
    x = _vec(x, 3 * n)
    tau = _vec(tau, n)
    w = np.asarray(w, dtype=float).reshape(3 * n)
    q_d = _vec(q_d, n)
    e, v, s = _blocks(x, n)
    w1, w2 = w[n : 2 * n], w[2 * n : 3 * n]
    q = q_d + e
    arm = plant.arm
    # (22), (23), (25): M q̈ + C q̇ + G + F = τ + w1
    rhs = tau + w1 - coriolis_matrix(arm, q, v) @ v - gravity(arm, q) - friction_torque(plant.friction, v, s, w2)
    v_dot = np.linalg.solve(mass_matrix(arm, q), rhs)
    s_dot = friction_rate(plant.friction, v, s, w2)  # (24), (26) or LuGre
    return np.concatenate([v, v_dot, s_dot])


def input_matrices(plant, q_d, x):
    """g1 (3n × 3n, columns for w0, w1, w2) and g2 (3n × n) of the form (1) at x.

    ``g1 = [[0, 0, 0], [0, M⁻¹, −M⁻¹ D], [0, 0, B]]`` and ``g2 = [0; M⁻¹; 0]`` with ``M = M(q_d + e)``,
    ``D = diag(∂F/∂w2)`` and ``B = diag(∂ṡ/∂w2)`` (formulation §2 for Dahl, where D = 0 and B = I;
    for LuGre w2 is a force rate, ż gets w2/σ0 and reaches the torque balance through σ1 ż:
    B = 1/σ0, D = σ1/σ0). The plant rhs is affine in (τ, w):
    ``rhs(x, G(q_d) + u, w) = rhs(x, G(q_d), 0) + g1 w + g2 u``.
    """
    n = N_JOINTS
    x = _vec(x, 3 * n)
    q_d = _vec(q_d, n)
    Minv = np.linalg.solve(mass_matrix(plant.arm, q_d + x[0:n]), np.eye(n))
    D = np.diag(friction_w2_torque(plant.friction))
    g1 = np.zeros((3 * n, 3 * n))
    g1[n : 2 * n, n : 2 * n] = Minv
    g1[n : 2 * n, 2 * n : 3 * n] = -Minv @ D
    g1[2 * n : 3 * n, 2 * n : 3 * n] = np.diag(lugre.w2_rate(plant.friction)) if is_lugre(plant.friction) else np.eye(n)
    g2 = np.zeros((3 * n, n))
    g2[n : 2 * n, :] = Minv
    return g1, g2


def rk4_step(f, x, dt) -> np.ndarray:
    """One step of the classic fourth-order Runge–Kutta method for ``ẋ = f(x)``.

    Parameters
    ----------
    f : callable
        ``f(x) -> ẋ`` (autonomous: any inputs are held constant over the step).
    x : array_like, shape (m,)
        State at the start of the step.
    dt : float
        Step length.

    Returns
    -------
    numpy.ndarray, shape (m,)
        State after the step.
    """
    x = np.asarray(x, dtype=float)
    dt = float(dt)
    k1 = np.asarray(f(x), dtype=float)
    k2 = np.asarray(f(x + 0.5 * dt * k1), dtype=float)
    k3 = np.asarray(f(x + 0.5 * dt * k2), dtype=float)
    k4 = np.asarray(f(x + dt * k3), dtype=float)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def plant_rk4_step(plant, q_d, x, tau, w, dt) -> np.ndarray:
    """Classic RK4 on the whole state (e, v, s) with τ and w held (the Dahl plant's step; for
    stiff LuGre bristles it is unstable at dt = 1 ms, which is why the split step exists)."""
    return rk4_step(lambda s: plant_rhs(plant, q_d, s, tau, w), x, dt)


#: A LuGre joint whose decay rate a·dt exceeds this (at v_k or at the end velocity its first stage
#: predicts) takes the exponential bristle update in the step; below it its bristle state is
#: integrated by RK4 like the rest.
EXPLICIT_DECAY = 1.0
#: |λ|·h a sub-step allows the bound of the stuck-bristle modes (RK4's region holds the left
#: half-disc of radius 2.61).
STUCK_REACH = 2.0


def stuck_rate(plant, q) -> float:
    """A bound of the fastest stuck-bristle mode [1/s] at q: the modes of λ² M + λ D + K = 0
    (D = diag(σ1 + σ2), K = diag σ0) obey |λ| ≤ δ/2 + √(δ²/4 + κ) with δ, κ the largest absolute
    row sums of D^½ M⁻¹ D^½ and K^½ M⁻¹ K^½ (bounds of their largest eigenvalues)."""
    fr = plant.friction
    W = np.abs(np.linalg.inv(mass_matrix(plant.arm, q)))
    d = np.sqrt(np.asarray(fr.sigma1, dtype=float) + np.asarray(fr.sigma2, dtype=float))
    k = np.sqrt(np.asarray(fr.sigma0, dtype=float))
    delta = np.max((d[:, None] * W * d[None, :]).sum(axis=1))
    kappa = np.max((k[:, None] * W * k[None, :]).sum(axis=1))
    return float(0.5 * delta + math.sqrt(0.25 * delta**2 + kappa))


def lugre_split_step(plant, q_d, x, tau, w, dt) -> np.ndarray:
    """One plant step for LuGre friction, as the core defines it (written out plainly): m equal
    sub-steps of :func:`lugre_substep`, m = ⌈stuck_rate(q_k)·dt / STUCK_REACH⌉ (at least 1)."""
    n = N_JOINTS
    x = _vec(x, 3 * n)
    m = max(1, math.ceil(stuck_rate(plant, np.asarray(q_d, dtype=float) + x[0:n]) * dt / STUCK_REACH))
    for _ in range(m):
        x = lugre_substep(plant, q_d, x, tau, w, dt / m)
    return x


def lugre_substep(plant, q_d, x, tau, w, dt) -> np.ndarray:
    """One sub-step:

    1. a joint is "fast" when a·dt > EXPLICIT_DECAY (a = σ0|v|/g(v)) at v_k or at v_k + dt·v̇_k;
    2. classic RK4 on the whole state (e, v, z), except that at every stage after the first the
       fast joints' z is replaced by the exponential update (:func:`oracle.lugre.advance`) from
       z_k over the stage's time c·dt, for a velocity going from v_k to the stage's v;
    3. after the RK4 combination, each fast joint's z_{k+1} is that update over the whole step
       to v_{k+1}, and its velocity gets back the part of the bristle-damping impulse RK4's
       quadrature missed: v_{k+1} += M⁻¹(q_{k+1}) σ1 (z_rk4 − z_{k+1}), z_rk4 the RK4 value.
    """
    n = N_JOINTS
    x = _vec(x, 3 * n)
    w = np.asarray(w, dtype=float).reshape(3 * n)
    fr = plant.friction
    v0, z0, w2 = x[n : 2 * n], x[2 * n : 3 * n], w[2 * n : 3 * n]
    f = lambda s: plant_rhs(plant, q_d, s, tau, w)  # noqa: E731
    k1 = f(x)
    v_end = v0 + dt * k1[n : 2 * n]
    fast = lugre.decay(fr, np.maximum(np.abs(v0), np.abs(v_end))) * dt > EXPLICIT_DECAY

    def at(stage_x, c):
        s = stage_x.copy()
        if c > 0.0:
            z_exp = lugre.advance(fr, v0, s[n : 2 * n], w2, c * dt, z0)
            s[2 * n : 3 * n] = np.where(fast, z_exp, s[2 * n : 3 * n])
        return s

    k2 = f(at(x + 0.5 * dt * k1, 0.5))
    k3 = f(at(x + 0.5 * dt * k2, 0.5))
    k4 = f(at(x + dt * k3, 1.0))
    x_next = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    if np.any(fast):
        z_rk4 = x_next[2 * n : 3 * n].copy()
        z_exp = lugre.advance(fr, v0, x_next[n : 2 * n], w2, dt, z0)
        z_next = np.where(fast, z_exp, z_rk4)
        missed = np.asarray(fr.sigma1, dtype=float) * (z_rk4 - z_next)
        q_next = np.asarray(q_d, dtype=float) + x_next[0:n]
        x_next[n : 2 * n] = x_next[n : 2 * n] + np.linalg.solve(mass_matrix(plant.arm, q_next), missed)
        x_next[2 * n : 3 * n] = z_next
    return x_next


def plant_step(plant, q_d, x, tau, w, dt) -> np.ndarray:
    """The plant step the core takes: RK4 for Dahl, the split step for LuGre."""
    if is_lugre(plant.friction):
        return lugre_split_step(plant, q_d, x, tau, w, dt)
    return plant_rk4_step(plant, q_d, x, tau, w, dt)


def storage(plant, q_d, x) -> float:
    """T + U + the friction state's storage (never increases when τ = 0, w = 0; for LuGre
    while σ1|v| ≤ 4 g(v))."""
    n = N_JOINTS
    x = _vec(x, 3 * n)
    q = _vec(q_d, n) + x[0:n]
    return (
        kinetic_energy(plant.arm, q, x[n : 2 * n])
        + potential_energy(plant.arm, q)
        + friction_storage(plant.friction, x[2 * n : 3 * n])
    )


def torque_limits(plant) -> np.ndarray:
    """The plant's |τ_i| limits as an array (inf where none)."""
    limit = getattr(plant, "torque_limit", None)
    return np.full(N_JOINTS, np.inf) if limit is None else _vec(limit, N_JOINTS)


def saturate(plant, tau) -> np.ndarray:
    """τ clipped to ±torque_limit (unchanged without limits)."""
    limit = torque_limits(plant)
    return np.minimum(np.maximum(_vec(tau, N_JOINTS), -limit), limit)


# --------------------------------------------------------------------------------------------
# H∞ regulator (33)–(34), formulation §7, with the plant's general g1
# --------------------------------------------------------------------------------------------


def regulator_control(plant_nominal, q_d, P, xi) -> np.ndarray:
    """Control ``u = -g2(ξ)ᵀ P ξ`` of the regulator (34).

    Parameters
    ----------
    plant_nominal : object with arm, friction
        Nominal plant the regulator is built on.
    q_d : array_like, shape (2,)
        Target position [rad].
    P : array_like, shape (6, 6)
        Solution of (13).
    xi : array_like, shape (6,)
        Regulator state ``(ê, v̂, ŝ)``.

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``u = -M(q_d + ê)⁻¹ (P ξ)[2:4]`` (``g2 = [0; M⁻¹; 0]``, ``M`` symmetric) [N m].
    """
    n = N_JOINTS
    q_d = _vec(q_d, n)
    P = np.asarray(P, dtype=float)
    xi = _vec(xi, 3 * n)
    s = P @ xi
    M = mass_matrix(plant_nominal.arm, q_d + xi[0:n])
    return -np.linalg.solve(M, s[n : 2 * n])  # (34)


def regulator_worst_case(plant_nominal, q_d, P, gamma, xi) -> np.ndarray:
    """``[γ⁻² g1(ξ) g1(ξ)ᵀ − g2(ξ) g2(ξ)ᵀ] P ξ`` with the explicit matrices of :func:`input_matrices`."""
    g1, g2 = input_matrices(plant_nominal, q_d, xi)
    s = np.asarray(P, dtype=float) @ _vec(xi, 3 * N_JOINTS)
    return float(gamma) ** -2 * (g1 @ (g1.T @ s)) - g2 @ (g2.T @ s)


def regulator_rhs(plant_nominal, q_d, P, Z, gamma, xi, y) -> np.ndarray:
    """Right-hand side of the regulator's state equation (33).

    ``ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1 g1ᵀ - g2 g2ᵀ] P ξ + Z C2ᵀ (y - q_d - h2(ξ))`` where
    ``f1 + f2`` is the nominal plant's rhs at ``τ = G(q_d)`` (u = 0) and ``w = 0``, g1 and g2 the
    nominal plant's (:func:`input_matrices`, g1 including the LuGre −M⁻¹σ1 block), ``h2(ξ) = ê``.

    Parameters
    ----------
    plant_nominal : object with arm, friction
        Nominal plant (the model the observer carries, friction included).
    q_d : array_like, shape (2,)
        Target position [rad].
    P, Z : array_like, shape (6, 6)
        Solutions of (13) and (14).
    gamma : float
        Attenuation level ``γ``.
    xi : array_like, shape (6,)
        Regulator state ``(ê, v̂, ŝ)``.
    y : array_like, shape (2,)
        ABSOLUTE measured position ``q + w0`` [rad] (paper (29)).

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``ξ̇``.
    """
    n = N_JOINTS
    q_d = _vec(q_d, n)
    Z = np.asarray(Z, dtype=float)
    xi = _vec(xi, 3 * n)
    y = _vec(y, n)
    # f1(ξ) + f2(ξ): the nominal plant with τ = G(q_d) (u = 0) and w = 0   (formulation §2)
    f = plant_rhs(plant_nominal, q_d, xi, gravity(plant_nominal.arm, q_d), np.zeros(3 * n))
    worst = regulator_worst_case(plant_nominal, q_d, P, gamma, xi)  # (33)
    # Z C2ᵀ (y - q_d - h2(ξ)), C2 = [I, 0, 0], h2(ξ) = ê   (33)
    innovation = Z[:, 0:n] @ (y - q_d - xi[0:n])
    return f + worst + innovation


def regulator_step(plant_nominal, q_d, P, Z, gamma, xi, y, dt):
    """One controller period: ``(τ_k, ξ_{k+1})`` with ``τ_k = G(q_d) + u(ξ_k)`` (27), (34) and ξ
    advanced by one RK4 step of dt with y held."""
    tau = gravity(plant_nominal.arm, q_d) + regulator_control(plant_nominal, q_d, P, xi)
    xi_next = rk4_step(lambda s: regulator_rhs(plant_nominal, q_d, P, Z, gamma, s, y), xi, dt)
    return tau, xi_next


def closed_loop_rhs(plant, plant_nominal, q_d, P, Z, gamma, X, w) -> np.ndarray:
    """Right-hand side of the continuous-time closed loop (plant + regulator, no sampling).

    Parameters
    ----------
    plant : object with arm, friction
        True plant.
    plant_nominal : object with arm, friction
        Nominal plant of the regulator.
    q_d : array_like, shape (2,)
        Target position [rad].
    P, Z : array_like, shape (6, 6)
        Solutions of (13) and (14).
    gamma : float
        Attenuation level.
    X : array_like, shape (12,)
        ``(x, ξ)``: plant state then regulator state.
    w : array_like, shape (6,)
        Disturbance ``(w0, w1, w2)``.

    Returns
    -------
    numpy.ndarray, shape (12,)
        ``(ẋ, ξ̇)`` with ``u`` from (34), ``τ = G_nominal(q_d) + u`` (27) clipped to the true
        plant's torque limits (if any), ``y = q_d + e + w0`` (29).
    """
    n = N_JOINTS
    X = _vec(X, 6 * n)
    w = np.asarray(w, dtype=float).reshape(3 * n)
    q_d = _vec(q_d, n)
    x, xi = X[0 : 3 * n], X[3 * n : 6 * n]
    u = regulator_control(plant_nominal, q_d, P, xi)  # (34)
    tau = saturate(plant, gravity(plant_nominal.arm, q_d) + u)  # (27)
    y = q_d + x[0:n] + w[0:n]  # (29)
    return np.concatenate([plant_rhs(plant, q_d, x, tau, w), regulator_rhs(plant_nominal, q_d, P, Z, gamma, xi, y)])


# --------------------------------------------------------------------------------------------
# PD + gravity compensation with a filtered derivative
# --------------------------------------------------------------------------------------------


def pd_torque(arm, q_d, kp, kd, tf, torque_limit, y, y_f) -> np.ndarray:
    """``τ = G(y) + Kp (q_d − y) − Kd v̂`` with ``v̂ = (y − y_f)/T_f``, clipped to ±torque_limit.

    v̂ is the output of the derivative filter s/(T_f s + 1) whose state y_f obeys
    ẏ_f = (y − y_f)/T_f. Gains, T_f and limits are per joint (scalars broadcast).
    """
    n = N_JOINTS
    y, y_f, q_d = _vec(y, n), _vec(y_f, n), _vec(q_d, n)
    kp, kd, tf, limit = (np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in (kp, kd, tf, torque_limit))
    v_hat = (y - y_f) / tf
    tau = gravity(arm, y) + kp * (q_d - y) - kd * v_hat
    return np.minimum(np.maximum(tau, -limit), limit)


def pd_filter_update(tf, y, y_f, dt) -> np.ndarray:
    """y_f after dt with y held (zero-order hold): the exact solution of ẏ_f = (y − y_f)/T_f,
    ``y + (y_f − y) exp(−dt/T_f)``."""
    y, y_f = _vec(y), _vec(y_f)
    tf = np.broadcast_to(np.asarray(tf, dtype=float), y.shape)
    return y + (y_f - y) * np.exp(-float(dt) / tf)


# --------------------------------------------------------------------------------------------
# Controllers for the sampled-data loop: reset(y0), step(y, dt) -> τ, state, set_state
# --------------------------------------------------------------------------------------------


class HinfController:
    """The H∞ regulator (33)–(34) as a sampled controller; ξ(0) = 0 at reset (formulation §7)."""

    def __init__(self, plant_nominal, q_d, P, Z, gamma):
        self.nominal = plant_nominal
        self.q_d = _vec(q_d, N_JOINTS).copy()
        self.P = np.asarray(P, dtype=float)
        self.Z = np.asarray(Z, dtype=float)
        self.gamma = float(gamma)
        self.equilibrium_torque = gravity(plant_nominal.arm, self.q_d)
        self.state = np.zeros(3 * N_JOINTS)

    def reset(self, y0) -> None:
        self.state = np.zeros(3 * N_JOINTS)

    def set_state(self, state) -> None:
        self.state = _vec(state, 3 * N_JOINTS).copy()

    def step(self, y, dt) -> np.ndarray:
        tau, self.state = regulator_step(self.nominal, self.q_d, self.P, self.Z, self.gamma, self.state, y, dt)
        return tau


class PDGravityController:
    """PD + gravity (:func:`pd_torque`); the filter state y_f starts at the first measurement."""

    def __init__(self, arm, q_d, kp, kd, tf=0.01, torque_limit=np.inf):
        n = N_JOINTS
        self.arm = arm
        self.q_d = _vec(q_d, n).copy()
        self.kp, self.kd, self.tf, self.torque_limit = (
            np.broadcast_to(np.asarray(a, dtype=float), (n,)).copy() for a in (kp, kd, tf, torque_limit)
        )
        self.equilibrium_torque = gravity(arm, self.q_d)
        self.state = self.q_d.copy()

    def reset(self, y0) -> None:
        self.state = _vec(y0, N_JOINTS).copy()

    def set_state(self, state) -> None:
        self.state = _vec(state, N_JOINTS).copy()

    def step(self, y, dt) -> np.ndarray:
        tau = pd_torque(self.arm, self.q_d, self.kp, self.kd, self.tf, self.torque_limit, y, self.state)
        self.state = pd_filter_update(self.tf, y, self.state, dt)
        return tau


# --------------------------------------------------------------------------------------------
# Sampled-data closed loop (any controller above)
# --------------------------------------------------------------------------------------------


def simulate(
    plant, controller, x0, dt, steps, control_every=1, disturbance=None, controller_state0=None, rho=None
) -> dict:
    """Sampled-data closed loop: the plant's own step (:func:`plant_step`), the controller every
    ``control_every`` plant steps with its torque held (zero-order hold).

    The controller is reset at the first measurement ``y_0 = q_d + e_0 + w0_0`` (then set to
    ``controller_state0`` if given). At a control instant t_k (``k % control_every == 0``):
    ``y = q_d + e + w0`` with the disturbance row k, the controller state is recorded, the
    controller returns τ (then advances its state over ``control_every · dt``), τ is clipped to
    the plant's torque limits and ``u = τ − τ_eq`` (τ_eq: the controller's equilibrium torque
    G(q_d)). Between control instants τ, u and the recorded controller state are held. The plant
    advances one step with τ and disturbance row k held. The final row (t_N) comes from one
    more controller step when N is a control instant (its y uses the last disturbance row,
    which is still held), otherwise it holds the previous values.

    Parameters
    ----------
    plant : object with arm, friction (and torque_limit)
        True plant.
    controller : HinfController or PDGravityController (or anything with the same methods)
        Changed in place (its state is advanced).
    x0 : array_like, shape (6,)
        Initial plant state ``(e, v, s)``.
    dt : float
        Plant step [s].
    steps : int
        Number of plant steps; ``steps + 1`` rows are recorded.
    control_every : int, optional
        Controller period in plant steps (1 by default).
    disturbance : None or array_like, shape (6,) or (steps, 6), optional
        ``None``: zero; shape (6,): constant; shape (steps, 6): row ``k`` held on ``[t_k, t_{k+1})``.
    controller_state0 : array_like, optional
        Initial controller state instead of its reset.
    rho : float, optional
        If given, also ``z = [u; ρ e]`` (28).

    Returns
    -------
    dict
        ``t`` (steps+1,), ``x`` (steps+1, 6), ``c`` (steps+1, nc) (the controller state the held
        torque was computed from), ``u`` (steps+1, 2), ``tau`` (steps+1, 2) and, with rho, ``z``.
    """
    n = N_JOINTS
    dt = float(dt)
    steps = int(steps)
    control_every = int(control_every)
    if steps < 0:
        raise ValueError(f"steps={steps}: must be >= 0")
    if control_every < 1:
        raise ValueError(f"control_every={control_every}: must be >= 1")
    if disturbance is None:
        dist = np.zeros((steps, 3 * n))
    else:
        d = np.asarray(disturbance, dtype=float)
        if d.shape == (3 * n,):
            dist = np.tile(d, (steps, 1))
        elif d.shape == (steps, 3 * n):
            dist = d
        else:
            raise ValueError(f"disturbance must have shape ({3 * n},) or ({steps}, {3 * n}), got {d.shape}")

    q_d = _vec(controller.q_d, n)
    tau_eq = _vec(controller.equilibrium_torque, n)
    x = _vec(x0, 3 * n).copy()
    Tc = control_every * dt
    w = np.zeros(3 * n)
    controller.reset(q_d + x[0:n] + (dist[0, 0:n] if steps else 0.0))
    if controller_state0 is not None:
        controller.set_state(controller_state0)
    nc = np.size(controller.state)

    out = dict(
        t=dt * np.arange(steps + 1),
        x=np.zeros((steps + 1, 3 * n)),
        c=np.zeros((steps + 1, nc)),
        u=np.zeros((steps + 1, n)),
        tau=np.zeros((steps + 1, n)),
    )
    c_used = np.array(controller.state, dtype=float)
    tau = tau_eq.copy()
    u = np.zeros(n)

    def control():
        nonlocal c_used, tau, u
        y = q_d + x[0:n] + w[0:n]  # (29)
        c_used = np.array(controller.state, dtype=float)
        tau = saturate(plant, controller.step(y, Tc))
        u = tau - tau_eq

    def record(k):
        out["x"][k], out["c"][k], out["u"][k], out["tau"][k] = x, c_used, u, tau

    for k in range(steps):
        w = dist[k]
        if k % control_every == 0:
            control()
        record(k)
        x = plant_step(plant, q_d, x, tau, w, dt)
    if steps % control_every == 0:
        control()
    record(steps)
    if rho is not None:
        out["z"] = np.hstack([out["u"], float(rho) * out["x"][:, 0:n]])  # (28)
    return out
