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
    return exciting_trajectory(
        ARM, duration=10.0, restarts=1, iterations=30, tau_noise=0.2, harmonics=5, base_frequency=0.1, acceleration=10.0
    )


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


def test_the_log_starts_and_ends_at_rest(excited):
    for t in (0.0, 10.0):  # the 10 s log is one period of 0.1 Hz
        q, dq, ddq = excited.trajectory(t)
        np.testing.assert_allclose(dq, 0.0, atol=1e-12)
        np.testing.assert_allclose(ddq, 0.0, atol=1e-12)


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
        ("duration", 7.5),  # not a whole number of 5 s periods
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


def test_a_log_shorter_than_the_filter_edge_trims_is_refused():
    # one whole period of 0.5 Hz, but identify trims 1.2 s at each end
    with pytest.raises(ParameterError, match="duration.*edge trims"):
        exciting_trajectory(ARM, duration=2.0, base_frequency=0.5)


def test_the_command_writes_a_trajectory_csv_that_follows_the_series(tmp_path, capsys):
    import csv

    from nlhinf.cli import main

    out = tmp_path / "out"
    argv = ["excite", "--robot", "two-link", "--duration", "5", "--rate", "200", "--harmonics", "3", "--out", str(out)]
    assert main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == ["excitation.md", "trajectory.csv"]
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "q_1", "q_2", "dq_1", "dq_2", "ddq_1", "ddq_2"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (5 * 200 + 1, 7)
    # q̇ is the derivative of q (central differences at 200 Hz: error ~ h² q⁽³⁾ / 6 ≲ 1e-3),
    # and the log starts and ends at rest (9 significant digits written)
    h = 1 / 200
    np.testing.assert_allclose((data[2:, 1:3] - data[:-2, 1:3]) / (2 * h), data[1:-1, 3:5], atol=5e-3)
    np.testing.assert_allclose(data[[0, -1], 3:7], 0.0, atol=1e-8)
    assert "excitation.md" in capsys.readouterr().out
    # a second run replaces nothing without --force; with it, it does
    before = (out / "trajectory.csv").read_bytes()
    assert main(argv) == 2
    assert "exists; not replaced without --force" in capsys.readouterr().err
    assert (out / "trajectory.csv").read_bytes() == before
    assert main([*argv, "--force"]) == 0


@pytest.mark.parametrize(
    "option, value",
    [("--harmonics", "0"), ("--duration", "7.5"), ("--rate", "nan"), ("--acceleration", "-1"), ("--holdout", "1")],
)
def test_the_command_names_the_option_of_a_bad_value(tmp_path, capsys, option, value):
    from nlhinf.cli import main

    assert main(["excite", option, value, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"nlhinf excite: error: {option}={value}") and "Traceback" not in err
    assert not (tmp_path / "o").exists()
