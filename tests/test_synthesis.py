"""Tests of the synthesis: linearization, Riccati equations (13)–(14), γ-iteration, diagnosis,
and every number a design reports (closed loops, Riccati records, H∞ norms).

Expected values come from hand derivations written out here (closed-form Riccati solutions,
closed loops and Hamiltonians built from A1, B1, B2, C2, P, Z, γ in this file), from independent
solvers (SLICOT's sb10ad and ab13dd via slycot, scipy's CARE solver, a Boyd–Balakrishnan H∞-norm
bisection written here), from finite differences of the numpy oracle and of the C++ plant rhs,
or from the paper's printed text; never from the code under test.

Tests that need slycot skip themselves (``need_slycot`` inside the test) with the reason.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

sys.path.insert(0, str(Path(__file__).resolve().parent))

import nlhinf  # noqa: E402
from nlhinf import (  # noqa: E402
    GammaRangeError,
    GammaTooSmallError,
    InfeasibleProblemError,
    LuGreFriction,
    ParameterError,
    Plant,
    Problem,
    TwoLinkArm,
    gamma_iteration,
    linearize,
    residuals_of,
    synthesize,
)
from nlhinf.analysis import l2gain  # noqa: E402
from nlhinf.design import hinf  # noqa: E402
from nlhinf.design.diagnosis import check_stabilizability_detectability  # noqa: E402
from nlhinf.design.riccati import solve_observer_are, solve_state_feedback_are  # noqa: E402
from oracle import reference as ref  # noqa: E402  (the numpy oracle, independent of nlhinf)


def need_slycot(what: str):
    """slycot, or skip the calling test (only it) with the reason. A missing or broken install
    (any ImportError) skips; pytest.importorskip would let a broken one fail on pytest >= 8.2."""
    try:
        import slycot
    except ImportError as exc:
        pytest.skip(f"{what} needs slycot (SLICOT), which cannot be imported: {exc}")
    return slycot


PAPER = Plant()
QD = np.array(nlhinf.PAPER_Q_DESIRED)
RHO, GAMMA, EPS, V_BAR = 1.45, 350.0, 0.8, 0.05  # the paper's study (v̄: formulation §5)
OTHER = Plant(arm=TwoLinkArm(m11=3.0, m12=0.5, m22=1.0, b=0.4, g1=10.0, g2=3.0))
LUGRE = Plant(friction=LuGreFriction())  # σ0 = 1e5, σ1 = 316, σ2 = (1, 1.2), ...
LUGRE_SOFT = Plant(
    friction=LuGreFriction(
        sigma0=(50.0, 80.0), sigma1=(2.0, 3.0), sigma2=(0.5, 0.7), fc=(2.0, 1.0), fs=(3.0, 1.6), vs=(0.04, 0.1)
    )
)


def problem(plant=PAPER, q_d=QD, rho=RHO, eps=EPS, v_bar=V_BAR) -> Problem:
    return Problem(plant, q_d, rho=rho, eps=eps, v_bar=v_bar)


@pytest.fixture(scope="module")
def paper_design():
    return synthesize(problem(), GAMMA)


@pytest.fixture(scope="module")
def paper_search():
    return gamma_iteration(problem())


@pytest.fixture(scope="module")
def designs(paper_design):
    """Designs whose every reported number is checked: the paper's, one at ε = 0 near the DGKF
    optimum, one on another arm, and one on the stiff LuGre plant."""
    eps0 = gamma_iteration(problem(eps=0.0), rtol=1e-6)
    lugre = gamma_iteration(problem(LUGRE))
    return {
        "paper": paper_design,
        "eps0-near-gamma*": eps0.design(eps0.gamma_star * 1.05),
        "other-arm": synthesize(problem(OTHER, q_d=(-1.2, 2.0), rho=3.0, eps=0.1), 100.0),  # γ* ≈ 63
        "lugre": lugre.design(2.0 * lugre.gamma_star),
    }


DESIGN_IDS = ["paper", "eps0-near-gamma*", "other-arm", "lugre"]


def sym_eigs(M):
    return np.linalg.eigvalsh(0.5 * (M + M.T))


def assert_same_spectrum(actual, expected, atol):
    """The two multisets of eigenvalues agree within atol (optimal one-to-one matching)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape
    cost = np.abs(actual[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(cost)
    worst = cost[rows, cols].max()
    assert worst <= atol, f"eigenvalues differ by {worst:.3e} > {atol:.3e}"


def jacobian(f, x0, h):
    """Central finite differences of f at x0, step h (error O(h²) plus rounding)."""
    x0 = np.asarray(x0, dtype=float)
    cols = []
    for j in range(x0.size):
        d = np.zeros(x0.size)
        d[j] = h
        cols.append((f(x0 + d) - f(x0 - d)) / (2 * h))
    return np.column_stack(cols)


# ------------------------------------------------------------------- independent H∞ norms


def hinf_norm_bb(A, B, C, rtol=1e-9):
    """‖C (sI − A)⁻¹ B‖∞ of a stable system by the Boyd–Balakrishnan bisection (bounded real
    lemma): γ > ‖G‖∞ iff H(γ) = [[A, BBᵀ/γ²], [−CᵀC, −Aᵀ]] has no imaginary eigenvalue. The lower
    bound is always an evaluated σ_max(G(jω)); it stops when H((1 + 2 rtol)·lb) has none."""
    A, B, C = (np.asarray(a, dtype=float) for a in (A, B, C))
    n = A.shape[0]
    eig_a = np.linalg.eigvals(A)
    assert eig_a.real.max() < 0, "hinf_norm_bb: A is not Hurwitz"
    eye = np.eye(n)

    def sv(w):
        return np.linalg.svd(C @ np.linalg.solve(1j * w * eye - A, B), compute_uv=False)[0]

    lb = max(sv(w) for w in np.concatenate([[0.0], np.abs(eig_a.imag)]))
    for _ in range(60):
        g = (1.0 + 2.0 * rtol) * lb
        H = np.block([[A, B @ B.T / g**2], [-C.T @ C, -A.T]])
        ev = np.linalg.eigvals(H)
        # On the axis: a real part small absolutely and next to the imaginary part (just above a
        # peak at ω = 0 the pair at the origin splits into a small *real* pair).
        small = (np.abs(ev.real) <= 1e-9 * np.linalg.norm(H, 1)) & (np.abs(ev.real) <= 1e-3 * np.abs(ev.imag))
        on_axis = np.sort(ev.imag[small])
        if on_axis.size == 0:
            return lb
        mids = 0.5 * (on_axis[:-1] + on_axis[1:])
        lb = max([lb] + [sv(abs(w)) for w in mids])
    raise AssertionError("hinf_norm_bb did not converge")


def hinf_norm_ab13dd(A, B, C):
    """‖C (sI − A)⁻¹ B‖∞ by SLICOT ab13dd (tolerance 1e-10)."""
    slycot = need_slycot("SLICOT's ab13dd")
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    return slycot.ab13dd(
        "C", "I", "S", "Z", n, m, p, np.array(A), np.eye(n), np.array(B), np.array(C), np.zeros((p, m))
    )[0]


def loop_written_out(m, P, Z, gamma, literal=False):
    """The synthesis model in feedback with the linearized observer-controller (formulation §7),
    written out here: ẋ = A x + B1 w + B2 u, y = C2 x + D21 w, u = −B2ᵀPξ,
    ξ̇ = Aξ + (γ⁻²B1B1ᵀ − B2B2ᵀ)Pξ + ZC2ᵀ(y − C2ξ), z = C1 x + D12 u. States (x, ξ)."""
    A = np.array(m.A1_literal if literal else m.A1)
    B1 = np.array(m.B1_literal if literal else m.B1)
    B2, C1, C2, D12, D21 = m.B2, m.C1, m.C2, m.D12, m.D21
    L = Z @ C2.T
    K = -B2.T @ P
    A_cl = np.block([[A, B2 @ K], [L @ C2, A + (B1 @ B1.T / gamma**2) @ P + B2 @ K - L @ C2]])
    B_cl = np.vstack([B1, L @ D21])
    C_cl = np.hstack([C1, D12 @ K])
    return A_cl, B_cl, C_cl


# ------------------------------------------------------------------------------ linearization


def _cpp_rhs(plant):
    """The C++ plant rhs (``plant.rhs``), with the oracle's call signature."""
    return lambda _plant, q_d, x, tau, w: plant.rhs(q_d, x, tau, w)


@pytest.mark.parametrize("implementation", ["oracle", "c++"])
@pytest.mark.parametrize("plant", [PAPER, OTHER], ids=["paper", "other-arm"])
@pytest.mark.parametrize("q_d", [QD, np.array([-1.2, 2.0])], ids=["paper-qd", "other-qd"])
def test_linearization_matches_finite_differences_of_reference_rhs(plant, q_d, implementation):
    rhs = ref.plant_rhs if implementation == "oracle" else _cpp_rhs(plant)
    model = linearize(problem(plant, q_d, v_bar=0.0))
    tau0 = ref.gravity(plant.arm, q_d)  # τ = G(q_d) + u, formulation (27)
    x0, w0 = np.zeros(6), np.zeros(6)
    h = 1e-6
    A_fd = jacobian(lambda x: rhs(plant, q_d, x, tau0, w0), x0, h)
    B2_fd = jacobian(lambda tau: rhs(plant, q_d, x0, tau, w0), tau0, h)
    B1_fd = jacobian(lambda w: rhs(plant, q_d, x0, tau0, w), w0, h)
    # Stated tolerance: central differences of a smooth (at x = 0) rhs with h = 1e-6.
    for analytic, fd in ((model.A1_literal, A_fd), (model.B2, B2_fd), (model.B1, B1_fd)):
        np.testing.assert_allclose(analytic, fd, rtol=1e-6, atol=1e-7 * np.max(np.abs(fd)))
    # v_bar = 0 is the literal linearization: no leak at all.
    np.testing.assert_array_equal(model.A1, model.A1_literal)
    np.testing.assert_array_equal(model.B1, model.B1_literal)
    np.testing.assert_array_equal(model.leak, [0.0, 0.0])


def test_leak_is_sigma1_vbar_over_fc_only_in_the_dahl_block():
    fr = PAPER.friction
    model = linearize(problem(v_bar=V_BAR))
    expected = np.array([fr.sigma1[0] * V_BAR / fr.fc[0], fr.sigma1[1] * V_BAR / fr.fc[1]])
    np.testing.assert_allclose(model.leak, expected, rtol=1e-15)
    np.testing.assert_array_equal(model.friction_rate_v, fr.sigma1)
    diff = model.A1 - model.A1_literal
    np.testing.assert_allclose(np.diag(diff[4:, 4:]), -expected, rtol=1e-15)
    diff[4:, 4:] -= np.diag(np.diag(diff[4:, 4:]))
    assert np.all(diff == 0.0)
    np.testing.assert_array_equal(model.B1, model.B1_literal)  # Dahl: w2 does not enter the torque
    # Per-joint v_bar.
    m2 = linearize(problem(v_bar=(0.05, 0.2)))
    np.testing.assert_allclose(m2.leak, [0.05 / 5.0, 0.2 / 1.0], rtol=1e-15)


@pytest.mark.parametrize("plant", [PAPER, LUGRE, LUGRE_SOFT], ids=["dahl", "lugre", "lugre-soft"])
def test_friction_columns_of_synthesis_A1_are_the_rhs_jacobian_at_v_bar(plant):
    # The describing-function leak, seen in the C++ rhs: at e = 0, s = 0 and both joints moving
    # at v̄, ∂ṡ/∂s = −Λ and ∂v̇/∂s = −M(q_d)⁻¹ ∂F/∂s exactly (the rhs is linear in s at fixed v),
    # which is what the synthesis model's friction-state columns hold.
    for v_bar in (0.05, 0.3):
        model = linearize(problem(plant, v_bar=v_bar))
        x0 = np.concatenate([np.zeros(2), np.full(2, v_bar), np.zeros(2)])
        tau0 = ref.gravity(plant.arm, QD)
        h = 1e-6
        fd = jacobian(lambda x, tau0=tau0: plant.rhs(QD, x, tau0, np.zeros(6)), x0, h)[:, 4:]
        np.testing.assert_allclose(model.A1[:, 4:], fd, rtol=1e-6, atol=1e-8 * np.max(np.abs(fd)))
        np.testing.assert_allclose(model.leak, -np.diag(fd[4:]), rtol=1e-6)


def test_lugre_linearization_matches_finite_differences_of_cpp_rhs():
    # ż = v − σ0|v|z/g(v) + w2/σ0, F = σ0 z + σ1 ż + σ2 v (lugre.hpp; w2 a force rate): at rest
    # the |v| term is O(|v||z|), so the literal Jacobian is that of ż = v + w2/σ0,
    # F = σ0 z + σ1(v + w2/σ0) + σ2 v.
    for plant in (LUGRE, LUGRE_SOFT):
        fr = plant.friction
        model = linearize(problem(plant, v_bar=0.0))
        tau0 = ref.gravity(plant.arm, QD)
        x0, w0 = np.zeros(6), np.zeros(6)
        h = 1e-7
        # jacobian() calls each function at once; the defaults bind this iteration's plant and point
        A_fd = jacobian(lambda x, plant=plant, tau0=tau0, w0=w0: plant.rhs(QD, x, tau0, w0), x0, h)
        B1_fd = jacobian(lambda w, plant=plant, x0=x0, tau0=tau0: plant.rhs(QD, x0, tau0, w), w0, h)
        B2_fd = jacobian(lambda tau, plant=plant, x0=x0, w0=w0: plant.rhs(QD, x0, tau, w0), tau0, h)
        for analytic, fd in ((model.A1_literal, A_fd), (model.B1_literal, B1_fd), (model.B2, B2_fd)):
            np.testing.assert_allclose(analytic, fd, rtol=1e-6, atol=1e-8 * np.max(np.abs(fd)))
        np.testing.assert_array_equal(model.A1, model.A1_literal)
        # The same written out from the formulas (M⁻¹ from the oracle).
        Mi = np.linalg.inv(ref.mass_matrix(plant.arm, QD))
        s0, s1, s2 = (np.array(getattr(fr, k)) for k in ("sigma0", "sigma1", "sigma2"))
        K = ref.gravity_jacobian(plant.arm, QD)
        Z2, I2 = np.zeros((2, 2)), np.eye(2)
        A_hand = np.block([[Z2, I2, Z2], [-Mi @ K, -Mi @ np.diag(s1 + s2), -Mi @ np.diag(s0)], [Z2, I2, Z2]])
        B1_hand = np.block([[Z2, Z2, Z2], [Z2, Mi, -Mi @ np.diag(s1 / s0)], [Z2, Z2, np.diag(1.0 / s0)]])
        np.testing.assert_allclose(model.A1_literal, A_hand, rtol=1e-12, atol=1e-12 * np.abs(A_hand).max())
        np.testing.assert_allclose(model.B1_literal, B1_hand, rtol=1e-12, atol=1e-15)
        assert model.state_labels == ("e1", "e2", "v1", "v2", "z1", "z2")
        np.testing.assert_array_equal(model.friction_rate_v, [1.0, 1.0])


@pytest.mark.parametrize("plant", [LUGRE, LUGRE_SOFT], ids=["lugre", "lugre-soft"])
def test_lugre_leak_is_the_bristle_decay_at_v_bar_in_the_friction_blocks_only(plant):
    # Λ = σ0 v̄ / g(v̄), g(v) = FC + (FS − FC) exp(−(v/vs)²); linearized at that decay,
    # ż ≈ v − Λz + w2 and F ≈ (σ1 + σ2)v + (σ0 − σ1Λ)z + σ1 w2 (friction.py, lugre.hpp): the leak
    # changes only the z-columns of the v- and z-rows of A1 (by +M⁻¹σ1Λ and −Λ) and not B1.
    fr = plant.friction
    v_bar = np.array([0.05, 0.08])
    model = linearize(problem(plant, v_bar=tuple(v_bar)))
    s0, s1 = np.array(fr.sigma0), np.array(fr.sigma1)
    g = np.array(fr.fc) + (np.array(fr.fs) - np.array(fr.fc)) * np.exp(-((v_bar / np.array(fr.vs)) ** 2))
    lam = s0 * v_bar / g
    np.testing.assert_allclose(model.leak, lam, rtol=1e-14)
    Mi = np.linalg.inv(ref.mass_matrix(plant.arm, QD))
    expected = np.zeros((6, 6))
    expected[2:4, 4:6] = Mi @ np.diag(s1 * lam)
    expected[4:6, 4:6] = -np.diag(lam)
    np.testing.assert_allclose(model.A1 - model.A1_literal, expected, rtol=1e-9, atol=1e-12 * np.abs(model.A1).max())
    assert np.all((model.A1 - model.A1_literal)[:, :4] == 0.0)
    assert np.all((model.A1 - model.A1_literal)[:2] == 0.0)
    np.testing.assert_array_equal(model.B1, model.B1_literal)


def test_lugre_literal_plant_is_infeasible_naming_the_conserved_bristle_quantity():
    with pytest.raises(InfeasibleProblemError) as info:
        gamma_iteration(problem(LUGRE, v_bar=0.0))
    msg = str(info.value)
    # ℓ = [−1, 0, I]: ż − ė = w2 at rest, so z_i − (q_i − q_d,i) is conserved (∂ż/∂q̇ = 1).
    assert "z1 − 1·(q1 − q_d,1)" in msg and "z2 − 1·(q2 − q_d,2)" in msg
    assert "conserved" in msg and "v_bar > 0" in msg and "γ* = ∞" in msg and "joint(s) 1, 2" in msg
    assert np.all(np.abs(np.array(info.value.modes)) < 1e-10) and len(info.value.modes) == 2
    with pytest.raises(InfeasibleProblemError, match="z1 − 1·"):
        synthesize(problem(LUGRE, v_bar=0.0), GAMMA)
    # The conserved quantity, checked here: ℓA1 = 0 and ℓB2 = 0 for ℓ = [−I, 0, I].
    m = linearize(problem(LUGRE, v_bar=0.0))
    ell = np.hstack([-np.eye(2), np.zeros((2, 2)), np.eye(2)])
    assert np.all(ell @ m.A1 == 0.0) and np.all(ell @ m.B2 == 0.0)


def test_lugre_design_is_verified(designs):
    # With the leak the stiff LuGre plant has a finite γ*, and the design solves (13)–(14).
    d = designs["lugre"]
    r13, r14 = _residuals_written_out(d)
    assert r13 < 1e-8 and r14 < 1e-8  # ‖A1‖ ≈ 3e6: relative to ‖Q‖ alone rounding is ~1e-9
    assert d.riccati_P.scaled_residual < 1e-13 and d.riccati_Z.scaled_residual < 1e-13
    assert sym_eigs(d.P)[0] > 0 and sym_eigs(d.Z)[0] > 0
    assert d.model.state_labels[4:] == ("z1", "z2")


def test_linear_model_labels_and_assumption_A3():
    m = linearize(problem())
    assert m.state_labels == ("e1", "e2", "v1", "v2", "F1", "F2")
    assert m.disturbance_labels == ("w0_1", "w0_2", "w1_1", "w1_2", "w2_1", "w2_2")
    assert m.C1.shape == (4, 6) and m.D12.shape == (4, 2) and m.C2.shape == (2, 6)
    assert m.D21.shape == (2, 6) and m.B1.shape == (6, 6) and m.B2.shape == (6, 2)
    np.testing.assert_array_equal(m.C1.T @ m.D12, 0.0)  # h1ᵀ k12 = 0
    np.testing.assert_array_equal(m.D12.T @ m.D12, np.eye(2))  # k12ᵀ k12 = I
    np.testing.assert_array_equal(m.B1 @ m.D21.T, 0.0)  # k21 g1ᵀ = 0
    np.testing.assert_array_equal(m.D21 @ m.D21.T, np.eye(2))  # k21 k21ᵀ = I
    np.testing.assert_array_equal(m.C1[2:, :2], RHO * np.eye(2))
    np.testing.assert_array_equal(m.C2, np.hstack([np.eye(2), np.zeros((2, 4))]))
    assert m.problem.rho == RHO and m.dof == 2 and m.nx == 6
    with pytest.raises(ValueError):
        m.A1[0, 0] = 1.0  # read-only


# --------------------------------------------------------------- closed-form Riccati solutions


def test_scalar_plant_closed_form_P_and_Z():
    # ẋ = a x + b1 w + b2 u, z = [u; c x], y = c2 x + ...; all scalars.
    a, b1, b2, c, c2, g, eps = 0.7, 2.0, 1.5, 1.2, 0.8, 5.0, 0.3
    # (13): 2ap + c² + ε + p²(b1²/γ² − b2²) = 0. With r = b2² − b1²/γ² > 0, q = c² + ε:
    # r p² − 2a p − q = 0, stabilizing root p = (a + √(a² + rq))/r, closed loop −√(a² + rq),
    # Hamiltonian [[a, −r], [−q, −a]] with eigenvalues ±√(a² + rq).
    r, q = b2**2 - b1**2 / g**2, c**2 + eps
    p = (a + math.sqrt(a**2 + r * q)) / r
    s13 = solve_state_feedback_are([[a]], [[b1]], [[b2]], [[c]], g, eps)
    assert s13.ok, s13.reason
    assert s13.equation == "(13)" and s13.condition == "C1" and s13.reason is None
    assert s13.X[0, 0] == pytest.approx(p, rel=1e-13)
    root = math.sqrt(a**2 + r * q)
    assert s13.closed_loop[0, 0] == pytest.approx(a - r * p, rel=1e-12)
    assert s13.closed_loop_eigenvalues[0].real == pytest.approx(-root, rel=1e-12)
    assert s13.stability_margin == pytest.approx(root, rel=1e-12)
    np.testing.assert_allclose(np.sort(s13.hamiltonian_eigenvalues.real), [-root, root], rtol=1e-12)
    assert s13.min_eig == s13.max_eig == pytest.approx(p, rel=1e-13) and s13.cond_X == pytest.approx(1.0)
    assert s13.cond_U1 == pytest.approx(1.0, abs=1e-12)  # a 1×1 block of an orthonormal basis
    assert s13.asymmetry == 0.0 and s13.residual < 1e-14 and s13.scaled_residual <= s13.residual
    # ‖H̃‖₁ ≥ spectral radius ⇒ axis_gap = min|Re λ| / ‖H̃‖₁ ≤ 1, and > 0 here.
    assert 0.0 < s13.axis_gap <= 1.0
    # (14): Aε = a + b1² p/γ², s = c2² − b2² p²/γ²: −s z² + 2Aε z + b1² + ε = 0,
    # z = (Aε + √(Aε² + s(b1² + ε)))/s, closed loop Aε − s z = −√(Aε² + s(b1² + ε)).
    a_eps = a + b1**2 * p / g**2
    s_ = c2**2 - b2**2 * p**2 / g**2
    assert s_ > 0
    z = (a_eps + math.sqrt(a_eps**2 + s_ * (b1**2 + eps))) / s_
    s14 = solve_observer_are([[a]], [[b1]], [[b2]], [[c2]], [[p]], g, eps)
    assert s14.ok, s14.reason
    assert s14.equation == "(14)" and s14.condition == "C2"
    assert s14.X[0, 0] == pytest.approx(z, rel=1e-12)
    root = math.sqrt(a_eps**2 + s_ * (b1**2 + eps))
    assert s14.closed_loop[0, 0] == pytest.approx(a_eps - s_ * z, rel=1e-12)
    assert s14.closed_loop_eigenvalues[0].real == pytest.approx(-root, rel=1e-12)
    np.testing.assert_allclose(np.sort(s14.hamiltonian_eigenvalues.real), [-root, root], rtol=1e-12)
    assert s14.min_eig == pytest.approx(z, rel=1e-12) and s14.residual < 1e-14


def test_scalar_state_feedback_gamma_star_closed_form():
    # Stable a < 0: the discriminant a² + rq ≥ 0 iff b1²/γ² ≤ b2² + a²/q, and then p > 0 even for
    # r < 0. So C1 holds iff γ > γc = b1/√(b2² + a²/q). Here a = −1, b1 = 2, b2 = 1, q = 1: γc = √2.
    gc = math.sqrt(2.0)
    above = solve_state_feedback_are([[-1.0]], [[2.0]], [[1.0]], [[1.0]], gc * 1.001, 0.0)
    below = solve_state_feedback_are([[-1.0]], [[2.0]], [[1.0]], [[1.0]], gc * 0.999, 0.0)
    assert above.ok and above.X[0, 0] > 0
    assert not below.ok and "imaginary axis" in below.reason and below.condition == "C1"
    assert below.X is None and math.isnan(below.residual) and below.closed_loop is None
    # Below γc the Hamiltonian [[a, −r], [−q, −a]] has eigenvalues ±j√(−(a² + rq)).
    r = 1.0 - 4.0 / (gc * 0.999) ** 2
    np.testing.assert_allclose(
        np.sort(np.abs(below.hamiltonian_eigenvalues.imag)), [math.sqrt(-(1.0 + r))] * 2, rtol=1e-8
    )
    # Unstable a = +1: for r < 0 the stabilizing root p = (a + √(a² + rq))/r is negative, so
    # C1 needs r > 0, i.e. γ > b1/b2 = 2; between √2 and 2, P exists but P < 0.
    ok = solve_state_feedback_are([[1.0]], [[2.0]], [[1.0]], [[1.0]], 2.01, 0.0)
    neg = solve_state_feedback_are([[1.0]], [[2.0]], [[1.0]], [[1.0]], 1.9, 0.0)
    r = 1.0 - 4.0 / 1.9**2
    assert ok.ok
    assert not neg.ok and "positive semidefinite" in neg.reason
    assert neg.X[0, 0] == pytest.approx((1.0 + math.sqrt(1.0 + r)) / r, rel=1e-10)
    assert neg.min_eig == pytest.approx((1.0 + math.sqrt(1.0 + r)) / r, rel=1e-10)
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
    # Its closed loop A − r B2B2ᵀP = [[0, 1], [−r p2, −r p3]].
    np.testing.assert_allclose(s.closed_loop, [[0.0, 1.0], [-r * p2, -r * p3]], rtol=1e-12, atol=1e-15)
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
    # C2's matrix A − Z C2ᵀC2 = [[−z1, 1], [−z2, 0]] (not its transpose).
    np.testing.assert_allclose(s.closed_loop, [[-z1, 1.0], [-z2, 0.0]], rtol=1e-12, atol=1e-15)


# ----------------------------------------------------------------- ε = 0: the DGKF cross-checks


def sb10ad_gamma(model):
    """γ_opt of the leaky linear plant by SLICOT sb10ad (job=1: bisection only; job=3 would
    add a slow downward scan in steps of 0.1). Its gtol is absolute, so a coarse run from
    γ = 1e3 is refined by a second run from twice its estimate with gtol = 1e-9 of it.
    Returns γ_opt, the gtol used, and sb10ad's Riccati condition estimates rcond."""
    slycot = need_slycot("SLICOT's sb10ad")
    B = np.hstack([model.B1, model.B2])
    C = np.vstack([model.C1, model.C2])
    D = np.zeros((6, 8))
    D[:4, 6:] = model.D12
    D[4:, :6] = model.D21
    coarse = slycot.sb10ad(6, 8, 6, 2, 2, 1e3, model.A1, B, C, D, job=1, gtol=1e-6)[0]
    gtol = 1e-9 * coarse
    out = slycot.sb10ad(6, 8, 6, 2, 2, 2.0 * coarse, model.A1, B, C, D, job=1, gtol=gtol)
    return out[0], gtol, out[-1]


@pytest.mark.parametrize(
    "plant,rho,binding",
    [
        (PAPER, RHO, "C1"),  # the X-Riccati (13) limits γ*
        (PAPER, 100.0, "C2"),  # (14), i.e. the coupling ρ(XY) < γ², limits γ*
        (PAPER.scaled(1e3), RHO, "C1"),  # badly scaled coefficients
    ],
    ids=["paper", "rho100", "scaled1e3"],
)
def test_gamma_star_at_eps0_equals_sb10ad(plant, rho, binding):
    rtol = 1e-6
    pr = problem(plant, rho=rho, eps=0.0)
    g_sb, gtol, rcond = sb10ad_gamma(linearize(pr))
    search = gamma_iteration(pr, rtol=rtol)
    assert search.converged and search.failed_condition == binding
    assert np.all(rcond[2:] > 1e-13)  # sb10ad's own Riccati solves were meaningful
    # Our γ* is the upper end of a bracket of relative width ≤ rtol around the true value;
    # sb10ad's is within ± its gtol.
    tol_sb = 2.0 * gtol / g_sb
    assert -tol_sb <= search.gamma_star / g_sb - 1.0 <= rtol + tol_sb


def test_eps0_solutions_are_dgkf_X_and_Y_of_scipy():
    # At ε = 0, P is the DGKF X and Z = Y (I − γ⁻²XY)⁻¹, with X and Y from scipy's own CARE
    # solver (indefinite R) and the coupling condition ρ(XY) < γ².
    m = linearize(problem(eps=0.0))
    g = 8.0
    d = synthesize(problem(eps=0.0), g)
    R = np.diag([-(g**2)] * 6 + [1.0] * 2)
    X = sla.solve_continuous_are(m.A1, np.hstack([m.B1, m.B2]), m.C1.T @ m.C1, R)
    R = np.diag([-(g**2)] * 4 + [1.0] * 2)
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
    pr = problem(eps=0.0, v_bar=1.0)
    m = linearize(pr)
    s = gamma_iteration(pr, rtol=1e-6)
    assert s.failed_condition == "C2"

    def y_residual(g):
        R = np.diag([-(g**2)] * 4 + [1.0] * 2)
        try:
            Y = sla.solve_continuous_are(m.A1.T, np.hstack([m.C1.T, m.C2.T]), m.B1 @ m.B1.T, R)
        except np.linalg.LinAlgError:
            return math.inf
        F = m.A1 @ Y + Y @ m.A1.T + m.B1 @ m.B1.T + Y @ (m.C1.T @ m.C1 / g**2 - m.C2.T @ m.C2) @ Y
        return np.linalg.norm(F) / np.linalg.norm(m.B1 @ m.B1.T)

    assert y_residual(s.gamma_star * (1 + 1e-3)) < 1e-12
    assert y_residual(s.gamma_star * (1 - 1e-3)) > 1e-8
    d = s.design(s.gamma_star * (1 + 1e-3))
    assert hinf_norm_bb(*loop_written_out(d.model, d.P, d.Z, d.gamma)) < d.gamma


@pytest.mark.parametrize("norm", ["boyd-balakrishnan", "ab13dd"])
def test_design_attains_its_gamma(norm):
    # ε = 0 just above γ*: the central controller has ‖T_zw‖∞ < γ (bounded real lemma),
    # and it cannot beat the optimum by more than the bisection tolerance.
    compute = hinf_norm_bb if norm == "boyd-balakrishnan" else hinf_norm_ab13dd
    search = gamma_iteration(problem(eps=0.0), rtol=1e-5)
    d = search.design(search.gamma_star * 1.01)
    value = compute(*loop_written_out(d.model, d.P, d.Z, d.gamma))
    assert search.gamma_star * (1 - 1e-4) < value < d.gamma
    # The paper's design (ε = 0.8, γ = 350) also has L2-gain < γ on the synthesis model.
    d = synthesize(problem(), GAMMA)
    assert compute(*loop_written_out(d.model, d.P, d.Z, d.gamma)) < GAMMA


# ------------------------------------------------- every reported number of a design, rebuilt here


def _residuals_written_out(d):
    m, g, eps, P, Z, I6 = d.model, d.gamma, d.eps, d.P, d.Z, np.eye(6)
    r13 = P @ m.A1 + m.A1.T @ P + m.C1.T @ m.C1 + P @ (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P + eps * I6
    A_eps = m.A1 + m.B1 @ m.B1.T @ P / g**2
    r14 = A_eps @ Z + Z @ A_eps.T + m.B1 @ m.B1.T + Z @ (P @ m.B2 @ m.B2.T @ P / g**2 - m.C2.T @ m.C2) @ Z + eps * I6
    return (
        np.linalg.norm(r13) / np.linalg.norm(m.C1.T @ m.C1 + eps * I6),
        np.linalg.norm(r14) / np.linalg.norm(m.B1 @ m.B1.T + eps * I6),
    )


@pytest.mark.parametrize("name", DESIGN_IDS)
def test_closed_loop_eigenvalues_match_the_loop_rebuilt_here(designs, name):
    # Design.closed_loop_eigenvalues(_literal) against the eigenvalues of the loop of
    # loop_written_out (A1, B1, B2, C2, P, Z, γ only; not the package's closed_loop_matrix).
    d = designs[name]
    for literal, reported in ((False, d.closed_loop_eigenvalues), (True, d.closed_loop_eigenvalues_literal)):
        A_cl, _, _ = loop_written_out(d.model, d.P, d.Z, d.gamma, literal=literal)
        expected = np.linalg.eigvals(A_cl)
        assert_same_spectrum(reported, expected, atol=1e-9 * np.linalg.norm(A_cl, 2))
    assert d.closed_loop_eigenvalues.real.max() < 0


@pytest.mark.parametrize("name", DESIGN_IDS)
def test_design_fields_match_quantities_rebuilt_here(designs, name):
    d = designs[name]
    m, g, P, Z = d.model, d.gamma, d.P, d.Z
    A, B1, B2, C2 = m.A1, m.B1, m.B2, m.C2
    a_size = np.linalg.norm(A, 2)
    c1 = A + (B1 @ B1.T / g**2 - B2 @ B2.T) @ P
    A_eps = A + B1 @ B1.T @ P / g**2
    c2 = A_eps - Z @ (C2.T @ C2 - P @ B2 @ B2.T @ P / g**2)
    assert_same_spectrum(d.c1_eigenvalues, np.linalg.eigvals(c1), atol=1e-9 * np.linalg.norm(c1, 2))
    assert_same_spectrum(d.c2_eigenvalues, np.linalg.eigvals(c2), atol=1e-9 * np.linalg.norm(c2, 2))
    np.testing.assert_allclose(d.state_feedback_gain, -B2.T @ P, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(d.observer_gain, Z @ C2.T, rtol=1e-14, atol=1e-300)
    assert d.riccati_P.X is P and d.riccati_Z.X is Z
    assert d.residual_P == d.riccati_P.residual and d.residual_Z == d.riccati_Z.residual
    r13, r14 = _residuals_written_out(d)
    # Both are rounding-level; they agree to a rounding-level absolute tolerance (the LuGre
    # model's ‖A1‖ ≈ 3e6 makes its rounding level larger).
    tol = 1e-13 * max(1.0, a_size)
    assert abs(d.residual_P - r13) <= tol and abs(d.residual_Z - r14) <= tol
    np.testing.assert_allclose(residuals_of(P, Z, m, g), (r13, r14), rtol=1e-3, atol=tol)
    c = d.conditioning
    eP, eZ = np.linalg.eigvalsh(P), np.linalg.eigvalsh(Z)
    assert c["cond_P"] == pytest.approx(eP[-1] / eP[0], rel=1e-8)
    assert c["cond_Z"] == pytest.approx(eZ[-1] / eZ[0], rel=1e-8)
    assert c["margin_C1"] == pytest.approx(-np.linalg.eigvals(c1).real.max(), rel=1e-8)
    assert c["margin_C2"] == pytest.approx(-np.linalg.eigvals(c2).real.max(), rel=1e-8)
    assert c["margin_C1"] > 0 and c["margin_C2"] > 0
    for key, rec in (("P", d.riccati_P), ("Z", d.riccati_Z)):
        assert c[f"axis_gap_{key}"] == rec.axis_gap and c[f"cond_U1_{key}"] == rec.cond_U1
        assert c[f"asymmetry_{key}"] == rec.asymmetry


@pytest.mark.parametrize("name", DESIGN_IDS)
def test_riccati_records_entry_by_entry(designs, name):
    d = designs[name]
    m, g, eps, P, Z = d.model, d.gamma, d.eps, d.P, d.Z
    A, B1, B2, C1, C2 = (np.array(a) for a in (m.A1, m.B1, m.B2, m.C1, m.C2))
    I6 = np.eye(6)
    A_eps = A + B1 @ B1.T @ P / g**2
    # Each equation as AᵀX + XA + Q + XRX = 0, written out from formulation §6:
    cases = {
        "P": dict(
            rec=d.riccati_P,
            X=P,
            equation="(13)",
            condition="C1",
            At=A,
            R=B1 @ B1.T / g**2 - B2 @ B2.T,
            Q=C1.T @ C1 + eps * I6,
            cl=A + (B1 @ B1.T / g**2 - B2 @ B2.T) @ P,
        ),
        "Z": dict(
            rec=d.riccati_Z,
            X=Z,
            equation="(14)",
            condition="C2",
            At=A_eps.T,
            R=P @ B2 @ B2.T @ P / g**2 - C2.T @ C2,
            Q=B1 @ B1.T + eps * I6,
            cl=A_eps - Z @ (C2.T @ C2 - P @ B2 @ B2.T @ P / g**2),
        ),
    }
    for key, c in cases.items():
        rec, X, At, R, Q = c["rec"], c["X"], c["At"], c["R"], c["Q"]
        assert rec.ok and rec.reason is None
        assert (rec.equation, rec.condition) == (c["equation"], c["condition"])
        assert np.array_equal(X, X.T)
        F = At.T @ X + X @ At + Q + X @ R @ X
        xn = np.linalg.norm(X)
        terms = np.linalg.norm(Q) + 2 * np.linalg.norm(At) * xn + np.linalg.norm(R) * xn**2
        tol = 1e-13 * max(1.0, np.linalg.norm(At, 2))
        assert abs(rec.residual - np.linalg.norm(F) / np.linalg.norm(Q)) <= tol, key
        # The two residuals share their numerator: their ratio is exact, ‖Q‖ / (size of the terms).
        assert rec.scaled_residual / rec.residual == pytest.approx(np.linalg.norm(Q) / terms, rel=1e-10)
        assert rec.scaled_residual < 1e-13
        # The closed loop of C1 / C2, entry by entry (C2's: Aε − Z(…), not its transpose).
        np.testing.assert_allclose(
            rec.closed_loop,
            c["cl"],
            rtol=1e-10,
            atol=1e-12 * np.abs(c["cl"]).max(),
            err_msg=f"closed_loop of {c['equation']}",
        )
        cl_eigs = np.linalg.eigvals(c["cl"])
        assert_same_spectrum(rec.closed_loop_eigenvalues, cl_eigs, atol=1e-9 * np.linalg.norm(c["cl"], 2))
        assert rec.stability_margin == pytest.approx(-cl_eigs.real.max(), rel=1e-8)
        # Hamiltonian [[Â, R], [−Q, −Âᵀ]] of the game form; its spectrum is ±λ(closed loop).
        H = np.block([[At, R], [-Q, -At.T]])
        h_eigs = np.linalg.eigvals(H)
        h_tol = 1e-8 * np.linalg.norm(H, 2)
        assert_same_spectrum(rec.hamiltonian_eigenvalues, h_eigs, atol=h_tol)
        assert_same_spectrum(rec.hamiltonian_eigenvalues, np.concatenate([cl_eigs, -cl_eigs]), atol=h_tol)
        # axis_gap = min |Re λ(H)| / ‖H̃‖₁ with ‖H̃‖₁ ≥ ρ(H) (any induced norm of a similar matrix).
        assert 0.0 < rec.axis_gap <= np.abs(h_eigs.real).min() / np.abs(h_eigs).max() * (1 + 1e-8)
        x_eigs = np.linalg.eigvalsh(X)
        assert rec.min_eig == pytest.approx(x_eigs[0], rel=1e-9, abs=1e-13 * x_eigs[-1])
        assert rec.max_eig == pytest.approx(x_eigs[-1], rel=1e-12)
        assert rec.cond_X == pytest.approx(x_eigs[-1] / x_eigs[0], rel=1e-8)
        assert rec.min_eig > 0  # every design here has P, Z > 0
        assert 1.0 <= rec.cond_U1 < 1e12 and 0 <= rec.newton_steps <= 3
        assert 0.0 <= rec.asymmetry < 1e-8


@pytest.mark.parametrize("name", DESIGN_IDS)
def test_l2gain_linear_closed_loop_is_the_loop_rebuilt_here(designs, name):
    d = designs[name]
    for literal in (False, True):
        loop = l2gain.linear_closed_loop(d, literal=literal)
        A_cl, B_cl, C_cl = loop_written_out(d.model, d.P, d.Z, d.gamma, literal=literal)
        for got, want in ((loop.A, A_cl), (loop.B, B_cl), (loop.C, C_cl)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())


@pytest.mark.parametrize("norm", ["boyd-balakrishnan", "ab13dd"])
@pytest.mark.parametrize("name", DESIGN_IDS)
def test_hinf_norm_of_synthesis_loop_matches_independent_solver(designs, name, norm):
    # nlhinf.analysis.l2gain.hinf_norm (a frequency sweep refined by a 1-D search) of
    # linear_closed_loop against ab13dd / the bisection above on the loop rebuilt here.
    # Stated tolerance: 1e-7 relative (both sides converge to ≤ 1e-9).
    compute = hinf_norm_bb if norm == "boyd-balakrishnan" else hinf_norm_ab13dd
    d = designs[name]
    expected = compute(*loop_written_out(d.model, d.P, d.Z, d.gamma))
    got = l2gain.hinf_norm(l2gain.linear_closed_loop(d))
    assert got.stable
    assert got.value == pytest.approx(expected, rel=1e-7)
    assert got.value < d.gamma
    # The reported frequency and direction reach the reported value.
    A_cl, B_cl, C_cl = loop_written_out(d.model, d.P, d.Z, d.gamma)
    G = C_cl @ np.linalg.solve(1j * got.frequency * np.eye(12) - A_cl, B_cl)
    assert np.linalg.norm(G @ got.direction) / np.linalg.norm(got.direction) == pytest.approx(got.value, rel=1e-9)


@pytest.mark.parametrize("norm", ["boyd-balakrishnan", "ab13dd"])
def test_hinf_norm_of_true_linearization_from_w0_w1_matches_independent_solver(paper_design, norm):
    # The literal loop has n poles at 0 (F − σ1 e is conserved, formulation §4), unreachable from
    # (w0, w1): restrict it here to ker ℓ, ℓ = [−σ1, 0, I, 0] written from the plant's σ1, and
    # compute the norm of the restriction independently. Stated tolerance 1e-7 relative.
    compute = hinf_norm_bb if norm == "boyd-balakrishnan" else hinf_norm_ab13dd
    d = paper_design
    A_cl, B_cl, C_cl = loop_written_out(d.model, d.P, d.Z, d.gamma, literal=True)
    sigma1 = np.array(d.plant.friction.sigma1)
    ell = np.hstack([-np.diag(sigma1), np.zeros((2, 2)), np.eye(2), np.zeros((2, 6))])
    B = B_cl[:, :4]
    assert np.abs(ell @ A_cl).max() <= 1e-12 * np.abs(A_cl).max() and np.abs(ell @ B).max() == 0.0
    V = sla.null_space(ell)
    expected = compute(V.T @ A_cl @ V, V.T @ B, C_cl @ V)
    got = l2gain.peak_of_true_loop(d)
    assert got.stable and got.value == pytest.approx(expected, rel=1e-7)
    # From w2 it is unbounded: the literal loop itself is not Hurwitz.
    assert np.sum(np.abs(np.linalg.eigvals(A_cl)) < 1e-10) == 2
    assert not l2gain.hinf_norm(l2gain.linear_closed_loop(d, literal=True)).stable


# ------------------------------------------------------------------------ the paper's setting


def test_paper_setting_design_is_verified(paper_design):
    d = paper_design
    m = d.model
    P, Z = d  # unpacks as (P, Z)
    assert P is d.P and Z is d.Z
    g, eps = GAMMA, EPS
    r13, r14 = _residuals_written_out(d)
    assert r13 < 1e-10 and r14 < 1e-10
    assert d.residual_P < 1e-10 and d.residual_Z < 1e-10
    assert np.array_equal(P, P.T) and np.array_equal(Z, Z.T)
    assert sym_eigs(P)[0] > 0 and sym_eigs(Z)[0] > 0
    c1 = m.A1 + (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P
    A_eps = m.A1 + m.B1 @ m.B1.T @ P / g**2
    c2 = A_eps - Z @ (m.C2.T @ m.C2 - P @ m.B2 @ m.B2.T @ P / g**2)
    assert np.linalg.eigvals(c1).real.max() < 0 and np.linalg.eigvals(c2).real.max() < 0
    assert d.closed_loop_eigenvalues.shape == (12,) and d.closed_loop_eigenvalues.real.max() < 0
    assert (d.gamma, d.eps, d.rho, d.v_bar) == (GAMMA, EPS, RHO, V_BAR)
    assert d.q_d == tuple(QD) and d.problem.plant is d.plant
    # ε lower-bounds λ_min of a solution: bound_from_eps (derived below) for (13) and (14).
    assert sym_eigs(P)[0] >= bound_from_eps(m.A1, m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T, eps)
    assert sym_eigs(Z)[0] >= bound_from_eps(A_eps, P @ m.B2 @ m.B2.T @ P / g**2 - m.C2.T @ m.C2, eps)
    assert residuals_of(P, Z, m, g) == pytest.approx((r13, r14), rel=1e-3, abs=1e-15)
    assert m.problem.eps == eps


def bound_from_eps(A, R, eps):
    """A lower bound on λ_min(X) of any X > 0 with AᵀX + XA + Q + XRX = 0, Q ≥ εI: for the unit
    eigenvector x of λ = λ_min(X), xᵀ(…)x = 0 gives 2λ xᵀAx + λ² xᵀRx = −xᵀQx ≤ −ε, so
    ε ≤ λ(2‖A‖ + λ‖R‖), i.e. λ ≥ (−‖A‖ + √(‖A‖² + ε‖R‖)) / ‖R‖ (2-norms)."""
    a, r = np.linalg.norm(A, 2), np.linalg.norm(R, 2)
    return (-a + math.sqrt(a * a + eps * r)) / r


def test_literal_loop_keeps_the_conserved_dahl_modes(paper_design):
    # With the leak-free A1 in plant and observer, ℓ = [−σ1, 0, I] still has ℓA1 = 0 and
    # ℓB2 = 0, so [ℓ, 0] is a left eigenvector of the closed loop for s = 0, once per joint.
    eigs = paper_design.closed_loop_eigenvalues_literal
    assert np.sum(np.abs(eigs) < 1e-10) == 2
    assert np.sum(np.abs(paper_design.closed_loop_eigenvalues) < 1e-6) == 0


PRINTED_P = np.array(
    [
        [6.129, 0.0, 0.0, 0.743, 0.0, 0.0],
        [0.0, 9.93, 2.977, 0.0, 1.952, 0.758],
        [0.0, 2.977, 1.466, 0.0, 0.795, 0.352],
        [0.743, 0.0, 0.0, 0.182, 0.0, 0.0],
        [0.0, 1.952, 0.795, 0.0, 0.495, 0.203],
        [0.0, 0.758, 0.352, 0.0, 0.203, 0.088],
    ]
)
PRINTED_Z = np.array(
    [
        [40.55, 0.0, 0.0, 139.69, 0.0, 0.0],
        [0.0, 890.83, 234.12, 0.0, 313.53, 92.61],
        [0.0, 234.12, 152.61, 0.0, 51.22, 95.02],
        [139.69, 0.0, 0.0, 504.28, 0.0, 0.0],
        [0.0, 313.53, 51.22, 0.0, 132.20, -13.57],
        [0.0, 92.61, 95.02, 0.0, -13.57, 117.59],
    ]
)


@pytest.mark.parametrize(
    "order", [("e1", "e2", "v1", "v2", "F1", "F2"), ("e1", "v1", "F1", "e2", "v2", "F2")], ids=["blocks", "joints"]
)
@pytest.mark.parametrize("v_bar", [0.05, 0.0])
def test_printed_P_Z_do_not_solve_13_14(order, v_bar):
    m = linearize(problem(v_bar=v_bar))
    idx = [m.state_labels.index(label) for label in order]  # printed index -> model index
    perm = np.zeros((6, 6))
    perm[idx, range(6)] = 1.0
    P, Z = perm @ PRINTED_P @ perm.T, perm @ PRINTED_Z @ perm.T
    r13, r14 = residuals_of(P, Z, m, GAMMA)
    assert r13 > 1.0 and r14 > 1.0  # a solution would give ~1e-15
    # residuals_of is (13)/(14) as written out here (not rounding-level: 1e-12 relative).
    g, I6 = GAMMA, np.eye(6)
    q13 = m.C1.T @ m.C1 + EPS * I6
    f13 = P @ m.A1 + m.A1.T @ P + q13 + P @ (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P
    A_eps = m.A1 + m.B1 @ m.B1.T @ P / g**2
    q14 = m.B1 @ m.B1.T + EPS * I6
    f14 = A_eps @ Z + Z @ A_eps.T + q14 + Z @ (P @ m.B2 @ m.B2.T @ P / g**2 - m.C2.T @ m.C2) @ Z
    assert r13 == pytest.approx(np.linalg.norm(f13) / np.linalg.norm(q13), rel=1e-12)
    assert r14 == pytest.approx(np.linalg.norm(f14) / np.linalg.norm(q14), rel=1e-12)
    # Sanity: the paper's (smallest eigenvalue ≈ 9.1e-4) P is positive definite as printed, and
    # too close to singular to solve (13) with ε = 0.8 in any state order (the bound is
    # invariant under permutations): formulation §6's "smallest eigenvalue is too small".
    assert sym_eigs(PRINTED_P)[0] == pytest.approx(9.1e-4, rel=0.01)
    bound = bound_from_eps(m.A1, m.B1 @ m.B1.T / GAMMA**2 - m.B2 @ m.B2.T, EPS)
    assert sym_eigs(PRINTED_P)[0] < 0.1 * bound


# ------------------------------------------------------------------------------ γ-iteration


def test_gamma_iteration_history_and_bracket(paper_search):
    s = paper_search
    assert s.converged and s.gamma_star / s.gamma_lower - 1.0 <= 1e-4
    assert s.iterations <= 100 and len(s.history) > s.iterations
    assert s.problem is s.model.problem and s.rtol == 1e-4
    for t in s.history:
        assert t.passed == (t.gamma >= s.gamma_star)  # one threshold, no exceptions
        if not t.passed:
            assert t.condition in ("C1", "C2") and t.reason.startswith(t.condition)
        else:
            assert t.condition is None and t.reason is None
    fails = [t for t in s.history if not t.passed]
    assert fails and max(t.gamma for t in fails) == s.gamma_lower
    assert min(t.gamma for t in s.history if t.passed) == s.gamma_star
    # The paper reports γ* ≈ 100 for this setting; it is of that order here.
    assert 50.0 < s.gamma_star < 150.0
    # Independently of the bisection: at γ* (1 ± 1e-3) C1 holds / fails, checked with the
    # Riccati solver and the conditions written out (closed loop Hurwitz, P > 0).
    m = s.model
    for factor, holds in ((1 + 1e-3, True), (1 - 1e-3, False)):
        g = s.gamma_star * factor
        rec = solve_state_feedback_are(m.A1, m.B1, m.B2, m.C1, g, EPS)
        if holds:
            P = rec.X
            c1 = m.A1 + (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P
            assert rec.ok and np.linalg.eigvals(c1).real.max() < 0 and sym_eigs(P)[0] > 0
        else:
            assert not rec.ok


def test_gamma_iteration_with_range_tolerance_and_iteration_bound(paper_search):
    pr = problem()
    s = gamma_iteration(pr, gamma_range=(10.0, 1000.0), rtol=1e-6)
    assert s.history[0].gamma == 1000.0 and s.history[1].gamma == 10.0
    assert s.converged and s.gamma_star / s.gamma_lower - 1.0 <= 1e-6
    assert abs(s.gamma_star / paper_search.gamma_star - 1.0) <= 1e-4 + 1e-6
    assert pr.gamma_iteration(gamma_range=(10.0, 1000.0), rtol=1e-6).gamma_star == s.gamma_star
    short = gamma_iteration(pr, gamma_range=(10.0, 1000.0), max_iter=3)
    assert short.iterations == 3 and not short.converged and len(short.history) == 5
    low = gamma_iteration(pr, gamma_range=(200.0, 1000.0))
    assert low.gamma_star == 200.0 and low.gamma_lower is None and low.failed_condition is None
    with pytest.raises(GammaRangeError) as info:
        gamma_iteration(pr, gamma_range=(1.0, 20.0))
    assert info.value.condition == "C1" and "gamma_range" in str(info.value)
    assert info.value.gamma_range == (1.0, 20.0) and info.value.history[0].gamma == 20.0
    # Only the top was tried; the message names it, its failure and the remedy.
    top = info.value.history
    assert len(top) == 1 and top[0].passed is False and top[0].condition == "C1"
    assert str(info.value) == f"C1/C2 fail at the top of gamma_range, γ = 20: {top[0].reason}. " + (
        "Widen gamma_range (γ* > its upper end)."
    )


def test_gamma_star_beyond_the_default_range_raises_gamma_range_error_with_its_range_and_history(paper_search):
    # W_d = W_f = 1e9 multiply B1 by 1e9 and change nothing else that (13) reads (A1, B2, C1):
    # R = γ⁻²(1e9 B1)(1e9 B1)ᵀ − B2B2ᵀ, so C1 holds at γ exactly where the paper's C1 holds at
    # γ / 1e9. The paper's γ* is about 100, so γ* here is about 1e11, beyond the default search
    # (γ = 1, 10, ... up to 1e8), at every γ of which C1 fails (γ / 1e9 <= 0.1).
    heavy = Problem(PAPER, QD, rho=RHO, eps=EPS, v_bar=V_BAR, weights=nlhinf.Weights(torque=1e9, friction=1e9))
    m, m0 = linearize(heavy), paper_search.model
    np.testing.assert_array_equal(m.B1, 1e9 * m0.B1)
    for name in ("A1", "B2", "C1", "C2"):
        np.testing.assert_array_equal(getattr(m, name), getattr(m0, name))
    assert paper_search.gamma_star > 0.1  # so C1 fails wherever γ / 1e9 <= 0.1
    with pytest.raises(GammaRangeError) as info:
        gamma_iteration(heavy)
    err = info.value
    assert err.gamma_range == (1e-8, 1e8)
    assert err.condition == "C1"
    tried = [10.0**k for k in range(9)]  # 1, 10, ..., 1e8: the documented steps of 10 from γ = 1
    assert [t.gamma for t in err.history] == tried
    assert all(t.passed is False and t.condition == "C1" and t.reason.startswith("C1: ") for t in err.history)
    msg = str(err)
    assert msg.startswith("C1/C2 still fail at γ = 1e+08 (searched up to 1e+08): ")
    assert err.history[-1].reason in msg and "beyond the search range" in msg
    # ... and the likely cause, for the user to act on.
    assert msg.endswith("a mode is nearly uncontrollable or undetectable (e.g. a very small v_bar).")
    # The same scaling, measured above the default range: γ* = 1e9 × the paper's γ* (each to the
    # bisection's relative tolerance 1e-4).
    above = gamma_iteration(heavy, gamma_range=(1e10, 1e12))
    assert above.gamma_star == pytest.approx(1e9 * paper_search.gamma_star, rel=3e-4)
    assert above.failed_condition == "C1" and above.converged
    # synthesize at a γ inside the searched range: too small, and γ* is reported as infinite.
    with pytest.raises(GammaTooSmallError) as small:
        synthesize(heavy, 1e8)
    assert small.value.gamma == 1e8 and small.value.condition == "C1" and small.value.gamma_star == math.inf
    assert "γ* is beyond the search range" in str(small.value) and "searched up to 1e+08" in str(small.value)


def test_when_every_gamma_down_to_the_range_end_passes_gamma_star_is_the_last_gamma_tried():
    # No disturbance reaches the plant (W_d = W_f = 0: B1 = 0, the w0 columns are zero anyway) and
    # ε = 0, at a q_d where A1 is Hurwitz. Then (13) does not involve γ (it is the LQR equation
    # with R = −B2B2ᵀ, Q = C1ᵀC1), and (14) has Q = B1B1ᵀ = 0 and Aε = A1, so Z = 0 is its
    # stabilizing solution at every γ: C1 and C2 hold for every γ.
    quiet = Problem(PAPER, QD, rho=RHO, eps=0.0, v_bar=V_BAR, weights=nlhinf.Weights(torque=0.0, friction=0.0))
    m = linearize(quiet)
    assert not np.any(m.B1) and np.linalg.eigvals(m.A1).real.max() < 0.0
    s = gamma_iteration(quiet)
    # The documented search: γ = 1, then down by factors of 10 while γ >= 1e-8.
    expected = [10.0**-k for k in range(9)]
    assert [t.gamma for t in s.history] == pytest.approx(expected, rel=1e-14)
    assert all(t.passed is True and t.condition is None and t.reason is None for t in s.history)
    assert s.gamma_star == s.history[-1].gamma == pytest.approx(1e-8, rel=1e-14)
    assert s.gamma_lower is None and s.failed_condition is None
    assert s.converged is True and s.iterations == 0
    # The design there is the LQR state feedback (scipy's CARE) with Z = 0.
    d = s.design(s.gamma_star)
    lqr = sla.solve_continuous_are(m.A1, m.B2, m.C1.T @ m.C1, np.eye(m.B2.shape[1]))
    np.testing.assert_allclose(d.P, lqr, rtol=1e-8, atol=1e-10 * np.abs(lqr).max())
    np.testing.assert_allclose(d.Z, 0.0, atol=1e-12)
    # With Q = 0 in (14) its residual is reported absolute (there is no ‖Q‖ to divide by): 0 here.
    assert d.residual_Z == pytest.approx(0.0, abs=1e-12)
    assert d.riccati_Z.asymmetry == 0.0  # X = 0 is symmetric (0, not 0/0)
    # With a range, the lower end passing ends the search there without bisection.
    ranged = gamma_iteration(quiet, gamma_range=(1e-3, 1e3))
    assert [t.gamma for t in ranged.history] == [1e3, 1e-3]
    assert ranged.gamma_star == 1e-3 and ranged.gamma_lower is None and ranged.iterations == 0


def test_design_just_below_gamma_star_raises_gamma_too_small(paper_search):
    g = paper_search.gamma_lower * (1 - 1e-3)
    with pytest.raises(GammaTooSmallError) as info:
        synthesize(problem(), g)
    err = info.value
    assert err.condition == paper_search.failed_condition == "C1"
    assert err.gamma == g
    assert err.gamma_star == pytest.approx(paper_search.gamma_star, rel=2e-4)
    assert "C1" in str(err) and f"{err.gamma_star:.6g}" in str(err)
    with pytest.raises(GammaTooSmallError):
        problem().synthesize(g)
    with pytest.raises(GammaTooSmallError):
        paper_search.design(g)


def test_design_just_below_gamma_star_when_c2_binds_raises_gamma_too_small_naming_c2():
    # With ρ = 100 and ε = 0 the coupling, i.e. (14), limits γ* (cross-checked against sb10ad in
    # test_gamma_star_at_eps0_equals_sb10ad): just below γ*, C1 still holds and C2 fails, so
    # synthesize must refuse γ for C2, not build a design from the failed (14).
    pr = problem(rho=100.0, eps=0.0)
    s = gamma_iteration(pr)
    assert s.failed_condition == "C2"
    g = s.gamma_lower * (1 - 1e-3)
    m = s.model
    assert solve_state_feedback_are(m.A1, m.B1, m.B2, m.C1, g, 0.0).ok  # C1 holds at g
    with pytest.raises(GammaTooSmallError) as info:
        synthesize(pr, g)
    assert info.value.condition == "C2" and info.value.gamma == g
    assert info.value.gamma_star == pytest.approx(s.gamma_star, rel=2e-4)


def test_conditioning_is_reported_near_gamma_star():
    s = gamma_iteration(problem(), rtol=1e-8)
    near = s.design(s.gamma_star)
    far = s.design(GAMMA)
    assert near.residual_P < 1e-10 and near.residual_Z < 1e-10
    # The binding C1 degenerates as γ ↓ γ*: the Hamiltonian of (13) approaches the imaginary
    # axis and the closed loop of C1 loses its margin; far from γ* both are much larger.
    assert near.conditioning["axis_gap_P"] < 1e-3 * far.conditioning["axis_gap_P"]
    assert near.conditioning["margin_C1"] < 1e-3 * far.conditioning["margin_C1"]
    assert near.conditioning["margin_C1"] > 0
    c1 = near.model.A1 + (near.model.B1 @ near.model.B1.T / near.gamma**2 - near.model.B2 @ near.model.B2.T) @ near.P
    assert near.conditioning["margin_C1"] == pytest.approx(-np.linalg.eigvals(c1).real.max(), rel=1e-6)


# ---------------------------------------------------------------------------------- diagnosis


@pytest.mark.parametrize("call", ["gamma_iteration", "synthesize"])
def test_literal_plant_is_diagnosed_before_any_riccati_equation(call, monkeypatch):
    # "Diagnosed fast" without a clock: no Riccati equation may be solved on the way to the error.
    def forbidden(*args, **kwargs):
        raise AssertionError("a Riccati equation was solved for an infeasible problem")

    monkeypatch.setattr(hinf, "solve_state_feedback_are", forbidden)
    monkeypatch.setattr(hinf, "solve_observer_are", forbidden)
    with pytest.raises(InfeasibleProblemError) as info:
        if call == "gamma_iteration":
            gamma_iteration(problem(v_bar=0.0))
        else:
            synthesize(problem(v_bar=0.0), GAMMA)
    msg = str(info.value)
    assert "F - sigma1*(q - q_d)" in msg and "F_i − σ1_i·(q_i − q_d,i)" in msg
    assert "v_bar > 0" in msg and "uncontrollable" in msg and "γ* = ∞" in msg
    modes = np.array(info.value.modes)
    assert modes.shape == (2,) and np.all(np.abs(modes) < 1e-10)


def test_one_joint_without_leak_is_named():
    with pytest.raises(InfeasibleProblemError) as info:
        gamma_iteration(problem(v_bar=(0.05, 0.0)))
    assert "joint(s) 2" in str(info.value) and len(info.value.modes) == 1
    assert "F2 − σ1_2·(q2 − q_d,2)" in str(info.value)


def test_undetectable_mode_is_named():
    # Measuring velocity only (C2 = [0, I, 0]) leaves e unobservable at s = 0 in the literal plant.
    m = linearize(problem(v_bar=0.0))
    m = dataclasses.replace(m, C2=np.hstack([np.zeros((2, 2)), np.eye(2), np.zeros((2, 2))]))
    with pytest.raises(InfeasibleProblemError) as info:
        check_stabilizability_detectability(m)
    assert "undetectable" in str(info.value) and "uncontrollable" in str(info.value)
    check_stabilizability_detectability(linearize(problem()))  # the leaky model passes
    # PBH written out here: rank [A1 − 0·I; C2] < 6 for the velocity measurement.
    assert np.linalg.matrix_rank(np.vstack([m.A1, m.C2])) < 6


# ------------------------------------------------------------------------- numerical regimes


def test_very_large_gamma_tends_to_lqr_and_kalman():
    m = linearize(problem())
    d = synthesize(problem(), 1e8)
    I6 = np.eye(6)
    P_lqr = sla.solve_continuous_are(m.A1, m.B2, m.C1.T @ m.C1 + EPS * I6, np.eye(2))
    Z_kal = sla.solve_continuous_are(m.A1.T, m.C2.T, m.B1 @ m.B1.T + EPS * I6, np.eye(2))
    np.testing.assert_allclose(d.P, P_lqr, rtol=1e-8, atol=1e-10 * np.abs(P_lqr).max())
    np.testing.assert_allclose(d.Z, Z_kal, rtol=1e-8, atol=1e-10 * np.abs(Z_kal).max())
    assert d.residual_P < 1e-10 and d.residual_Z < 1e-10


def test_eps_to_zero_is_continuous():
    d0 = synthesize(problem(eps=0.0), 10.0)
    d1 = synthesize(problem(eps=1e-10), 10.0)
    for a, b in ((d0.P, d1.P), (d0.Z, d1.Z)):
        assert np.linalg.norm(a - b) / np.linalg.norm(a) < 1e-7
    g0 = gamma_iteration(problem(eps=0.0), rtol=1e-7).gamma_star
    g1 = gamma_iteration(problem(eps=1e-10), rtol=1e-7).gamma_star
    assert abs(g1 / g0 - 1.0) < 1e-6


@pytest.mark.parametrize("factor", [1e-3, 1e3, 1e6])
def test_scaled_plant_designs_are_accurate(factor):
    s = gamma_iteration(problem(PAPER.scaled(factor)))
    d = s.design(2.0 * s.gamma_star)
    # Relative to the size of its terms the residual is at rounding level, and the closed
    # loop is stable; relative to ‖Q‖ alone it cannot be (‖P‖ grows like factor²).
    assert d.riccati_P.scaled_residual < 1e-13 and d.riccati_Z.scaled_residual < 1e-13
    assert d.closed_loop_eigenvalues.real.max() < 0
    assert sym_eigs(d.P)[0] > 0 and sym_eigs(d.Z)[0] > 0
    A_cl, _, _ = loop_written_out(d.model, d.P, d.Z, d.gamma)
    assert np.linalg.eigvals(A_cl).real.max() < 0


# ------------------------------------------------------------------------------ bad arguments


@pytest.mark.parametrize(
    "name,value",
    [
        ("eps", -1e-3),
        ("eps", math.nan),
        ("rho", 0.0),
        ("rho", -1.45),
        ("rho", math.inf),
        ("v_bar", -0.01),
        ("v_bar", math.nan),
        ("v_bar", (0.05, -1.0)),
        ("q_d", (math.nan, 0.3)),
        ("q_d", (0.1, 0.3, 0.0)),
    ],
)
def test_bad_problem_arguments_are_named(name, value):
    kwargs = dict(plant=PAPER, q_d=QD, rho=RHO, eps=EPS, v_bar=V_BAR)
    with pytest.raises(ParameterError) as info:
        Problem(**{**kwargs, name: value})
    assert info.value.name == name and str(info.value).startswith(name)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, 1e-101, 1e101])
def test_bad_gamma_is_named(value):
    with pytest.raises(ParameterError) as info:
        synthesize(problem(), value)
    assert info.value.name == "gamma" and str(info.value).startswith("gamma")


def test_problem_and_plant_types_are_checked():
    with pytest.raises(TypeError, match="Problem"):
        synthesize(PAPER, GAMMA)
    with pytest.raises(TypeError, match="Problem"):
        gamma_iteration(PAPER)
    with pytest.raises(TypeError, match="Plant"):
        Problem(PAPER.arm, QD)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(rtol=0.0), "rtol"),
        (dict(rtol=1.0), "rtol"),
        (dict(max_iter=0), "max_iter"),
        (dict(gamma_range=(5.0, 1.0)), "gamma_range"),
        (dict(gamma_range=(-1.0, 10.0)), "gamma_range"),
        (dict(gamma_range=(math.nan, 10.0)), "gamma_range"),
    ],
)
def test_bad_search_arguments_are_named(kwargs, name):
    with pytest.raises(ParameterError) as info:
        gamma_iteration(problem(), **kwargs)
    assert info.value.name == name


@pytest.mark.parametrize(
    "kwargs,name,value,rule",
    [
        (dict(rtol=1.5), "rtol", 1.5, "must be < 1"),
        (dict(rtol=1e-13), "rtol", 1e-13, "must be >= 1e-12 "),
        (dict(max_iter=10_001), "max_iter", 10_001, "must be an integer in [1, 10000]"),
        (dict(gamma_range=(0.0, 5.0)), "gamma_range", (0.0, 5.0), "must be (lo, hi) with 0 < lo < hi"),
        (dict(gamma_range=(1e-101, 5.0)), "gamma_range[0]", 1e-101, "must be in [1e-100, 1e+100] "),
        (dict(gamma_range=(1.0, 1e101)), "gamma_range[1]", 1e101, "must be in [1e-100, 1e+100] "),
    ],
    ids=["rtol-1.5", "rtol-1e-13", "max_iter-10001", "range-from-0", "range-below-1e-100", "range-above-1e100"],
)
def test_bad_search_arguments_are_refused_with_their_value_and_the_rule(kwargs, name, value, rule):
    # The documented bounds: rtol in [1e-12, 1), 1 <= max_iter <= 10000, 0 < lo < hi, γ in [1e-100, 1e100].
    with pytest.raises(ParameterError) as info:
        gamma_iteration(problem(), **kwargs)
    assert info.value.name == name and info.value.value == value and info.value.rule.startswith(rule)


def test_a_gamma_outside_1e_100_to_1e100_is_refused_with_the_rule():
    for g in (1e-101, 1e101):
        with pytest.raises(ParameterError) as info:
            synthesize(problem(), g)
        assert info.value.name == "gamma" and info.value.value == g
        assert info.value.rule.startswith("must be in [1e-100, 1e+100] ")


def test_residuals_of_refuses_a_p_or_z_of_the_wrong_shape_or_not_symmetric_by_name(paper_design):
    d = paper_design
    nx = d.P.shape[0]
    asym = d.Z.copy()
    asym[0, 1] += 1.0
    for P, Z, name in (
        (d.P[:-1, :-1], d.Z, "P"),
        (d.P, d.Z[:-1, :-1], "Z"),
        (d.P, np.eye(nx + 1), "Z"),
        (d.P, asym, "Z"),
    ):
        with pytest.raises(ParameterError) as info:
            residuals_of(P, Z, d.model, d.gamma)
        assert info.value.name == name
    with pytest.raises(ParameterError) as info:
        residuals_of(d.P, d.Z, d.model, -1.0)
    assert info.value.name == "gamma"


def test_riccati_solvers_check_their_arguments():
    with pytest.raises(ParameterError, match="^gamma"):
        solve_state_feedback_are([[1.0]], [[1.0]], [[1.0]], [[1.0]], -2.0, 0.0)
    for k, name in enumerate(("A1", "B1", "B2", "C1")):
        args = [[[1.0]], [[1.0]], [[1.0]], [[1.0]]]
        args[k] = [[math.nan]]
        with pytest.raises(ParameterError) as info:
            solve_state_feedback_are(*args, 2.0, 0.0)
        assert info.value.name == name
    with pytest.raises(ParameterError, match="^eps"):
        solve_observer_are([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]], 2.0, -0.5)
    with pytest.raises(ParameterError, match="^P"):
        solve_observer_are(np.eye(2), np.eye(2), np.eye(2), np.eye(2), [[1.0, 2.0], [0.0, 1.0]], 2.0, 0.0)


def test_a_riccati_solution_whose_closed_loop_is_not_hurwitz_fails_by_that_rule(monkeypatch):
    # a = 1, bu = 1, bw = 0, q = 1: −x² + 2x + 1 = 0 has the roots 1 ± √2. The stabilizing one is
    # 1 + √2 (closed loop a − x = −√2); 1 − √2 solves the equation just as well but leaves the
    # closed loop at +√2. The subspace method always finds the first; a refinement that drifted
    # to the other root (replaced here by one returning it) must be caught by the Hurwitz check.
    from nlhinf.design import riccati

    def to_the_other_root(A, R, Q, X, measure):
        a, r, q = float(A[0, 0]), float(R[0, 0]), float(Q[0, 0])
        roots = [(-a + sign * math.sqrt(a * a - r * q)) / r for sign in (1.0, -1.0)]
        return np.array([[next(x for x in roots if a + r * x > 0.0)]]), 0

    monkeypatch.setattr(riccati, "_newton", to_the_other_root)
    rec = riccati.solve_game_are([[1.0]], [[0.0]], [[1.0]], [[1.0]], 2.0, definite=False)
    assert rec.ok is False and rec.condition == "C1"
    assert rec.X[0, 0] == pytest.approx(1.0 - math.sqrt(2.0), rel=1e-12)
    assert rec.residual < 1e-14  # it does solve the equation: only the Hurwitz rule rejects it
    assert rec.closed_loop_eigenvalues.real == pytest.approx([math.sqrt(2.0)], rel=1e-12)
    assert rec.reason == f"C1: the closed-loop matrix of C1 is not Hurwitz (max Re λ = {math.sqrt(2.0):.3e})"


def test_a_riccati_solution_that_is_not_finite_fails_by_that_rule_and_keeps_cond_u1(monkeypatch):
    # A refinement that overflowed (replaced here by one returning inf): the record says so and
    # still reports the stable subspace's cond U1 (a 1 × 1 U1 has condition number 1).
    from nlhinf.design import riccati

    monkeypatch.setattr(riccati, "_newton", lambda A, R, Q, X, measure: (np.full_like(X, np.inf), 1))
    rec = riccati.solve_game_are([[1.0]], [[0.0]], [[1.0]], [[1.0]], 2.0, definite=True, name="P")
    assert rec.ok is False and rec.reason == "C1: P is not finite"
    assert rec.cond_U1 == 1.0 and rec.newton_steps == 2  # one "step" in each of the two refinements


def test_newton_refinement_does_not_start_from_a_non_stabilizing_x():
    # Near the anti-stabilizing root 1 − √2 of −x² + 2x + 1 = 0 the closed loop 1 − x is unstable:
    # a Newton (Kleinman) step from there is not a descent step; X must come back unchanged.
    from nlhinf.design import riccati

    A, R, Q = np.array([[1.0]]), np.array([[-1.0]]), np.array([[1.0]])
    X0 = np.array([[1.0 - math.sqrt(2.0) + 1e-3]])
    X, steps = riccati._newton(A, R, Q, X0, riccati._rel_residual)
    assert steps == 0 and X[0, 0] == X0[0, 0]


def test_an_overflowing_hamiltonian_gives_a_failed_record_without_x():
    # γ⁻²·bw² = 1e400 is not representable: the record fails (ok is False, not merely falsy),
    # names the equation and γ, and carries no solution and no Newton steps.
    from nlhinf.design import riccati

    rec = riccati.solve_game_are([[1.0]], [[1e200]], [[1.0]], [[1.0]], 1e-100, definite=True)
    assert rec.ok is False and rec.condition == "C1" and rec.equation == "(13)"
    assert (
        rec.reason
        == "C1: the Hamiltonian of (13) is not representable in floating point at γ = 1e-100 (its entries overflow)"
    )
    assert rec.X is None and rec.closed_loop is None and rec.newton_steps == 0 and rec.cond_U1 == math.inf
    assert math.isnan(rec.residual) and rec.closed_loop_eigenvalues.size == 0


def test_definiteness_of_x_is_checked_relative_to_its_largest_eigenvalue():
    # a = −1, no inputs: −2X + Q = 0, X = Q/2, closed loop −I (Hurwitz). Q = [[s, d], [d, s]]
    # (symmetric under swapping the states, so the state scaling is the same for both and the
    # ratio λ_min/λ_max is that of X) gives X the eigenvalues (s + d)/2 = 100 and (s − d)/2 = λ.
    from nlhinf.design import riccati

    def solve(lam, definite):
        s, d = 100.0 + lam, 100.0 - lam
        return riccati.solve_game_are(
            -np.eye(2), np.zeros((2, 1)), np.zeros((2, 1)), [[s, d], [d, s]], 1.0, definite=definite
        )

    # X >= 0 to 1e-10 of λ_max: λ = −5e-9 (−5e-11 relative) passes, −2.5e-8 (−2.5e-10) does not.
    assert solve(-5e-9, definite=False).ok
    bad = solve(-2.5e-8, definite=False)
    assert bad.ok is False and bad.reason.startswith("C1: X is not positive semidefinite (λ_min = -2.500e-08, ")
    # X > 0: X = −diag(1, 0.5) is refused, the message giving its extreme eigenvalues.
    neg = riccati.solve_game_are(
        -np.eye(2), np.zeros((2, 1)), np.zeros((2, 1)), -np.diag([2.0, 1.0]), 1.0, definite=True
    )
    assert neg.reason == "C1: X is not positive definite (λ_min = -1.000e+00, λ_max = -5.000e-01)"
    assert neg.min_eig == pytest.approx(-1.0) and neg.max_eig == pytest.approx(-0.5)


def test_a_mass_matrix_positive_definite_but_singular_in_floating_point_is_refused_by_name():
    # M = [[46, 29], [29, m22]] (b = 0: M does not depend on q) with m22 = 18.282608695652176:
    # det M = 46 m22 − 29² > 0 exactly (the arm accepts it), but LU's Schur complement
    # m22 − fl(29/46)·29 rounds to exactly 0, so numpy's inverse raises LinAlgError. The
    # linearization must then refuse the plant by name, not let the LinAlgError out.
    from fractions import Fraction

    m22 = 18.282608695652176
    assert Fraction(46) * Fraction(m22) - Fraction(29) ** 2 > 0
    arm = TwoLinkArm(m11=46.0, m12=29.0, m22=m22, b=0.0)
    mass = arm.mass(QD)
    try:
        np.linalg.inv(mass)
    except np.linalg.LinAlgError:
        pass
    else:
        pytest.skip("this LAPACK inverts M (its LU did not hit the exact zero pivot): the branch is not reached")
    with pytest.raises(ParameterError) as info:
        linearize(problem(Plant(arm=arm)))
    assert info.value.name == "plant"
    # B2 = [0; M⁻¹; 0] is checked first: its first entry of M⁻¹, row n = 2 (the v rows), column 0.
    assert "B2[2, 0] = inf" in str(info.value) and "M(q_d)⁻¹: the arm's coefficients" in str(info.value)


# ------------------------------------------------------------------- hand-off to the controller


def test_regulator_takes_a_design_and_its_matrices(paper_design):
    """Hand-off to the C++ regulator: the design's P, Z, γ, q_d, ρ and nominal plant arrive intact."""
    d = paper_design
    reg = nlhinf.HinfRegulator(d)
    np.testing.assert_array_equal(reg.P, d.P)
    np.testing.assert_array_equal(reg.Z, d.Z)
    assert reg.gamma == d.gamma and reg.rho == d.rho and reg.design is d and reg.model is d.plant
    np.testing.assert_array_equal(reg.q_d, np.asarray(d.q_d))
    # τ_eq = G(q_d) of the nominal arm (the oracle's gravity).
    np.testing.assert_allclose(reg.equilibrium_torque, ref.gravity(d.plant.arm, QD), rtol=1e-14)
    # The linear part of u = −g2(ξ)ᵀPξ at small ξ is the state-feedback gain −B2ᵀP (written here).
    xi = 1e-7 * np.arange(1, 7)
    np.testing.assert_allclose(reg.control(xi), -d.model.B2.T @ d.P @ xi, rtol=1e-5)
    # And at any ξ it is the oracle's (34); the observer's ξ̇ is the oracle's (33).
    xi = np.array([0.02, -0.03, 0.1, -0.2, 0.4, -0.1])
    y = QD + np.array([0.01, -0.02])
    np.testing.assert_allclose(reg.control(xi), ref.regulator_control(d.plant, QD, d.P, xi), rtol=1e-12)
    np.testing.assert_allclose(
        reg.rhs(xi, y), ref.regulator_rhs(d.plant, QD, d.P, d.Z, d.gamma, xi, y), rtol=1e-11, atol=1e-12
    )
    # step returns the ABSOLUTE torque: from ξ(0) = 0, τ = G(q_d) + u(0) = G(q_d).
    tau = reg.step(QD + 0.01, 1e-3)
    np.testing.assert_allclose(tau, ref.gravity(d.plant.arm, QD), rtol=1e-14)
    P, Z = d
    with pytest.raises(ParameterError, match="P"):
        nlhinf.HinfRegulator.from_matrices(d.plant, QD, P + np.triu(np.ones_like(P), 1), Z, d.gamma)
    twin = nlhinf.HinfRegulator.from_matrices(d.plant, QD, P, Z, d.gamma)
    np.testing.assert_array_equal(twin.control(xi), reg.control(xi))
