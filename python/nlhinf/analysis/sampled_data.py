"""Sampled-data analysis of a loop as it runs (formulation §11): the plant linearized at q_d and held
by a zero-order hold over the controller period T, the controller as its implemented one-step map.

Plant (literal linearization, :mod:`nlhinf.design.linearization`): ẋ = A x + B u, e = C x, exactly
discretized with the hold, Φ = e^{AT}, Γ = ∫₀ᵀ e^{As} ds B. Controller: its C++ ``step`` linearized
by central differences around its state at rest at q_d,

    ξ_{k+1} = A_c ξ_k + B_c e_k,   u_k = τ_k − τ_eq = C_c ξ_k + D_c e_k,

which covers every family at once (RK4 or exponential H∞, PD, PID, friction observer) and is what
runs, integrator included. One optional extra sample of delay adds the state u_k ← u_{k−1}. The
loop is stable iff the spectral radius of the lifted matrix M is < 1 on the part the feedback can
reach: the literal plant conserves n quantities ℓ x (Dahl: F − σ1 q, formulation §4), and a
friction observer of gain 0 keeps its estimate: eigenvalue 1 with ℓ M = ℓ for any T. The radius is
taken on the invariant subspace where every such ℓ is 0 (:func:`conserved`).

Central differences: every map here is affine near rest up to terms that are products of two
state functions vanishing at rest (Coriolis, Dahl |v|F, M(q_d + ê)·Pξ): central differences are
exact for those up to rounding; with the step :data:`FD_STEP` the rest is O(h²) relative, and the
rounding of τ (≈ G(q_d), 10 N m) contributes eps·10/h ≈ 2e-9 N m/rad against gains of 1e2–1e5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize

from .. import _validate as check
from ..errors import ParameterError

#: Central-difference step [state units: rad, rad/s, N m] of the controller's one-step map.
FD_STEP = 1e-6
#: Relative tolerance of the largest stable period's bisection.
PERIOD_RTOL = 1e-4


@dataclass(frozen=True, eq=False)
class PlantModel:
    """ẋ = A x + B u, e = C x: the plant linearized at q_d (x = (e, v, s), u the torque deviation)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    _held: dict = field(default_factory=dict, repr=False)
    _conserved: list = field(default_factory=list, repr=False)

    def held(self, T: float):
        """(Φ, Γ) = :func:`zoh` (A, B, T), kept per T (a tuner asks for the same periods for every
        candidate)."""
        if T not in self._held:
            if len(self._held) > 4096:
                self._held.clear()
            self._held[T] = zoh(self.A, self.B, T)
        return self._held[T]

    def conserved(self) -> np.ndarray:
        """The plant's conserved rows ℓ[A, B] = 0 (:func:`conserved`), computed once."""
        if not self._conserved:
            self._conserved.append(_left_null(np.hstack([self.A, self.B]), PLANT_CONSERVED_TOL))
        return self._conserved[0]


@dataclass(frozen=True, eq=False)
class ControllerMap:
    """ξ+ = A ξ + B e, u = C ξ + D e: a controller's one-step map at period T."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    period: float


@dataclass(frozen=True)
class SampledDataReport:
    """What :func:`analyze` finds for one controller at its period.

    Attributes
    ----------
    period : float
        The controller period T [s] analysed.
    spectral_radius, spectral_radius_delayed : float
        Of the loop at T, without and with one extra sample of delay (< 1: stable).
    largest_stable_period, largest_stable_period_delayed : float
        The largest T [s] (controller re-built for each T) with the loop stable from small T up
        to it; inf when still stable at ``t_max``.
    delay_margin : int
        Extra samples of delay the loop at T tolerates (0: none; -1: unstable without delay).
    peak_gain, gamma : float or None
        H∞ designs only: the implemented loop's peak gain from the design's unit disturbances to
        its weighted outputs (on the synthesis model, with w held over each period), and γ.
    """

    period: float
    spectral_radius: float
    spectral_radius_delayed: float
    largest_stable_period: float
    largest_stable_period_delayed: float
    delay_margin: int
    peak_gain: float | None
    gamma: float | None


def zoh(A, B, T: float):
    """(Φ, Γ) = (e^{AT}, ∫₀ᵀ e^{As} ds B): the exact zero-order-hold discretization, from one
    exponential of [[A, B], [0, 0]] T."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    nx, nu = B.shape
    aug = np.zeros((nx + nu, nx + nu))
    aug[:nx, :nx], aug[:nx, nx:] = A, B
    e = scipy.linalg.expm(T * aug)
    return e[:nx, :nx], e[:nx, nx:]


