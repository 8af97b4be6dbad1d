"""SimulationResult's derived numbers computed independently from its own arrays."""

import math

import numpy as np
import pytest

import nlhinf
from conftest import Q_D


def pd_run(disturbance, horizon=0.02):
    plant = nlhinf.Plant()
    pd = nlhinf.PDGravity(plant, Q_D, kp=50.0, kd=5.0)
    return nlhinf.simulate(plant, pd, horizon=horizon, dt=1e-3, disturbance=disturbance, q0=Q_D + 0.01)


def test_energy_ratio_is_the_rectangle_rule_on_the_held_rows():
    w = np.linspace(0.01, 0.06, 6)
    r = pd_run(w)
    rho = 0.7
    z = np.hstack([r.u, rho * (r.q - r.q_d)])[:-1]
    expected = math.sqrt(np.sum(z**2) / np.sum(r.w[:-1] ** 2))
    assert r.energy_ratio(rho) == pytest.approx(expected, rel=1e-13)


def test_energy_ratio_is_inf_without_a_warning_when_it_overflows():
    # Found by the scenario fuzzer: w0 = 6.9e-156 makes ∫|w|² subnormal, |z|²/|w|² overflows.
    tiny = np.zeros(6)
    tiny[1] = 6.908158119975116e-156
    assert pd_run(tiny).energy_ratio(1.0) == math.inf  # filterwarnings = error: no RuntimeWarning
    assert pd_run(np.zeros(6)).energy_ratio(1.0) == math.inf


@pytest.mark.parametrize("disturbance", [np.ones(5), np.ones((3, 6))], ids=["constant", "per-step"])
def test_a_disturbance_of_the_wrong_shape_is_named(disturbance):
    with pytest.raises(nlhinf.ParameterError) as info:
        pd_run(disturbance)
    assert info.value.name == "disturbance"


def test_a_per_step_disturbance_row_k_is_held_on_step_k():
    # Against the same disturbance given as a function of t_k = k·dt: the rows are the samples.
    steps = 20
    w = np.outer(np.arange(steps) * 1e-3, np.linspace(1.0, 6.0, 6))
    r = pd_run(w)
    np.testing.assert_array_equal(r.w[:-1], w)
    np.testing.assert_array_equal(r.w[-1], w[-1])  # the last row repeats
    fn = pd_run(lambda t: t * np.linspace(1.0, 6.0, 6))
    np.testing.assert_array_equal(fn.x, r.x)


@pytest.mark.parametrize("horizon", [1e5, 0.0105])
def test_a_horizon_of_too_many_steps_or_not_a_multiple_of_dt_is_named(horizon):
    with pytest.raises(nlhinf.ParameterError) as info:
        pd_run(None, horizon=horizon)
    assert info.value.name == "horizon" and info.value.value == horizon


def test_steps_for_accepts_up_to_the_step_limit_and_a_horizon_within_1e_9_of_a_multiple_of_dt():
    from nlhinf.sim.disturbance import steps_for

    # At most 1e7 steps (the documented limit): exactly 1e7 is accepted, one more is not.
    assert steps_for(1e7, 1.0) == 10_000_000
    with pytest.raises(nlhinf.ParameterError) as info:
        steps_for(1e7 + 1.0, 1.0)
    assert info.value.name == "horizon" and info.value.value == 1e7 + 1.0 and "exceeds the limit" in str(info.value)
    # "A whole multiple of dt" to a tolerance of 1e-9 × max(1, horizon): absolute 1e-9 for a
    # horizon up to 1 s (10 × 0.1 and 20 × 0.5 are exact in floating point) ...
    assert steps_for(1.0 + 0.5e-9, 0.1) == 10
    with pytest.raises(nlhinf.ParameterError, match="must be a whole multiple of dt=0.1"):
        steps_for(1.0 + 1.5e-9, 0.1)
    # ... and relative 1e-9 beyond: 1e-8 for a horizon of 10 s.
    assert steps_for(10.0 + 5e-9, 0.5) == 20
    with pytest.raises(nlhinf.ParameterError) as info:
        steps_for(10.0 + 1.5e-8, 0.5)
    assert info.value.name == "horizon" and info.value.value == 10.0 + 1.5e-8


@pytest.mark.parametrize("horizon, dt, name", [(0.0, 0.1, "horizon"), (1.0, 0.0, "dt"), (1.0, -0.1, "dt")])
def test_steps_for_names_a_nonpositive_horizon_or_dt(horizon, dt, name):
    from nlhinf.sim.disturbance import steps_for

    with pytest.raises(nlhinf.ParameterError) as info:
        steps_for(horizon, dt)
    assert info.value.name == name and info.value.value == (horizon if name == "horizon" else dt)


@pytest.mark.parametrize(
    "fn, exc", [(lambda t: [1.0, 2.0], nlhinf.ParameterError), (lambda t: "x", TypeError)], ids=["size", "text"]
)
def test_a_disturbance_function_with_a_bad_value_is_named_with_its_time(fn, exc):
    # A wrong size used to end in "ParameterError.__init__() missing 2 required positional arguments".
    with pytest.raises(exc, match=r"^disturbance\(t=0\)"):
        pd_run(fn)
