"""Physics tests of the plain-numpy oracle (tests/oracle), written from formulation.md and the
model definitions.

Expected values come from the paper's printed model (formulation §1), from physics (energy,
Christoffel structure, passivity), from hand derivations, from finite differences, or from
scipy's independent integrators; never from the code under test. Model coefficients are held in
nlhinf's dataclasses (plain values) or in SimpleNamespace where a test needs values the package
would refuse or more joints than it has.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nlhinf
from oracle import lugre
from oracle import reference as ref

PAPER = nlhinf.Plant()
# A non-paper arm, so that a formula hard-wired to the paper's numbers would be caught.
OTHER_ARM = nlhinf.TwoLinkArm(m11=3.0, m12=0.5, m22=1.0, b=0.4, g1=10.0, g2=3.0)
ARMS = [PAPER.arm, OTHER_ARM]
QD = np.array(nlhinf.PAPER_Q_DESIRED)
# LuGre with σ1 small enough that σ1|v| ≤ 4 g(v) for |v| ≤ 4 rad/s (the passivity condition), and
# the package's stiff default.
LUGRE_PASSIVE = nlhinf.LuGreFriction(
    sigma0=(1e3, 2e3), sigma1=(1.0, 0.5), sigma2=(0.5, 0.3), fc=(5.0, 1.0), fs=(6.0, 1.5), vs=(0.1, 0.05)
)
LUGRE_STIFF = nlhinf.LuGreFriction()
PLANTS = {"dahl": PAPER, "lugre": nlhinf.Plant(friction=LUGRE_PASSIVE)}


def random_q(rng, size):
    return rng.uniform(-np.pi, np.pi, size=(size, 2))


def spd(rng, n=6, shift=1.0):
    A = rng.normal(size=(n, n))
    return A @ A.T / n + shift * np.eye(n)


def random_state(rng, plant):
    """(e, v, s) with a friction state of the model's scale (Dahl: N m; LuGre: FC/σ0)."""
    x = rng.normal(size=6)
    if ref.is_lugre(plant.friction):
        x[4:6] *= np.array(plant.friction.fc) / np.array(plant.friction.sigma0)
    return x


def g_matrices_by_differences(plant, q_d, x):
    """g1 (6×6) and g2 (6×2) as the (exact, the rhs being affine) differences of the oracle's rhs
    in w and τ: an independent check of the explicit matrices of formulation §2."""
    tau0 = ref.gravity(plant.arm, q_d)
    base = ref.plant_rhs(plant, q_d, x, tau0, np.zeros(6))
    g1 = np.column_stack([ref.plant_rhs(plant, q_d, x, tau0, np.eye(6)[j]) - base for j in range(6)])
    g2 = np.column_stack([ref.plant_rhs(plant, q_d, x, tau0 + np.eye(2)[j], np.zeros(6)) - base for j in range(2)])
    return g1, g2


def dahl_gamma_matrices(arm, q):
    """g1 (6x6, columns w0, w1, w2) and g2 (6x2) of formulation §2, built as explicit matrices."""
    Minv = np.linalg.inv(ref.mass_matrix(arm, q))
    g1 = np.zeros((6, 6))
    g1[2:4, 2:4] = Minv
    g1[4:6, 4:6] = np.eye(2)
    g2 = np.zeros((6, 2))
    g2[2:4, :] = Minv
    return g1, g2


def f1_plus_f2(plant, q_d, x):
    """f1(x) + f2(x) of formulation §2 for Dahl friction, written out independently of plant_rhs."""
    arm, fr = plant.arm, plant.friction
    e, v, F = x[0:2], x[2:4], x[4:6]
    q = q_d + e
    M = ref.mass_matrix(arm, q)
    fv, s1, fc = (np.array(a) for a in (fr.fv, fr.sigma1, fr.fc))
    f1 = np.concatenate(
        [
            v,
            -np.linalg.inv(M)
            @ (ref.coriolis_matrix(arm, q, v) @ v + ref.gravity(arm, q) - ref.gravity(arm, q_d) + np.diag(fv) @ v + F),
            np.diag(s1) @ v,
        ]
    )
    f2 = np.concatenate([np.zeros(4), -np.diag(s1) @ np.diag(np.abs(v)) @ np.linalg.inv(np.diag(fc)) @ F])
    return f1 + f2


def storage(plant, q_d, x):
    """E = T + U + the friction storage: Σ F_i²/(2 σ1_i) for the Dahl springs, Σ σ0 z²/2 for
    the LuGre bristles; written out here, not taken from the oracle."""
    q = q_d + x[0:2]
    fr = plant.friction
    if hasattr(fr, "sigma0"):
        spring = float(np.sum(0.5 * np.array(fr.sigma0) * x[4:6] ** 2))
    else:
        spring = float(np.sum(x[4:6] ** 2 / (2.0 * np.array(fr.sigma1))))
    return ref.kinetic_energy(plant.arm, q, x[2:4]) + ref.potential_energy(plant.arm, q) + spring


def rk4_trajectory(f, x0, dt, steps):
    xs = [np.asarray(x0, float)]
    for _ in range(steps):
        xs.append(ref.rk4_step(f, xs[-1], dt))
    return np.array(xs)


# ------------------------------------------------------------------------------------------
# Arm model
# ------------------------------------------------------------------------------------------


def test_mass_matrix_paper_values():
    # formulation §1: M11 = 8.77 + 1.02 cos q2, M12 = 0.76 + 0.51 cos q2, M22 = 0.62
    np.testing.assert_allclose(ref.mass_matrix(PAPER.arm, [0.0, 0.0]), [[9.79, 1.27], [1.27, 0.62]], rtol=1e-14)
    np.testing.assert_allclose(ref.mass_matrix(PAPER.arm, [0.3, np.pi / 2]), [[8.77, 0.76], [0.76, 0.62]], atol=1e-14)
    np.testing.assert_allclose(ref.mass_matrix(PAPER.arm, [-1.0, np.pi]), [[7.75, 0.25], [0.25, 0.62]], rtol=1e-14)


def test_gravity_and_coriolis_paper_values():
    q = np.array([0.7, -0.2])
    v = np.array([1.5, -0.5])
    g_expected = [74.48 * np.sin(0.7) + 6.174 * np.sin(0.5), 6.174 * np.sin(0.5)]
    np.testing.assert_allclose(ref.gravity(PAPER.arm, q), g_expected, rtol=1e-14)
    s = 0.51 * np.sin(-0.2)
    np.testing.assert_allclose(
        ref.coriolis_matrix(PAPER.arm, q, v), [[-s * -0.5, -s * 1.0], [s * 1.5, 0.0]], rtol=1e-14, atol=1e-15
    )
    assert ref.potential_energy(PAPER.arm, [0.0, 0.0]) == pytest.approx(-(74.48 + 6.174), rel=1e-14)