def plant_model(plant, q_d) -> PlantModel:
    """The literal linearization of ``plant`` at ``q_d`` (analytic, :func:`nlhinf.design.linearize`)."""
    from ..design.linearization import linearize
    from ..design.problem import Problem

    lin = linearize(Problem(plant, q_d))
    n = plant.dof
    A = np.array(lin.A1_literal)[: 3 * n, : 3 * n]
    B = np.array(lin.B2_physical)[: 3 * n]
    C = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
    return PlantModel(A, B, C)


#: Conserved quantities: ℓ[A, B] = 0 of the analytic plant within 1e-12 of its largest entry
#: (exact zeros in practice); ℓ[A_c − I, B_c] = 0 of a controller's map within 1e-8 of
#: max(1, its largest entry) (a state nothing drives comes out of the differences to ~1e-10).
PLANT_CONSERVED_TOL, CONTROLLER_CONSERVED_TOL = 1e-12, 1e-8


def _left_null(M, tol: float) -> np.ndarray:
    u, s, _ = np.linalg.svd(M)
    s = np.concatenate([s, np.zeros(u.shape[0] - s.size)])
    return u[:, s <= tol * max(1.0, float(np.max(np.abs(M), initial=0.0)))].T


def conserved(plant: PlantModel, ctrl: ControllerMap, delay: int = 0) -> np.ndarray:
    """Rows ℓ of the loop's state (x, ξ, delay line) with ℓ M = ℓ for every T: the plant's ℓ[A, B] = 0
    (the literal plant's F − σ1 q) and the controller's ℓ[A_c − I, B_c] = 0 (a state nothing drives,
    e.g. a friction observer of gain 0), orthonormal."""
    nx, nxi, n = plant.A.shape[0], ctrl.A.shape[0], plant.B.shape[1]
    N = nx + nxi + delay * n
    lp = plant.conserved()
    lc = _left_null(np.hstack([ctrl.A - np.eye(nxi), ctrl.B]), CONTROLLER_CONSERVED_TOL) if nxi else np.zeros((0, 0))
    rows = np.zeros((lp.shape[0] + lc.shape[0], N))
    rows[: lp.shape[0], :nx] = lp
    if lc.size:
        rows[lp.shape[0] :, nx : nx + nxi] = lc
    return rows


def controller_map(controller, period: float) -> ControllerMap:
    """The one-step map of ``controller`` (a core controller built for / stepped at ``period``) by
    central differences around its state at rest at q_d (see the module docstring)."""
    q_d = np.asarray(controller.q_d, dtype=float)
    base = controller.copy()
    base.reset(q_d)
    xi0 = np.array(base.state, dtype=float)
    nxi, n = xi0.size, q_d.size

    def step(xi, e):
        c = controller.copy()
        if nxi:
            c.set_state(xi)
        else:
            c.reset(q_d)
        tau = np.asarray(c.step(q_d + e, period), dtype=float)
        return np.array(c.state, dtype=float), tau

    h = FD_STEP
    A, C = np.zeros((nxi, nxi)), np.zeros((n, nxi))
    B, D = np.zeros((nxi, n)), np.zeros((n, n))
    for j in range(nxi):
        d = np.zeros(nxi)
        d[j] = h
        (xp, tp), (xm, tm) = step(xi0 + d, np.zeros(n)), step(xi0 - d, np.zeros(n))
        A[:, j], C[:, j] = (xp - xm) / (2 * h), (tp - tm) / (2 * h)
    for j in range(n):
        d = np.zeros(n)
        d[j] = h
        (xp, tp), (xm, tm) = step(xi0, d), step(xi0, -d)
        B[:, j], D[:, j] = (xp - xm) / (2 * h), (tp - tm) / (2 * h)
    return ControllerMap(A, B, C, D, float(period))


