"""nlhinf.identify on the package's own synthetic logs with known parameters (issue 21).

Tolerances: a linear least-squares estimate of white-noise data is unbiased with the covariance
the fit reports (σ² (AᵀWA)⁻¹, set by the 0.2 N m torque noise and the regressor's
conditioning); a recovered parameter is accepted within 5 of its standard deviations (a false
failure has probability < 6e-7 per parameter) plus a bias allowance for the derivative filter:
its relative amplitude error at the trajectory's top harmonic, (1 Hz / 5 Hz)^8 ≈ 3e-6, and the
q̈ noise of the filtered 1e-4 rad encoder noise (≈ 0.01 rad/s², module filtering), far below σ.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import nlhinf
from nlhinf.identify import JointLog, LogError, StaticFriction, read_log, synthetic_log
from nlhinf.identify.dynamic_friction import dahl_torque, lugre_torque
from nlhinf.identify.pipeline import identify
from nlhinf.identify.rigid_body import TwoLinkRegressor, base_parameters

TRUE_ARM = nlhinf.TwoLinkArm(m11=9.0, m12=0.7, m22=0.6, b=0.45, g1=70.0, g2=6.5)


def test_two_link_regressor_matches_the_core_dynamics():
    # independent construction: M(q) q̈ + C(q, q̇) q̇ + G(q) from the C++ core
    rng = np.random.default_rng(0)
    q, v, a = (rng.uniform(-2, 2, (30, 2)) for _ in range(3))
    Y = TwoLinkRegressor(TRUE_ARM).regressor(q, v, a)
    ref = np.array([TRUE_ARM.mass(q[k]) @ a[k] + TRUE_ARM.bias(q[k], v[k]) for k in range(30)])
    np.testing.assert_allclose(Y @ TwoLinkRegressor(TRUE_ARM).nominal(), ref, rtol=1e-13, atol=1e-12)
    assert base_parameters(TwoLinkRegressor(TRUE_ARM)).count == 6


def test_lugre_torque_matches_the_core_model_step_by_step():
    # the same exponential update as the C++ plant (advance + evaluate): rounding only
    h = 1e-3
    t = np.arange(0.0, 3.0, h)
    v = np.column_stack([np.sin(2 * np.pi * 0.7 * t), 0.4 * np.cos(2 * np.pi * 1.1 * t)])
    fr = nlhinf.LuGreFriction()
    z = np.sign(v[0]) * (
        np.array(fr.fc) + (np.array(fr.fs) - np.array(fr.fc)) * np.exp(-((v[0] / np.array(fr.vs)) ** 2))
    )
    z = z / np.array(fr.sigma0)
    ref = []
    for k in range(t.size):
        ref.append(fr.evaluate(v[k], z, np.zeros(2))[1])
        if k + 1 < t.size:
            z = fr.advance(v[k], v[k + 1], np.zeros(2), h, z)
    F = lugre_torque(v, h, fr.sigma0, fr.sigma1, fr.sigma2, fr.fc, fr.fs, fr.vs)
    np.testing.assert_allclose(F, np.array(ref), atol=1e-11)


def test_dahl_torque_converges_to_a_fine_step_reference():
    # the exponential update at h = 1 ms against explicit Euler at h / 200 (first order: its
    # own error is ~ σ1 h / 200 ≈ 2.5e-4 relative), a property of the integrator
    h, sub = 1e-3, 200
    t = np.arange(0.0, 2.0, h / sub)
    v = np.sin(2 * np.pi * 0.9 * t)[:, None]
    fv, s1, fc = 0.5, 50.0, 2.0
    s = np.sign(v[0, 0]) * fc
    fine = np.empty(t.size)
    for k in range(t.size):
        fine[k] = fv * v[k, 0] + s
        s += h / sub * (s1 * v[k, 0] - s1 * abs(v[k, 0]) * s / fc)
    F = dahl_torque(v[::sub], h, [fv], [s1], [fc])[:, 0]
    assert np.max(np.abs(F - fine[::sub])) < 2e-3 * fc


def test_coulomb_viscous_truth_is_recovered_within_its_intervals():
    truth = StaticFriction("coulomb-viscous", {"fc": (4.0, 1.0), "fv": (1.0, 0.8)})
    s = synthetic_log(TRUE_ARM, truth, duration=10.0, seed=2)
    r = identify(s.log, "two-link", friction=(), inertia=True)
    m = r.models["coulomb-viscous"]
    expected = dict(zip(m.columns, m.linear.x))
    std = dict(zip(m.columns, m.linear.std))
    want = {**dict(zip(TwoLinkRegressor.names, [getattr(TRUE_ARM, k) for k in TwoLinkRegressor.names]))}
    want.update({"fc[0]": 4.0, "fc[1]": 1.0, "fv[0]": 1.0, "fv[1]": 0.8, "offset[0]": 0.3, "offset[1]": -0.3})
    for name, value in want.items():
        assert abs(expected[name] - value) <= 5 * std[name] + 3e-6 * abs(value), name
    # the held-out residual is the torque noise: the rms of 0.2 N m noise over ~2800 samples
    # spreads by 1/sqrt(2·2800) ≈ 1.3 % (relative); 5 % is 3.7 spreads
    assert np.all(np.abs(m.rms_held / s.tau_noise - 1.0) < 0.05)


def test_a_logged_velocity_is_used_and_gives_the_same_parameters():
    # the log's own q̇ (true velocity + 1e-3 rad/s noise) replaces the differentiated q: FC and
    # fv of a Coulomb-viscous truth within 5 of their standard deviations again
    truth = StaticFriction("coulomb-viscous", {"fc": (4.0, 1.0), "fv": (1.0, 0.8)})
    s = synthetic_log(TRUE_ARM, truth, duration=8.0, seed=6, dq_noise=1e-3)
    assert s.log.dq is not None
    m = identify(s.log, TRUE_ARM, friction=()).models["coulomb-viscous"]
    x, std = dict(zip(m.columns, m.linear.x)), dict(zip(m.columns, m.linear.std))
    for name, value in {"fc[0]": 4.0, "fc[1]": 1.0, "fv[0]": 1.0, "fv[1]": 0.8}.items():
        assert abs(x[name] - value) <= 5 * std[name], name


def test_lugre_truth_fits_to_the_noise_floor_and_coulomb_level():
    s = synthetic_log(TRUE_ARM, nlhinf.LuGreFriction(), duration=10.0, seed=4)
    r = identify(s.log, TRUE_ARM, friction=("lugre",))
    f = r.models["lugre"].friction
    # FC is set by every sliding sample: 5 % is the target (its interval is ~0.2 %)
    np.testing.assert_allclose(f.values[:, 3], [5.0, 1.0], rtol=0.05)
    np.testing.assert_allclose(f.values[:, 2], [1.0, 1.2], rtol=0.05)  # σ2, the viscous part
    assert np.all(r.models["lugre"].rms_held < 1.2 * s.tau_noise)
    # the rigid body alone leaves the friction in the residual: far above the floor
    assert np.all(r.models["rigid"].rms_held > 2 * s.tau_noise)


def test_sigmoid_truth_is_recovered_within_its_intervals():
    # nonlinear least squares: near its optimum the estimate is Gaussian with the Jacobian
    # covariance (the noise is white), so 5 of the reported σ (the 95 % half-width / 1.96)
    phi = {"phi1": (8.0, 2.0), "phi2": (60.0, 40.0), "phi3": (0.01, -0.02), "fv": (1.0, 0.8)}
    s = synthetic_log(TRUE_ARM, StaticFriction("sigmoid", phi), duration=10.0, seed=8)
    f = identify(s.log, TRUE_ARM, friction=("sigmoid",)).models["sigmoid"].friction
    truth = np.column_stack([phi[k] for k in f.names])
    sigma = np.maximum(f.values - f.low, f.high - f.values) / 1.96
    assert np.all(np.abs(f.values - truth) <= 5 * sigma)


def test_dahl_truth_fits_to_the_noise_floor_and_coulomb_level():
    truth = nlhinf.DahlFriction(fv=(1.0, 0.8), sigma1=(200.0, 100.0), fc=(4.0, 1.0))
    s = synthetic_log(TRUE_ARM, truth, duration=10.0, seed=9)
    r = identify(s.log, TRUE_ARM, friction=("dahl",))
    f = r.models["dahl"].friction
    np.testing.assert_allclose(f.values[:, 2], [4.0, 1.0], rtol=0.05)  # FC: the 5 %
    np.testing.assert_allclose(f.values[:, 0], [1.0, 0.8], rtol=0.05)  # fv
    # σ1 sets the transient after each reversal (a few ms): within its own 95 % interval × 2
    assert np.all((f.low[:, 1] / 2 <= [200.0, 100.0]) & ([200.0, 100.0] <= 2 * f.high[:, 1]))
    assert np.all(r.models["dahl"].rms_held < 1.2 * s.tau_noise)


# --------------------------------------------------------------------------- errors of the log


def _columns(n=400, dt=1e-3):
    t = np.arange(n) * dt
    return {
        "t": t,
        "q_1": np.sin(t),
        "q_2": np.cos(t),
        "tau_1": np.ones(n),
        "tau_2": np.ones(n),
    }


JOINTS = ("1", "2")


def test_arrays_and_files_read_the_same(tmp_path):
    s = synthetic_log(TRUE_ARM, StaticFriction("coulomb-viscous", {"fc": (1.0, 1.0), "fv": (1.0, 1.0)}), duration=1.0)
    s.log.to_csv(tmp_path / "a.csv")
    s.log.to_parquet(tmp_path / "a.parquet")
    for path in (tmp_path / "a.csv", tmp_path / "a.parquet"):
        back = read_log(path, JOINTS)
        np.testing.assert_array_equal(back.q, s.log.q)
        np.testing.assert_array_equal(back.tau, s.log.tau)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda c: c.update(t=np.r_[c["t"][:10], c["t"][9], c["t"][11:]]), r"column t.*increase strictly: row 10"),
        (lambda c: c.update(t=np.r_[c["t"][:100], c["t"][100:] + 0.5]), r"column t.*gap of 0.501 s"),
        (lambda c: c["q_2"].__setitem__(7, np.nan), r"column q_2.*finite \(row 7"),
        (lambda c: c.update(q_elbow=np.zeros(400)), r"column q_elbow='elbow': unknown joint"),
        (lambda c: c.pop("tau_2"), r"no column tau_2"),
        (lambda c: c.pop("t"), r"no time column"),
        (lambda c: c.update(dq_1=np.zeros(400)), r"dq_ columns for some joints but not dq_2"),
        (lambda c: c.update(tau_1=np.ones(399)), r"column tau_1=399: has a different length"),
    ],
)
def test_bad_logs_are_refused_naming_the_column(change, match):
    cols = _columns()
    change(cols)
    with pytest.raises(LogError, match=match):
        read_log(cols, JOINTS)


def test_too_short_log():
    with pytest.raises(LogError, match=r"has 150 samples; at least 200"):
        read_log(_columns(150), JOINTS)


def test_a_log_that_does_not_move_is_not_exciting_with_its_condition_number():
    cols = _columns(3000)
    cols["q_1"] = np.full(3000, 0.3)
    cols["q_2"] = 0.2 + 1e-3 * np.sin(cols["t"])
    with pytest.raises(
        LogError, match=r"not exciting enough: the condition number .* is (inf|[0-9.e+]+) > max_condition"
    ):
        identify(cols, "two-link", friction=())


def test_files_are_regular_and_capped(tmp_path):
    with pytest.raises(LogError, match="is a folder"):
        read_log(tmp_path, JOINTS)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(LogError, match=r"is a FIFO \(named pipe\), not a log file; only regular files are read"):
        read_log(fifo, JOINTS)
    big = tmp_path / "big.csv"
    JointLog(t=np.arange(400) * 1e-3, q=np.zeros((400, 2)), tau=np.zeros((400, 2)), dq=None, joints=JOINTS).to_csv(big)
    with pytest.raises(LogError, match="more than 1000 bytes, more than a log file may have"):
        read_log(big, JOINTS, max_bytes=1000)
    text = tmp_path / "text.csv"
    text.write_text("t,q_1,q_2,tau_1,tau_2\n0,a,0,0,0\n")
    with pytest.raises(LogError, match=r"column q_1='a': must hold numbers only"):
        read_log(text, JOINTS)
    with pytest.raises(LogError, match=r"log='.*missing.csv': no such log file"):
        read_log(tmp_path / "missing.csv", JOINTS)


def test_bad_arguments():
    with pytest.raises(nlhinf.ParameterError, match="friction='stiction'"):
        identify(_columns(), "two-link", friction=("stiction",))
    with pytest.raises(nlhinf.ParameterError, match="holdout=0.9"):
        identify(_columns(), "two-link", holdout=0.9)
    with pytest.raises(LogError, match=r"cutoff=400.*quarter of the sampling rate"):
        identify(_columns(3000), "two-link", cutoff=400.0)
