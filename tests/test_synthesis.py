"""Tests of the synthesis: linearization, Riccati equations (13)–(14), γ-iteration, diagnosis.

Expected values come from hand derivations written out here (closed-form Riccati solutions),
from independent solvers (SLICOT's sb10ad and ab13dd via slycot, scipy's CARE solver), from
finite differences of the reference plant, or from the paper's printed text; never from the
code under test.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
import scipy.linalg as sla

from nlhinf.errors import (GammaRangeError, GammaTooSmallError, InfeasibleProblemError,
                           ParameterError)
from nlhinf.linearization import linearize
from nlhinf.params import PAPER_Q_DESIRED, ArmParams, PlantParams
from nlhinf.riccati import solve_observer_are, solve_state_feedback_are
from nlhinf.synthesis import (check_stabilizability_detectability, gamma_iteration, residuals_of,
                              synthesize)

slycot = pytest.importorskip("slycot")

PAPER = PlantParams()
QD = np.array(PAPER_Q_DESIRED)
RHO, GAMMA, EPS = 1.45, 350.0, 0.8          # the paper's study
OTHER = PlantParams(arm=ArmParams(m11=3.0, m12=0.5, m22=1.0, b=0.4, g1=10.0, g2=3.0))


@pytest.fixture(scope="module")
def paper_design():
    return synthesize(PAPER, QD, RHO, GAMMA, EPS)


@pytest.fixture(scope="module")
def paper_search():
    return gamma_iteration(PAPER, QD, RHO, EPS)


def sym_eigs(M):
    return np.linalg.eigvalsh(0.5 * (M + M.T))


# ------------------------------------------------------------------------------ linearization

def _cpp_rhs_module(plant):
    """The C++ plant rhs with the reference's call signature (for the finite-difference test)."""
    from types import SimpleNamespace

    from nlhinf import reference
    from nlhinf.core import core_plant

    cpp = core_plant(plant)
    return SimpleNamespace(gravity=reference.gravity,
                           plant_rhs=lambda _plant, q_d, x, tau, w: cpp.rhs(q_d, x, tau, w))


@pytest.mark.parametrize("implementation", ["python", "c++"])
@pytest.mark.parametrize("plant", [PAPER, OTHER], ids=["paper", "other-arm"])
@pytest.mark.parametrize("q_d", [QD, np.array([-1.2, 2.0])], ids=["paper-qd", "other-qd"])
def test_linearization_matches_finite_differences_of_reference_rhs(plant, q_d, implementation):
    ref = pytest.importorskip("nlhinf.reference") if implementation == "python" else _cpp_rhs_module(plant)
    model = linearize(plant, q_d, rho=RHO, v_bar=0.0)
    tau0 = ref.gravity(plant.arm, q_d)            # τ = G(q_d) + u, formulation (27)
    x0, w0 = np.zeros(6), np.zeros(6)
    h = 1e-6

    def jac(f, size):
        cols = []
        for j in range(size):
            d = np.zeros(size)
            d[j] = h
            cols.append((f(d) - f(-d)) / (2 * h))
        return np.column_stack(cols)

    A_fd = jac(lambda dx: ref.plant_rhs(plant, q_d, x0 + dx, tau0, w0), 6)
    B2_fd = jac(lambda du: ref.plant_rhs(plant, q_d, x0, tau0 + du, w0), 2)
    B1_fd = jac(lambda dw: ref.plant_rhs(plant, q_d, x0, tau0, w0 + dw), 6)
    for analytic, fd in ((model.A1_literal, A_fd), (model.B2, B2_fd), (model.B1, B1_fd)):
        np.testing.assert_allclose(analytic, fd, rtol=1e-6, atol=1e-7 * np.max(np.abs(fd)))
    # v_bar = 0 is the literal linearization: no leak at all.
    np.testing.assert_array_equal(model.A1, model.A1_literal)


def test_leak_is_sigma1_vbar_over_fc_only_in_the_dahl_block():
    fr = PAPER.friction
    v_bar = 0.05
    model = linearize(PAPER, QD, RHO, v_bar)
    expected = np.array([fr.sigma1[0] * v_bar / fr.fc[0], fr.sigma1[1] * v_bar / fr.fc[1]])
    diff = model.A1 - model.A1_literal
    np.testing.assert_allclose(np.diag(diff[4:, 4:]), -expected, rtol=1e-15)
    diff[4:, 4:] -= np.diag(np.diag(diff[4:, 4:]))
    assert np.all(diff == 0.0)
    # Per-joint v_bar.
    m2 = linearize(PAPER, QD, RHO, (0.05, 0.2))
    np.testing.assert_allclose(m2.leak, [0.05 / 5.0, 0.2 / 1.0], rtol=1e-15)


