"""The H∞ regulator built for its period (formulation §11): the exponential integrator is exact for
the linear part at q_d (against scipy's matrix exponential of the analytic linearization), keeps the
tuned weighted design's sampled-data loop stable far beyond RK4's limit, and a regulator built for
a period refuses any other one (step and simulate), re-building only when asked."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import nlhinf
from nlhinf.analysis.metrics import response_metrics
from nlhinf.analysis.sampled_data import analyze
from nlhinf.control.hinf import DEFAULT_PERIOD, PERIOD_RTOL
from nlhinf.design.closed_loop import linear_regulator
from nlhinf.tuning import build
from nlhinf.tuning.record import load_tuned

Q_D = np.array([0.1, 0.3])


@pytest.fixture(scope="module")
def tuned():
    """The committed tuned weighted design (family hinf_weighted), built as the tuner builds it."""
    _, params, _ = load_tuned()
    return build("hinf_weighted", params["hinf_weighted"])


def test_defaults_paper_form_keeps_rk4_new_designs_are_exact(tuned):
    paper = nlhinf.HinfRegulator(nlhinf.Problem.paper().synthesize(350.0))
    assert paper.integrator == "rk4" and paper.period is None
    assert tuned.integrator == "exponential" and tuned.period == DEFAULT_PERIOD
    rk4 = nlhinf.HinfRegulator(tuned.design, integrator="rk4")
    assert rk4.integrator == "rk4" and rk4.period is None
    again = tuned.at_period(2e-3)
    assert again.period == 2e-3 and again.integrator == "exponential"
    assert again.initial_estimate == "measurement" and np.array_equal(again.torque_limit, tuned.torque_limit)
    assert "period=0.002" in repr(again)
    with pytest.raises(nlhinf.ParameterError, match="integrator"):
        nlhinf.HinfRegulator(tuned.design, integrator="euler")
    with pytest.raises(nlhinf.ParameterError, match="period"):
        nlhinf.HinfRegulator(tuned.design, period=-1e-3)


def test_the_linear_part_is_the_analytic_linearization(tuned):
    # The core's A_L (central differences of its own evaluation) against the closed-form
    # linearization of the implemented regulator (design/closed_loop.py, the leak-free drift the
    # regulator carries). Central differences with h = 1e-6 leave O(h²) relative: 1e-8 is loose.
    analytic = linear_regulator(tuned.design, literal=True).A
    scale = np.max(np.abs(analytic))
    np.testing.assert_allclose(tuned.linearization, analytic, rtol=0, atol=1e-8 * scale)


def test_one_step_is_exact_on_the_linear_part(tuned):
    # Small signals (1e-7 rad: no clipping, the nonlinear remainder ~1e-14): one exponential step
    # against the exact discretization exp(T [[A_L, B_L], [0, 0]]) of ξ̇ = A_L ξ + B_L (y − q_d)
    # with y held. RK4 misses the fast mode (|λ|T = 1.89) by far more than the tolerance.
    lin = linear_regulator(tuned.design, literal=True)
    T = tuned.period
    m, n = lin.B.shape
    rng = np.random.default_rng(3)
    xi0, dy = 1e-7 * rng.standard_normal(m), 1e-7 * rng.standard_normal(n)
    aug = np.zeros((m + n, m + n))
    aug[:m, :m], aug[:m, m:] = lin.A, lin.B
    exact = (scipy.linalg.expm(T * aug) @ np.concatenate([xi0, dy]))[:m]
    rk4 = nlhinf.HinfRegulator(tuned.design, initial_estimate="measurement", torque_limit=40.0, integrator="rk4")
    got = {}
    for name, reg in (("exp", tuned.copy()), ("rk4", rk4)):
        reg.set_state(xi0)
        reg.step(Q_D + dy, T)
        got[name] = reg.state
    scale = np.max(np.abs(exact))
    # second-order remainder: |ξ|²·(curvature ~ |A_L|) against |ξ|·|A_L|: relative ~1e-7; 1e-5 is loose
    np.testing.assert_allclose(got["exp"], exact, rtol=0, atol=1e-5 * scale)
    assert np.max(np.abs(got["rk4"] - exact)) > 1e-3 * scale


def _tail_oscillation(run) -> float:
    """Peak-to-peak torque [N m] over the last quarter of a run."""
    tail = run.tau[3 * len(run.tau) // 4 :]
    return float(np.max(np.ptp(tail, axis=0)))


def test_the_tuned_loop_is_stable_at_three_times_its_period(tuned):
    # formulation §11: with RK4 the tuned design's sampled-data loop falls into a limit cycle
    # beyond its analysed limit (1.29 ms for the design tuned with the period margin), here between
    # it and RK4's own limit for the regulator (1.41 ms: measured 26 N m peak to peak at 1.35 ms);
    # with the exponential step it settles at 3 ms.
    plant = nlhinf.Plant(torque_limit=40.0)
    rk4 = nlhinf.HinfRegulator(tuned.design, initial_estimate="measurement", integrator="rk4")
    limit = analyze(rk4, plant, period=1e-3, max_delay=1).largest_stable_period
    T = 0.5 * (limit + rk4.rk4_dt_limit)
    assert 1.03 * limit < T < rk4.rk4_dt_limit
    cycle = nlhinf.simulate(plant, rk4, horizon=round(4.2 / T) * T, dt=T)
    assert _tail_oscillation(cycle) > 5.0
    for T in (1e-3, 3e-3):
        run = nlhinf.simulate(plant, tuned.at_period(T), horizon=6.0, dt=T)
        assert _tail_oscillation(run) < 1e-2
        m = response_metrics(run, (0.0, 0.0))
        assert np.all(m["final_error"] < 1e-3) and np.all(m["settling_time"] < 1.0)


def test_at_one_millisecond_the_response_is_rk4s(tuned):
    # The step RK4 takes while clipped and the exact linear part elsewhere: case 1 of the tuned
    # design keeps RK4's settling and overshoot within the 1 ms sampling (measured: 0.313 s both).
    plant = nlhinf.Plant(torque_limit=40.0)
    rk4 = nlhinf.HinfRegulator(tuned.design, initial_estimate="measurement", integrator="rk4")
    a = response_metrics(nlhinf.simulate(plant, tuned, horizon=3.0), (0.0, 0.0))
    b = response_metrics(nlhinf.simulate(plant, rk4, horizon=3.0), (0.0, 0.0))
    np.testing.assert_allclose(a["settling_time"], b["settling_time"], atol=5e-3)
    np.testing.assert_allclose(a["overshoot_pct"], b["overshoot_pct"], atol=0.2)


def test_a_period_belongs_to_the_regulator(tuned):
    reg = tuned.copy()
    reg.step(Q_D, DEFAULT_PERIOD * (1 + 0.5 * PERIOD_RTOL))  # rounding of a period: accepted
    with pytest.raises(nlhinf.ParameterError, match=r"dt.*period T = 0\.001"):
        reg.step(Q_D, DEFAULT_PERIOD * (1 + 3 * PERIOD_RTOL))
    with pytest.raises(nlhinf.ParameterError, match=r"dt\*control_every.*built for the period T = 0\.001"):
        nlhinf.simulate(nlhinf.Plant(torque_limit=40.0), tuned, horizon=0.1, dt=5e-4)
    with pytest.raises(nlhinf.ParameterError, match="dt\\*control_every"):
        nlhinf.simulate_batch([nlhinf.Plant(torque_limit=40.0)], tuned, horizon=0.1, dt=1e-3, control_every=2)
    # the same period in plant steps is the same controller
    a = nlhinf.simulate(nlhinf.Plant(torque_limit=40.0), tuned, horizon=0.1, dt=5e-4, control_every=2)
    assert a.control_every == 2
    # re-discretized only when asked: then exactly the regulator re-built for the period
    plant = nlhinf.Plant(torque_limit=40.0)
    asked = nlhinf.simulate(plant, tuned, horizon=0.2, dt=5e-4, rediscretize=True)
    rebuilt = nlhinf.simulate(plant, tuned.at_period(5e-4), horizon=0.2, dt=5e-4)
    np.testing.assert_array_equal(asked.x, rebuilt.x)
    assert tuned.period == DEFAULT_PERIOD  # the controller given is not changed
    with pytest.raises(TypeError, match="rediscretize"):
        nlhinf.simulate(plant, tuned, horizon=0.1, rediscretize="yes")


def test_rk4_with_a_period_is_rk4_bit_for_bit():
    # Giving a period to an RK4 regulator only adds the check: the same steps, the same bits.
    design = nlhinf.Problem.paper().synthesize(350.0)
    free, fixed = nlhinf.HinfRegulator(design), nlhinf.HinfRegulator(design, period=1e-3)
    plant = nlhinf.Plant()
    a = nlhinf.simulate(plant, free, horizon=0.5, disturbance=np.full(6, 0.1))
    b = nlhinf.simulate(plant, fixed, horizon=0.5, disturbance=np.full(6, 0.1))
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.controller_state, b.controller_state)


def _rk4_growth(A, T):
    """max |R(λT)| over the decaying modes λ of A, R RK4's amplification."""
    lam = np.linalg.eigvals(A)
    z = lam[lam.real < 0] * T
    return float(np.max(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)))


