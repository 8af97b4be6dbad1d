"""nlhinf.identify on a URDF arm (the UR5): Pinocchio's regressor, base parameters, the
physically consistent fit and the identified URDF read back by UrdfArm."""

from __future__ import annotations

import numpy as np
import pytest

import nlhinf
from nlhinf.cli import main
from nlhinf.identify import StaticFriction, synthetic_log
from nlhinf.identify.pipeline import identify
from nlhinf.identify.rigid_body import UrdfRegressor
from nlhinf.identify.urdf_out import body_of, identified_urdf

pytest.importorskip("pinocchio")
pytest.importorskip("nlhinf._urdf")

SCALE = (1.1, 0.9, 1.05, 0.95, 1.1, 0.92)


@pytest.fixture(scope="module")
def truth():
    return nlhinf.UrdfArm.example("ur5", inertia_scale=SCALE)


def test_regressor_and_base_parameters_match_the_core_dynamics(truth):
    # independent construction: M(q) q̈ + C q̇ + G from nlhinf's C++ core (its own Pinocchio
    # model, inertia scales applied there) against Y θ from Python Pinocchio's regressor
    reg = UrdfRegressor(truth)
    rng = np.random.default_rng(3)
    q, v, a = (rng.uniform(-1.5, 1.5, (20, 6)) for _ in range(3))
    ref = np.array([truth.mass(q[k]) @ a[k] + truth.bias(q[k], v[k]) for k in range(20)])
    Y = reg.regressor(q, v, a)
    np.testing.assert_allclose(Y @ reg.nominal(), ref, atol=1e-10 * np.abs(ref).max())
    from nlhinf.identify.rigid_body import base_parameters

    base = base_parameters(reg)
    assert base.count == 36  # the UR5's known base-parameter count (6 revolute joints, first vertical)
    np.testing.assert_allclose(base.columns(Y) @ base.of(reg.nominal()), ref, atol=1e-10 * np.abs(ref).max())


def test_base_parameters_recovered_and_written_back_as_a_urdf(truth, tmp_path):
    friction = StaticFriction(
        "coulomb-viscous", {"fc": (4.0, 3.5, 3.0, 1.0, 1.0, 0.8), "fv": (2.0, 2.0, 1.5, 0.5, 0.5, 0.4)}
    )
    s = synthetic_log(truth, friction, duration=8.0, seed=5)
    r = identify(s.log, nlhinf.UrdfArm.example("ur5"), friction=(), inertia=True)
    beta_true = r.base.of(UrdfRegressor(truth).nominal())
    beta, half = r.base_estimate()
    sigma = half / 1.96
    # unbiased least squares: within 5 σ (σ from the noise and the regressor's conditioning)
    assert np.all(np.abs(beta - beta_true) <= 5 * sigma)
    # every body of the consistent fit is a real one: positive mass, principal inertias at the
    # centre of mass positive and within the triangle inequality
    for j in range(6):
        m, _, inertia = body_of(r.consistent.theta[10 * j : 10 * j + 10])
        ev = np.linalg.eigvalsh(inertia)
        assert m > 0 and ev[0] > 0 and 2 * ev.max() <= ev.sum() * (1 + 1e-9)
    path = tmp_path / "identified.urdf"
    path.write_text(identified_urdf(r))
    back = nlhinf.UrdfArm.from_urdf(str(path))
    assert back.joint_names == truth.joint_names
    # the file holds the consistent parameters: its base parameters, through Pinocchio's reading
    # of the file, are the fit's (to the 12 significant digits written)
    np.testing.assert_allclose(r.base.of(UrdfRegressor(back).nominal()), r.consistent.beta, rtol=1e-9, atol=1e-9)


def test_cli_writes_the_identified_urdf_and_a_campaign_that_load(truth, tmp_path):
    n = 6
    friction = nlhinf.LuGreFriction(
        sigma0=[1e5] * n, sigma1=[316.0] * n, sigma2=[1.0] * n, fc=[3.0] * n, fs=[3.5] * n, vs=[0.01] * n
    )
    s = synthetic_log(truth, friction, duration=6.0, seed=2)
    s.log.to_parquet(tmp_path / "log.parquet")
    out = tmp_path / "out"
    argv = ["identify", str(tmp_path / "log.parquet"), "--robot", "ur5", "--inertia", "--friction", "lugre"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "identified.urdf").is_file()
    assert nlhinf.UrdfArm.from_urdf(str(out / "identified.urdf")).joint_names == truth.joint_names
    campaign = nlhinf.load_campaign(out / "campaign.toml")
    assert {f"friction.fc[{j}]" for j in range(n)} <= set(campaign.parameters)
    assert "Physically consistent inertias" in (out / "report.md").read_text()
