"""The weighted H∞ design with integral action (formulation §10, issue #10 part A).

Expected values come from hand derivations (the standard form, scaling laws of γ*, the
regulator's formulas), the independent numpy oracle (tests/oracle/weighted_hinf.py), finite
differences of the C++ regulator, and nonlinear simulations against the issue's targets.
"""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import nlhinf  # noqa: E402
from nlhinf.analysis.l2gain import hinf_norm, linear_closed_loop  # noqa: E402
from nlhinf.analysis.metrics import overshoot, settling_time  # noqa: E402
from nlhinf.design.closed_loop import implemented_closed_loop, linear_regulator  # noqa: E402
from nlhinf.design.weighted import BOUNDS, DEFAULT_PARAMETERS, PARAMETERS, parameters  # noqa: E402
from oracle import reference as ref  # noqa: E402  (independent of nlhinf)
from oracle import weighted_hinf as oracle  # noqa: E402

QD = np.array(nlhinf.PAPER_Q_DESIRED)
LIMIT = 40.0
LIMITED = nlhinf.Plant(torque_limit=LIMIT)
# A weighted, integral design away from the tuned one (noise, torque, friction, velocity weights ≠ 1).
W = nlhinf.Weights(u=0.0147, e=46.2, v=0.5, i=33.9, noise=1.6e-3, torque=1.77, friction=0.274)


@pytest.fixture(scope="module")
def weighted():
    return nlhinf.Problem(LIMITED, QD, weights=W).synthesize(60.0)


@pytest.fixture(scope="module")
def tuned():
    return nlhinf.weighted_design(LIMITED, QD)


def input_weights(design):
    w = design.weights
    return dict(u=w.u, noise=w.noise, torque=w.torque, friction=w.friction)


# ------------------------------------------------------------------------------------ weights


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(u=0.0), "weights.u"),
        (dict(u=-1.0), "weights.u"),
        (dict(noise=0.0), "weights.noise"),
        (dict(e=-1.0), "weights.e"),
        (dict(v=-0.1), "weights.v"),
        (dict(i=math.nan), "weights.i"),
        (dict(torque=math.inf), "weights.torque"),
        (dict(friction=(1.0, -1.0)), "weights.friction"),
        (dict(u=1e101), "weights.u"),
        (dict(noise=1e-101), "weights.noise"),
        (dict(delta=0.0), "weights.delta"),
        (dict(delta=2.0), "weights.delta"),
        (dict(delta=1e-9), "weights.delta"),
        (dict(e=[[1.0, 2.0]]), "weights.e"),
        (dict(i=[]), "weights.i"),
    ],
)
def test_weights_refuse_bad_values_naming_them(kwargs, name):
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.Weights(**kwargs)
    assert err.value.name == name


@pytest.mark.parametrize("kwargs", [dict(u=True), dict(e="1"), dict(noise=1j), dict(v=None)])
def test_weights_refuse_non_numbers(kwargs):
    with pytest.raises(TypeError, match=f"weights.{next(iter(kwargs))}"):
        nlhinf.Weights(**kwargs)


def test_problem_checks_weight_lengths_and_rho_given_once():
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(u=(1.0, 2.0, 3.0)))
    assert err.value.name == "weights.u"
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.Problem(LIMITED, QD, rho=2.0, weights=nlhinf.Weights(e=3.0))
    assert err.value.name == "rho"
    with pytest.raises(TypeError, match="weights"):
        nlhinf.Problem(LIMITED, QD, weights={"u": 1.0})
    # ρ: the paper's by default, the uniform W_e when given as weights.e, None for per-joint W_e
    assert nlhinf.Problem(LIMITED, QD).rho == 1.45
    assert nlhinf.Problem(LIMITED, QD, rho=2.0).joint_weights.e.tolist() == [2.0, 2.0]
    assert nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(e=3.0)).rho == 3.0
    assert nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(e=(3.0, 4.0))).rho is None
    assert nlhinf.Problem.paper().paper_form and not nlhinf.Problem(LIMITED, QD, weights=W).paper_form


# ------------------------------------------------------------------ the standard form, by hand