def test_linear_model_labels_and_assumption_A3():
    m = linearize(PAPER, QD, RHO)
    assert m.state_labels == ("e1", "e2", "v1", "v2", "F1", "F2")
    assert m.disturbance_labels == ("w0_1", "w0_2", "w1_1", "w1_2", "w2_1", "w2_2")
    assert m.C1.shape == (4, 6) and m.D12.shape == (4, 2) and m.C2.shape == (2, 6)
    assert m.D21.shape == (2, 6) and m.B1.shape == (6, 6) and m.B2.shape == (6, 2)
    np.testing.assert_array_equal(m.C1.T @ m.D12, 0.0)            # h1ᵀ k12 = 0
    np.testing.assert_array_equal(m.D12.T @ m.D12, np.eye(2))     # k12ᵀ k12 = I
    np.testing.assert_array_equal(m.B1 @ m.D21.T, 0.0)            # k21 g1ᵀ = 0
    np.testing.assert_array_equal(m.D21 @ m.D21.T, np.eye(2))     # k21 k21ᵀ = I
    np.testing.assert_array_equal(m.C1[2:, :2], RHO * np.eye(2))
    with pytest.raises(ValueError):
        m.A1[0, 0] = 1.0                                           # read-only


# --------------------------------------------------------------- closed-form Riccati solutions

def test_scalar_plant_closed_form_P_and_Z():
    # ẋ = a x + b1 w + b2 u, z = [u; c x], y = c2 x + ...; all scalars.
    a, b1, b2, c, c2, g, eps = 0.7, 2.0, 1.5, 1.2, 0.8, 5.0, 0.3
    # (13): 2ap + c² + ε + p²(b1²/γ² − b2²) = 0. With r = b2² − b1²/γ² > 0, q = c² + ε:
    # r p² − 2a p − q = 0, stabilizing root p = (a + √(a² + rq))/r, closed loop −√(a² + rq).
    r, q = b2**2 - b1**2 / g**2, c**2 + eps
    p = (a + math.sqrt(a**2 + r * q)) / r
    s13 = solve_state_feedback_are([[a]], [[b1]], [[b2]], [[c]], g, eps)
    assert s13.ok, s13.reason
    assert s13.X[0, 0] == pytest.approx(p, rel=1e-13)
    assert s13.closed_loop_eigenvalues[0].real == pytest.approx(-math.sqrt(a**2 + r * q), rel=1e-12)
    # (14): Aε = a + b1² p/γ², s = c2² − b2² p²/γ²: −s z² + 2Aε z + b1² + ε = 0,
    # z = (Aε + √(Aε² + s(b1² + ε)))/s, closed loop Aε − s z = −√(Aε² + s(b1² + ε)).
    a_eps = a + b1**2 * p / g**2
    s_ = c2**2 - b2**2 * p**2 / g**2
    assert s_ > 0
    z = (a_eps + math.sqrt(a_eps**2 + s_ * (b1**2 + eps))) / s_
    s14 = solve_observer_are([[a]], [[b1]], [[b2]], [[c2]], [[p]], g, eps)
    assert s14.ok, s14.reason
    assert s14.X[0, 0] == pytest.approx(z, rel=1e-12)
    assert s14.closed_loop_eigenvalues[0].real == pytest.approx(
        -math.sqrt(a_eps**2 + s_ * (b1**2 + eps)), rel=1e-12)


