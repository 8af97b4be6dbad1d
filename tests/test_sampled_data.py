"""Sampled-data analysis (nlhinf.analysis.sampled_data, formulation §11) against independent
constructions: python-control's ZOH, closed forms for a scalar plant with a static gain, the exact
discretization of the analytic regulator linearization, and the continuous-time limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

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
    # formulation §11 and issue 19: with RK4 the tuned weighted design's loop is stable up to
    # ≈ 1.18 ms (1.17 ms with one more sample of delay), with the exact step up to ≈ 4 ms; the
    # baselines 12.8-15.2 ms; the implemented gain ≈ 592 against γ = 1.79e5.
    spec, ctrls = tuned
    exact = sd.analyze(ctrls["hinf_weighted"], spec.plant)
    rk4 = nlhinf.HinfRegulator(
        exact_design := ctrls["hinf_weighted"].design, initial_estimate="measurement", integrator="rk4"
    )
    slow = sd.analyze(rk4, spec.plant, period=1e-3)
    assert 1.15e-3 < slow.largest_stable_period < 1.22e-3
    assert 1.14e-3 < slow.largest_stable_period_delayed < slow.largest_stable_period
    assert exact.largest_stable_period > 3.5e-3 and exact.largest_stable_period_delayed >= 3e-3
    assert exact.spectral_radius < 1 and exact.delay_margin >= 1
    assert exact.gamma == pytest.approx(exact_design.gamma) and exact.peak_gain < 1e-2 * exact.gamma
    for name in ("pd_gravity", "pid", "friction_observer"):
        r = sd.analyze(ctrls[name], spec.plant)
        assert 12e-3 < r.largest_stable_period < 16e-3, name
        assert r.peak_gain is None and r.delay_margin >= 1, name


def test_bad_arguments_are_named(tuned):
    reg = tuned[1]["pd_gravity"]
    with pytest.raises(TypeError, match="controller"):
        sd.analyze("pd")
    with pytest.raises(nlhinf.ParameterError, match="period"):
        sd.analyze(reg, period=-1e-3)
    with pytest.raises(nlhinf.ParameterError, match="max_delay"):
        sd.analyze(reg, max_delay=-1)
    with pytest.raises(nlhinf.ParameterError, match="regulator"):
        sd.weighted_peak_gain(
            nlhinf.HinfRegulator.from_matrices(nlhinf.Plant(), (0.1, 0.3), np.eye(6), np.eye(6), 10.0)
        )
