"""The weighted H∞ family of the tuner (``hinf_weighted``): its parametrization (the weighted
design's own ranges, W_d and γ/γ* fixed), that a point builds exactly nlhinf.weighted_regulator
with the fixed options, that a point whose regulator is too fast for RK4 is a failed candidate
and not an error, that it is searched like every other family, and that the committed tuned
design meets the default spec when re-measured by plain loops."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import nlhinf
from nlhinf.design.weighted import BOUNDS
from nlhinf.tuning import Case, Requirements, Spec, build, default_spec, get_family, tune
from nlhinf.tuning.families import WEIGHTED_FIXED
from nlhinf.tuning.record import load_tuned

Q_D = (0.1, 0.3)
FAMILY = get_family("hinf_weighted")
POINT = {"u": 0.005, "e": 40.0, "v": 2.0, "i": 10.0, "noise": 2e-3, "friction": 100.0}


def test_the_parametrization():
    names = [p.name for p in FAMILY.parameters]
    assert names == ["u", "e", "v", "i", "noise", "friction"]
    for p in FAMILY.parameters:
        assert (p.low, p.high) == BOUNDS[p.name]
        assert p.log == (p.name != "v")
    # the box's corners and centre map to the ranges' ends and (geometric / arithmetic) middle
    lo, hi, mid = FAMILY.params_at([0.0] * 6), FAMILY.params_at([1.0] * 6), FAMILY.params_at([0.5] * 6)
    for k, (a, b) in BOUNDS.items():
        if k in lo:
            assert lo[k] == pytest.approx(a, rel=1e-12, abs=1e-15) and hi[k] == pytest.approx(b, rel=1e-12)
            assert mid[k] == pytest.approx((a + b) / 2 if k == "v" else math.sqrt(a * b), rel=1e-12)
    assert lo["v"] == 0.0  # no velocity rows in z is inside the family
    assert FAMILY.fixed == WEIGHTED_FIXED
    assert WEIGHTED_FIXED["torque"] == 1.0 and WEIGHTED_FIXED["gamma_factor"] == 2.0
    assert "hinf_weighted" in default_spec().families


def test_a_point_builds_the_weighted_regulator_with_the_fixed_options():
    plant = nlhinf.Plant(torque_limit=40.0)
    ctrl = build("hinf_weighted", POINT)
    weights = nlhinf.Weights(**POINT, torque=1.0)
    problem = nlhinf.Problem(plant, Q_D, eps=WEIGHTED_FIXED["eps"], v_bar=WEIGHTED_FIXED["v_bar"], weights=weights)
    star = nlhinf.gamma_iteration(problem, rtol=1e-3).gamma_star
    assert ctrl.gamma == pytest.approx(2.0 * star, rel=1e-12)
    ref = nlhinf.HinfRegulator(
        nlhinf.synthesize(problem, 2.0 * star),
        initial_estimate="measurement",
        torque_limit=40.0,
    )
    np.testing.assert_allclose(ctrl.P, ref.P, rtol=1e-12, atol=0)
    np.testing.assert_allclose(ctrl.Z, ref.Z, rtol=1e-12, atol=0)
    assert ctrl.integral and ctrl.initial_estimate == "measurement" and ctrl.anti_windup
    assert not ctrl.friction_compensation
    np.testing.assert_array_equal(ctrl.torque_limit, [40.0, 40.0])
    gains = FAMILY.gains(POINT, ctrl)
    assert gains["gamma"] == pytest.approx(2 * gains["gamma_star"], rel=1e-15)
    assert gains["regulator_speed"] * 1e-3 <= 2.0
    assert {k: gains[k] for k in POINT} == POINT


def test_a_point_too_fast_for_rk4_is_a_failed_candidate_not_an_error():
    fast = {**POINT, "u": 1e-3}  # a small W_u: a control gain whose mode is ~4800 1/s, beyond RK4 at 1 ms
    with pytest.raises(nlhinf.errors.RegulatorTooFastError):
        build("hinf_weighted", fast)
    # a one-parameter family around such points: every candidate fails, the tuner says so by name
    from nlhinf.tuning import FAMILIES, Family, Parameter, SpecError, register_family

    register_family(
        Family(
            "test_too_fast",
            "too fast",
            (Parameter("u", 1e-3, 1.1e-3),),
            build=lambda p, ctx: FAMILY.build({**fast, "u": p["u"]}, ctx),
        )
    )
    try:
        with pytest.raises(SpecError, match="no candidate of 4 could be built.*RegulatorTooFastError"):
            tune(None, small_spec(), "test_too_fast", budget=4)
    finally:
        del FAMILIES["test_too_fast"]


def small_spec() -> Spec:
    return Spec(
        name="test",
        plant=nlhinf.Plant(torque_limit=40.0),
        requirements=Requirements(settling_time=2.0, overshoot=20.0, final_error=5e-3),
        corners=0.0,
        cases=(Case("still", (0.0,) * 6), Case("biased", (0.1,) * 6)),
        horizon=2.0,
        budget=8,
        families=("hinf_weighted",),
    ).checked()


def test_it_is_searched_like_every_family():
    spec = small_spec()
    r = tune(None, spec, "hinf_weighted")
    assert r.evaluations == spec.budget and len(r.history) == spec.budget
    assert all(b <= a for a, b in zip(r.history, r.history[1:]))
    assert 0 <= r.failed < spec.budget
    again = tune(None, spec, "hinf_weighted", seed=0)
    assert again.best.params == r.best.params and again.best.objective == r.best.objective


def plain_overshoot(q, q0, target):
    worst = 0.0
    for j in range(q.shape[1]):
        step = abs(Q_D[j] - q0[j])
        sign = 1.0 if Q_D[j] >= q0[j] else -1.0
        worst = max(worst, max(0.0, max((q[:, j] - target[j]) * sign)) / step * 100)
    return worst


def test_the_committed_weighted_design_meets_the_default_spec_by_plain_measurement():
    spec, params, record = load_tuned()
    entry = record["families"]["hinf_weighted"]
    assert entry["meets_spec"] and entry["evaluations"] == spec.budget == 600 and entry["seed"] == 0
    ctrl = build("hinf_weighted", params["hinf_weighted"], spec)
    for label, plant, case in spec.runs():
        run = nlhinf.simulate(plant, ctrl, horizon=spec.horizon, q0=spec.q0, disturbance=case.disturbance)
        target = np.asarray(Q_D) - np.asarray(case.w[:2])
        over = plain_overshoot(run.q, spec.q0, target)
        assert over <= spec.requirements.overshoot, label
        assert np.max(np.abs(run.q[-1] - target)) <= spec.requirements.final_error, label
        assert np.max(np.abs(run.tau)) <= spec.requirements.peak_torque, label
        if label == entry["worst_run"]["overshoot"]:
            assert over == pytest.approx(entry["values"]["overshoot"], rel=1e-9)
    # the sensor-noise requirement, re-run as the tuner defines it (seeded white noise from equilibrium)
    r = spec.requirements
    steps = int(round(r.noise_horizon / spec.dt))
    w = np.zeros((steps, 6))
    w[:, :2] = r.noise_rms * np.random.default_rng(spec.tuner_seed).standard_normal((steps, 2))

    def noise_rms(c):
        run = nlhinf.simulate(
            replace(spec.plant, torque_limit=None),
            c,
            horizon=r.noise_horizon,
            q0=Q_D,
            disturbance=w,
            controller_state0=np.zeros(8),
        )
        return float(np.max(np.sqrt(np.mean(run.u[:-1] ** 2, axis=0))))

    assert noise_rms(ctrl) <= r.noise_torque
    assert noise_rms(ctrl) == pytest.approx(entry["values"]["noise_torque"], rel=1e-9)