def test_scalar_state_feedback_gamma_star_closed_form():
    # Stable a < 0: the discriminant a² + rq ≥ 0 iff b1²/γ² ≤ b2² + a²/q, and then p > 0 even for
    # r < 0. So C1 holds iff γ > γc = b1/√(b2² + a²/q). Here a = −1, b1 = 2, b2 = 1, q = 1: γc = √2.
    gc = math.sqrt(2.0)
    above = solve_state_feedback_are([[-1.0]], [[2.0]], [[1.0]], [[1.0]], gc * 1.001, 0.0)
    below = solve_state_feedback_are([[-1.0]], [[2.0]], [[1.0]], [[1.0]], gc * 0.999, 0.0)
    assert above.ok and above.X[0, 0] > 0
    assert not below.ok and "imaginary axis" in below.reason and below.condition == "C1"
    # Unstable a = +1: for r < 0 the stabilizing root p = (a + √(a² + rq))/r is negative, so
    # C1 needs r > 0, i.e. γ > b1/b2 = 2; between √2 and 2, P exists but P < 0.
    ok = solve_state_feedback_are([[1.0]], [[2.0]], [[1.0]], [[1.0]], 2.01, 0.0)
    neg = solve_state_feedback_are([[1.0]], [[2.0]], [[1.0]], [[1.0]], 1.9, 0.0)
    r = 1.0 - 4.0 / 1.9**2
    assert ok.ok
    assert not neg.ok and "positive semidefinite" in neg.reason
    assert neg.X[0, 0] == pytest.approx((1.0 + math.sqrt(1.0 + r)) / r, rel=1e-10)
    # The same with ε > 0, where P must be positive definite: q = 1 + ε.
    eps = 0.1
    neg = solve_state_feedback_are([[1.0]], [[2.0]], [[1.0]], [[1.0]], 1.9, eps)
    assert not neg.ok and "positive definite" in neg.reason
    assert neg.X[0, 0] == pytest.approx((1.0 + math.sqrt(1.0 + r * (1 + eps))) / r, rel=1e-10)


def test_double_integrator_closed_form():
    # (13) with A = [[0,1],[0,0]], B2 = [0;1], B1 = [0;b] (so R = −(1 − b²/γ²) B2B2ᵀ),
    # Q = diag(Q11, Q22). With r = 1 − b²/γ² the three scalar equations are
    # −r p2² + Q11 = 0,  p1 − r p2 p3 = 0,  2 p2 − r p3² + Q22 = 0.
    A = [[0.0, 1.0], [0.0, 0.0]]
    b, g, eps = 1.5, 4.0, 0.1
    C1 = np.diag([2.0, 0.5])
    Q11, Q22 = 4.0 + eps, 0.25 + eps
    r = 1.0 - b**2 / g**2
    p2 = math.sqrt(Q11 / r)
    p3 = math.sqrt((2.0 * p2 + Q22) / r)
    p1 = r * p2 * p3
    s = solve_state_feedback_are(A, [[0.0], [b]], [[0.0], [1.0]], C1, g, eps)
    assert s.ok, s.reason
    np.testing.assert_allclose(s.X, [[p1, p2], [p2, p3]], rtol=1e-12)
    # (14) with P = 0 (then Aε = A and the γ term vanishes): the Kalman filter of the double
    # integrator measured in position, C2 = [1, 0], Q = B1B1ᵀ + εI = diag(Q11, Q22):
    # 2 z2 + Q11 − z1² = 0, z3 − z1 z2 = 0, Q22 − z2² = 0.
    B1 = np.diag([0.7, 1.3])
    Q11, Q22 = 0.49 + eps, 1.69 + eps
    z2 = math.sqrt(Q22)
    z1 = math.sqrt(2.0 * z2 + Q11)
    s = solve_observer_are(A, B1, [[0.0], [1.0]], [[1.0, 0.0]], np.zeros((2, 2)), g, eps)
    assert s.ok, s.reason
    np.testing.assert_allclose(s.X, [[z1, z2], [z2, z1 * z2]], rtol=1e-12)


# ----------------------------------------------------------------- ε = 0: the DGKF cross-checks

def sb10ad_gamma(model):
    """γ_opt of the leaky linear plant by SLICOT sb10ad (job=1: bisection only; job=3 would
    add a slow downward scan in steps of 0.1). Its gtol is absolute, so a coarse run from
    γ = 1e3 is refined by a second run from twice its estimate with gtol = 1e-9 of it.
    Returns γ_opt, the gtol used, and sb10ad's Riccati condition estimates rcond."""
    B = np.hstack([model.B1, model.B2])
    C = np.vstack([model.C1, model.C2])
    D = np.zeros((6, 8))
    D[:4, 6:] = model.D12
    D[4:, :6] = model.D21
    coarse = slycot.sb10ad(6, 8, 6, 2, 2, 1e3, model.A1, B, C, D, job=1, gtol=1e-6)[0]
    gtol = 1e-9 * coarse
    out = slycot.sb10ad(6, 8, 6, 2, 2, 2.0 * coarse, model.A1, B, C, D, job=1, gtol=gtol)
    return out[0], gtol, out[-1]


