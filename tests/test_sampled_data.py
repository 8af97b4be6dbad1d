"""Sampled-data analysis (nlhinf.analysis.sampled_data, formulation §11) against independent
constructions: python-control's ZOH, closed forms for a scalar plant with a static gain, the exact
discretization of the analytic regulator linearization, and the continuous-time limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import nlhinf
from nlhinf.analysis import sampled_data as sd
from nlhinf.design.closed_loop import implemented_closed_loop, linear_regulator
from nlhinf.tuning import build
from nlhinf.tuning.record import load_tuned


@pytest.fixture(scope="module")
def tuned():
    spec, params, _ = load_tuned()
    return spec, {name: build(name, p, spec) for name, p in params.items() if name != "hinf_paper"}


def test_zoh_is_python_controls_c2d():
    control = pytest.importorskip("control")
    plant = nlhinf.Plant(torque_limit=40.0)
    m = sd.plant_model(plant, (0.1, 0.3))
    Phi, Gam = sd.zoh(m.A, m.B, 1e-3)
    ref = control.c2d(control.ss(m.A, m.B, m.C, np.zeros((2, 2))), 1e-3, method="zoh")
    np.testing.assert_allclose(Phi, ref.A, rtol=0, atol=1e-12 * np.abs(ref.A).max())
    np.testing.assert_allclose(Gam, ref.B, rtol=0, atol=1e-12 * np.abs(ref.B).max())


def _static(k):
    return lambda T: sd.ControllerMap(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[-k]]), T)


@pytest.mark.parametrize("k", [3.0, 40.0])
def test_a_static_gain_on_an_integrator_and_on_a_first_order_lag(k):
    # ẋ = u, u = −k x: x+ = (1 − kT) x, stable iff T < 2/k; one extra sample of delay:
    # z² − z + kT = 0, stable iff kT < 1. ẋ = −x + u: x+ = ((1 + k)e^{−T} − k) x, stable iff
    # T < ln((k + 1)/(k − 1)).
    integrator = sd.PlantModel(np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)))
    lag = sd.PlantModel(-np.ones((1, 1)), np.ones((1, 1)), np.ones((1, 1)))
    rtol = 2 * sd.PERIOD_RTOL  # the bisection's bracket
    assert sd.largest_stable_period(_static(k), integrator) == pytest.approx(2.0 / k, rel=rtol)
    assert sd.largest_stable_period(_static(k), integrator, delay=1) == pytest.approx(1.0 / k, rel=rtol)
    assert sd.largest_stable_period(_static(k), lag) == pytest.approx(math.log((k + 1) / (k - 1)), rel=rtol)
    assert sd.largest_stable_period(_static(0.5), lag, t_max=10.0) == math.inf  # k < 1: stable for every T


def test_the_exponential_regulators_map_is_the_exact_discretization(tuned):
    # The central-difference map of the C++ step against exp(T[[A_L, B_L], [0, 0]]) of the analytic
    # linearization (closed_loop.linear_regulator, leak-free): the step is exact on the linear part.
    reg = tuned[1]["hinf_weighted"]
    lin = linear_regulator(reg.design, literal=True)
    Phi, Gam = sd.zoh(lin.A, lin.B, reg.period)
    got = sd.controller_map(reg, reg.period)
    # differences of a map affine near rest: rounding ~1e-9 of the entries; 1e-6 is loose
    for a, b in ((got.A, Phi), (got.B, Gam), (got.C, lin.C)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * np.abs(b).max())
    np.testing.assert_array_equal(got.D, np.zeros((2, 2)))  # τ_k depends on ξ_k only


def _continuous_peak(A, B, C):
    ws = np.logspace(-4, 5, 4000)
    return max(np.linalg.svd(C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B), compute_uv=False)[0] for w in ws)


def test_the_peak_gain_tends_to_the_continuous_loops_at_small_periods(tuned):
    # T → 0: the sampled loop's weighted gain tends to the continuous implemented loop's H∞ norm
    # (formulation §10, on the synthesis model); at T = 1e-5 the hold's phase lag at the peak
    # frequency (≈ 1e2 rad/s) is ~1e-3 rad: agreement to 1 %.
    reg = tuned[1]["hinf_weighted"]
    loop = implemented_closed_loop(reg.design)
    want = _continuous_peak(loop.A, loop.B, loop.C)
    small = sd.weighted_peak_gain(reg.at_period(1e-5))
    assert small == pytest.approx(want, rel=1e-2)


def test_the_tuned_designs_margins(tuned):
    # issue 19's targets for the committed tuned designs (default spec, period_margin = 3): the
    # weighted design's loop at 1 ms, exact step, stable up to ≥ 3 ms with one extra sample of
    # delay, γ within 10× of the implemented loop's gain; the same design stepped by RK4 has the thin
    # margin of formulation §11 (its integrator's, not the design's); every baseline meets 3× too.
    spec, ctrls = tuned
    ours = ctrls["hinf_weighted"]
    exact = sd.analyze(ours, spec.plant)
    rk4 = nlhinf.HinfRegulator(ours.design, initial_estimate="measurement", integrator="rk4")
    slow = sd.analyze(rk4, spec.plant, period=1e-3)
    assert exact.period == 1e-3 and exact.spectral_radius < 1 and exact.delay_margin >= 1
    assert exact.largest_stable_period_delayed >= 3e-3
    assert slow.largest_stable_period < exact.largest_stable_period
    assert exact.gamma == pytest.approx(ours.design.gamma) and exact.peak_gain <= exact.gamma <= 10 * exact.peak_gain
    for name in ("pd_gravity", "pid", "friction_observer", "adrc"):
        r = sd.analyze(ctrls[name], spec.plant)
        assert r.largest_stable_period_delayed >= 3e-3, name
        assert r.peak_gain is None and r.delay_margin >= 1, name


def test_bad_arguments_are_named(tuned):
    reg = tuned[1]["pd_gravity"]
    with pytest.raises(TypeError, match="controller"):
        sd.analyze("pd")
    with pytest.raises(nlhinf.ParameterError, match="period"):
        sd.analyze(reg, period=-1e-3)
    with pytest.raises(nlhinf.ParameterError, match="max_delay"):
        sd.analyze(reg, max_delay=-1)
    with pytest.raises(nlhinf.ParameterError, match="period"):
        sd.stable_period_ratio(reg, period=0.0, up_to=3.0)
    with pytest.raises(nlhinf.ParameterError, match="up_to"):
        sd.stable_period_ratio(reg, period=1e-3, up_to=float("nan"))
    with pytest.raises(nlhinf.ParameterError, match="regulator"):
        sd.weighted_peak_gain(
            nlhinf.HinfRegulator.from_matrices(nlhinf.Plant(), (0.1, 0.3), np.eye(6), np.eye(6), 10.0)
        )


# ------------------------------------------------------------------------------ every family


def _roots_radius(coeffs) -> float:
    return float(np.max(np.abs(np.roots(coeffs))))


def _pd_map(kp, kd, tf, T):
    # PD with the filtered derivative of pd_gravity.hpp on e = y − q_d, unit mass, no gravity:
    # u = −kp e − kd (e − ξ)/tf, ξ+ = e + (ξ − e) a, a = e^{−T/tf} (ξ = y_f − q_d)
    a = math.exp(-T / tf)
    return sd.ControllerMap(np.array([[a]]), np.array([[1 - a]]), np.array([[kd / tf]]), np.array([[-kp - kd / tf]]), T)


@pytest.mark.parametrize("delay", [0, 1])
def test_a_sampled_pd_on_a_double_integrator_against_its_characteristic_polynomial(delay):
    # q̈ = u, ZOH: G(z) = T²(z + 1)/(2(z − 1)²); the PD's C(z) = D + C(1 − a)/(z − a). The loop
    # u = C(z) e (+ z⁻¹ per extra sample) has the characteristic polynomial
    # 2(z − 1)²(z − a) z^delay − T²(z + 1)(D(z − a) + C(1 − a)): its roots, not the lifted matrix.
    kp, kd, tf = 400.0, 30.0, 5e-3
    plant = sd.PlantModel(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]))

    def radius(T):
        m = _pd_map(kp, kd, tf, T)
        a, C, D = m.A[0, 0], m.C[0, 0], m.D[0, 0]
        den = np.polymul(np.polymul([2.0, -4.0, 2.0], [1.0, -a]), [1.0] + [0.0] * delay)
        num = T**2 * np.polymul([1.0, 1.0], [D, -D * a + C * (1 - a)])
        return _roots_radius(np.polysub(den, np.concatenate([np.zeros(den.size - num.size), num])))

    for T in (1e-4, 1e-3, 5e-3, 2e-2):
        assert sd.spectral_radius(plant, _pd_map(kp, kd, tf, T), delay) == pytest.approx(radius(T), rel=1e-9)
    ts = np.geomspace(1e-5, 1.0, 400)
    first = next(i for i, T in enumerate(ts) if radius(T) >= 1.0)
    want = scipy.optimize.brentq(lambda T: radius(T) - 1.0, ts[first - 1], ts[first], xtol=1e-12)
    got = sd.largest_stable_period(lambda T: _pd_map(kp, kd, tf, T), plant, delay=delay)
    assert got == pytest.approx(want, rel=2 * sd.PERIOD_RTOL)  # the bisection's bracket


def _kind(name):
    from nlhinf.control.registry import KINDS

    return KINDS[name]


def test_the_pd_gravity_map_is_its_closed_form(tuned):
    spec, ctrls = tuned
    c = ctrls["pd_gravity"]
    T = 1e-3
    got = sd.controller_map(c, T)
    kp, kd, tf = np.asarray(c.kp), np.asarray(c.kd), np.asarray(c.tf)
    a = np.exp(-T / tf)
    dG = np.asarray(spec.plant.arm.gravity_jacobian(np.asarray(c.q_d)))
    # central differences of maps affine near rest: rounding ~ eps·|τ|/h ≈ 1e-9 of gains ~1e2-1e5
    tol = 1e-6 * max(1.0, float(np.max(np.abs(kd / tf))))
    np.testing.assert_allclose(got.A, np.diag(a), rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.B, np.diag(1 - a), rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.C, np.diag(kd / tf), rtol=0, atol=tol)
    np.testing.assert_allclose(got.D, dG - np.diag(kp + kd / tf), rtol=0, atol=tol)


def test_the_pid_map_is_its_closed_form(tuned):
    # pid.hpp at rest (unsaturated: back-calculation inactive): τ = G(y) − Kp e + I − Kd (e − ξ)(1 − a)/h,
    # I+ = I − h Ki e, ξ+ = e + (ξ − e) a; state (y_f − q_d, I), e = y − q_d.
    spec, ctrls = tuned
    c = ctrls["pid"]
    T = 1e-3
    got = sd.controller_map(c, T)
    kp, ki, kd, tf = (np.asarray(getattr(c, k)) for k in ("kp", "ki", "kd", "tf"))
    n = kp.size
    a = np.exp(-T / tf)
    g = (1 - a) / T
    dG = np.asarray(spec.plant.arm.gravity_jacobian(np.asarray(c.q_d)))
    A = np.block([[np.diag(a), np.zeros((n, n))], [np.zeros((n, n)), np.eye(n)]])
    B = np.vstack([np.diag(1 - a), -T * np.diag(ki)])
    C = np.hstack([np.diag(kd * g), np.eye(n)])
    D = dG - np.diag(kp + kd * g)
    tol = 1e-6 * max(1.0, float(np.max(np.abs(kd * g))))
    for x, y in ((got.A, A), (got.B, B)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)
    for x, y in ((got.C, C), (got.D, D)):
        np.testing.assert_allclose(x, y, rtol=0, atol=tol)


def test_the_adrc_map_is_its_exact_observer_discretization(tuned):
    # adrc.hpp at rest (unsaturated): per joint the ESO ż = A z + e2 b0 u + L y, A = [[−β1, 1, 0],
    # [−β2, 0, 1], [−β3, 0, 0]], L = (β1, β2, β3), exactly ZOH-discretized (scipy's expm of the
    # augmented matrix, not the package's closed form), u = (−kp ζ1 − kd ζ2 − ζ3)/b0 on ζ = z − (q_d, 0, 0),
    # τ = u + G(y): ζ+ = (Φ + g_a K) ζ + g_y e, τ − G(q_d) = K ζ/b0 + ∂G/∂q e.
    spec, ctrls = tuned
    c = ctrls["adrc"]
    T = 1e-3
    got = sd.controller_map(c, T)
    q_d = np.asarray(c.q_d)
    n = q_d.size
    b0 = 1.0 / np.diag(np.asarray(spec.plant.arm.mass(q_d)))
    wo, wc = np.asarray(c.omega_o) * np.ones(n), np.asarray(c.omega_c) * np.ones(n)
    A, B, C = np.zeros((3 * n, 3 * n)), np.zeros((3 * n, n)), np.zeros((n, 3 * n))
    for i in range(n):
        w = wo[i]
        beta = np.array([3 * w, 3 * w**2, w**3])
        Ao = np.array([[-beta[0], 1, 0], [-beta[1], 0, 1], [-beta[2], 0, 0]])
        aug = np.zeros((5, 5))
        aug[:3, :3], aug[1, 3], aug[:3, 4] = Ao, 1.0, beta
        E = scipy.linalg.expm(T * aug)
        Phi, ga, gy = E[:3, :3], E[:3, 3], E[:3, 4]
        K = np.array([-(wc[i] ** 2), -2 * wc[i], -1.0])
        idx = [i, n + i, 2 * n + i]
        A[np.ix_(idx, idx)] = Phi + np.outer(ga, K)
        B[idx, i] = gy
        C[i, idx] = K / b0[i]
    D = np.asarray(spec.plant.arm.gravity_jacobian(q_d))
    np.testing.assert_allclose(got.A, A, rtol=0, atol=1e-7 * np.abs(A).max())
    np.testing.assert_allclose(got.B, B, rtol=0, atol=1e-7 * np.abs(B).max())
    np.testing.assert_allclose(got.C, C, rtol=0, atol=1e-7 * np.abs(C).max())
    np.testing.assert_allclose(got.D, D, rtol=0, atol=1e-6 * max(1.0, np.abs(D).max()))


def test_the_rk4_regulators_map_is_rk4_of_its_linearization(tuned):
    # The paper-form family steps by RK4 with y held: at rest its Jacobian is RK4 of the analytic
    # linear regulator ξ̇ = A ξ + B e (literal friction model), ξ+ = ξ + T Σ_{k<4} (TA)^k/(k+1)! (A ξ + B e).
    spec, _ = tuned
    c = build("hinf_paper", load_tuned()[1]["hinf_paper"], spec)
    T = 1e-3
    assert c.period is None and T <= c.rk4_dt_limit
    lin = linear_regulator(c.design, literal=True)
    TA = T * lin.A
    S = sum(np.linalg.matrix_power(TA, k) / math.factorial(k + 1) for k in range(4))
    got = sd.controller_map(c, T)
    for a, b in ((got.A, np.eye(TA.shape[0]) + T * S @ lin.A), (got.B, T * S @ lin.B), (got.C, lin.C)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * np.abs(b).max())


def _paper_hinf_kind_controller(spec):
    design = nlhinf.Problem(spec.plant, spec.q_d).synthesize(350.0)
    return _kind("hinf").make(spec.plant, spec.q_d, {"design": design, "period": None})


def test_every_registered_family_is_analysed(tuned):
    # every kind of the registry, as the tuner and compare build it, on its implemented map at 1 ms
    from nlhinf.control.registry import KINDS

    spec, ctrls = tuned
    params = load_tuned()[1]
    built = {name: build(name, params[name], spec) for name in KINDS if name in params}
    built["hinf"] = _paper_hinf_kind_controller(spec)
    assert set(built) == set(KINDS)
    for name, c in built.items():
        r = sd.analyze(c, spec.plant, period=1e-3, max_delay=5)
        assert r.spectral_radius < 1 and r.largest_stable_period > 1e-3, name
        assert r.delay_margin >= 0 and (r.spectral_radius_delayed < 1) == (r.delay_margin >= 1), name
        assert (r.peak_gain is not None) == KINDS[name].hinf, name
        if KINDS[name].hinf:
            assert r.gamma == pytest.approx(c.gamma) and 0 < r.peak_gain < math.inf, name


def _decay(plant, controller, T, k=8, horizon=6.0):
    # the nonlinear loop from 1e-5 rad off q_d at rest, the plant stepped k times per period (close to
    # a hold), the controller every k steps: |e| at the end over |e| at the start
    q_d = np.asarray(controller.q_d)
    run = nlhinf.simulate(
        plant,
        controller,
        horizon=round(horizon / T) * T,
        dt=T / k,
        control_every=k,
        q0=q_d + 1e-5,
    )
    e = np.abs(run.q - q_d).max(axis=1)
    return float(e[-1] / e[0])


@pytest.mark.parametrize("name", ["pd_gravity", "pid", "friction_observer", "adrc", "hinf_weighted"])
def test_the_largest_stable_period_is_where_the_simulated_loop_turns(tuned, name):
    # Another simulator: the C++ closed loop (plant ODE integrated, controller stepped at T). 10 %
    # below the analysed limit a small error decays; 10 % above it grows: over 6 s (400-1700
    # periods) measured ≤ 1e-3 against ≥ 1e2 (the least: the PID's and the ADRC's, whose critical
    # pair leaves the unit circle slowest), so the thresholds 1e-1 and 1e1 are loose.
    spec, ctrls = tuned
    c = ctrls[name]
    limit = sd.analyze(c, spec.plant, period=1e-3, max_delay=1).largest_stable_period
    at = sd._rebuilder(c)
    below, above = _decay(spec.plant, at(0.9 * limit), 0.9 * limit), _decay(spec.plant, at(1.1 * limit), 1.1 * limit)
    assert below < 1e-1 and above > 1e1, (below, above)