@pytest.mark.parametrize("arm", ARMS)
def test_mass_matrix_symmetric_positive_definite(arm):
    rng = np.random.default_rng(1)
    grid = [(q1, q2) for q1 in np.linspace(-np.pi, np.pi, 7) for q2 in np.linspace(-np.pi, np.pi, 73)]
    for q in list(grid) + list(random_q(rng, 200)):
        M = ref.mass_matrix(arm, q)
        assert M.shape == (2, 2)
        assert np.array_equal(M, M.T)
        assert np.min(np.linalg.eigvalsh(M)) > 0.0
        # M depends on q2 only
        np.testing.assert_allclose(M, ref.mass_matrix(arm, [0.0, q[1]]), rtol=1e-15)


@pytest.mark.parametrize("arm", ARMS)
def test_mdot_minus_2c_is_skew_symmetric(arm):
    # Ṁ along q̇ by central differences: Ṁ ≈ (M(q + h q̇) - M(q - h q̇)) / 2h, error O(h²) + round-off
    # ≈ 1e-10 at h = 1e-5; tolerance 1e-8 (entries of M are O(1..10)).
    rng = np.random.default_rng(2)
    h = 1e-5
    for q, v in zip(random_q(rng, 50), rng.normal(scale=2.0, size=(50, 2))):
        Mdot = (ref.mass_matrix(arm, q + h * v) - ref.mass_matrix(arm, q - h * v)) / (2 * h)
        N = Mdot - 2.0 * ref.coriolis_matrix(arm, q, v)
        np.testing.assert_allclose(N + N.T, np.zeros((2, 2)), atol=1e-8)
        # and not vacuously: the Coriolis matrix is not zero here
        assert np.max(np.abs(ref.coriolis_matrix(arm, q, v))) > 1e-6


@pytest.mark.parametrize("arm", ARMS)
def test_coriolis_is_christoffel_matrix(arm):
    # Skew-symmetry alone does not pin C down (C + any skew S passes); the Christoffel symbols do:
    # C_kj = Σ_i ½ (∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k) v_i, with ∂M/∂q_i by central differences.
    rng = np.random.default_rng(3)
    h = 1e-5
    for q, v in zip(random_q(rng, 30), rng.normal(scale=2.0, size=(30, 2))):
        dM = [
            (ref.mass_matrix(arm, q + h * np.eye(2)[i]) - ref.mass_matrix(arm, q - h * np.eye(2)[i])) / (2 * h)
            for i in range(2)
        ]
        C_fd = np.zeros((2, 2))
        for k in range(2):
            for j in range(2):
                C_fd[k, j] = sum(0.5 * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * v[i] for i in range(2))
        np.testing.assert_allclose(ref.coriolis_matrix(arm, q, v), C_fd, atol=1e-8)


@pytest.mark.parametrize("arm", ARMS)
def test_gravity_jacobian_and_potential_by_finite_differences(arm):
    # central differences, h = 1e-6: truncation ~ g h² ≈ 1e-10, round-off ~ 1e-16 g / h ≈ 1e-9
    rng = np.random.default_rng(4)
    h = 1e-6
    for q in random_q(rng, 50):
        J_fd = np.column_stack(
            [
                (ref.gravity(arm, q + h * np.eye(2)[i]) - ref.gravity(arm, q - h * np.eye(2)[i])) / (2 * h)
                for i in range(2)
            ]
        )
        J = ref.gravity_jacobian(arm, q)
        np.testing.assert_allclose(J, J_fd, atol=1e-7)
        np.testing.assert_allclose(J, J.T, atol=1e-14)  # G is a gradient: its Jacobian is a Hessian
        grad_U = np.array(
            [
                (ref.potential_energy(arm, q + h * np.eye(2)[i]) - ref.potential_energy(arm, q - h * np.eye(2)[i]))
                / (2 * h)
                for i in range(2)
            ]
        )
        np.testing.assert_allclose(ref.gravity(arm, q), grad_U, atol=1e-7)


def test_kinetic_energy_is_half_vMv():
    q, v = np.array([0.2, 1.1]), np.array([0.3, -0.8])
    M = np.array([[8.77 + 1.02 * np.cos(1.1), 0.76 + 0.51 * np.cos(1.1)], [0.76 + 0.51 * np.cos(1.1), 0.62]])
    assert ref.kinetic_energy(PAPER.arm, q, v) == pytest.approx(0.5 * v @ M @ v, rel=1e-14)


# ------------------------------------------------------------------------------------------
# Friction: Dahl
# ------------------------------------------------------------------------------------------


def test_friction_any_number_of_joints():
    fr = SimpleNamespace(fv=(1.0, 2.0, 0.5), sigma1=(3.0, 1.0, 2.0), fc=(2.0, 4.0, 1.0))
    v = np.array([0.5, -2.0, 0.0])
    F = np.array([1.0, 2.0, -3.0])
    w2 = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(ref.friction_torque(fr, v, F), [1.5, -2.0, -3.0], rtol=1e-15)
    np.testing.assert_allclose(ref.friction_torque(fr, v, F, w2), [1.5, -2.0, -3.0], rtol=1e-15)  # no w2 in F
    # σ1 v − σ1 |v| F / FC + w2, by hand
    expected = [1.5 - 3 * 0.5 * 1 / 2 + 0.1, -2.0 - 1 * 2.0 * 2 / 4 + 0.2, 0.0 + 0.3]
    np.testing.assert_allclose(ref.dahl_rate(fr, v, F, w2), expected, rtol=1e-15)
    np.testing.assert_allclose(ref.friction_rate(fr, v, F, w2), expected, rtol=1e-15)
    np.testing.assert_array_equal(ref.friction_w2_torque(fr), np.zeros(3))
    assert ref.friction_storage(fr, F) == pytest.approx(1 / 6 + 2.0 + 9 / 4, rel=1e-15)


def test_dahl_saturates_at_coulomb_level():
    # Under a constant velocity the Dahl state tends to FC sign(v): there the rate vanishes,
    # below it F grows towards it, above it F decays.
    fr = PAPER.friction
    fc = np.array(fr.fc)
    for v in (np.array([0.7, -0.3]), np.array([-2.0, 5.0])):
        s = np.sign(v)
        np.testing.assert_allclose(ref.dahl_rate(fr, v, fc * s, np.zeros(2)), 0.0, atol=1e-14)
        assert np.all(s * ref.dahl_rate(fr, v, 0.5 * fc * s, np.zeros(2)) > 0)
        assert np.all(s * ref.dahl_rate(fr, v, 1.5 * fc * s, np.zeros(2)) < 0)