@pytest.mark.parametrize("plant,rho,binding", [
    (PAPER, RHO, "C1"),               # the X-Riccati (13) limits γ*
    (PAPER, 100.0, "C2"),             # (14), i.e. the coupling ρ(XY) < γ², limits γ*
    (PAPER.scaled(1e3), RHO, "C1"),   # badly scaled coefficients
], ids=["paper", "rho100", "scaled1e3"])
def test_gamma_star_at_eps0_equals_sb10ad(plant, rho, binding):
    rtol = 1e-6
    search = gamma_iteration(plant, QD, rho, 0.0, rtol=rtol)
    assert search.converged and search.failed_condition == binding
    g_sb, gtol, rcond = sb10ad_gamma(linearize(plant, QD, rho))
    assert np.all(rcond[2:] > 1e-13)          # sb10ad's own Riccati solves were meaningful
    # Our γ* is the upper end of a bracket of relative width ≤ rtol around the true value;
    # sb10ad's is within ± its gtol.
    tol_sb = 2.0 * gtol / g_sb
    assert -tol_sb <= search.gamma_star / g_sb - 1.0 <= rtol + tol_sb


def test_eps0_solutions_are_dgkf_X_and_Y_of_scipy():
    # At ε = 0, P is the DGKF X and Z = Y (I − γ⁻²XY)⁻¹, with X and Y from scipy's own CARE
    # solver (indefinite R) and the coupling condition ρ(XY) < γ².
    m = linearize(PAPER, QD, RHO)
    g = 8.0
    d = synthesize(PAPER, QD, RHO, g, 0.0)
    R = np.diag([-g**2] * 6 + [1.0] * 2)
    X = sla.solve_continuous_are(m.A1, np.hstack([m.B1, m.B2]), m.C1.T @ m.C1, R)
    R = np.diag([-g**2] * 4 + [1.0] * 2)
    Y = sla.solve_continuous_are(m.A1.T, np.hstack([m.C1.T, m.C2.T]), m.B1 @ m.B1.T, R)
    assert max(abs(np.linalg.eigvals(X @ Y))) < g**2
    np.testing.assert_allclose(d.P, X, rtol=1e-8, atol=1e-10 * np.abs(X).max())
    Z_dgkf = Y @ np.linalg.inv(np.eye(6) - X @ Y / g**2)
    np.testing.assert_allclose(d.Z, Z_dgkf, rtol=1e-7, atol=1e-9 * np.abs(Z_dgkf).max())


def test_gamma_star_where_sb10ad_is_unreliable_is_confirmed_by_scipy():
    # With a large leak (v̄ = 1) γ* is set by the Y-Riccati of DGKF (C2 fails below it). There
    # sb10ad's bisection reports a smaller γ (its Y "solutions" have rcond ~ 1e-16), so check
    # against scipy instead: just above our γ* scipy's Y solves its equation; just below, what
    # it returns does not (or it raises).
    m = linearize(PAPER, QD, RHO, 1.0)
    s = gamma_iteration(PAPER, QD, RHO, 0.0, v_bar=1.0, rtol=1e-6)
    assert s.failed_condition == "C2"

    def y_residual(g):
        R = np.diag([-g**2] * 4 + [1.0] * 2)
        try:
            Y = sla.solve_continuous_are(m.A1.T, np.hstack([m.C1.T, m.C2.T]), m.B1 @ m.B1.T, R)
        except np.linalg.LinAlgError:
            return math.inf
        F = m.A1 @ Y + Y @ m.A1.T + m.B1 @ m.B1.T + Y @ (m.C1.T @ m.C1 / g**2 - m.C2.T @ m.C2) @ Y
        return np.linalg.norm(F) / np.linalg.norm(m.B1 @ m.B1.T)

    assert y_residual(s.gamma_star * (1 + 1e-3)) < 1e-12
    assert y_residual(s.gamma_star * (1 - 1e-3)) > 1e-8
    d = s.design(s.gamma_star * (1 + 1e-3))
    assert closed_loop_hinf_norm(d) < d.gamma


