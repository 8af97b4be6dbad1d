"""Plain-numpy reference implementation: the oracle for parity tests against the C++ core.

Everything here is written straight from ``formulation.md`` (sections 1, 2, 7 and 8), plainly
and without shortcuts: clarity beats speed. ``M⁻¹`` is always applied with
:func:`numpy.linalg.solve`. The C++ core implements the very same algorithm, step by step, so
the two agree to round-off.

Conventions
-----------
* The arm has ``n = 2`` joints; the friction functions work for any ``n``.
* Plant state ``x = (e, v, F)`` with ``e = q - q_d`` (deviation), ``v = q̇``, ``F = Fd``
  (blocks of ``n``, formulation §2). Regulator state ``ξ = (ê, v̂, F̂)`` likewise (§7).
* Disturbance ``w = (w0, w1, w2)``: ``w0`` is measurement noise, ``w1`` enters the torque
  balance, ``w2`` the Dahl state.
* Inputs are array_like and converted with ``np.asarray(..., dtype=float)``; validation is
  light on purpose (the public entry points validate).

Equation numbers in comments are the paper's.
"""

from __future__ import annotations

import numpy as np



__all__ = [
    "mass_matrix", "coriolis_matrix", "gravity", "gravity_jacobian",
    "potential_energy", "kinetic_energy", "friction_torque", "dahl_rate",
    "plant_rhs", "regulator_control", "regulator_rhs", "rk4_step",
    "closed_loop_rhs", "simulate",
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

def mass_matrix(arm: ArmParams, q) -> np.ndarray:
    """Inertia matrix ``M(q)`` of the 2-DOF arm.

    Parameters
    ----------
    arm : ArmParams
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
    return np.array([[m11, m12],
                     [m12, arm.m22]])


def coriolis_matrix(arm: ArmParams, q, v) -> np.ndarray:
    """Coriolis/centrifugal matrix ``C(q, q̇)`` (the Christoffel matrix of ``M``).

    Parameters
    ----------
    arm : ArmParams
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
    return np.array([[-h * v[1], -h * (v[0] + v[1])],
                     [h * v[0], 0.0]])


def gravity(arm: ArmParams, q) -> np.ndarray:
    """Gravity torque ``G(q)``.

    Parameters
    ----------
    arm : ArmParams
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
    return np.array([arm.g1 * np.sin(q[0]) + arm.g2 * s12,
                     arm.g2 * s12])


def gravity_jacobian(arm: ArmParams, q) -> np.ndarray:
    """Jacobian ``∂G/∂q`` of the gravity torque (``K_d`` of formulation §3 at ``q = q_d``).

    Parameters
    ----------
    arm : ArmParams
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
    return np.array([[arm.g1 * np.cos(q[0]) + c12, c12],
                     [c12, c12]])


def potential_energy(arm: ArmParams, q) -> float:
    """Gravitational potential ``U(q)`` with ``∂U/∂q = G(q)``.

    Parameters
    ----------
    arm : ArmParams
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


def kinetic_energy(arm: ArmParams, q, v) -> float:
    """Kinetic energy ``T = ½ vᵀ M(q) v``.

    Parameters
    ----------
    arm : ArmParams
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
# Friction: viscous + Dahl (paper (23)–(26)); any number of joints
# --------------------------------------------------------------------------------------------

def friction_torque(friction: FrictionParams, v, Fd) -> np.ndarray:
    """Total friction torque ``fv q̇ + Fd`` (paper (23), (25)).

    Parameters
    ----------
    friction : FrictionParams
        Friction coefficients of ``n`` joints.
    v : array_like, shape (n,)
        Joint velocities [rad/s].
    Fd : array_like, shape (n,)
        Dahl friction state [N m].

    Returns
    -------
    numpy.ndarray, shape (n,)
        Friction torque [N m].
    """
    n = friction.dof
    v = _vec(v, n)
    Fd = _vec(Fd, n)
    fv = np.asarray(friction.fv, dtype=float)
    return fv * v + Fd                                   # (23), (25)


def dahl_rate(friction: FrictionParams, v, Fd, w2) -> np.ndarray:
    """Time derivative of the Dahl state (paper (24), (26)).

    Parameters
    ----------
    friction : FrictionParams
        Friction coefficients of ``n`` joints.
    v : array_like, shape (n,)
        Joint velocities [rad/s].
    Fd : array_like, shape (n,)
        Dahl friction state [N m].
    w2 : array_like, shape (n,)
        Disturbance on the Dahl state [N m/s].

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``σ1 v - σ1 |v| / FC · Fd + w2`` (elementwise; ``σ1``, ``FC`` diagonal).
    """
    n = friction.dof
    v = _vec(v, n)
    Fd = _vec(Fd, n)
    w2 = _vec(w2, n)
    sigma1 = np.asarray(friction.sigma1, dtype=float)
    fc = np.asarray(friction.fc, dtype=float)
    return sigma1 * v - sigma1 * np.abs(v) / fc * Fd + w2   # (24), (26)


# --------------------------------------------------------------------------------------------
# Plant in deviation coordinates (formulation §2)
# --------------------------------------------------------------------------------------------

def plant_rhs(plant: PlantParams, q_d, x, tau, w) -> np.ndarray:
    """Right-hand side of the plant in deviation coordinates ``x = (e, v, F)``.

    Parameters
    ----------
    plant : PlantParams
        Plant coefficients (arm and friction).
    q_d : array_like, shape (2,)
        Target position [rad]; the absolute position is ``q = q_d + e``.
    x : array_like, shape (6,)
        State ``(e, v, F)``.
    tau : array_like, shape (2,)
        Applied joint torque [N m] (in closed loop ``τ = G_nominal(q_d) + u``, paper (27)).
    w : array_like, shape (6,) or (3, 2)
        Disturbance ``(w0, w1, w2)``; ``w0`` (measurement noise) is not used here.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(ė, v̇, Ḟ)`` with ``ė = v``,
        ``v̇ = M(q)⁻¹ (τ + w1 - C(q, v) v - G(q) - fv v - F)``,
        ``Ḟ = σ1 v - σ1 |v| FC⁻¹ F + w2``.
    """
    n = N_JOINTS
    x = _vec(x, 3 * n)
    tau = _vec(tau, n)
    w = np.asarray(w, dtype=float).reshape(3, n)
    q_d = _vec(q_d, n)
    e, v, F = x[0:n], x[n:2 * n], x[2 * n:3 * n]
    w1, w2 = w[1], w[2]
    q = q_d + e
    arm = plant.arm
    # (22), (23), (25): M q̈ + C q̇ + G + fv q̇ + Fd = τ + w1
    rhs = tau + w1 - coriolis_matrix(arm, q, v) @ v - gravity(arm, q) - friction_torque(plant.friction, v, F)
    v_dot = np.linalg.solve(mass_matrix(arm, q), rhs)
    F_dot = dahl_rate(plant.friction, v, F, w2)           # (24), (26)
    return np.concatenate([v, v_dot, F_dot])


# --------------------------------------------------------------------------------------------
# Regulator (33)–(34), formulation §7
# --------------------------------------------------------------------------------------------

def regulator_control(plant_nominal: PlantParams, q_d, P, xi) -> np.ndarray:
    """Control ``u = -g2(ξ)ᵀ P ξ`` of the regulator (34).

    Parameters
    ----------
    plant_nominal : PlantParams
        Nominal plant the regulator is built on.
    q_d : array_like, shape (2,)
        Target position [rad].
    P : array_like, shape (6, 6)
        Solution of (13).
    xi : array_like, shape (6,)
        Regulator state ``(ê, v̂, F̂)``.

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
    return -np.linalg.solve(M, s[n:2 * n])               # (34)


def regulator_rhs(plant_nominal: PlantParams, q_d, P, Z, gamma, xi, y) -> np.ndarray:
    """Right-hand side of the regulator's state equation (33).

    ``ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1 g1ᵀ - g2 g2ᵀ] P ξ + Z C2ᵀ (y - q_d - h2(ξ))``
    with ``g1 g1ᵀ = diag(0, M⁻², I)`` and ``g2 g2ᵀ = diag(0, M⁻², 0)``, ``M = M(q_d + ê)``.

    Parameters
    ----------
    plant_nominal : PlantParams
        Nominal plant (the model the observer carries, Dahl term included).
    q_d : array_like, shape (2,)
        Target position [rad].
    P : array_like, shape (6, 6)
        Solution of (13).
    Z : array_like, shape (6, 6)
        Solution of (14).
    gamma : float
        Attenuation level ``γ``.
    xi : array_like, shape (6,)
        Regulator state ``(ê, v̂, F̂)``.
    y : array_like, shape (2,)
        ABSOLUTE measured position ``q + w0`` [rad] (paper (29)).

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``ξ̇``.
    """
    n = N_JOINTS
    q_d = _vec(q_d, n)
    P = np.asarray(P, dtype=float)
    Z = np.asarray(Z, dtype=float)
    xi = _vec(xi, 3 * n)
    y = _vec(y, n)
    gamma = float(gamma)
    e_hat = xi[0:n]
    arm = plant_nominal.arm
    # f1(ξ) + f2(ξ): the nominal plant with τ = G(q_d) (u = 0) and w = 0   (formulation §2)
    f = plant_rhs(plant_nominal, q_d, xi, gravity(arm, q_d), np.zeros(3 * n))
    # [γ⁻² g1 g1ᵀ - g2 g2ᵀ] P ξ   (33)
    s = P @ xi
    s_v, s_F = s[n:2 * n], s[2 * n:3 * n]
    M = mass_matrix(arm, q_d + e_hat)
    Minv2_sv = np.linalg.solve(M, np.linalg.solve(M, s_v))   # M⁻¹ M⁻¹ s_v
    g2 = gamma ** -2
    worst = np.concatenate([np.zeros(n), (g2 - 1.0) * Minv2_sv, g2 * s_F])
    # Z C2ᵀ (y - q_d - h2(ξ)), C2 = [I, 0, 0], h2(ξ) = ê   (33)
    innovation = Z[:, 0:n] @ (y - q_d - e_hat)
    return f + worst + innovation


# --------------------------------------------------------------------------------------------
# Integration and closed loop
# --------------------------------------------------------------------------------------------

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


def closed_loop_rhs(plant: PlantParams, plant_nominal: PlantParams, q_d, P, Z, gamma, X, w) -> np.ndarray:
    """Right-hand side of the continuous-time closed loop (plant + regulator).

    Parameters
    ----------
    plant : PlantParams
        True plant.
    plant_nominal : PlantParams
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
        ``(ẋ, ξ̇)`` with ``u`` from (34), ``τ = G_nominal(q_d) + u`` (27), ``y = q_d + e + w0`` (29).
    """
    n = N_JOINTS
    X = _vec(X, 6 * n)
    w = np.asarray(w, dtype=float).reshape(3 * n)
    q_d = _vec(q_d, n)
    x, xi = X[0:3 * n], X[3 * n:6 * n]
    u = regulator_control(plant_nominal, q_d, P, xi)          # (34)
    tau = gravity(plant_nominal.arm, q_d) + u                  # (27)
    y = q_d + x[0:n] + w[0:n]                                  # (29)
    return np.concatenate([plant_rhs(plant, q_d, x, tau, w),
                           regulator_rhs(plant_nominal, q_d, P, Z, gamma, xi, y)])


def simulate(plant: PlantParams, plant_nominal: PlantParams, q_d, P, Z, gamma, rho, x0, xi0, dt, steps,
             control_every=1, disturbance=None) -> dict:
    """Sampled-data closed loop: RK4 plant, regulator updated every ``control_every`` steps.

    At each control instant ``t_k`` (``k % control_every == 0``) the measurement
    ``y = q_d + e + w0`` is taken, the control ``u`` is computed from ``ξ`` before the update,
    and ``ξ`` is advanced by one RK4 step of length ``Tc = control_every · dt`` with ``y`` held.
    Between control instants ``u`` (and the recorded ``ξ``) are held. The plant is advanced by
    one RK4 step of length ``dt`` with ``τ`` and ``w`` held.

    Parameters
    ----------
    plant : PlantParams
        True plant.
    plant_nominal : PlantParams
        Nominal plant of the regulator.
    q_d : array_like, shape (2,)
        Target position [rad].
    P, Z : array_like, shape (6, 6)
        Solutions of (13) and (14).
    gamma : float
        Attenuation level.
    rho : float
        Weight of the position error in ``z`` (28).
    x0, xi0 : array_like, shape (6,)
        Initial plant state ``(e, v, F)`` and regulator state.
    dt : float
        Plant step [s].
    steps : int
        Number of plant steps; ``steps + 1`` rows are recorded.
    control_every : int, optional
        Regulator period in plant steps (1 by default).
    disturbance : None or array_like, shape (6,) or (steps, 6), optional
        ``None``: zero; shape (6,): constant; shape (steps, 6): row ``k`` held on ``[t_k, t_{k+1})``.

    Returns
    -------
    dict
        ``t`` (steps+1,), ``x`` (steps+1, 6), ``xi`` (steps+1, 6) (the regulator state the
        applied control was computed from), ``u`` (steps+1, 2), ``tau`` (steps+1, 2),
        ``z`` (steps+1, 4) = ``[u, ρ e]``.
    """
    n = N_JOINTS
    q_d = _vec(q_d, n)
    P = np.asarray(P, dtype=float)
    Z = np.asarray(Z, dtype=float)
    gamma = float(gamma)
    rho = float(rho)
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

    x = _vec(x0, 3 * n).copy()
    xi = _vec(xi0, 3 * n).copy()
    Tc = control_every * dt
    G_d = gravity(plant_nominal.arm, q_d)                      # τ = G(q_d) + u   (27)

    t_out = np.zeros(steps + 1)
    x_out = np.zeros((steps + 1, 3 * n))
    xi_out = np.zeros((steps + 1, 3 * n))
    u_out = np.zeros((steps + 1, n))
    tau_out = np.zeros((steps + 1, n))
    z_out = np.zeros((steps + 1, 2 * n))

    xi_used = xi.copy()
    u = np.zeros(n)
    for k in range(steps):
        w = dist[k]
        if k % control_every == 0:
            y = q_d + x[0:n] + w[0:n]                          # (29)
            xi_used = xi.copy()
            u = regulator_control(plant_nominal, q_d, P, xi)   # (34), from ξ before the update
            xi = rk4_step(lambda s: regulator_rhs(plant_nominal, q_d, P, Z, gamma, s, y), xi, Tc)   # (33)
        tau = G_d + u
        t_out[k] = k * dt
        x_out[k] = x
        xi_out[k] = xi_used
        u_out[k] = u
        tau_out[k] = tau
        z_out[k] = np.concatenate([u, rho * x[0:n]])           # (28)
        x = rk4_step(lambda s: plant_rhs(plant, q_d, s, tau, w), x, dt)

    # final row: the control that would be applied at t_N (no regulator update)
    if steps % control_every == 0:
        xi_used = xi.copy()
        u = regulator_control(plant_nominal, q_d, P, xi)
    t_out[steps] = steps * dt
    x_out[steps] = x
    xi_out[steps] = xi_used
    u_out[steps] = u
    tau_out[steps] = G_d + u
    z_out[steps] = np.concatenate([u, rho * x[0:n]])
    return dict(t=t_out, x=x_out, xi=xi_out, u=u_out, tau=tau_out, z=z_out)
