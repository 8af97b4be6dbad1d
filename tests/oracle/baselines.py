"""Plain-numpy oracle of the baseline controllers (issue #10): PID with anti-windup and the
friction-observer compensator, and their sampled-data closed loop on the Dahl plant.

Written from the equations in the docstrings below (the same ones the C++ headers
``control/pid.hpp`` and ``control/friction_observer.hpp`` state), plainly, one joint at a time,
without nlhinf: the arm's gravity, the plant's rhs and RK4 come from the numpy oracle
``reference.py``; the friction observer's equations are written here from the friction models'
definitions (formulation §1, LuGre 1995). Parameters are duck-typed on attribute names
(``arm.g1``, ``friction.fv``/``sigma1``/``fc`` for Dahl, ``sigma0``/``sigma1``/``sigma2``/``fc``/
``fs``/``vs`` for LuGre).

Filtered derivative (both controllers), the filtered backward difference
``v̂_k = a v̂_{k−1} + (1 − a)(y_k − y_{k−1})/h``, a = exp(−h/T_f), kept as the lag state
``y_f ← y + (y_f − y) a`` with ``v̂ = (1 − a)(y − y_f)/h``; ``y_f(0) = y(0)``.
"""

from __future__ import annotations

import numpy as np

from .reference import gravity, plant_rhs, rk4_step

__all__ = ["PIDOracle", "FrictionObserverOracle", "closed_loop", "linear_decay_step"]


def _joints(value, n):
    a = np.asarray(value, dtype=float)
    return np.full(n, float(a)) if a.ndim == 0 else a.copy()


def linear_decay_step(s, a, c, h):
    """Exact solution after h of ``ṡ = c − a s`` (a ≥ 0, c constant), written as
    ``s + (c − a s) h φ1(a h)`` with ``φ1(x) = (1 − e^{−x})/x`` (φ1(0) = 1)."""
    x = a * h
    phi1 = 1.0 if x == 0.0 else -np.expm1(-x) / x
    return s + (c - a * s) * h * phi1


class PIDOracle:
    """PID of ``control/pid.hpp``, one joint at a time.

    ``e = q_d − y``, ``τ_u = g + Kp e + I − Kd v̂``, ``τ = min(max(τ_u, −L), L)``; then
    none: ``I += h Ki e``; back_calculation: ``I += h Ki e + (1 − exp(−h/T_t)) (τ − τ_u)``;
    conditional: ``I += h Ki e`` only if ``τ == τ_u`` or ``h Ki e (τ_u − τ) < 0``.
    g: ``G(y)`` (measured), ``G(q_d)`` (target) or 0 (none). State (y_f, I).
    """

    def __init__(
        self, arm, q_d, kp, ki, kd, tf, limit=np.inf, anti_windup="back_calculation", tt=0.1, gravity_mode="measured"
    ):
        self.arm = arm
        self.q_d = np.asarray(q_d, dtype=float)
        n = len(self.q_d)
        self.kp, self.ki, self.kd, self.tf = (_joints(v, n) for v in (kp, ki, kd, tf))
        self.limit, self.tt = _joints(limit, n), _joints(tt, n)
        self.anti_windup = anti_windup
        self.gravity_mode = gravity_mode
        self.y_f = self.q_d.copy()
        self.I = np.zeros(n)

    def reset(self, y0):
        self.y_f = np.asarray(y0, dtype=float).copy()
        self.I = np.zeros(len(self.q_d))

    @property
    def state(self):
        return np.concatenate([self.y_f, self.I])

    def step(self, y, h):
        y = np.asarray(y, dtype=float)
        n = len(y)
        if self.gravity_mode == "measured":
            g = gravity(self.arm, y)
        elif self.gravity_mode == "target":
            g = gravity(self.arm, self.q_d)
        else:
            g = np.zeros(n)
        tau = np.zeros(n)
        for i in range(n):
            e = self.q_d[i] - y[i]
            v_hat = (1.0 - np.exp(-h / self.tf[i])) * (y[i] - self.y_f[i]) / h
            tau_u = g[i] + self.kp[i] * e + self.I[i] - self.kd[i] * v_hat
            tau[i] = min(max(tau_u, -self.limit[i]), self.limit[i])
            di = h * self.ki[i] * e
            if self.anti_windup == "none":
                self.I[i] += di
            elif self.anti_windup == "back_calculation":
                beta = 1.0 - np.exp(-h / self.tt[i]) if np.isfinite(self.tt[i]) else 0.0
                self.I[i] += di + beta * (tau[i] - tau_u)
            elif self.anti_windup == "conditional":
                if tau[i] == tau_u or di * (tau_u - tau[i]) < 0.0:
                    self.I[i] += di
            else:
                raise ValueError(self.anti_windup)
            self.y_f[i] = y[i] + (self.y_f[i] - y[i]) * np.exp(-h / self.tf[i])
        return tau


def _is_lugre(friction) -> bool:
    return hasattr(friction, "sigma0")


