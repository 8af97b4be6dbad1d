"""The study's step-response measures (nlhinf.analysis.metrics) on trajectories made by hand."""

import math

import numpy as np
import pytest

import nlhinf
from conftest import Q_D
from nlhinf.analysis.metrics import MIN_STEP, overshoot, response_metrics, settling_time, step_info, summarize
from nlhinf.errors import ParameterError


def test_overshoot_is_the_excursion_past_the_target_in_percent_of_the_step():
    q_d, q0 = np.array([1.0, -2.0]), np.zeros(2)
    q = np.array([[0.0, 0.0], [1.2, -2.1], [0.9, -2.3], [1.0, -2.0]])
    assert overshoot(q, q_d, q0) == pytest.approx([20.0, 15.0], rel=1e-12)
    # Never below 0: a response that stays short of the target has no overshoot.
    assert overshoot(q[:1], q_d, q0) == [0.0, 0.0]


def test_a_step_below_min_step_is_no_step():
    # Found by the scenario fuzzer: q_d = 2.2e-313 rad made the percentage overflow (and the CLI
    # report an internal error). filterwarnings = error: any RuntimeWarning fails here.
    q_d, q0 = np.array([2.2250738585e-313, 0.5 * MIN_STEP]), np.zeros(2)
    q = np.array([[0.0, 0.0], [1e-3, 1e-3]])
    assert overshoot(q, q_d, q0) == [0.0, 0.0]
    assert overshoot(q, np.array([2 * MIN_STEP, 0.0]), q0)[0] == pytest.approx(
        (1e-3 - 2 * MIN_STEP) / (2 * MIN_STEP) * 100
    )


def test_settling_time_is_the_first_time_after_which_the_error_stays_in_the_band():
    t = np.arange(5) * 0.1
    q_d, q0 = np.array([1.0, 1.0]), np.zeros(2)
    # Joint 1 enters the 2 % band at t = 0.2, leaves it at 0.3 and is back at 0.4; joint 2 ends outside.
    q = np.array([[0.0, 0.0], [0.5, 0.5], [0.99, 0.99], [1.05, 0.99], [1.01, 0.9]])
    assert settling_time(t, q, q_d, q0) == [0.4, None]
    assert settling_time(t, np.ones((5, 2)), q_d, q0) == [0.0, 0.0]


# ----------------------------------------------------------------- on real runs (PD + gravity, fast)


def pd_run(q0, v0=(0.0, 0.0), horizon=0.05, disturbance=None):
    plant = nlhinf.Plant()
    pd = nlhinf.PDGravity(plant, Q_D, kp=50.0, kd=5.0)
    return nlhinf.simulate(plant, pd, horizon=horizon, dt=1e-3, q0=q0, v0=v0, disturbance=disturbance)


def test_summarize_without_any_rho_has_no_energy_ratio_and_reports_the_final_error():
    q0 = np.array([0.0, 0.0])
    r = pd_run(q0)
    s = summarize(r, q0)  # PD has no design ρ and none is given
    assert s["energy_ratio"] is None
    assert s["max_abs_final_error"] == float(np.max(np.abs(r.q[-1] - r.q_d)))
    assert s["final_error"] == (r.q[-1] - r.q_d).tolist()
    assert s["energy_ratio_initial_condition"].endswith("not the L2 gain of (3))")
    at_rest = summarize(pd_run(Q_D), Q_D, rho=1.0)
    assert at_rest["energy_ratio_initial_condition"] == f"from q(0) = {Q_D.tolist()}, q_d = {Q_D.tolist()}"


def test_response_metrics_of_a_single_run_follow_their_definitions():
    q0 = np.array([0.0, 0.0])
    r = pd_run(q0, v0=(2.0, -2.0))
    m = response_metrics(r, q0, rest_fraction=1.0)
    assert m["diverged"].tolist() == [False]
    e = r.e  # q − q_d, and w0 = 0: the target is q_d
    step = np.abs(Q_D - q0)
    np.testing.assert_array_equal(m["final_error"][0], np.abs(e[-1]))
    np.testing.assert_allclose(
        m["overshoot_pct"][0], np.maximum((e * np.sign(Q_D - q0)).max(axis=0), 0) / step * 100, rtol=1e-14
    )
    # rest_fraction = 1: every sample after the first (the speed is largest right after the start)
    np.testing.assert_array_equal(m["tail_speed"][0], np.abs(r.v[1:]).max(axis=0))
    assert np.abs(r.v[1]).max() > np.abs(r.v[2:]).max()