# ------------------------------------------------------------------------------------------
# Friction: LuGre
# ------------------------------------------------------------------------------------------


def test_lugre_by_hand_any_number_of_joints():
    fr = SimpleNamespace(
        sigma0=(100.0, 200.0, 50.0),
        sigma1=(2.0, 1.0, 0.0),
        sigma2=(0.5, 0.0, 1.0),
        fc=(1.0, 2.0, 3.0),
        fs=(2.0, 2.0, 4.0),
        vs=(0.1, 1.0, 0.5),
    )
    v = np.array([0.1, -2.0, 0.0])
    z = np.array([1e-3, 2e-3, -4e-3])
    w2 = np.array([0.01, 0.0, 0.02])
    g = np.array([1.0 + np.exp(-1.0), 2.0, 4.0])  # FC + (FS − FC) exp(−(v/vs)²)
    np.testing.assert_allclose(lugre.stribeck(fr, v), g, rtol=1e-15)
    a = np.array([100.0 * 0.1 / g[0], 200.0 * 2.0 / 2.0, 0.0])
    np.testing.assert_allclose(lugre.decay(fr, v), a, rtol=1e-15)
    z_dot = v - a * z + w2 / np.array([100.0, 200.0, 50.0])  # w2 a force rate: ż gets w2/σ0
    np.testing.assert_allclose(ref.friction_rate(fr, v, z, w2), z_dot, rtol=1e-15)
    F = np.array([100.0, 200.0, 50.0]) * z + np.array([2.0, 1.0, 0.0]) * z_dot + np.array([0.5, 0.0, 1.0]) * v
    np.testing.assert_allclose(ref.friction_torque(fr, v, z, w2), F, rtol=1e-15)
    np.testing.assert_array_equal(ref.friction_w2_torque(fr), [2.0 / 100.0, 1.0 / 200.0, 0.0])  # σ1/σ0
    assert ref.friction_storage(fr, z) == pytest.approx(0.5 * (100 * 1e-6 + 200 * 4e-6 + 50 * 16e-6), rel=1e-15)


def test_lugre_stribeck_curve_and_steady_sliding():
    fr = LUGRE_STIFF
    fc, fs, vs, s0, s2 = (np.array(getattr(fr, k)) for k in ("fc", "fs", "vs", "sigma0", "sigma2"))
    np.testing.assert_allclose(lugre.stribeck(fr, [0.0, 0.0]), fs, rtol=1e-15)
    np.testing.assert_allclose(lugre.stribeck(fr, vs), fc + (fs - fc) / np.e, rtol=1e-15)
    np.testing.assert_allclose(lugre.stribeck(fr, 50 * vs), fc, rtol=1e-15)
    assert np.all(np.diff([lugre.stribeck(fr, k * vs) for k in np.linspace(0, 5, 20)], axis=0) < 0)  # decreasing
    # At a constant velocity z settles where ż = 0: z = sign(v) g(v)/σ0; there F is the static
    # friction curve sign(v) g(v) + σ2 v (Stribeck plus viscous); below it z grows, above it decays.
    for v in (np.array([0.004, -0.02]), np.array([-1.0, 3.0])):
        z_ss = np.sign(v) * lugre.stribeck(fr, v) / s0
        np.testing.assert_allclose(ref.friction_rate(fr, v, z_ss, np.zeros(2)), 0.0, atol=1e-15)
        np.testing.assert_allclose(
            ref.friction_torque(fr, v, z_ss), np.sign(v) * lugre.stribeck(fr, v) + s2 * v, rtol=1e-13
        )
        assert np.all(np.sign(v) * ref.friction_rate(fr, v, 0.5 * z_ss, np.zeros(2)) > 0)
        assert np.all(np.sign(v) * ref.friction_rate(fr, v, 1.5 * z_ss, np.zeros(2)) < 0)


def test_lugre_phi1_series_and_closed_form_agree():
    # φ1(x) = (1 − e^{−x})/x: the series (x ≤ 1) against the closed form just above, and against
    # expm1 where that is accurate; φ1(0) = 1; the closed form's large-x behaviour 1/x.
    for x in (1e-300, 1e-12, 1e-6, 0.01, 0.0999, 0.1, 0.3, 0.7, 1.0):
        assert lugre.phi1(x) == pytest.approx(-np.expm1(-x) / x, rel=2e-16)
    assert lugre.phi1(0.0) == 1.0
    assert lugre.phi1(1.0) == pytest.approx(lugre.phi1(np.nextafter(1.0, 2.0)), rel=1e-15)
    assert lugre.phi1(1e6) == pytest.approx(1e-6, rel=1e-15)


def test_lugre_update_solves_its_frozen_ode_exactly():
    # advance() is the exact solution of ż = v̄ − a(v̄) z + w2/σ0 over h (v̄ the mid-point velocity):
    # compare with scipy at tight tolerances, over decays x = a h from 1e-3 to 30.
    fr = LUGRE_PASSIVE
    z0, w2 = np.array([2e-3, -1e-3]), np.array([0.05, -0.02])
    for v0, v1, h in (
        (np.array([0.01, -0.02]), np.array([0.03, 0.01]), 1e-3),
        (np.array([1.0, -2.0]), np.array([1.5, -1.0]), 1e-2),
        (np.array([0.2, 0.4]), np.array([0.3, 0.1]), 0.05),
    ):
        vm = 0.5 * (v0 + v1)
        a = lugre.decay(fr, vm)
        sigma0 = np.array(fr.sigma0)
        sol = solve_ivp(
            lambda t, z, vm=vm, a=a, sigma0=sigma0: vm - a * z + w2 / sigma0,
            (0, h),
            z0,
            method="DOP853",
            rtol=1e-13,
            atol=1e-16,
        )
        np.testing.assert_allclose(lugre.advance(fr, v0, v1, w2, h, z0), sol.y[:, -1], rtol=1e-10)