def test_standard_form_matrices_by_hand(weighted):
    m = weighted.model
    n = 2
    M = ref.mass_matrix(LIMITED.arm, QD)
    Minv = np.linalg.inv(M)
    K = ref.gravity_jacobian(LIMITED.arm, QD)
    fv, s1, fc = (np.array(getattr(LIMITED.friction, k)) for k in ("fv", "sigma1", "fc"))
    lam = s1 * 0.05 / fc
    Z2, I2 = np.zeros((n, n)), np.eye(n)
    A = np.block(
        [
            [Z2, I2, Z2, Z2],
            [-Minv @ K, -Minv @ np.diag(fv), -Minv, Z2],
            [Z2, np.diag(s1), -np.diag(lam), Z2],
            [I2, Z2, Z2, Z2],
        ]
    )
    wn, wd, wf, wu = (np.full(n, x) for x in (1.6e-3, 1.77, 0.274, 0.0147))
    B1 = np.zeros((8, 8))
    B1[2:4, 2:4] = Minv * wd[None, :]
    B1[4:6, 4:6] = np.diag(wf)
    B2 = np.vstack([Z2, Minv / wu[None, :], Z2, Z2])
    C1 = np.block([[Z2, Z2, Z2, Z2], [46.2 * I2, Z2, Z2, Z2], [Z2, 0.5 * I2, Z2, Z2], [Z2, Z2, Z2, 33.9 * I2]])
    C2 = np.block([[np.diag(1 / wn), Z2, Z2, Z2], [Z2, Z2, Z2, I2 / 1e-2]])
    D12 = np.vstack([I2, np.zeros((6, n))])
    D21 = np.block([[I2, Z2, Z2, Z2], [Z2, Z2, Z2, I2]])
    for got, want in ((m.A1, A), (m.B1, B1), (m.B2, B2), (m.C1, C1), (m.C2, C2), (m.D12, D12), (m.D21, D21)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    # A3 of the paper in standard form
    np.testing.assert_array_equal(m.D12.T @ m.C1, np.zeros((n, 8)))
    np.testing.assert_array_equal(m.D12.T @ m.D12, I2)
    np.testing.assert_array_equal(m.B1 @ m.D21.T, np.zeros((8, 4)))
    np.testing.assert_array_equal(m.D21 @ m.D21.T, np.eye(4))
    assert m.state_labels[-2:] == ("sigma1", "sigma2") and m.disturbance_labels[-2:] == ("w3_1", "w3_2")
    assert m.output_labels == ("z_u1", "z_u2", "z_e1", "z_e2", "z_v1", "z_v2", "z_i1", "z_i2")


def test_general_design_with_the_papers_weights_is_the_paper_design_exactly():
    paper = nlhinf.Problem.paper()
    spelled = nlhinf.Problem(
        nlhinf.Plant(),
        QD,
        weights=nlhinf.Weights(u=1.0, e=1.45, v=0.0, i=0.0, noise=1.0, torque=(1.0, 1.0), friction=1.0),
    )
    a, b = nlhinf.linearize(paper), nlhinf.linearize(spelled)
    for k in ("A1", "B1", "B2", "C1", "C2", "D12", "D21", "A1_literal", "B1_literal"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert a.state_labels == b.state_labels and a.output_labels == b.output_labels and not b.integral
    da, db = paper.synthesize(350.0), spelled.synthesize(350.0)
    np.testing.assert_array_equal(da.P, db.P)
    np.testing.assert_array_equal(da.Z, db.Z)
    np.testing.assert_array_equal(da.state_feedback_gain, -da.model.B2.T @ da.P)
    # The regulator: the explicit unit weights and options give the paper regulator's bits.
    ra = nlhinf.HinfRegulator(da)
    rb = nlhinf.HinfRegulator.from_matrices(
        nlhinf.Plant(),
        QD,
        db.P,
        db.Z,
        350.0,
        u_weight=[1.0, 1.0],
        noise_weight=[1.0, 1.0],
        torque_weight=[1.0, 1.0],
        friction_weight=[1.0, 1.0],
        torque_limit=math.inf,
    )
    plant = nlhinf.Plant().varied("+5%")
    runs = [nlhinf.simulate(plant, r, horizon=2.0, disturbance=np.full(6, 0.1)) for r in (ra, rb)]
    np.testing.assert_array_equal(runs[0].x, runs[1].x)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    # ... and agree with the paper oracle (33)-(34) and the weighted oracle at the paper's weights
    rng = np.random.default_rng(3)
    for _ in range(20):
        xi, y = rng.normal(size=6), QD + 0.1 * rng.normal(size=2)
        want = ref.regulator_rhs(nlhinf.Plant(), QD, da.P, da.Z, 350.0, xi, y)
        got, _ = oracle.regulator_rhs(nlhinf.Plant(), QD, da.P, da.Z, 350.0, xi, y)
        np.testing.assert_allclose(ra.rhs(xi, y), want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    assert ra.rho == 1.45 and nlhinf.HinfRegulator(nlhinf.Problem(LIMITED, QD, weights=W).synthesize(60.0)).rho is None


def test_gamma_star_scales_with_the_weights_at_eps0():
    # At ε = 0: z → c z multiplies every closed-loop gain by c, so γ* → c γ*; all disturbance
    # inputs → c w (W_n, W_d, W_f and δ) likewise. Exact laws of the standard form.
    base = dict(u=0.02, e=30.0, v=0.3, i=20.0, noise=5e-3, torque=1.0, friction=0.2, delta=1e-2)
    g0 = nlhinf.Problem(LIMITED, QD, eps=0.0, weights=nlhinf.Weights(**base)).gamma_iteration(rtol=1e-7).gamma_star
    out = {k: base[k] * 3.0 for k in ("u", "e", "v", "i")}
    g_out = (
        nlhinf.Problem(LIMITED, QD, eps=0.0, weights=nlhinf.Weights(**{**base, **out}))
        .gamma_iteration(rtol=1e-7)
        .gamma_star
    )
    inp = {k: base[k] * 0.5 for k in ("noise", "torque", "friction", "delta")}
    g_in = (
        nlhinf.Problem(LIMITED, QD, eps=0.0, weights=nlhinf.Weights(**{**base, **inp}))
        .gamma_iteration(rtol=1e-7)
        .gamma_star
    )
    assert g_out / g0 == pytest.approx(3.0, rel=5e-7)
    assert g_in / g0 == pytest.approx(0.5, rel=5e-7)


def test_delta_barely_moves_gamma_star():
    # formulation §10: δ = 1e-2 gave the same γ* as 1e-1 and 1e-3 (to the bisection's tolerance)
    gs = [
        nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(**{**W.to_dict(), "delta": d}))
        .gamma_iteration(rtol=1e-6)
        .gamma_star
        for d in (1e-1, 1e-2, 1e-3)
    ]
    assert max(gs) / min(gs) - 1 < 1e-3


def test_diagnosis_does_not_depend_on_how_the_measurement_is_scaled():
    # δ = 1e-8 makes C2's σ-rows 1e8 times its y-rows: still detectable (a scaling of outputs).
    gs = [
        nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(i=1.0, delta=d)).gamma_iteration().gamma_star
        for d in (1e-2, 1e-8)
    ]
    assert gs[1] == pytest.approx(gs[0], rel=1e-3)


def test_diagnosis_covers_the_augmented_model():
    pr = nlhinf.Problem(LIMITED, QD, v_bar=0.0, weights=W)
    with pytest.raises(nlhinf.InfeasibleProblemError, match=r"F1 − σ1_1·\(q1 − q_d,1\)") as err:
        pr.gamma_iteration()
    assert len(err.value.modes) == 2 and all(abs(m) < 1e-12 for m in err.value.modes)
    # With the leak the augmented model is stabilizable and detectable: γ* is finite, C1 binds.
    s = nlhinf.Problem(LIMITED, QD, weights=W).gamma_iteration()
    assert math.isfinite(s.gamma_star) and s.failed_condition in ("C1", "C2")


def test_synthesis_loop_norm_is_below_gamma_and_implemented_loop_is_stable(weighted):
    assert weighted.residual_P < 1e-10 and weighted.residual_Z < 1e-10
    syn = hinf_norm(linear_closed_loop(weighted))
    assert syn.stable and syn.value < weighted.gamma
    imp = implemented_closed_loop(weighted)
    assert np.max(np.linalg.eigvals(imp.A).real) < 0
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(imp.A)), np.sort_complex(weighted.implemented_eigenvalues), rtol=1e-9
    )
    # without integral action the implemented regulator is the synthesis controller itself
    d = nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(**{**W.to_dict(), "i": 0.0})).synthesize(60.0)
    loop, imp = linear_closed_loop(d), implemented_closed_loop(d)
    np.testing.assert_allclose(imp.A, loop.A, rtol=1e-13, atol=1e-13 * np.abs(loop.A).max())
    np.testing.assert_allclose(imp.C, loop.C, rtol=1e-13, atol=1e-13 * np.abs(loop.C).max())
    np.testing.assert_allclose(imp.B, loop.B, rtol=1e-13, atol=1e-13 * np.abs(loop.B).max())