def test_response_metrics_of_a_diverged_run_are_inf():
    plant = nlhinf.Plant()
    pd = nlhinf.PDGravity(plant, Q_D, kp=50.0, kd=5.0)
    kick = np.zeros(6)
    kick[2:4] = 400.0
    batch = nlhinf.simulate_batch([plant, plant], pd, horizon=0.2, disturbances=[None, kick], state_bound=5.0)
    assert batch.diverged.tolist() == [False, True]
    m = response_metrics(batch, Q_D)
    for key in ("final_error", "iae", "peak_tau", "tail_speed", "settling_time", "overshoot_pct"):
        assert np.all(m[key][1] == np.inf), key
    for key in ("final_error", "iae", "peak_tau", "tail_speed"):  # run 0 only has not settled yet
        assert np.all(np.isfinite(m[key][0])), key


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(band=0.0), "band"),
        (dict(band=1.0), "band"),
        (dict(rest_fraction=0.0), "rest_fraction"),
        (dict(min_step=-1.0), "min_step"),
    ],
)
def test_response_metrics_name_a_bad_argument(kwargs, name):
    r = pd_run(Q_D)
    with pytest.raises(ParameterError) as info:
        response_metrics(r, Q_D, **kwargs)
    assert info.value.name == name


def test_response_metrics_name_a_bad_q0():
    r = pd_run(Q_D)
    with pytest.raises(TypeError, match="^q0='q0\\?': must be a real numeric array"):
        response_metrics(r, "q0?")
    with pytest.raises(ParameterError) as info:
        response_metrics(r, [0.0, 0.0, 0.0])
    assert info.value.name == "q0"


# ---------------------------------------------------------------- a limit cycle is not "settled" (issue 19)


def _synthetic(e_of_t, horizon=4.0, dt=1e-3):
    t = np.arange(0.0, horizon + dt / 2, dt)
    return t, np.asarray(e_of_t(t))


def test_a_limit_cycle_inside_the_band_is_a_sustained_oscillation_not_settled():
    from nlhinf.analysis.metrics import sustained_oscillation

    # step 0.1 rad, band 2 %: tol 2e-3 rad; a 9 Hz cycle of amplitude 1e-3 rad stays inside it
    t, e = _synthetic(lambda t: 0.1 * np.exp(-t / 0.05) + 1e-3 * np.sin(2 * np.pi * 9.0 * t))
    amplitude, frequency = sustained_oscillation(t, e, 2e-3)
    assert amplitude == pytest.approx(1e-3, rel=1e-3)  # the sampled sine's peak: within 1e-3 at 111 samples a period
    assert frequency == pytest.approx(9.0, rel=0.01)  # crossing times to the 1 ms sample over 0.44 s
    q = (0.1 + e)[:, None]
    assert settling_time(t, q, [0.1], [0.0]) == [None]


def test_a_decaying_oscillation_or_a_slow_approach_settles():
    from nlhinf.analysis.metrics import sustained_oscillation

    decaying = lambda t: 0.1 * np.exp(-t / 0.3) * np.cos(2 * np.pi * 5.0 * t)  # noqa: E731
    slow = lambda t: 1.5e-3 * np.exp(-t / 10.0)  # noqa: E731  (inside the band, hardly decaying, monotone)
    for f in (decaying, slow):
        t, e = _synthetic(f)
        assert sustained_oscillation(t, e, 2e-3) is None
        assert settling_time(t, (0.1 + e)[:, None], [0.1], [0.0])[0] is not None