def test_lugre_update_is_exact_for_the_true_bristle_ode_in_sliding():
    # Why the update holds v̄: with w2 = 0 and |v| ≫ vs (g = FC), ż = v − σ0|v|z/FC is linear in
    # the distance travelled, so for v linear in t without a sign change the exact solution is
    # z = sζ + (z0 − sζ) exp(−Δs/ζ), ζ = FC/σ0, s = sign(v), Δs = h|v̄| — which advance() is. A
    # fine integration of the true (time-varying) ODE agrees; a linear-v forcing with the frozen
    # decay would not (its error is v̇h/(2v) relative in the quasi-static deflection).
    fr = nlhinf.LuGreFriction(
        sigma0=(1e3, 1e4), sigma1=(1.0, 1.0), sigma2=(0.0, 0.0), fc=(5.0, 1.0), fs=(6.0, 1.5), vs=(0.01, 0.01)
    )
    s0, fc = np.array(fr.sigma0), np.array(fr.fc)
    v0, v1, h = np.array([0.5, -0.3]), np.array([1.5, -0.9]), 2e-3
    z0 = np.array([1e-3, -5e-5])
    vt = lambda t: v0 + (v1 - v0) * t / h  # noqa: E731
    sol = solve_ivp(
        lambda t, z: vt(t) - s0 * np.abs(vt(t)) * z / fc, (0, h), z0, method="Radau", rtol=1e-12, atol=1e-16
    )
    zeta, sgn, ds = fc / s0, np.sign(v0), h * np.abs(0.5 * (v0 + v1))
    by_hand = sgn * zeta + (z0 - sgn * zeta) * np.exp(-ds / zeta)
    got = lugre.advance(fr, v0, v1, np.zeros(2), h, z0)
    np.testing.assert_allclose(got, by_hand, rtol=1e-13)
    np.testing.assert_allclose(got, sol.y[:, -1], rtol=1e-8)
    x = lugre.decay(fr, 0.5 * (v0 + v1)) * h
    assert np.all(x > 0.3)  # not the trivial small-decay regime (x = 0.4 and 12 here)


@pytest.mark.parametrize("fr", [LUGRE_PASSIVE, LUGRE_STIFF], ids=["sigma1-small", "default"])
def test_lugre_power_balance_pointwise(fr):
    # F v − d/dt(σ0 z²/2) = σ2 v² + σ0 a z² + σ1 ż² + σ1 a z ż  (w2 = 0; write v = ż + a z):
    # with dE/dt of the plant (E = T + U + Σσ0 z²/2, τ = 0, w = 0) from central differences
    # along the vector field (h = 1e-6: round-off ~ 1e-16·|E|/h ≈ 1e-8), dE/dt = −Σ(that). It is
    # ≤ 0 where σ1|v| ≤ 4 g(v): the quadratic form in (z, ż) is PSD exactly then.
    plant = nlhinf.Plant(friction=fr)
    s0, s1, s2 = (np.array(getattr(fr, k)) for k in ("sigma0", "sigma1", "sigma2"))
    rng = np.random.default_rng(6)
    h = 1e-6

    def balance(x):
        f = ref.plant_rhs(plant, QD, x, np.zeros(2), np.zeros(6))
        dE = (storage(plant, QD, x + h * f) - storage(plant, QD, x - h * f)) / (2 * h)
        v, z = x[2:4], x[4:6]
        a = lugre.decay(fr, v)
        zd = v - a * z
        loss = s2 * v**2 + s0 * a * z**2 + s1 * zd**2 + s1 * a * z * zd
        assert dE == pytest.approx(-np.sum(loss), abs=1e-6 * (1 + np.sum(np.abs(loss))))
        return loss, np.all(s1 * np.abs(v) <= 4 * lugre.stribeck(fr, v))

    passive_draws = 0
    for _ in range(40):
        x = random_state(rng, plant)
        x[2:4] *= rng.choice([0.001, 0.01, 1.0])
        loss, passive = balance(x)
        if passive:
            passive_draws += 1
            assert np.sum(loss) >= -1e-12 * (1 + np.sum(np.abs(loss)))
    assert passive_draws > 0
    if fr is LUGRE_STIFF:
        # the condition is not vacuous: at v = 1 rad/s (σ1|v| = 316 > 4 g) the deflection
        # z* = σ1 v/(2σ0) minimizes the loss of joint 1 at v²(σ1 + σ2 − σ1² a/(4σ0)) < 0
        x = np.zeros(6)
        x[2:4] = 1.0
        x[4:6] = s1 / (2 * s0)
        loss, passive = balance(x)
        assert (
            not passive
            and loss[0] < 0
            and loss[0]
            == pytest.approx(
                1.0 * (s1[0] + s2[0] - s1[0] ** 2 * lugre.decay(fr, [1.0, 1.0])[0] / (4 * s0[0])), rel=1e-9
            )
        )


# ------------------------------------------------------------------------------------------
# Plant right-hand side, the form (1) and energy
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["dahl", "lugre"])
def test_plant_rhs_matches_form_1(kind):
    # ẋ = f1(x) + f2(x) + g1(x) w + g2(x) u with τ = G(q_d) + u (formulation §2); for LuGre g1 has
    # the block −M⁻¹σ1 in (v, w2) because F contains σ1 ż and ż contains w2.
    plant = PLANTS[kind]
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = random_state(rng, plant)
        u = rng.normal(size=2)
        w = rng.normal(size=6)
        g1, g2 = ref.input_matrices(plant, QD, x)
        g1_fd, g2_fd = g_matrices_by_differences(plant, QD, x)
        np.testing.assert_allclose(g1, g1_fd, atol=1e-12)
        np.testing.assert_allclose(g2, g2_fd, atol=1e-12)
        Minv = np.linalg.inv(ref.mass_matrix(plant.arm, QD + x[0:2]))
        # D = ∂F/∂w2 = σ1/σ0 and B = ∂ż/∂w2 = 1/σ0 for LuGre (w2 a force rate); 0 and I for Dahl
        if kind == "lugre":
            D = np.diag(np.array(plant.friction.sigma1) / np.array(plant.friction.sigma0))
            B = np.diag(1.0 / np.array(plant.friction.sigma0))
        else:
            D, B = np.zeros((2, 2)), np.eye(2)
        np.testing.assert_allclose(g1[2:4, 4:6], -Minv @ D, atol=1e-15)
        np.testing.assert_allclose(g1[4:6, 4:6], B, atol=1e-15)
        if kind == "dahl":
            np.testing.assert_allclose(g1, dahl_gamma_matrices(plant.arm, QD + x[0:2])[0], atol=1e-15)
            expected = f1_plus_f2(plant, QD, x) + g1 @ w + g2 @ u
        else:
            expected = ref.plant_rhs(plant, QD, x, ref.gravity(plant.arm, QD), np.zeros(6)) + g1 @ w + g2 @ u
        got = ref.plant_rhs(plant, QD, x, ref.gravity(plant.arm, QD) + u, w)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
        # w0 (measurement noise) does not enter the plant
        w_no0 = w.copy()
        w_no0[0:2] = 0.0
        np.testing.assert_array_equal(ref.plant_rhs(plant, QD, x, u, w), ref.plant_rhs(plant, QD, x, u, w_no0))