def closed_loop_hinf_norm(d):
    """‖T_zw‖∞ of the synthesis model with the linearized controller, by SLICOT ab13dd."""
    m, g = d.model, d.gamma
    K, L = d.state_feedback_gain, d.observer_gain
    A_obs = m.A1 + (m.B1 @ m.B1.T / g**2) @ d.P + m.B2 @ K - L @ m.C2
    A = np.block([[m.A1, m.B2 @ K], [L @ m.C2, A_obs]])
    B = np.vstack([m.B1, L @ m.D21])
    C = np.hstack([m.C1, m.D12 @ K])
    return slycot.ab13dd("C", "I", "S", "Z", 12, 6, 4, A, np.eye(12), B, C, np.zeros((4, 6)))[0]


def test_design_attains_its_gamma():
    # ε = 0 just above γ*: the central controller has ‖T_zw‖∞ < γ (bounded real lemma),
    # and it cannot beat the optimum by more than the bisection tolerance.
    search = gamma_iteration(PAPER, QD, RHO, 0.0, rtol=1e-5)
    d = search.design(search.gamma_star * 1.01)
    norm = closed_loop_hinf_norm(d)
    assert search.gamma_star * (1 - 1e-4) < norm < d.gamma
    # The paper's design (ε = 0.8, γ = 350) also has L2-gain < γ on the synthesis model.
    assert closed_loop_hinf_norm(synthesize(PAPER, QD, RHO, GAMMA, EPS)) < GAMMA


# ------------------------------------------------------------------------ the paper's setting