# ----------------------------------------------------------------------------- the regulator


def test_linear_regulator_is_the_finite_difference_linearization_of_the_cpp_regulator(weighted):
    # The C++ regulator's rhs and torque at ξ = 0, y = q_d, differentiated numerically, against the
    # hand-derived linearization (exact integrator, y-columns of Z C̃2ᵀ; literal: no leak).
    reg = nlhinf.HinfRegulator(weighted, torque_limit=math.inf)
    lin = linear_regulator(weighted, literal=True)
    nx = lin.A.shape[0]
    h = 1e-6
    A = np.zeros((nx, nx))
    C = np.zeros((2, nx))
    for k in range(nx):
        d = np.zeros(nx)
        d[k] = h
        A[:, k] = (reg.rhs(d, QD) - reg.rhs(-d, QD)) / (2 * h)
        C[:, k] = (reg.torque(d) - reg.torque(-d)) / (2 * h)
    B = np.zeros((nx, 2))
    for k in range(2):
        dy = np.zeros(2)
        dy[k] = h
        B[:, k] = (reg.rhs(np.zeros(nx), QD + dy) - reg.rhs(np.zeros(nx), QD - dy)) / (2 * h)
    for got, want in ((A, lin.A), (B, lin.B), (C, lin.C)):
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7 * np.abs(want).max())
    assert reg.state_labels == list(lin.state_labels)