def loop_matrix(plant: PlantModel, ctrl: ControllerMap, delay: int = 0) -> np.ndarray:
    """The lifted matrix of (x, ξ[, u_{k−1}, …]) with ``delay`` extra samples of delay."""
    Phi, Gam = plant.held(ctrl.period)
    C = plant.C
    nx, nxi, n = Phi.shape[0], ctrl.A.shape[0], plant.B.shape[1]
    N = nx + nxi + delay * n
    M = np.zeros((N, N))
    # u_k = C_c ξ + D_c C x  (the torque computed at k)
    u_row = np.zeros((n, N))
    u_row[:, :nx], u_row[:, nx : nx + nxi] = ctrl.D @ C, ctrl.C
    M[:nx, :nx] = Phi
    M[nx : nx + nxi, :nx] = ctrl.B @ C
    M[nx : nx + nxi, nx : nx + nxi] = ctrl.A
    if delay == 0:
        M[:nx] += Gam @ u_row
        return M
    # u applied = the oldest stored; the stored line shifts by one
    start = nx + nxi
    M[:nx, start + (delay - 1) * n : start + delay * n] = Gam
    M[start : start + n] = u_row
    for i in range(1, delay):
        M[start + i * n : start + (i + 1) * n, start + (i - 1) * n : start + i * n] = np.eye(n)
    return M


def spectral_radius(plant: PlantModel, ctrl: ControllerMap, delay: int = 0) -> float:
    """Spectral radius of the loop on the invariant subspace where its conserved quantities
    (:func:`conserved`) are 0; a Jordan block at 1 (growth) keeps its eigenvalue 1 there."""
    M = loop_matrix(plant, ctrl, delay)
    L = conserved(plant, ctrl, delay)
    if L.shape[0]:
        Q = scipy.linalg.null_space(L)
        M = Q.T @ M @ Q
    return float(np.max(np.abs(np.linalg.eigvals(M)))) if M.size else 0.0


def largest_stable_period(
    map_at, plant: PlantModel, *, delay: int = 0, t_min: float = 1e-5, t_max: float = 1.0, rtol: float = PERIOD_RTOL
):
    """The largest T in [t_min, t_max] up to which the loop is stable, from ``map_at(T)`` (the
    controller's map re-built for T, or None where the controller cannot run at T, which counts as
    unstable): geometric growth by 1.25 from t_min to the first unstable T, then bisection to
    ``rtol`` (default :data:`PERIOD_RTOL`). 0 if unstable at t_min; inf if stable at t_max."""

    def stable(T):
        ctrl = map_at(T)
        return ctrl is not None and spectral_radius(plant, ctrl, delay) < 1.0

    if not stable(t_min):
        return 0.0
    lo = t_min
    while True:
        hi = min(lo * 1.25, t_max)
        if not stable(hi):
            break
        if hi >= t_max:
            return float("inf")
        lo = hi
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def discrete_peak_gain(A, B, C, D, T: float, points: int = 1500) -> float:
    """max over ω in (0, π/T] of the largest singular value of C (e^{jωT} I − A)⁻¹ B + D: a
    log-frequency sweep refined by a bounded 1-D search around the largest sample."""
    n = A.shape[0]
    eye = np.eye(n)

    def gain(w):
        z = np.exp(1j * w * T)
        return float(np.linalg.svd(C @ np.linalg.solve(z * eye - A, B) + D, compute_uv=False)[0])

    ws = np.logspace(np.log10(1e-4), np.log10(np.pi / T), points)
    gs = np.array([gain(w) for w in ws])
    i = int(np.argmax(gs))
    lo, hi = ws[max(i - 1, 0)], ws[min(i + 1, points - 1)]
    res = scipy.optimize.minimize_scalar(lambda w: -gain(w), bounds=(lo, hi), method="bounded")
    return max(float(gs[i]), -float(res.fun))