def test_the_rk4_limit_cycle_of_the_tuned_design_is_reported():
    # formulation §11: the weighted design tuned before the period margin (its weights, the paper's
    # ε = 0.8; issue 19) with RK4 beyond 1.18 ms (here 1.2 ms) falls into an 8.6 Hz limit cycle;
    # joint 1's stays inside its 2 % band, which alone would call it settled. The exponential
    # regulator at 1.2 ms converges.
    weights = {"u": 0.005911345752207647, "e": 72.459673682, "v": 5.069489459977733, "i": 8.685584992554258}
    weights |= {"noise": 0.0019221728202666077, "friction": 999.9999999999989, "torque": 1.0, "gamma_factor": 2.0}
    exact = nlhinf.weighted_regulator(
        nlhinf.Plant(torque_limit=40.0), (0.1, 0.3), weights, eps=0.8, v_bar=0.05, rtol=1e-3
    ).at_period(1.2e-3)
    rk4 = nlhinf.HinfRegulator(exact.design, initial_estimate="measurement", integrator="rk4")
    plant = nlhinf.Plant(torque_limit=40.0)
    run = nlhinf.simulate(plant, rk4, horizon=4.2, dt=1.2e-3)
    cycle = response_metrics(run, (0.0, 0.0))
    band1 = 0.02 * 0.1
    inside = np.abs(run.q[:, 0] - 0.1) <= band1
    assert inside[len(inside) // 2 :].all()  # the band alone: joint 1 settled
    assert np.all(np.isinf(cycle["settling_time"]))
    assert np.all((cycle["oscillation_frequency"] > 7.0) & (cycle["oscillation_frequency"] < 10.0))
    assert 0.0 < cycle["oscillation_amplitude"][0, 0] < band1
    fine = response_metrics(nlhinf.simulate(plant, exact, horizon=4.2, dt=1.2e-3), (0.0, 0.0))
    assert np.all(np.isfinite(fine["settling_time"])) and np.all(fine["oscillation_amplitude"] == 0.0)


# ---------------------------------------------------------------- the one kernel (issue 18)


def test_step_info_measures_against_the_stated_reference():
    from nlhinf.analysis.metrics import step_info

    # e = q − q_d settles at −w0: against the reachable q_d − w0 it settles, against q_d it never does
    dt, w0 = 1e-2, np.array([0.01, -0.02])
    t = np.arange(0.0, 3.0 + dt / 2, dt)
    step = np.array([0.1, -0.3])
    e = -w0 + (-step - (-w0)) * np.exp(-t / 0.2)[:, None]  # from q0 (e = −step) to −w0
    reachable = step_info(t, e, step, sensor_bias=w0, dt=dt)
    commanded = step_info(t, e, step, dt=dt)
    # |ε| = |step − w0|·exp(−t/τ) ≤ 0.02·|step|: t ≥ τ·ln(|step − w0| / (0.02·|step|)), the next sample
    crossing = 0.2 * np.log(np.abs(step - w0) / (0.02 * np.abs(step)))
    assert np.all(np.abs(reachable["settling_time"][0] - crossing) <= dt + 1e-12)
    assert np.all(np.isinf(commanded["settling_time"][0]))  # |w0| > 2 % of each step
    final = np.abs(-w0 + (w0 - step) * np.exp(-t[-1] / 0.2))  # the closed form at T
    np.testing.assert_allclose(commanded["final_error"][0], final, rtol=1e-12)
    # ε(T) = e(T) + w0 ≈ 3e-8 rad comes out of a cancellation of 0.02 rad terms: known to ~1e-10 relative
    np.testing.assert_allclose(reachable["final_error"][0], np.abs(w0 - step) * np.exp(-t[-1] / 0.2), rtol=1e-9)
    np.testing.assert_allclose(reachable["iae"][0], np.sum(np.abs(e[:-1] + w0), axis=0) * dt, rtol=1e-12)
    assert reachable["overshoot_pct"][0].tolist() == [0.0, 0.0]  # a monotone approach


def test_step_info_no_step_and_a_diverged_run():
    from nlhinf.analysis.metrics import step_info

    t = np.arange(4) * 0.1
    e = np.zeros((2, 4, 2))
    e[0, :, 0] = [0.0, 5e-4, -2e-4, 0.0]  # joint 0 is not commanded to move (step 0): no overshoot
    e[1, -1, 1] = np.nan  # run 1 diverged at the end
    out = step_info(t, e, np.array([0.0, 0.2]), min_step=1e-3)
    assert out["overshoot_pct"][0, 0] == 0.0
    assert out["diverged"].tolist() == [False, True]
    for key in ("settling_time", "overshoot_pct", "iae", "final_error"):
        assert np.all(out[key][1] == np.inf), key
    # the band of an unmoved joint is band·min_step = 2e-5 rad: joint 0 leaves it and is back at 0.3
    assert out["settling_time"][0, 0] == pytest.approx(0.3)


def test_batch_measures_are_a_direct_recomputation_in_the_run_rows_joint_layout():
    # step_info measures over time on a (runs, n, rows) copy (issue #22): against the plain
    # numpy expressions on the caller's (runs, rows, n) array. Maxima, comparisons and the last
    # row are exact whatever the layout; the IAE is a sum of 800 non-negative terms, whose
    # rounding is at most 800·ε ≈ 2e-13 relative in any order: 1e-12.
    rng = np.random.default_rng(5)
    runs, rows, n, dt = 4, 801, 3, 1e-3
    t = np.arange(rows) * dt
    e = rng.normal(scale=0.02, size=(runs, rows, n)) * np.linspace(1.0, 0.01, rows)[None, :, None]
    step = rng.uniform(0.1, 0.5, size=(runs, n))
    bias = rng.normal(scale=0.01, size=(runs, n))
    given = e.copy()
    out = step_info(t, e, step, sensor_bias=bias, band=0.05, dt=dt)
    assert np.array_equal(e, given)  # the caller's array is not written to
    err = e + bias[:, None, :]
    tol = 0.05 * step
    for k in range(runs):
        for j in range(n):
            outside = np.nonzero(np.abs(err[k, :, j]) > tol[k, j])[0]
            expected = 0.0 if outside.size == 0 else (math.inf if outside[-1] == rows - 1 else t[outside[-1] + 1])
            if out["oscillation_amplitude"][k, j] == 0.0:
                assert out["settling_time"][k, j] == expected
            assert out["band_settling_time"][k, j] == expected
    assert np.array_equal(out["overshoot_pct"], np.maximum(np.max(err, axis=1), 0.0) / step * 100.0)
    assert np.array_equal(out["final_error"], np.abs(err[:, -1, :]))
    np.testing.assert_allclose(out["iae"], np.abs(err[:, :-1, :]).sum(axis=1) * dt, rtol=1e-12, atol=0.0)
    # one joint: the (runs, 1, rows) copy may be a view of the input; it is still not written to
    one = e[:, :, :1].copy()
    step_info(t, one, step[:, :1], sensor_bias=bias[:, :1])
    assert np.array_equal(one, given[:, :, :1])


def test_the_l2_set_is_one_construction_for_both_studies():
    from nlhinf.analysis.l2gain import HinfNorm, disturbance_set, paper_disturbances
    from nlhinf.study.compare import l2_disturbances

    dt, steps, n, amplitude = 1e-3, 8000, 2, 0.05
    t = np.arange(steps) * dt
    cmp = l2_disturbances(dt, steps, n, amplitude, 3)
    assert list(cmp) == [
        "pulse w0",
        "pulse w1",
        "pulse w2",
        "pulse all",
        "sinusoid 0.5 rad/s",
        "sinusoid 2 rad/s",
        "sinusoid 8 rad/s",
        "band-limited noise (seed 3)",
    ]
    on = t < 2.0  # min(2 s, T/4 = 2 s)
    for k, cols in enumerate(((0, 1), (2, 3), (4, 5))):
        w = cmp[f"pulse w{k}"]
        assert np.all(w[on][:, cols] == amplitude) and np.all(w[~on] == 0) and np.sum(w != 0) == 2 * on.sum()
    half = t < t[-1] / 2
    s = cmp["sinusoid 2 rad/s"]
    # amplitude·√(3n)·sin(2t) along the unit (1, …, 1)/√(3n): every component amplitude·sin(2t)
    np.testing.assert_allclose(s[half], amplitude * np.sin(2 * t[half])[:, None] * np.ones(6), rtol=1e-12, atol=1e-15)
    assert np.all(s[~half] == 0)
    noise = cmp["band-limited noise (seed 3)"]
    assert np.all(noise[~half] == 0) and 0.5 * amplitude < np.std(noise[half]) < 2 * amplitude
    # the paper's set: one sinusoid at the peak frequency in the peak direction, for 20 periods
    direction = np.array([0.0, 0.0, 3.0, 4.0, 0.0, 0.0])
    paper = paper_disturbances(dt, steps, HinfNorm(1.0, 50.0, direction, True), amplitude, 0)
    s = paper["sinusoid 50 rad/s"]
    window = t < 20 * 2 * np.pi / 50.0
    np.testing.assert_allclose(s[window, 3], amplitude * np.sqrt(6) * 0.8 * np.sin(50.0 * t[window]), atol=1e-15)
    assert np.all(s[~window] == 0) and np.all(s[:, [0, 1, 4, 5]] == 0)
    assert list(paper)[:4] == list(cmp)[:4]
    for name in list(cmp)[:4]:
        np.testing.assert_array_equal(paper[name], cmp[name])
    with pytest.raises(TypeError):
        disturbance_set(dt, steps, n, amplitude, 0)  # the sinusoids and the noise are always stated