class FrictionObserverOracle:
    """Friction observer + PD + gravity of ``control/friction_observer.hpp``, one joint at a time.

    ``b = −K_o (y − q_d)``. Dahl: ``ŝ' = σ1 v̂ − σ1 |v̂| ŝ / FC + b``, ``F̂ = fv v̂ + ŝ``.
    LuGre: ``g(v) = FC + (FS − FC) exp(−(v/vs)²)``, ``ŝ' = v̂ − σ0 |v̂| ŝ / g(v̂) + b``,
    ``F̂ = σ0 ŝ + σ1 ŝ' + σ2 v̂``. ``τ = clip(G(y) + Kp (q_d − y) − Kd v̂ + F̂)``; ŝ advances by the
    exact solution of its linear equation with v̂ and b held. State (y_f, ŝ).
    """

    def __init__(self, arm, friction, q_d, kp, kd, tf, ko, limit=np.inf):
        self.arm, self.friction = arm, friction
        self.q_d = np.asarray(q_d, dtype=float)
        n = len(self.q_d)
        self.kp, self.kd, self.tf, self.ko = (_joints(v, n) for v in (kp, kd, tf, ko))
        self.limit = _joints(limit, n)
        self.y_f = self.q_d.copy()
        self.s = np.zeros(n)

    def reset(self, y0):
        self.y_f = np.asarray(y0, dtype=float).copy()
        self.s = np.zeros(len(self.q_d))

    @property
    def state(self):
        return np.concatenate([self.y_f, self.s])

    def _rate_parts(self, i, v):
        """(input coefficient r, decay a, correction scale c) of ŝ' = r v − a ŝ + c b at velocity v,
        joint i: the correction b is a friction force rate like w2, so LuGre's ẑ' gets b/σ0."""
        f = self.friction
        if _is_lugre(f):
            g = f.fc[i] + (f.fs[i] - f.fc[i]) * np.exp(-((v / f.vs[i]) ** 2))
            return 1.0, f.sigma0[i] * abs(v) / g, 1.0 / f.sigma0[i]
        return f.sigma1[i], f.sigma1[i] * abs(v) / f.fc[i], 1.0

    def estimate(self, y, h, state=None):
        """(v̂, F̂, ŝ') at measurement y, period h, from the state (y_f, ŝ) (default: the current one)."""
        y = np.asarray(y, dtype=float)
        n = len(y)
        st = self.state if state is None else np.asarray(state, dtype=float)
        y_f, s = st[:n], st[n:]
        f = self.friction
        v_hat, F_hat, s_dot = np.zeros(n), np.zeros(n), np.zeros(n)
        for i in range(n):
            v_hat[i] = (1.0 - np.exp(-h / self.tf[i])) * (y[i] - y_f[i]) / h
            b = -self.ko[i] * (y[i] - self.q_d[i])
            r, a, c = self._rate_parts(i, v_hat[i])
            s_dot[i] = r * v_hat[i] - a * s[i] + c * b
            if _is_lugre(f):
                F_hat[i] = f.sigma0[i] * s[i] + f.sigma1[i] * s_dot[i] + f.sigma2[i] * v_hat[i]
            else:
                F_hat[i] = f.fv[i] * v_hat[i] + s[i]
        return v_hat, F_hat, s_dot

    def step(self, y, h):
        y = np.asarray(y, dtype=float)
        n = len(y)
        v_hat, F_hat, _ = self.estimate(y, h)
        G = gravity(self.arm, y)
        tau = np.zeros(n)
        for i in range(n):
            t = G[i] + self.kp[i] * (self.q_d[i] - y[i]) - self.kd[i] * v_hat[i] + F_hat[i]
            tau[i] = min(max(t, -self.limit[i]), self.limit[i])
            b = -self.ko[i] * (y[i] - self.q_d[i])
            r, a, c = self._rate_parts(i, v_hat[i])
            self.s[i] = linear_decay_step(self.s[i], a, r * v_hat[i] + c * b, h)
            self.y_f[i] = y[i] + (self.y_f[i] - y[i]) * np.exp(-h / self.tf[i])
        return tau


def closed_loop(plant, controller, q_d, x0, dt, steps, tau_eq, torque_limit=np.inf, control_every=1, disturbance=None):
    """The sampled-data loop of a Dahl plant (reference.plant_rhs, RK4) and an oracle controller.

    At each control instant the measurement ``y = q_d + e + w0`` is taken, the recorded
    controller state is the one before the step, ``τ = clip(controller.step(y, control_every·dt))``
    by the plant's limit and ``u = τ − tau_eq``; the plant takes RK4 steps of dt with τ and w held.
    The controller is reset at y(0). Returns t, x, c, u, tau with steps + 1 rows (the last row
    holds the torque returned at t_N).
    """
    n = len(q_d)
    q_d = np.asarray(q_d, dtype=float)
    limit = _joints(torque_limit, n)
    w_rows = (
        np.zeros((steps, 3 * n))
        if disturbance is None
        else np.broadcast_to(np.asarray(disturbance, dtype=float), (steps, 3 * n))
    )
    x = np.asarray(x0, dtype=float).copy()
    w0 = w_rows[0] if steps else np.zeros(3 * n)
    controller.reset(q_d + x[:n] + w0[:n])
    out = {k: [] for k in ("t", "x", "c", "u", "tau")}
    tau = np.zeros(n)
    c_rec = controller.state
    for k in range(steps + 1):
        w = w_rows[min(k, steps - 1)] if steps else np.zeros(3 * n)
        if k % control_every == 0:
            c_rec = controller.state
            y = q_d + x[:n] + w[:n]
            tau = np.clip(controller.step(y, control_every * dt), -limit, limit)
        out["t"].append(k * dt)
        out["x"].append(x.copy())
        out["c"].append(c_rec.copy())
        out["u"].append(tau - tau_eq)
        out["tau"].append(tau.copy())
        if k < steps:
            x = rk4_step(lambda s, tau=tau, w=w: plant_rhs(plant, q_d, s, tau, w), x, dt)
    return {k: np.array(v) for k, v in out.items()}