def weighted_peak_gain(regulator, period: float | None = None) -> float:
    """The implemented loop's peak gain from the design's unit disturbances w = (w0, w1, w2) to its
    weighted outputs z (the γ channels), on the synthesis model (the leak of formulation §5 keeps
    it finite), the plant ZOH-discretized with w held over each period and the regulator as its
    one-step map at ``period`` (default its own)."""
    design = regulator.design
    if design is None:
        raise ParameterError("regulator", regulator, "needs a design (HinfRegulator(design)) for its weighted channels")
    T = regulator.period if period is None else period
    if T is None:
        raise ParameterError("period", None, "give the period of an RK4 regulator without one")
    m = design.model
    n, n3 = m.dof, 3 * m.dof
    wt = m.weights
    ctrl = controller_map(regulator, T)
    A = np.array(m.A1)[:n3, :n3]
    Bw = np.array(m.B1)[:n3, :n3]
    Bu = np.array(m.B2)[:n3] * wt.u[None, :]
    Phi, G = zoh(A, np.hstack([Bu, Bw]), T)
    Gu, Gw = G[:, :n], G[:, n:]
    Ce = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
    Dy = np.hstack([np.diag(wt.noise), np.zeros((n, 2 * n))])  # y − q_d = e + W_n w0
    nxi = ctrl.A.shape[0]
    Acl = np.block([[Phi + Gu @ ctrl.D @ Ce, Gu @ ctrl.C], [ctrl.B @ Ce, ctrl.A]])
    Bcl = np.vstack([Gw + Gu @ ctrl.D @ Dy, ctrl.B @ Dy])
    C1, D12 = np.array(m.C1), np.array(m.D12)
    # z = C1 [x; σ] + D12 W_u u, u = C_c ξ + D_c (e + W_n w0), σ the regulator's integral
    Ccl = np.zeros((C1.shape[0], n3 + nxi))
    Ccl[:, :n3] = C1[:, :n3]
    if m.integral:
        Ccl[:, n3 + n3 :] += C1[:, n3:]
    Ku = D12 @ np.diag(wt.u)
    Ccl[:, :n3] += Ku @ ctrl.D @ Ce
    Ccl[:, n3:] += Ku @ ctrl.C
    Dcl = Ku @ ctrl.D @ Dy
    return discrete_peak_gain(Acl, Bcl, Ccl, Dcl, T)


def _rebuilder(controller):
    """T ↦ the controller for period T: re-built (at_period) when it has a period, else itself."""
    if getattr(controller, "period", None) is not None:
        return controller.at_period
    return lambda T: controller


def at_rest(controller):
    """The controller whose loop is analysed at q_d: past its move (r = q_d) a tracking wrapper
    adds nothing to its inner controller (control/tracking.hpp), so the loop there is the inner's."""
    from ..control.tracking import Tracking

    return controller.inner if isinstance(controller, Tracking) else controller


def _map_builder(controller):
    """T ↦ the controller's one-step map at T, or None where it cannot run at T: an RK4 regulator
    refuses a step beyond its own stability (rk4_dt_limit)."""
    at = _rebuilder(controller)
    limit = getattr(controller, "rk4_dt_limit", math.inf) if getattr(controller, "period", None) is None else math.inf
    return lambda t: controller_map(at(t), t) if t <= limit else None