def test_paper_setting_design_is_verified(paper_design):
    d = paper_design
    m = d.model
    P, Z = d                                                      # unpacks as (P, Z)
    assert P is d.P and Z is d.Z
    g, eps, I6 = GAMMA, EPS, np.eye(6)
    # Residuals of (13) and (14) written out here, relative to ‖Q‖.
    r13 = P @ m.A1 + m.A1.T @ P + m.C1.T @ m.C1 + P @ (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P + eps * I6
    A_eps = m.A1 + m.B1 @ m.B1.T @ P / g**2
    r14 = (A_eps @ Z + Z @ A_eps.T + m.B1 @ m.B1.T
           + Z @ (P @ m.B2 @ m.B2.T @ P / g**2 - m.C2.T @ m.C2) @ Z + eps * I6)
    assert np.linalg.norm(r13) / np.linalg.norm(m.C1.T @ m.C1 + eps * I6) < 1e-10
    assert np.linalg.norm(r14) / np.linalg.norm(m.B1 @ m.B1.T + eps * I6) < 1e-10
    assert d.residual_P < 1e-10 and d.residual_Z < 1e-10
    assert np.allclose(P, P.T, rtol=0, atol=0) and np.allclose(Z, Z.T, rtol=0, atol=0)
    assert sym_eigs(P)[0] > 0 and sym_eigs(Z)[0] > 0
    c1 = m.A1 + (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P
    c2 = A_eps - Z @ (m.C2.T @ m.C2 - P @ m.B2 @ m.B2.T @ P / g**2)
    assert np.linalg.eigvals(c1).real.max() < 0 and np.linalg.eigvals(c2).real.max() < 0
    np.testing.assert_allclose(np.sort_complex(d.c1_eigenvalues), np.sort_complex(np.linalg.eigvals(c1)),
                               rtol=1e-10)
    np.testing.assert_allclose(d.state_feedback_gain, -m.B2.T @ P, rtol=1e-15)
    np.testing.assert_allclose(d.observer_gain, Z @ m.C2.T, rtol=1e-15)
    assert d.closed_loop_eigenvalues.shape == (12,) and d.closed_loop_eigenvalues.real.max() < 0
    assert (d.gamma, d.eps, d.rho, d.v_bar) == (GAMMA, EPS, RHO, 0.05)
    np.testing.assert_allclose(residuals_of(P, Z, m, g, eps), (d.residual_P, d.residual_Z),
                               rtol=1e-3, atol=1e-15)


def test_literal_loop_keeps_the_conserved_dahl_modes(paper_design):
    # With the leak-free A1 in plant and observer, ℓ = [−σ1, 0, I] still has ℓA1 = 0 and
    # ℓB2 = 0, so [ℓ, 0] is a left eigenvector of the closed loop for s = 0, once per joint.
    eigs = paper_design.closed_loop_eigenvalues_literal
    assert np.sum(np.abs(eigs) < 1e-10) == 2
    assert np.sum(np.abs(paper_design.closed_loop_eigenvalues) < 1e-6) == 0


PRINTED_P = np.array([
    [6.129, 0.0, 0.0, 0.743, 0.0, 0.0], [0.0, 9.93, 2.977, 0.0, 1.952, 0.758],
    [0.0, 2.977, 1.466, 0.0, 0.795, 0.352], [0.743, 0.0, 0.0, 0.182, 0.0, 0.0],
    [0.0, 1.952, 0.795, 0.0, 0.495, 0.203], [0.0, 0.758, 0.352, 0.0, 0.203, 0.088]])
PRINTED_Z = np.array([
    [40.55, 0.0, 0.0, 139.69, 0.0, 0.0], [0.0, 890.83, 234.12, 0.0, 313.53, 92.61],
    [0.0, 234.12, 152.61, 0.0, 51.22, 95.02], [139.69, 0.0, 0.0, 504.28, 0.0, 0.0],
    [0.0, 313.53, 51.22, 0.0, 132.20, -13.57], [0.0, 92.61, 95.02, 0.0, -13.57, 117.59]])


@pytest.mark.parametrize("order", [("e1", "e2", "v1", "v2", "F1", "F2"),
                                   ("e1", "v1", "F1", "e2", "v2", "F2")], ids=["blocks", "joints"])
@pytest.mark.parametrize("v_bar", [0.05, 0.0])
def test_printed_P_Z_do_not_solve_13_14(order, v_bar):
    m = linearize(PAPER, QD, RHO, v_bar)
    idx = [m.state_labels.index(label) for label in order]   # printed index -> model index
    perm = np.zeros((6, 6))
    perm[idx, range(6)] = 1.0
    P, Z = perm @ PRINTED_P @ perm.T, perm @ PRINTED_Z @ perm.T
    r13, r14 = residuals_of(P, Z, m, GAMMA, EPS)
    assert r13 > 1.0 and r14 > 1.0            # a solution would give ~1e-15
    # Sanity: the paper's (smallest eigenvalue ≈ 9.1e-4) P is positive definite as printed.
    assert sym_eigs(PRINTED_P)[0] == pytest.approx(9.1e-4, rel=0.01)


# ------------------------------------------------------------------------------ γ-iteration

def test_gamma_iteration_history_and_bracket(paper_search):
    s = paper_search
    assert s.converged and s.gamma_star / s.gamma_lower - 1.0 <= 1e-4
    assert s.iterations <= 100 and len(s.history) > s.iterations
    for t in s.history:
        assert t.passed == (t.gamma >= s.gamma_star)          # one threshold, no exceptions
        if not t.passed:
            assert t.condition in ("C1", "C2") and t.reason.startswith(t.condition)
    fails = [t for t in s.history if not t.passed]
    assert fails and max(t.gamma for t in fails) == s.gamma_lower
    # The paper reports γ* ≈ 100 for this setting; it is of that order here.
    assert 50.0 < s.gamma_star < 150.0


def test_gamma_iteration_with_range_tolerance_and_iteration_bound(paper_search):
    s = gamma_iteration(PAPER, QD, RHO, EPS, gamma_range=(10.0, 1000.0), rtol=1e-6)
    assert s.history[0].gamma == 1000.0 and s.history[1].gamma == 10.0
    assert s.converged and s.gamma_star / s.gamma_lower - 1.0 <= 1e-6
    assert abs(s.gamma_star / paper_search.gamma_star - 1.0) <= 1e-4 + 1e-6
    short = gamma_iteration(PAPER, QD, RHO, EPS, gamma_range=(10.0, 1000.0), max_iter=3)
    assert short.iterations == 3 and not short.converged and len(short.history) == 5
    low = gamma_iteration(PAPER, QD, RHO, EPS, gamma_range=(200.0, 1000.0))
    assert low.gamma_star == 200.0 and low.gamma_lower is None
    with pytest.raises(GammaRangeError) as info:
        gamma_iteration(PAPER, QD, RHO, EPS, gamma_range=(1.0, 20.0))
    assert info.value.condition == "C1" and "gamma_range" in str(info.value)


def test_design_just_below_gamma_star_raises_gamma_too_small(paper_search):
    g = paper_search.gamma_lower * (1 - 1e-3)
    with pytest.raises(GammaTooSmallError) as info:
        synthesize(PAPER, QD, RHO, g, EPS)
    err = info.value
    assert err.condition == paper_search.failed_condition == "C1"
    assert err.gamma == g
    assert err.gamma_star == pytest.approx(paper_search.gamma_star, rel=2e-4)
    assert "C1" in str(err) and f"{err.gamma_star:.6g}" in str(err)


def test_conditioning_is_reported_near_gamma_star():
    s = gamma_iteration(PAPER, QD, RHO, EPS, rtol=1e-8)
    near = s.design(s.gamma_star)
    far = s.design(GAMMA)
    assert near.residual_P < 1e-10 and near.residual_Z < 1e-10
    # The binding C1 degenerates as γ ↓ γ*: the Hamiltonian of (13) approaches the imaginary
    # axis and the closed loop of C1 loses its margin; far from γ* both are much larger.
    assert near.conditioning["axis_gap_P"] < 1e-3 * far.conditioning["axis_gap_P"]
    assert near.conditioning["margin_C1"] < 1e-3 * far.conditioning["margin_C1"]
    assert near.conditioning["margin_C1"] > 0


# ---------------------------------------------------------------------------------- diagnosis

@pytest.mark.parametrize("call", ["gamma_iteration", "synthesize"])
def test_literal_plant_is_diagnosed_fast(call):
    t0 = time.perf_counter()
    with pytest.raises(InfeasibleProblemError) as info:
        if call == "gamma_iteration":
            gamma_iteration(PAPER, QD, RHO, EPS, v_bar=0.0)
        else:
            synthesize(PAPER, QD, RHO, GAMMA, EPS, v_bar=0.0)
    assert time.perf_counter() - t0 < 1.0
    msg = str(info.value)
    assert "F - sigma1*(q - q_d)" in msg and "F_i − σ1_i·(q_i − q_d,i)" in msg
    assert "v_bar > 0" in msg and "uncontrollable" in msg and "γ* = ∞" in msg
    modes = np.array(info.value.modes)
    assert modes.shape == (2,) and np.all(np.abs(modes) < 1e-10)


def test_one_joint_without_leak_is_named():
    with pytest.raises(InfeasibleProblemError) as info:
        gamma_iteration(PAPER, QD, RHO, EPS, v_bar=(0.05, 0.0))
    assert "joint(s) 2" in str(info.value) and len(info.value.modes) == 1


def test_undetectable_mode_is_named():
    # Measuring velocity only (C2 = [0, I, 0]) leaves e unobservable at s = 0 in the literal plant.
    m = linearize(PAPER, QD, RHO, 0.0)
    m = dataclasses.replace(m, C2=np.hstack([np.zeros((2, 2)), np.eye(2), np.zeros((2, 2))]))
    with pytest.raises(InfeasibleProblemError) as info:
        check_stabilizability_detectability(m)
    assert "undetectable" in str(info.value) and "uncontrollable" in str(info.value)
    check_stabilizability_detectability(linearize(PAPER, QD, RHO))      # the leaky model passes


# ------------------------------------------------------------------------- numerical regimes

def test_very_large_gamma_tends_to_lqr_and_kalman():
    m = linearize(PAPER, QD, RHO)
    d = synthesize(PAPER, QD, RHO, 1e8, EPS)
    I6 = np.eye(6)
    P_lqr = sla.solve_continuous_are(m.A1, m.B2, m.C1.T @ m.C1 + EPS * I6, np.eye(2))
    Z_kal = sla.solve_continuous_are(m.A1.T, m.C2.T, m.B1 @ m.B1.T + EPS * I6, np.eye(2))
    np.testing.assert_allclose(d.P, P_lqr, rtol=1e-8, atol=1e-10 * np.abs(P_lqr).max())
    np.testing.assert_allclose(d.Z, Z_kal, rtol=1e-8, atol=1e-10 * np.abs(Z_kal).max())
    assert d.residual_P < 1e-10 and d.residual_Z < 1e-10


def test_eps_to_zero_is_continuous():
    d0 = synthesize(PAPER, QD, RHO, 10.0, 0.0)
    d1 = synthesize(PAPER, QD, RHO, 10.0, 1e-10)
    for a, b in ((d0.P, d1.P), (d0.Z, d1.Z)):
        assert np.linalg.norm(a - b) / np.linalg.norm(a) < 1e-7
    g0 = gamma_iteration(PAPER, QD, RHO, 0.0, rtol=1e-7).gamma_star
    g1 = gamma_iteration(PAPER, QD, RHO, 1e-10, rtol=1e-7).gamma_star
    assert abs(g1 / g0 - 1.0) < 1e-6


@pytest.mark.parametrize("factor", [1e-3, 1e3, 1e6])
def test_scaled_plant_designs_are_accurate(factor):
    plant = PAPER.scaled(factor)
    s = gamma_iteration(plant, QD, RHO, EPS)
    d = s.design(2.0 * s.gamma_star)
    # Relative to the size of its terms the residual is at rounding level, and the closed
    # loop is stable; relative to ‖Q‖ alone it cannot be (‖P‖ grows like factor²).
    assert d.riccati_P.scaled_residual < 1e-13 and d.riccati_Z.scaled_residual < 1e-13
    assert d.closed_loop_eigenvalues.real.max() < 0
    assert sym_eigs(d.P)[0] > 0 and sym_eigs(d.Z)[0] > 0


# ------------------------------------------------------------------------------ bad arguments

GOOD = dict(plant=PAPER, q_d=QD, rho=RHO, gamma=GAMMA, eps=EPS, v_bar=0.05)


@pytest.mark.parametrize("name,value", [
    ("gamma", 0.0), ("gamma", -1.0), ("gamma", math.nan), ("gamma", math.inf),
    ("eps", -1e-3), ("eps", math.nan), ("rho", 0.0), ("rho", -1.45), ("rho", math.inf),
    ("v_bar", -0.01), ("v_bar", math.nan), ("v_bar", (0.05, -1.0)), ("q_d", (math.nan, 0.3)),
    ("q_d", (0.1, 0.3, 0.0)),
])
def test_bad_arguments_are_named(name, value):
    with pytest.raises(ParameterError) as info:
        synthesize(**{**GOOD, name: value})
    assert info.value.name == name and str(info.value).startswith(name)
    if name != "gamma":
        kwargs = {k: v for k, v in {**GOOD, name: value}.items() if k != "gamma"}
        with pytest.raises(ParameterError) as info:
            gamma_iteration(**kwargs)
        assert info.value.name == name


@pytest.mark.parametrize("kwargs,name", [
    (dict(rtol=0.0), "rtol"), (dict(rtol=1.0), "rtol"), (dict(max_iter=0), "max_iter"),
    (dict(gamma_range=(5.0, 1.0)), "gamma_range"), (dict(gamma_range=(-1.0, 10.0)), "gamma_range"),
    (dict(gamma_range=(math.nan, 10.0)), "gamma_range"),
])
def test_bad_search_arguments_are_named(kwargs, name):
    with pytest.raises(ParameterError) as info:
        gamma_iteration(PAPER, QD, RHO, EPS, **kwargs)
    assert info.value.name == name


def test_riccati_solvers_check_their_arguments():
    with pytest.raises(ParameterError, match="^gamma"):
        solve_state_feedback_are([[1.0]], [[1.0]], [[1.0]], [[1.0]], -2.0, 0.0)
    with pytest.raises(ParameterError, match="^eps"):
        solve_observer_are([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]], 2.0, -0.5)
    with pytest.raises(ParameterError, match="^P"):
        solve_observer_are(np.eye(2), np.eye(2), np.eye(2), np.eye(2), [[1.0, 2.0], [0.0, 1.0]], 2.0, 0.0)


def test_regulator_takes_a_design_and_its_matrices(paper_design):
    """Hand-off to the C++ regulator: the design's P, Z, γ, q_d, ρ and nominal plant arrive intact."""
    import nlhinf

    reg = nlhinf.Regulator(paper_design)
    np.testing.assert_array_equal(reg.P, paper_design.P)
    np.testing.assert_array_equal(reg.Z, paper_design.Z)
    assert reg.gamma == paper_design.gamma and reg.rho == paper_design.rho
    np.testing.assert_array_equal(reg.q_d, np.asarray(paper_design.q_d))
    # the linear part of u = −g2(ξ)ᵀPξ at small ξ is the design's state-feedback gain −B2ᵀP
    xi = 1e-7 * np.arange(1, 7)
    np.testing.assert_allclose(reg.control(xi), paper_design.state_feedback_gain @ xi, rtol=1e-5)
    P, Z = paper_design
    with pytest.raises(ValueError, match="P"):
        nlhinf.Regulator(paper_design, P=P + np.triu(np.ones_like(P), 1))