def test_rk4_refuses_a_step_that_turns_a_decaying_mode_into_a_growing_one(tuned):
    # Against numpy: RK4's amplification at the eigenvalues of the analytic linearization crosses 1
    # at the regulator's rk4_dt_limit (its fastest mode is real, λ ≈ −1894 1/s: at most 2.7853/1894,
    # RK4's real-axis limit).
    rk4 = nlhinf.HinfRegulator(tuned.design, initial_estimate="measurement", integrator="rk4")
    A = linear_regulator(tuned.design, literal=True).A
    limit = rk4.rk4_dt_limit
    assert limit <= 2.785293563405 / np.max(np.abs(np.linalg.eigvals(A))) * (1 + 1e-9)
    assert _rk4_growth(A, 0.999 * limit) <= 1.0 < _rk4_growth(A, 1.001 * limit)
    rk4.copy().step(Q_D, 0.999 * limit)
    with pytest.raises(nlhinf.ParameterError, match=r"dt.*RK4.*growing"):
        rk4.copy().step(Q_D, 1.001 * limit)
    with pytest.raises(nlhinf.ParameterError, match=r"dt\*control_every.*RK4.*exponential"):
        nlhinf.simulate(nlhinf.Plant(torque_limit=40.0), rk4, horizon=0.1, dt=2e-3)
    with pytest.raises(nlhinf.ParameterError, match="period"):
        nlhinf.HinfRegulator(tuned.design, integrator="rk4", period=2e-3)
    assert tuned.rk4_dt_limit == math.inf  # the exponential step: its period only
    paper = nlhinf.HinfRegulator(nlhinf.Problem.paper().synthesize(350.0))
    assert paper.rk4_dt_limit > 0.1  # the paper's regulator: slow, any sensible dt