def test_power_balance_pointwise():
    # dE/dt = −vᵀ fv v − Σ |v_i| F_i² / FC_i for τ = 0, w = 0 (E = T + U + Σ F²/2σ1),
    # dE/dt evaluated as the central difference of E along the vector field.
    rng = np.random.default_rng(6)
    fr = PAPER.friction
    fv, fc = np.array(fr.fv), np.array(fr.fc)
    h = 1e-6
    for _ in range(30):
        x = rng.normal(size=6)
        f = ref.plant_rhs(PAPER, QD, x, np.zeros(2), np.zeros(6))
        dE = (storage(PAPER, QD, x + h * f) - storage(PAPER, QD, x - h * f)) / (2 * h)
        v, F = x[2:4], x[4:6]
        expected = -v @ (fv * v) - np.sum(np.abs(v) * F**2 / fc)
        assert dE == pytest.approx(expected, abs=1e-6 * (1 + abs(expected)))
        assert expected <= 0.0
        assert ref.storage(PAPER, QD, x) == pytest.approx(storage(PAPER, QD, x), rel=1e-14)


@pytest.mark.parametrize(
    "x0, spring_release",
    [
        # moving start, Dahl state loaded
        (np.array([0.6, -0.8, 1.5, -2.0, 0.8, -0.4]), False),
        # arm at rest hanging (q = 0) with the Dahl springs loaded: they push the arm, so T + U alone
        # *increases* at first, and only the full storage function E is monotone
        (np.concatenate([-QD, [0.0, 0.0, 4.0, 0.9]]), True),
    ],
)
def test_unforced_plant_never_gains_energy(x0, spring_release):
    # τ = 0 (no gravity compensation), w = 0, nonzero start (including the Dahl state):
    # E = T + U + Σ F²/2σ1 must be non-increasing along the RK4 trajectory. The velocities cross
    # zero several times (the |v| kink), so each step may carry a tiny integration error; allow 1e-9 J.
    dt, steps = 1e-3, 3000
    xs = rk4_trajectory(lambda s: ref.plant_rhs(PAPER, QD, s, np.zeros(2), np.zeros(6)), x0, dt, steps)
    E = np.array([storage(PAPER, QD, x) for x in xs])
    assert np.all(np.isfinite(E))
    assert np.max(np.diff(E)) <= 1e-9
    # not vacuous: it dissipates substantially, and the velocities do change sign
    assert E[-1] < E[0] - 0.5
    assert np.any(np.diff(np.sign(xs[:, 2])) != 0) and np.any(np.diff(np.sign(xs[:, 3])) != 0)
    if spring_release:
        TU = np.array(
            [
                ref.kinetic_energy(PAPER.arm, QD + x[0:2], x[2:4]) + ref.potential_energy(PAPER.arm, QD + x[0:2])
                for x in xs
            ]
        )
        assert np.max(TU) > TU[0] + 0.1


def test_unforced_lugre_plant_never_gains_energy():
    # The same with passive LuGre bristles (σ1|v| ≤ 4 g(v) checked along the run), stepped by the
    # oracle's split step: E = T + U + Σσ0 z²/2 never increases (1e-9 J per step for round-off
    # and the |v| kink), dissipates, and the velocities reverse.
    plant = PLANTS["lugre"]
    fr = plant.friction
    x = np.array([0.6, -0.8, 1.5, -2.0, 1e-3, -4e-4])
    E = [storage(plant, QD, x)]
    vs = [x[2:4]]
    for _ in range(1500):
        x = ref.plant_step(plant, QD, x, np.zeros(2), np.zeros(6), 1e-3)
        E.append(storage(plant, QD, x))
        vs.append(x[2:4])
        assert np.all(np.array(fr.sigma1) * np.abs(x[2:4]) <= 4 * lugre.stribeck(fr, x[2:4]))
    E, vs = np.array(E), np.array(vs)
    assert np.max(np.diff(E)) <= 1e-9
    assert E[-1] < E[0] - 0.5
    assert np.any(np.diff(np.sign(vs[:, 0])) != 0) and np.any(np.diff(np.sign(vs[:, 1])) != 0)


def test_lossless_arm_conserves_mechanical_energy():
    # fv = 0 and a negligible Dahl stiffness (σ1 = 1e-12, F0 = 0, so F stays ~1e-12): T + U is
    # conserved up to RK4 accuracy (global error O(dt⁴)).
    plant = nlhinf.Plant(PAPER.arm, nlhinf.DahlFriction(fv=(0.0, 0.0), sigma1=(1e-12, 1e-12), fc=(5.0, 1.0)))
    x0 = np.array([0.6, -0.8, 1.5, -2.0, 0.0, 0.0])
    dt, steps = 1e-3, 2000
    xs = rk4_trajectory(lambda s: ref.plant_rhs(plant, QD, s, np.zeros(2), np.zeros(6)), x0, dt, steps)
    TU = np.array(
        [ref.kinetic_energy(plant.arm, QD + x[0:2], x[2:4]) + ref.potential_energy(plant.arm, QD + x[0:2]) for x in xs]
    )
    assert np.max(np.abs(TU - TU[0])) < 1e-8 * abs(TU[0])
    assert np.max(np.abs(xs[:, 4:6])) < 1e-10
    # and the motion is real (energy moves between T and U)
    T = np.array([ref.kinetic_energy(plant.arm, QD + x[0:2], x[2:4]) for x in xs])
    assert np.ptp(T) > 1.0


def test_lossless_dahl_spring_conserves_total_storage():
    # fv = 0 and FC huge: the Dahl element is a lossless spring of stiffness σ1, so
    # E = T + U + Σ F²/2σ1 is conserved (T + U alone is not: energy flows into the spring).
    plant = nlhinf.Plant(PAPER.arm, nlhinf.DahlFriction(fv=(0.0, 0.0), sigma1=(3.0, 2.0), fc=(1e15, 1e15)))
    x0 = np.array([0.6, -0.8, 1.5, -2.0, 0.8, -0.4])
    xs = rk4_trajectory(lambda s: ref.plant_rhs(plant, QD, s, np.zeros(2), np.zeros(6)), x0, 1e-3, 2000)
    E = np.array([storage(plant, QD, x) for x in xs])
    assert np.max(np.abs(E - E[0])) < 1e-8 * abs(E[0])
    spring = np.array([np.sum(x[4:6] ** 2 / (2 * np.array([3.0, 2.0]))) for x in xs])
    assert np.ptp(spring) > 0.1