def test_regulator_matches_the_oracle_weighted_integral_compensated_saturating(weighted):
    reg = nlhinf.HinfRegulator(
        weighted, initial_estimate="measurement", friction_compensation=True, integrator="rk4"
    )  # the oracle: RK4
    opts = dict(weights=input_weights(weighted), torque_limit=LIMIT, friction_compensation=True)
    rng = np.random.default_rng(7)
    clipped = 0
    for _ in range(100):
        xi = rng.normal(size=8) * np.array([0.2, 0.2, 1.0, 1.0, 3.0, 3.0, 0.1, 0.1])
        y = QD + 0.2 * rng.normal(size=2)
        want, _ = oracle.regulator_rhs(LIMITED, QD, weighted.P, weighted.Z, weighted.gamma, xi, y, **opts)
        _, tau = oracle.regulator_rhs(LIMITED, QD, weighted.P, weighted.Z, weighted.gamma, xi, QD, **opts)
        np.testing.assert_allclose(reg.rhs(xi, y), want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        np.testing.assert_allclose(reg.torque(xi), tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
        clipped += int(np.any(np.abs(tau) == LIMIT))
    assert clipped > 20
    # The closed loop, 0.6 s from q = 0 with w = 0.1 on a +5 % plant: saturation and frozen integrators.
    steps = 600
    true = LIMITED.varied("+5%")
    run = nlhinf.simulate(true, reg, horizon=steps * 1e-3, disturbance=np.full(6, 0.1))
    want = oracle.simulate(
        true,
        LIMITED,
        QD,
        weighted.P,
        weighted.Z,
        weighted.gamma,
        np.concatenate([-QD, np.zeros(4)]),
        1e-3,
        steps,
        initial_estimate="measurement",
        plant_limit=LIMIT,
        disturbance=np.full(6, 0.1),
        **opts,
    )
    for got, key in ((run.x, "x"), (run.controller_state, "xi"), (run.tau, "tau")):
        np.testing.assert_allclose(got, want[key], rtol=0, atol=1e-12 * np.abs(want[key]).max())
    saturated = np.abs(want["tau"]) >= LIMIT
    sigma = want["xi"][:, 6:]
    frozen = (np.diff(sigma, axis=0) == 0.0) & (np.abs(want["x"][:-1, :2] + 0.1) > 1e-6)
    assert saturated.any() and frozen.any()


def test_observer_sees_the_applied_torque_and_the_compensation_is_the_model_friction(weighted):
    # Clipping changes ξ̇ by g2 (τ_a − τ_c) = M⁻¹(q_d + ê)(τ_a − τ_c) in the v-rows (and freezes σ);
    # compensation adds F(v̂, F̂) = fv v̂ + F̂ to the torque.
    free = nlhinf.HinfRegulator(weighted, torque_limit=math.inf)
    lim = nlhinf.HinfRegulator(weighted, torque_limit=LIMIT)
    comp = nlhinf.HinfRegulator(weighted, torque_limit=math.inf, friction_compensation=True)
    xi = np.array([-0.1, -0.3, 0.2, -0.1, 0.5, -0.2, 0.0, 0.0])
    tau_c = free.torque(xi)
    tau_a = np.clip(tau_c, -LIMIT, LIMIT)
    assert np.any(tau_c != tau_a)
    np.testing.assert_array_equal(lim.torque(xi), tau_a)
    Minv = np.linalg.inv(ref.mass_matrix(LIMITED.arm, QD + xi[:2]))
    diff = lim.rhs(xi, QD) - free.rhs(xi, QD)
    np.testing.assert_allclose(diff[2:4], Minv @ (tau_a - tau_c), rtol=1e-10)
    np.testing.assert_allclose(diff[[0, 1, 4, 5]], 0.0, atol=1e-12)
    F = np.array(LIMITED.friction.fv) * xi[2:4] + xi[4:6]
    np.testing.assert_allclose(comp.torque(xi) - tau_c, F, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(comp.control(xi), free.control(xi), rtol=1e-15)


def test_initial_estimate_options():
    d = nlhinf.Problem(LIMITED, QD, weights=W).synthesize(60.0)
    y0 = np.array([0.02, -0.05])
    meas = nlhinf.HinfRegulator(d, initial_estimate="measurement", torque_limit=math.inf)
    meas.reset(y0)
    np.testing.assert_array_equal(meas.state, np.concatenate([y0 - QD, np.zeros(6)]))
    zero = nlhinf.HinfRegulator(d, torque_limit=math.inf)
    zero.reset(y0)
    np.testing.assert_array_equal(zero.state, np.zeros(8))
    # first torque, by hand: τ = G(q_d) − W_u⁻² M(y0)⁻¹ (P[:, :2](y0 − q_d))_v
    s = d.P[:, :2] @ (y0 - QD)
    want = ref.gravity(LIMITED.arm, QD) - np.linalg.solve(ref.mass_matrix(LIMITED.arm, y0), s[2:4]) / 0.0147**2
    meas.reset()
    np.testing.assert_allclose(meas.step(y0, 1e-3), want, rtol=1e-12)
    np.testing.assert_array_equal(zero.step(y0, 1e-3), ref.gravity(LIMITED.arm, QD))
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.HinfRegulator(d, initial_estimate="y0")
    assert err.value.name == "initial_estimate"
    with pytest.raises(TypeError, match="initial_estimate"):
        nlhinf.HinfRegulator(d, initial_estimate=1)


def test_regulator_refuses_bad_options_naming_them(weighted):
    for kwargs, exc, name in [
        (dict(friction_compensation=1), TypeError, "friction_compensation"),
        (dict(anti_windup="yes"), TypeError, "anti_windup"),
        (dict(torque_limit=-1.0), nlhinf.ParameterError, "torque_limit"),
        (dict(torque_limit=[1.0, math.nan]), nlhinf.ParameterError, "torque_limit"),
        (dict(torque_limit=[1.0, 2.0, 3.0]), nlhinf.ParameterError, "torque_limit"),
        (dict(torque_limit="40"), TypeError, "torque_limit"),
    ]:
        with pytest.raises(exc, match=name):
            nlhinf.HinfRegulator(weighted, **kwargs)
    with pytest.raises(TypeError, match="design"):
        nlhinf.HinfRegulator(weighted.P)
    P8, Z8 = weighted.P, weighted.Z
    for bad, name in ((np.eye(7), "P"), (np.eye(10), "P"), (np.ones((8, 6)), "P")):
        with pytest.raises(nlhinf.ParameterError) as err:
            nlhinf.HinfRegulator.from_matrices(LIMITED, QD, bad, Z8, 60.0)
        assert err.value.name == name
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.HinfRegulator.from_matrices(LIMITED, QD, P8, np.eye(6), 60.0)
    assert err.value.name == "Z"
    for opt, name in (
        (dict(u_weight=[0.0, 1.0]), "u_weight"),
        (dict(noise_weight=[1.0, -1.0]), "noise_weight"),
        (dict(torque_weight=[math.nan, 1.0]), "torque_weight"),
        (dict(friction_weight=[1.0]), "friction_weight"),
    ):
        with pytest.raises(nlhinf.ParameterError) as err:
            nlhinf.HinfRegulator.from_matrices(LIMITED, QD, P8, Z8, 60.0, **opt)
        assert err.value.name == name
    with pytest.raises(TypeError, match="unknown"):
        nlhinf.HinfRegulator.from_matrices(LIMITED, QD, P8, Z8, 60.0, limit=3.0)
    reg = nlhinf.HinfRegulator(weighted)
    for bad in (np.zeros(6), np.full(8, math.nan)):
        with pytest.raises(nlhinf.ParameterError):
            reg.rhs(bad, QD)
        with pytest.raises(nlhinf.ParameterError):
            reg.torque(bad)
        with pytest.raises(nlhinf.ParameterError):
            reg.set_state(bad)


# ----------------------------------------------------------------------- closed-loop behaviour


@pytest.mark.parametrize("variation", ["+5%", "-5%", "random"])
def test_integral_action_removes_the_offset_of_a_constant_torque_disturbance(variation):
    # w1 = 0.1 N m on each joint, w0 = w2 = 0 (a constant sensor bias moves the reachable target,
    # see the next test; a constant w2 makes the Dahl state a ramp): with integral action q → q_d.
    # The offset decays with the slowest closed-loop modes (≈ −0.15 1/s here, set mostly by W_f:
    # the friction estimate), hence 60 s.
    true = LIMITED.varied(variation, seed=4)
    w = np.array([0, 0, 0.1, 0.1, 0, 0])
    integral = nlhinf.HinfRegulator(
        nlhinf.Problem(LIMITED, QD, weights=W).synthesize(60.0), initial_estimate="measurement"
    )
    plain = nlhinf.HinfRegulator(
        nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(**{**W.to_dict(), "i": 0.0})).synthesize(60.0),
        initial_estimate="measurement",
    )
    e_int = nlhinf.simulate(true, integral, horizon=60.0, disturbance=w).e[-1]
    e_plain = nlhinf.simulate(true, plain, horizon=60.0, disturbance=w).e[-1]
    assert np.max(np.abs(e_int)) < 1e-6
    # without the integrator an offset stays (its size depends on where the Dahl state froze)
    assert np.max(np.abs(e_plain)) > max(1e-5, 30 * np.max(np.abs(e_int)))


def test_a_constant_sensor_bias_moves_the_target_by_minus_the_bias():
    # y = q + w0: any output feedback regulates y to q_d, so q → q_d − w0.
    reg = nlhinf.HinfRegulator(nlhinf.Problem(LIMITED, QD, weights=W).synthesize(60.0), initial_estimate="measurement")
    w0 = np.array([0.01, -0.02])
    run = nlhinf.simulate(LIMITED.varied("-5%"), reg, horizon=60.0, disturbance=np.concatenate([w0, [0.1, 0.1, 0, 0]]))
    np.testing.assert_allclose(run.e[-1], -w0, atol=1e-6)


def test_anti_windup_keeps_the_integrator_bounded_while_the_torque_sits_at_its_limit():
    # q_d,1 = 1.2 rad needs |G1| ≈ 73 N m > 20 N m: joint 1 stays at its limit for good.
    plant = nlhinf.Plant(torque_limit=20.0)
    q_d = np.array([1.2, 0.3])
    d = nlhinf.Problem(plant, q_d, weights=W).synthesize(60.0)
    runs = {
        aw: nlhinf.simulate(
            plant, nlhinf.HinfRegulator(d, initial_estimate="measurement", anti_windup=aw), horizon=20.0
        )
        for aw in (True, False)
    }
    held = runs[True]
    assert np.all(np.abs(held.tau[1000:, 0]) == 20.0)  # at the limit from 1 s on
    sigma = held.controller_state[:, 6:]
    np.testing.assert_array_equal(sigma[5000:], np.broadcast_to(sigma[5000], sigma[5000:].shape))  # frozen
    assert np.max(np.abs(sigma)) < 0.01
    # without it σ1 integrates the standing error: |σ1(20 s)| ≈ ∫|e1| dt, tens of rad·s
    wound = runs[False].controller_state[:, 6]
    e1 = runs[False].e[:, 0]
    assert abs(wound[-1]) > 5.0
    assert wound[-1] == pytest.approx(np.sum(e1[:-1]) * 1e-3, rel=0.05)


def test_anti_windup_shortens_the_saturated_transient(tuned):
    on = nlhinf.simulate(LIMITED, nlhinf.HinfRegulator(tuned, initial_estimate="measurement"), horizon=5.0)
    off = nlhinf.simulate(
        LIMITED, nlhinf.HinfRegulator(tuned, initial_estimate="measurement", anti_windup=False), horizon=5.0
    )
    assert np.any(np.abs(on.tau) == LIMIT)
    assert max(overshoot(on.q, QD, np.zeros(2))) < max(overshoot(off.q, QD, np.zeros(2)))


def test_batch_runs_of_an_integral_design_are_the_single_runs(tuned):
    reg = nlhinf.HinfRegulator(tuned, initial_estimate="measurement")
    plants = [LIMITED.varied("random", seed=s, fraction=0.2) for s in range(3)]
    batch = nlhinf.simulate_batch(plants, reg, horizon=0.5, threads=2)
    for i, p in enumerate(plants):
        one = nlhinf.simulate(p, reg, horizon=0.5)
        np.testing.assert_array_equal(batch[i].x, one.x)
        np.testing.assert_array_equal(batch[i].controller_state, one.controller_state)


# ------------------------------------------------------------- the tuned design and its targets


def test_tuned_default_meets_the_case_targets(tuned):
    reg = nlhinf.HinfRegulator(tuned, initial_estimate="measurement")
    c1 = nlhinf.simulate(LIMITED, reg, horizon=20.0)
    ts = settling_time(c1.t, c1.q, QD, np.zeros(2))
    assert all(s is not None and s <= 1.5 for s in ts)
    assert max(overshoot(c1.q, QD, np.zeros(2))) <= 10.0
    assert np.max(np.abs(c1.e[-1])) <= 1e-4
    assert np.max(np.abs(c1.tau)) <= LIMIT
    c2 = nlhinf.simulate(LIMITED.varied("+5%"), reg, horizon=20.0, disturbance=np.full(6, 0.1))
    assert np.max(np.abs(c2.e[-1] + 0.1)) <= 5e-3


def test_tuned_default_is_stable_on_random_plants(tuned):
    # 40 plants ±20 % (the report's 200 are run by scripts): no divergence, |e(20 s)| < 1e-5 and,
    # measured for these plants, 2 % settling within 1.5 s.
    reg = nlhinf.HinfRegulator(tuned, initial_estimate="measurement")
    plants = [LIMITED.varied("random", seed=s, fraction=0.2) for s in range(40)]
    batch = nlhinf.simulate_batch(plants, reg, horizon=20.0)
    assert not np.any(batch.diverged)
    assert np.max(np.abs(batch.x[:, -1, :2])) < 1e-5
    for k in range(len(plants)):
        ts = settling_time(batch.t, batch.x[k, :, :2] + QD, QD, np.zeros(2))
        assert all(s is not None and s <= 1.5 for s in ts)


# ----------------------------------------------------------------------- weighted_design API


def test_weighted_design_from_a_vector_or_a_mapping():
    vec = [DEFAULT_PARAMETERS[k] for k in PARAMETERS]
    a = nlhinf.weighted_design(LIMITED, QD, vec)
    b = nlhinf.weighted_design(nlhinf.Problem(LIMITED, QD), None, dict(DEFAULT_PARAMETERS))
    np.testing.assert_array_equal(a.P, b.P)
    search = nlhinf.Problem(LIMITED, QD, weights=a.problem.weights).gamma_iteration()
    assert a.gamma == pytest.approx(DEFAULT_PARAMETERS["gamma_factor"] * search.gamma_star, rel=1e-12)
    assert set(BOUNDS) == set(PARAMETERS) == set(DEFAULT_PARAMETERS)
    for k, (lo, hi) in BOUNDS.items():
        assert lo <= DEFAULT_PARAMETERS[k] <= hi
    reg = nlhinf.weighted_regulator(LIMITED, QD, {"i": 20.0})
    assert reg.integral and reg.initial_estimate == "measurement" and reg.torque_limit.tolist() == [LIMIT, LIMIT]
    assert parameters({"i": 20.0})["i"] == 20.0


@pytest.mark.parametrize(
    "args,kwargs,exc,name",
    [
        ((LIMITED, QD, {"rho": 1.0}), {}, nlhinf.ParameterError, "params"),
        ((LIMITED, QD, [1.0, 2.0]), {}, nlhinf.ParameterError, "params"),
        ((LIMITED, QD, {"gamma_factor": 0.9}), {}, nlhinf.ParameterError, "params.gamma_factor"),
        ((LIMITED, None), {}, nlhinf.ParameterError, "q_d"),
        ((nlhinf.Problem(LIMITED, QD), QD), {}, nlhinf.ParameterError, "q_d"),
        ((LIMITED, QD, {"noise": 0.0}), {}, nlhinf.ParameterError, "weights.noise"),
        ((LIMITED, QD), {"period": 0.0}, nlhinf.ParameterError, "period"),
    ],
)
def test_weighted_design_refuses_bad_parameters(args, kwargs, exc, name):
    with pytest.raises(exc) as err:
        nlhinf.weighted_design(*args, **kwargs)
    assert err.value.name == name
    with pytest.raises(TypeError):
        nlhinf.weighted_design("plant", QD)


def test_a_regulator_too_fast_for_its_period_is_refused_not_simulated_into_divergence():
    params = {"noise": 1e-4}
    with pytest.raises(nlhinf.RegulatorTooFastError) as err:
        nlhinf.weighted_design(LIMITED, QD, params)
    assert err.value.speed * 1e-3 > 2.0 and err.value.period == 1e-3
    d = nlhinf.weighted_design(LIMITED, QD, params, period=None)  # unchecked: it does diverge at 1 ms
    with pytest.raises(nlhinf.DivergenceError):
        nlhinf.simulate(LIMITED, nlhinf.HinfRegulator(d, initial_estimate="measurement"), horizon=1.0)
    fine = nlhinf.weighted_design(LIMITED, QD, params, period=1e-4)  # ... and is fine at 0.1 ms
    assert fine.regulator_speed * 1e-4 <= 2.0
    with pytest.raises(nlhinf.InfeasibleProblemError):
        nlhinf.weighted_design(LIMITED, QD, v_bar=0.0)


def test_weighted_regulator_on_a_lugre_model_uses_its_g1_by_hand():
    # LuGre: ∂F/∂w2 = σ1 ≠ 0, g1 = [[0,0,0],[0,M⁻¹,−M⁻¹σ1],[0,0,I]]. ξ̇ = f(ξ, τ_a) + γ⁻² g̃1g̃1ᵀPξ
    # + Z[:6,:2] W_n⁻² (y − q_d − ê) (+ σ̇ = y − q_d), with f the nominal plant's rhs, g1 built here.
    plant = nlhinf.Plant(
        friction=nlhinf.LuGreFriction(
            sigma0=(50.0, 80.0), sigma1=(2.0, 3.0), sigma2=(0.5, 0.7), fc=(5.0, 1.0), fs=(6.0, 1.5), vs=(0.1, 0.1)
        ),
        torque_limit=40.0,
    )
    rng = np.random.default_rng(11)
    A = rng.normal(size=(8, 8))
    P, Z = A @ A.T + 8 * np.eye(8), 0.5 * (A + A.T) @ (A + A.T) + np.eye(8)
    wu, wn, wd, wf, g = np.array([0.5, 0.2]), np.array([0.1, 0.3]), np.array([2.0, 0.5]), np.array([0.3, 1.5]), 7.0
    reg = nlhinf.HinfRegulator.from_matrices(
        plant,
        QD,
        P,
        Z,
        g,
        u_weight=wu,
        noise_weight=wn,
        torque_weight=wd,
        friction_weight=wf,
        torque_limit=3.0,
        friction_compensation=True,
    )
    D = np.array([2.0, 3.0]) / np.array([50.0, 80.0])  # ∂F/∂w2 = σ1/σ0 (w2 a force rate)
    B = 1.0 / np.array([50.0, 80.0])  # ∂ż/∂w2 = 1/σ0
    for _ in range(20):
        xi = rng.normal(size=8) * 0.1
        y = QD + 0.05 * rng.normal(size=2)
        M = plant.arm.mass(QD + xi[:2])
        Minv = np.linalg.inv(M)
        s = P @ xi
        u = -np.linalg.solve(M, s[2:4]) / wu**2
        _, F = plant.friction.evaluate(xi[2:4], xi[4:6], np.zeros(2))
        tau_c = plant.arm.gravity(QD) + u + F
        tau_a = np.clip(tau_c, -3.0, 3.0)
        g1 = np.zeros((8, 8))
        g1[2:4, 2:4] = Minv * wd[None, :]
        g1[2:4, 4:6] = -Minv @ np.diag(D) * wf[None, :]
        g1[4:6, 4:6] = np.diag(B * wf)
        want = np.zeros(8)
        want[:6] = (
            plant.rhs(QD, xi[:6], tau_a, np.zeros(6))
            + (g1 @ g1.T @ s)[:6] / g**2
            + Z[:6, :2] / wn[None, :] ** 2 @ (y - QD - xi[:2])
        )
        want[6:] = y - QD
        excess = tau_c - tau_a
        du = -np.linalg.solve(M, P[2:4, 6:8]) / wu[:, None] ** 2
        for j in range(2):
            if any(excess[i] != 0 and excess[i] * du[i, j] * want[6 + j] > 0 for i in range(2)):
                want[6 + j] = 0.0
        np.testing.assert_allclose(reg.rhs(xi, y), want, rtol=1e-11, atol=1e-11 * np.abs(want).max())
        np.testing.assert_allclose(reg.torque(xi), tau_a, rtol=1e-13)


def test_the_q_d_refusals_carry_the_value_given_and_say_when_q_d_belongs():
    problem = nlhinf.Problem(LIMITED, QD)
    given = (0.2, -0.1)
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.weighted_design(problem, given)
    assert err.value.name == "q_d" and err.value.value is given
    assert "with a Plant, not with a Problem" in err.value.rule
    with pytest.raises(nlhinf.ParameterError) as err:
        nlhinf.weighted_design(LIMITED)
    assert err.value.value is None and err.value.rule == "is required with a Plant"


def test_a_too_fast_regulator_is_refused_with_its_speed_times_the_period_and_the_remedy():
    params = {"noise": 1e-4}
    speed = nlhinf.weighted_design(LIMITED, QD, params, period=None).regulator_speed
    with pytest.raises(nlhinf.RegulatorTooFastError) as err:
        nlhinf.weighted_design(LIMITED, QD, params, period=1e-3)
    message = str(err.value)
    shown = float(re.search(r"\|λ\| = (\S+) 1/s", message).group(1))
    product = float(re.search(r"\|λ\|·T = (\S+) >", message).group(1))
    assert shown == pytest.approx(speed, rel=1e-3)
    assert product == pytest.approx(speed * 1e-3, rel=1e-2) and product > 2.0
    assert "raise params.noise (W_n)" in message and "shorten the period" in message