def stable_period_ratio(controller, plant=None, *, period: float, delay: int = 1, up_to: float) -> float:
    """The largest stable period of ``controller``'s loop with ``delay`` extra samples, as a
    multiple of ``period``, searched up to ``up_to`` × period (returned when still stable there)
    to 1 % (a tuning constraint: cheaper than :func:`analyze`, and no sharper than it needs).

    ``plant``: a Plant (linearized at the controller's q_d), a :class:`PlantModel` (reused: its
    held matrices are kept per period), or None (the controller's model). The search starts at
    period/2 (the design runs at ``period``; below it nothing is asked); a design unstable there
    gets 0.
    """
    T = check.positive(period, "period")
    up_to = check.positive(up_to, "up_to")
    controller = at_rest(controller)
    if isinstance(plant, PlantModel):
        model = plant
    else:
        model = plant_model(controller.model if plant is None else plant, controller.q_d)
    largest = largest_stable_period(
        _map_builder(controller), model, delay=delay, t_min=T / 2, t_max=up_to * T, rtol=1e-2
    )
    return min(largest / T, up_to)


def analyze(
    controller, plant=None, *, period: float | None = None, t_max: float = 0.1, max_delay: int = 20
) -> SampledDataReport:
    """The sampled-data margins of ``controller`` on ``plant`` (default: its own model) at q_d.

    Parameters
    ----------
    controller : Controller
        Any core controller; one built for a period is re-built for each T analysed.
    plant : Plant, optional
        The plant to linearize (default: the controller's model).
    period : float, optional
        The controller period [s] (default: the controller's own, else 1 ms).
    t_max : float
        Upper end of the search for the largest stable period [s].
    max_delay : int
        Largest number of extra samples of delay tried for the delay margin.

    Returns
    -------
    SampledDataReport
    """
    from ..control.base import Controller

    if not isinstance(controller, Controller):
        raise TypeError(f"controller={controller!r}: must be a controller (HinfRegulator, PDGravity, ...)")
    controller = at_rest(controller)
    plant = controller.model if plant is None else plant
    T = period if period is not None else (getattr(controller, "period", None) or 1e-3)
    T = check.positive(T, "period")
    t_max = check.positive(t_max, "t_max")
    max_delay = check.integer(max_delay, "max_delay", minimum=0, maximum=1000)
    model = plant_model(plant, controller.q_d)
    at = _rebuilder(controller)
    map_at = _map_builder(controller)
    ctrl = map_at(T)
    rho0 = rho1 = math.inf  # a controller that cannot run at T (RK4 beyond its limit)
    margin = -1
    if ctrl is not None:
        rho0, rho1 = spectral_radius(model, ctrl, 0), spectral_radius(model, ctrl, 1)
        for d in range(max_delay + 1):
            if spectral_radius(model, ctrl, d) >= 1.0:
                break
            margin = d
    gamma = getattr(controller, "gamma", None)
    peak = weighted_peak_gain(at(T), T) if getattr(controller, "design", None) is not None else None
    return SampledDataReport(
        period=T,
        spectral_radius=rho0,
        spectral_radius_delayed=rho1,
        largest_stable_period=largest_stable_period(map_at, model, t_max=t_max),
        largest_stable_period_delayed=largest_stable_period(map_at, model, delay=1, t_max=t_max),
        delay_margin=margin,
        peak_gain=peak,
        gamma=None if peak is None or gamma is None else float(gamma),
    )


__all__ = [
    "FD_STEP",
    "PERIOD_RTOL",
    "PLANT_CONSERVED_TOL",
    "CONTROLLER_CONSERVED_TOL",
    "PlantModel",
    "ControllerMap",
    "SampledDataReport",
    "zoh",
    "conserved",
    "plant_model",
    "controller_map",
    "loop_matrix",
    "spectral_radius",
    "largest_stable_period",
    "stable_period_ratio",
    "discrete_peak_gain",
    "weighted_peak_gain",
    "analyze",
]