def test_rk4_fourth_order_convergence():
    # Smooth case: velocities start large and stay away from 0 over the short horizon, so |v| is
    # smooth along the trajectory. Reference: scipy DOP853 at rtol = atol = 1e-13.
    x0 = np.array([0.2, 0.1, 2.0, -1.5, 0.3, -0.2])
    tau = np.array([30.0, -5.0])
    w = np.array([0.0, 0.0, 0.5, -0.2, 0.1, 0.1])
    T = 0.2
    f = lambda s: ref.plant_rhs(PAPER, QD, s, tau, w)  # noqa: E731
    sol = solve_ivp(lambda t, s: f(s), (0.0, T), x0, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
    ts = np.linspace(0.0, T, 401)
    vs = sol.sol(ts)[2:4]
    assert np.min(np.abs(vs)) > 0.1  # premise: no velocity sign change
    x_true = sol.y[:, -1]
    errors = []
    for steps in (10, 20, 40):
        x = rk4_trajectory(f, x0, T / steps, steps)[-1]
        errors.append(np.max(np.abs(x - x_true)))
    assert errors[-1] > 1e-10  # well above the reference's own error
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for r in ratios:
        assert 12.0 < r < 20.0, (errors, ratios)
    np.testing.assert_array_equal(
        ref.plant_step(PAPER, QD, x0, tau, w, 1e-3), ref.plant_rk4_step(PAPER, QD, x0, tau, w, 1e-3)
    )


def test_rk4_step_on_linear_system_is_taylor_polynomial():
    # For ẋ = A x, one RK4 step is exactly (I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24) x.
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    x = np.array([1.0, -0.5])
    h = 0.1
    hA = h * A
    Phi = np.eye(2) + hA + hA @ hA / 2 + hA @ hA @ hA / 6 + hA @ hA @ hA @ hA / 24
    np.testing.assert_allclose(ref.rk4_step(lambda s: A @ s, x, h), Phi @ x, rtol=1e-14)


def test_lugre_split_step_converges_to_the_full_ode():
    # The oracle's split step (RK4 on (e, v), z by the exponential update) against scipy's Radau
    # on the full (e, v, z) ODE over 0.2 s of sliding with the stiff default bristles: error below
    # 1e-10 at dt = 1 ms (positions and velocities) and shrinking with dt.
    # (z starts at its quasi-static value sign(v) g(v)/σ0: with z far from it while sliding, the
    # first RK4 stage sees the bristle force of the transient, σ1 ż ≈ σ1 v, which lasts ~1/a ≪ dt)
    plant = nlhinf.Plant(friction=LUGRE_STIFF)
    v0 = np.array([0.8, -1.2])
    x0 = np.concatenate([[0.2, -0.1], v0, np.sign(v0) * lugre.stribeck(LUGRE_STIFF, v0) / np.array(LUGRE_STIFF.sigma0)])
    tau = np.array([5.0, -2.0])
    T = 0.2
    sol = solve_ivp(
        lambda t, s: ref.plant_rhs(plant, QD, s, tau, np.zeros(6)),
        (0, T),
        x0,
        method="Radau",
        rtol=1e-11,
        atol=np.array([1e-12] * 4 + [1e-16] * 2),
    )
    errors = []
    for dt in (1e-3, 5e-4):
        x = x0.copy()
        for _ in range(int(round(T / dt))):
            x = ref.plant_step(plant, QD, x, tau, np.zeros(6), dt)
        errors.append(np.max(np.abs(x[:4] - sol.y[:4, -1])))
    assert errors[0] < 1e-10 and errors[1] < errors[0] / 2, errors  # (measured 8e-13 and 5e-14)


# ------------------------------------------------------------------------------------------
# Regulator (33)–(34) and closed loop
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["dahl", "lugre"])
def test_regulator_matches_formula_33_34(kind):
    # ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1 g1ᵀ − g2 g2ᵀ] P ξ + Z C2ᵀ (y − q_d − C2 ξ),  u = −g2ᵀ P ξ, with
    # g1, g2 from differences of the rhs (so the LuGre D block is checked, not assumed).
    plant = PLANTS[kind]
    rng = np.random.default_rng(7)
    C2 = np.hstack([np.eye(2), np.zeros((2, 4))])
    for gamma in (0.7, 2.0, 350.0):
        P, Z = spd(rng), spd(rng)
        xi = random_state(rng, plant)
        y = QD + rng.normal(size=2)
        g1, g2 = g_matrices_by_differences(plant, QD, xi)
        f = (
            f1_plus_f2(plant, QD, xi)
            if kind == "dahl"
            else ref.plant_rhs(plant, QD, xi, ref.gravity(plant.arm, QD), np.zeros(6))
        )
        expected = f + (gamma**-2 * g1 @ g1.T - g2 @ g2.T) @ P @ xi + Z @ C2.T @ (y - QD - C2 @ xi)
        np.testing.assert_allclose(ref.regulator_rhs(plant, QD, P, Z, gamma, xi, y), expected, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(ref.regulator_control(plant, QD, P, xi), -g2.T @ P @ xi, rtol=1e-10, atol=1e-10)


def test_regulator_equilibrium_at_zero():
    # A2: f(0) = 0 and h2(0) = 0, so ξ = 0 with y = q_d is an equilibrium and u = 0
    rng = np.random.default_rng(8)
    P, Z = spd(rng), spd(rng)
    for plant in PLANTS.values():
        for q_d in (QD, np.array([-1.2, 2.0])):
            np.testing.assert_allclose(ref.regulator_rhs(plant, q_d, P, Z, 3.0, np.zeros(6), q_d), 0.0, atol=1e-13)
            np.testing.assert_allclose(ref.regulator_control(plant, q_d, P, np.zeros(6)), 0.0, atol=0.0)
            np.testing.assert_allclose(
                ref.closed_loop_rhs(plant, plant, q_d, P, Z, 3.0, np.zeros(12), np.zeros(6)), 0.0, atol=1e-13
            )
    # with a perturbed plant the equilibrium moves (G(q_d) differs): not zero, as it should be
    varied = PAPER.varied("+5%")
    assert np.max(np.abs(ref.closed_loop_rhs(varied, PAPER, QD, P, Z, 3.0, np.zeros(12), np.zeros(6)))) > 1e-3


@pytest.mark.parametrize("kind", ["dahl", "lugre"])
def test_closed_loop_exact_estimate_differs_by_worst_case_term_only(kind):
    # Nominal plant, ξ = x, w = 0: the innovation vanishes and the plant sees g2 u, so
    # ξ̇ − ẋ = γ⁻² g1 g1ᵀ P ξ (Dahl: [0; γ⁻² M⁻² (Pξ)_v; γ⁻² (Pξ)_F]).
    plant = PLANTS[kind]
    rng = np.random.default_rng(9)
    P, Z = spd(rng), spd(rng)
    gamma = 1.7
    x = random_state(rng, plant)
    d = ref.closed_loop_rhs(plant, plant, QD, P, Z, gamma, np.concatenate([x, x]), np.zeros(6))
    g1, _ = g_matrices_by_differences(plant, QD, x)
    np.testing.assert_allclose(d[6:] - d[:6], gamma**-2 * g1 @ g1.T @ P @ x, rtol=1e-9, atol=1e-11)


def test_closed_loop_measurement_noise_enters_observer_only():
    rng = np.random.default_rng(10)
    P, Z = spd(rng), spd(rng)
    X = rng.normal(size=12)
    w = np.zeros(6)
    w[0:2] = [0.3, -0.1]
    d0 = ref.closed_loop_rhs(PAPER, PAPER, QD, P, Z, 2.0, X, np.zeros(6))
    d1 = ref.closed_loop_rhs(PAPER, PAPER, QD, P, Z, 2.0, X, w)
    np.testing.assert_array_equal(d0[:6], d1[:6])
    np.testing.assert_allclose(d1[6:] - d0[6:], Z[:, 0:2] @ w[0:2], rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------------------------------
# PD + gravity
# ------------------------------------------------------------------------------------------


def test_pd_torque_by_hand_and_clipping():
    arm = PAPER.arm
    y, y_f = np.array([0.05, 0.2]), np.array([0.04, 0.25])
    kp, kd, tf = np.array([100.0, 30.0]), np.array([10.0, 2.0]), np.array([0.01, 0.02])
    G = np.array([74.48 * np.sin(0.05) + 6.174 * np.sin(0.25), 6.174 * np.sin(0.25)])
    unclipped = G + kp * (QD - y) - kd * (y - y_f) / tf
    np.testing.assert_allclose(ref.pd_torque(arm, QD, kp, kd, tf, np.inf, y, y_f), unclipped, rtol=1e-14)
    limit = np.array([0.1, 100.0])
    assert abs(unclipped[0]) > 0.1 and abs(unclipped[1]) < 100.0
    np.testing.assert_allclose(
        ref.pd_torque(arm, QD, kp, kd, tf, limit, y, y_f), [np.sign(unclipped[0]) * 0.1, unclipped[1]], rtol=1e-14
    )


def test_pd_filter_update_is_the_exact_zero_order_hold_solution():
    # ẏ_f = (y − y_f)/T_f with y held: compare one update with a fine RK4 integration (1e4 steps,
    # error ~ (dt/T_f)⁴ ≪ 1e-12), for dt below, at and above T_f.
    tf = np.array([0.01, 0.05])
    y, y_f0 = np.array([0.3, -0.2]), np.array([0.0, 0.1])
    for dt in (1e-3, 0.01, 0.1):
        yf = y_f0.copy()
        for _ in range(10000):
            yf = ref.rk4_step(lambda s: (y - s) / tf, yf, dt / 10000)
        np.testing.assert_allclose(ref.pd_filter_update(tf, y, y_f0, dt), yf, rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------------------------------
# Sampled-data simulation
# ------------------------------------------------------------------------------------------

RHO = 1.45


def _design(seed=11):
    rng = np.random.default_rng(seed)
    return spd(rng, shift=2.0), spd(rng, shift=2.0)


@pytest.mark.parametrize("control_every", [1, 2, 3])
def test_simulate_shapes_and_recorded_outputs(control_every):
    P, Z = _design()
    steps, dt = 13, 0.01
    x0 = np.array([-0.1, -0.3, 0.2, 0.0, 0.1, 0.0])
    out = ref.simulate(
        PAPER, ref.HinfController(PAPER, QD, P, Z, 5.0), x0, dt, steps, control_every=control_every, rho=RHO
    )
    shapes = dict(t=(14,), x=(14, 6), c=(14, 6), u=(14, 2), tau=(14, 2), z=(14, 4))
    assert {k: v.shape for k, v in out.items()} == shapes
    np.testing.assert_allclose(out["t"], dt * np.arange(steps + 1), rtol=1e-15)
    np.testing.assert_array_equal(out["x"][0], x0)
    np.testing.assert_array_equal(out["c"][0], np.zeros(6))  # ξ(0) = 0 (formulation §7)
    np.testing.assert_allclose(out["z"], np.hstack([out["u"], RHO * out["x"][:, 0:2]]), rtol=1e-15)
    np.testing.assert_allclose(out["tau"], ref.gravity(PAPER.arm, QD) + out["u"], rtol=1e-15)
    # the recorded u is the control of the recorded ξ (34)
    for k in range(steps + 1):
        # (u = τ − G(q_d) after the clip: round-off of the size of G)
        np.testing.assert_allclose(
            out["u"][k], ref.regulator_control(PAPER, QD, P, out["c"][k]), rtol=1e-13, atol=1e-13
        )
    # zero-order hold between control instants; the final row is held unless it is a control instant
    for k in range(steps + 1):
        j = k - k % control_every
        np.testing.assert_array_equal(out["u"][k], out["u"][j])
        np.testing.assert_array_equal(out["c"][k], out["c"][j])
    if control_every > 1:
        assert not np.array_equal(out["u"][0], out["u"][control_every])


def test_simulate_steps_by_hand():
    # Two control periods (control_every = 2) redone by hand from the per-step functions.
    P, Z = _design()
    dt, ce = 0.01, 2
    x0 = np.array([-0.1, -0.3, 0.2, 0.0, 0.1, 0.0])
    xi0 = np.array([0.01, 0.0, 0.0, 0.02, 0.0, 0.0])
    dist = np.random.default_rng(12).normal(scale=0.1, size=(4, 6))
    plant = PAPER.varied("+5%")
    out = ref.simulate(
        plant,
        ref.HinfController(PAPER, QD, P, Z, 5.0),
        x0,
        dt,
        4,
        control_every=ce,
        disturbance=dist,
        controller_state0=xi0,
    )
    x, xi = x0.copy(), xi0.copy()
    for k in range(4):
        w = dist[k]
        if k % ce == 0:
            y = QD + x[0:2] + w[0:2]
            u = ref.regulator_control(PAPER, QD, P, xi)
            xi_next = ref.rk4_step(lambda s, y=y: ref.regulator_rhs(PAPER, QD, P, Z, 5.0, s, y), xi, ce * dt)
            np.testing.assert_allclose(out["c"][k], xi, rtol=1e-14)
            xi = xi_next
        np.testing.assert_allclose(out["x"][k], x, rtol=1e-14)
        tau = ref.gravity(PAPER.arm, QD) + u
        np.testing.assert_allclose(out["tau"][k], tau, rtol=1e-14)
        x = ref.rk4_step(lambda s, tau=tau, w=w: ref.plant_rhs(plant, QD, s, tau, w), x, dt)
    np.testing.assert_allclose(out["x"][4], x, rtol=1e-14)
    np.testing.assert_allclose(out["c"][4], xi, rtol=1e-14)  # 4 % 2 == 0: final row is a control instant


def test_simulate_pd_on_lugre_by_hand_with_torque_limits():
    # PD + gravity on a LuGre plant with torque limits, control_every = 3, redone by hand: the
    # filter starts at y(0), the torque is clipped by the plant's limits, u = τ − G(q_d), the plant
    # takes its split step, and the final row (7 % 3 != 0) holds the last torque.
    plant = nlhinf.Plant(friction=LUGRE_STIFF, torque_limit=(9.0, 2.0))
    kp, kd, tf = np.array([300.0, 80.0]), np.array([20.0, 2.0]), np.array([0.01, 0.01])
    x0 = np.array([-0.05, 0.02, 0.1, -0.1, 0.0, 0.0])
    dist = np.random.default_rng(13).normal(scale=1e-3, size=(7, 6))
    dt, ce = 1e-3, 3
    out = ref.simulate(
        plant, ref.PDGravityController(plant.arm, QD, kp, kd, tf), x0, dt, 7, control_every=ce, disturbance=dist
    )
    x, y_f = x0.copy(), QD + x0[0:2] + dist[0, 0:2]
    G_d = ref.gravity(plant.arm, QD)
    clipped = False
    for k in range(7):
        w = dist[k]
        if k % ce == 0:
            y = QD + x[0:2] + w[0:2]
            np.testing.assert_allclose(out["c"][k], y_f, rtol=1e-15)
            raw = ref.gravity(plant.arm, y) + kp * (QD - y) - kd * (y - y_f) / tf
            tau = np.clip(raw, [-9.0, -2.0], [9.0, 2.0])
            clipped |= bool(np.any(raw != tau))
            y_f = y + (y_f - y) * np.exp(-ce * dt / tf)
        np.testing.assert_allclose(out["x"][k], x, rtol=1e-14)
        np.testing.assert_allclose(out["tau"][k], tau, rtol=1e-14)
        np.testing.assert_allclose(out["u"][k], tau - G_d, rtol=1e-14)
        x = ref.lugre_split_step(plant, QD, x, tau, w, dt)
    np.testing.assert_allclose(out["x"][7], x, rtol=1e-14)
    np.testing.assert_allclose(out["tau"][7], out["tau"][6], rtol=0)
    assert clipped


def test_simulate_final_row_is_one_more_controller_step():
    # steps % control_every == 0: the last row's torque is the controller's answer at t_N (its
    # measurement uses the last disturbance row, still held), and the recorded state is the one
    # before that step.
    plant = PAPER
    dist = np.random.default_rng(14).normal(scale=0.01, size=(4, 6))
    ctrl = ref.PDGravityController(plant.arm, QD, 50.0, 5.0)
    out = ref.simulate(plant, ctrl, np.zeros(6), 1e-3, 4, control_every=2, disturbance=dist)
    y_N = QD + out["x"][4, 0:2] + dist[3, 0:2]
    np.testing.assert_allclose(
        out["tau"][4], ref.pd_torque(plant.arm, QD, 50.0, 5.0, 0.01, np.inf, y_N, out["c"][4]), rtol=1e-14
    )
    np.testing.assert_allclose(ctrl.state, ref.pd_filter_update(0.01, y_N, out["c"][4], 2e-3), rtol=1e-14)


def test_simulate_constant_disturbance_equals_tiled():
    P, Z = _design()
    w = np.full(6, 0.1)

    def run(d):
        return ref.simulate(
            PAPER, ref.HinfController(PAPER, QD, P, Z, 5.0), np.zeros(6), 0.01, 20, disturbance=d, rho=RHO
        )

    a, b, c = run(w), run(np.tile(w, (20, 1))), run(None)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert np.max(np.abs(a["x"] - c["x"])) > 1e-6  # the disturbance does act


@pytest.mark.parametrize("kind", ["dahl", "lugre"])
def test_simulate_stays_at_equilibrium(kind):
    # nominal plant at q = q_d, ξ = 0, no disturbance: nothing moves (A2); likewise PD + gravity
    plant = PLANTS[kind]
    P, Z = _design()
    for ctrl in (ref.HinfController(plant, QD, P, Z, 5.0), ref.PDGravityController(plant.arm, QD, 100.0, 10.0)):
        out = ref.simulate(plant, ctrl, np.zeros(6), 0.01, 50, control_every=2)
        for key in ("x", "u"):
            np.testing.assert_allclose(out[key], 0.0, atol=1e-13)


def test_simulate_converges_to_continuous_closed_loop():
    # With control_every = 1 the sampled loop differs from the continuous one (closed_loop_rhs)
    # by the zero-order hold of u and y: a first-order error in dt. Halving dt halves it.
    P, Z = _design()
    x0 = np.array([-0.1, -0.3, 0.0, 0.0, 0.0, 0.0])
    T = 0.4
    sol = solve_ivp(
        lambda t, X: ref.closed_loop_rhs(PAPER, PAPER, QD, P, Z, 5.0, X, np.zeros(6)),
        (0, T),
        np.concatenate([x0, np.zeros(6)]),
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
    )
    errs = []
    for steps in (100, 200):
        out = ref.simulate(PAPER, ref.HinfController(PAPER, QD, P, Z, 5.0), x0, T / steps, steps)
        errs.append(np.max(np.abs(out["x"][-1] - sol.y[:6, -1])))
    assert errs[0] < 1e-2
    assert 1.6 < errs[0] / errs[1] < 2.5, errs


@pytest.mark.parametrize("control_every", [1, 2])
def test_simulate_two_seconds_paper_case_2_is_finite(control_every):
    # The paper's start (q = 0, ξ = 0), target q_d, permanent disturbances 0.1 and +5 % plant,
    # with a symmetric positive definite P, Z (identity-ish). Output must be finite and bounded.
    P = np.eye(6) + 0.1 * np.ones((6, 6))
    Z = np.eye(6)
    dt = 0.004
    steps = 500
    x0 = np.concatenate([-QD, np.zeros(4)])  # e = q − q_d with q(0) = 0
    out = ref.simulate(
        PAPER.varied("+5%"),
        ref.HinfController(PAPER, QD, P, Z, 350.0),
        x0,
        dt,
        steps,
        control_every=control_every,
        disturbance=np.full(6, 0.1),
        rho=RHO,
    )
    assert out["t"][-1] == pytest.approx(2.0)
    for key, arr in out.items():
        assert np.all(np.isfinite(arr)), key
    assert np.max(np.abs(out["x"][:, 0:2])) < 2.0
    assert np.max(np.abs(out["u"])) > 0.0
