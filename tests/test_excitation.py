"""Exciting trajectories (nlhinf.identify.excitation): limits held, the Cramér–Rao bound checked
against identify's own intervals on logs along the trajectory, the search improving on its start,
and base parameters that each move τ."""

import numpy as np
import pytest

import nlhinf
from nlhinf.errors import ParameterError
from nlhinf.identify import StaticFriction, identify, synthetic_log
from nlhinf.identify.excitation import Limits, exciting_trajectory
from nlhinf.identify.linear_fit import scaled_condition
from nlhinf.identify.rigid_body import UrdfRegressor, base_parameters

ARM = nlhinf.TwoLinkArm()
TRUTH = StaticFriction("coulomb-viscous", {"fc": (1.0, 0.8), "fv": (0.5, 0.3)})


@pytest.fixture(scope="module")
def excited():
    return exciting_trajectory(ARM, duration=10.0, restarts=1, iterations=30, tau_noise=0.2)


def test_the_trajectory_stays_within_its_limits(excited):
    limits = Limits.of(ARM, 0.7, 0.8, 10.0)
    # a fine grid other than the 2000-point one the scaling used: between grid points a peak of
    # the highest harmonic (L = 5 of 0.1 Hz) can exceed the sampled maximum by at most
    # (2π L / 2000)² / 2 ≈ 1.2e-4 of it
    q, dq, ddq = excited.trajectory(np.linspace(0.0, excited.trajectory.period, 7919))
    slack = 1 + 2e-4
    assert np.all(np.abs(q - limits.center) <= limits.reach * slack)
    assert np.all(np.abs(dq) <= limits.speed * slack)
    assert np.all(np.abs(ddq) <= limits.acceleration * slack)
    # q̇ and q̈ are the derivatives of q (central differences, step 1e-4 s: error ~ h² q⁽³⁾)
    h, t = 1e-4, np.linspace(0.3, 9.7, 50)
    (qp, dqp, _), (qm, dqm, _), (_, dq0, ddq0) = (excited.trajectory(x) for x in (t + h, t - h, t))
    np.testing.assert_allclose((qp - qm) / (2 * h), dq0, atol=1e-6)
    np.testing.assert_allclose((dqp - dqm) / (2 * h), ddq0, atol=1e-5)


def test_the_bound_is_what_identify_reports_on_a_log_along_it(excited):
    # identify's 95 % intervals come from its own fit on the log (filtered q̇, q̈, estimated noise
    # level); the bound from the exact trajectory and the stated noise. They agree up to the
    # noise estimate's sampling error (relative σ ≈ 1/√(2 N n) ≈ 0.7 % for N ≈ 5300 samples on 2
    # joints; 5 % leaves room for quantization and jitter).
    for seed in (1, 2):
        s = synthetic_log(ARM, TRUTH, duration=10.0, seed=seed, trajectory=excited.trajectory)
        r = identify(s.log, ARM, friction=("coulomb-viscous",), inertia=True)
        beta, half = r.base_estimate("coulomb-viscous")
        np.testing.assert_allclose(half, excited.half_width, rtol=0.05)
        assert r.data.t[0] == pytest.approx(excited.fit_window[0], abs=2e-3)
        assert r.data.t[r.split] == pytest.approx(excited.fit_window[1], abs=2e-3)


def test_the_search_narrows_the_widest_interval_of_its_random_start(excited):
    # one random start; a search that did not move (or moved the wrong way) would fail this
    assert np.nanmax(excited.relative) < 0.3 * np.nanmax(excited.initial_relative)
    # and the widest interval is then below 1 % (the random start: 3.5 %)
    assert np.nanmax(excited.relative) < 0.01


def test_every_base_parameter_moves_the_torque():
    # at states the base parameters were not computed from, the base regressor is well
    # conditioned: no base column is zero up to round-off (a regressor column at 1e-13, scaled to
    # unit norm, would look independent of all others; the Panda's m c_z of link 2 was one)
    for name in ("ur5", "panda"):
        reg = UrdfRegressor(nlhinf.UrdfArm.example(name))
        base = base_parameters(reg)
        rng = np.random.default_rng(99)
        n = reg.dof
        lo, hi = np.maximum(reg.arm.lower_limit, -np.pi), np.minimum(reg.arm.upper_limit, np.pi)
        q = lo + (hi - lo) * rng.random((300, n))
        Y = base.columns(reg.regressor(q, rng.uniform(-2, 2, (300, n)), rng.uniform(-2, 2, (300, n))))
        assert scaled_condition(Y.reshape(300 * n, -1)) < 1e5


@pytest.mark.parametrize(
    "key, value",
    [
        ("duration", 0.0),
        ("duration", 2.0),  # shorter than the filter's two edge trims
        ("rate", float("nan")),
        ("tau_noise", -1.0),
        ("harmonics", 0),
        ("harmonics", 2.5),
        ("base_frequency", float("inf")),
        ("reach_fraction", 1.5),
        ("speed_fraction", 0.0),
        ("acceleration", [1.0, 2.0, 3.0]),
        ("acceleration", -1.0),
        ("holdout", 1.0),
        ("restarts", 0),
        ("iterations", True),
    ],
)
def test_bad_arguments_are_named(key, value):
    with pytest.raises(ParameterError, match=key):
        exciting_trajectory(ARM, **{key: value})
