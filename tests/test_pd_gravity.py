"""PD + gravity compensation (cpp/include/nlhinf/control/pd_gravity.hpp, nlhinf.PDGravity).

Expected values come from the oracle (tests/oracle), from the controller's formula written out
by hand with the paper's numbers, and from the equilibrium conditions of the closed loop.
"""

import numpy as np
import pytest

import nlhinf
from conftest import Q_D, close
from oracle import reference as ref

PAPER = nlhinf.Plant()
KP, KD, TF = np.array([100.0, 30.0]), np.array([40.0, 5.0]), np.array([0.01, 0.02])


def paper_gravity(q):
    """G(q) of the paper's arm, by hand (formulation §1)."""
    return np.array([74.48 * np.sin(q[0]) + 6.174 * np.sin(q[0] + q[1]), 6.174 * np.sin(q[0] + q[1])])


@pytest.mark.parametrize("dt", [1e-3, 7e-3, 0.05])
def test_parity_with_the_oracle_over_a_sequence(dt):
    # A sequence of measurements, through reset, set_state and both branches of the clip.
    rng = np.random.default_rng(41)
    limit = np.array([12.0, 3.5])
    pd = nlhinf.PDGravity(PAPER, Q_D, kp=KP, kd=KD, tf=TF, torque_limit=limit)
    oracle = ref.PDGravityController(PAPER.arm, Q_D, KP, KD, TF, limit)
    y = Q_D + rng.normal(scale=0.02, size=2)
    oracle.reset(y)
    branches = set()
    for k in range(60):
        if k == 20:
            pd.reset()  # restart at the next measurement
            oracle.reset(y)
        if k == 40:
            s = Q_D + 0.01
            pd.set_state(s)
            oracle.set_state(s)
        tau, want = pd.step(y, dt), oracle.step(y, dt)
        assert close(tau, want) and close(pd.state, oracle.state)
        branches.update(bool(b) for b in np.abs(want) == limit)
        y = y + rng.normal(scale=0.01, size=2)
    assert branches == {True, False}


def test_no_derivative_kick():
    # The filter starts at the first measurement, so the first torque has no Kd term even with
    # y(0) far from q_d and a large Kd: τ_0 = G(y0) + Kp (q_d − y0), by hand to round-off.
    kd = np.array([1e3, 1e3])
    pd = nlhinf.PDGravity(PAPER, Q_D, kp=KP, kd=kd, tf=TF)
    y0 = np.array([-0.4, 0.9])
    tau0 = pd.step(y0, 1e-3)
    np.testing.assert_allclose(tau0, paper_gravity(y0) + KP * (Q_D - y0), rtol=1e-14)
    np.testing.assert_array_equal(pd.state, y0)  # the filter state stays at y0 while y is held
    # the second step sees the move: −Kd (y1 − y_f)/T_f with y_f = y0
    y1 = y0 + np.array([1e-3, -2e-3])
    np.testing.assert_allclose(pd.step(y1, 1e-3), paper_gravity(y1) + KP * (Q_D - y1) - kd * (y1 - y0) / TF, rtol=1e-13)
    # reset() restarts at the next measurement: no kick again
    pd.reset()
    y2 = np.array([0.7, -0.2])
    np.testing.assert_allclose(pd.step(y2, 1e-3), paper_gravity(y2) + KP * (Q_D - y2), rtol=1e-14)
    # reset(y) starts the filter at the given y: the next step's Kd term is from there
    pd.reset(Q_D)
    np.testing.assert_allclose(
        pd.step(y2, 1e-3), paper_gravity(y2) + KP * (Q_D - y2) - kd * (y2 - Q_D) / TF, rtol=1e-13
    )


def test_no_derivative_kick_in_simulation():
    # The simulator starts the controller at its first measurement y(0) = q(0) + w0(0) too.
    pd = nlhinf.PDGravity(PAPER, Q_D, kp=KP, kd=np.array([1e3, 1e3]), tf=TF)
    w = np.array([0.01, -0.02, 0.0, 0.0, 0.0, 0.0])
    run = nlhinf.simulate(PAPER, pd, horizon=0.01, q0=(0.0, 0.0), disturbance=w)
    y0 = np.array([0.01, -0.02])
    np.testing.assert_allclose(run.tau[0], paper_gravity(y0) + KP * (Q_D - y0), rtol=1e-14)
    np.testing.assert_array_equal(run.controller_state[0], y0)
    np.testing.assert_allclose(run.u[0], run.tau[0] - paper_gravity(Q_D), rtol=1e-14, atol=1e-14)
    assert pd.state.tolist() == Q_D.tolist() and not pd._core.started  # the caller's controller is left alone


def test_the_torque_limit_clips():
    limit = np.array([5.0, 3.0])
    pd = nlhinf.PDGravity(PAPER, Q_D, kp=KP, kd=KD, tf=TF, torque_limit=limit)
    np.testing.assert_array_equal(pd.torque_limit, limit)
    far = np.array([-1.0, -1.0])  # unclipped: G + Kp (q_d − y) = (−68, −5.6) + (110, 39): both beyond
    np.testing.assert_array_equal(pd.step(far, 1e-3), [5.0, 3.0])
    pd.reset()
    near = Q_D + np.array([0.01, -0.01])
    unclipped = paper_gravity(near) + KP * (Q_D - near)
    assert abs(unclipped[0]) > 5.0 and abs(unclipped[1]) < 3.0
    np.testing.assert_allclose(pd.step(near, 1e-3), [5.0 * np.sign(unclipped[0]), unclipped[1]], rtol=1e-14)
    # a limit of the model is the default; the plant's limit clips whatever the controller returns
    limited = nlhinf.Plant(torque_limit=(9.0, 3.0))
    np.testing.assert_array_equal(nlhinf.PDGravity(limited, Q_D, kp=KP, kd=KD).torque_limit, [9.0, 3.0])
    run = nlhinf.simulate(limited, nlhinf.PDGravity(PAPER, Q_D, kp=10 * KP, kd=KD), horizon=0.5)
    assert np.max(np.abs(run.tau[:, 0])) == 9.0 and np.max(np.abs(run.tau[:, 1])) == 3.0
    np.testing.assert_allclose(run.u, run.tau - paper_gravity(Q_D), atol=1e-13)


@pytest.mark.parametrize("kind", ["negligible-friction", "dahl", "lugre"])
def test_steady_state_with_gravity_compensation(kind):
    # PD + exact gravity compensation (the controller's model is the plant) from q(0) = 0, 15 s.
    # At rest (v = 0, v̂ = 0) the torque balance is Kp (q_d − q) = F: Kp e + F = 0 (by hand from
    # v̇ = M⁻¹(τ − G(q) − F) with τ = G(q) + Kp (q_d − q)). Without friction the loop reaches q_d
    # (Takegaki–Arimoto); with Dahl or LuGre friction it stops where the friction holds it,
    # |e_i| ≤ FC_i/Kp_i (Dahl: |Fd| < FC) or FS_i/Kp_i (LuGre: the bristles hold up to FS).
    friction = {
        "negligible-friction": nlhinf.DahlFriction(sigma1=(1e-9, 1e-9)),
        "dahl": nlhinf.DahlFriction(),
        "lugre": nlhinf.LuGreFriction(),
    }[kind]
    plant = nlhinf.Plant(friction=friction)
    run = nlhinf.simulate(plant, nlhinf.PDGravity(plant, Q_D, kp=KP, kd=KD, tf=0.01), horizon=15.0)
    e, v, s = run.e[-1], run.v[-1], run.s[-1]
    assert np.all(np.abs(v) < 1e-8)
    F = np.array(friction.sigma0) * s if kind == "lugre" else s
    np.testing.assert_allclose(KP * e + F, 0.0, atol=1e-8)
    if kind == "negligible-friction":
        assert np.all(np.abs(e) < 1e-8)  # (measured 1e-11)
        assert np.all(np.abs(run.e[0]) == Q_D)  # it did travel
    else:
        level = np.array(friction.fs if kind == "lugre" else friction.fc)
        assert np.all(np.abs(e) <= level / KP)
        assert np.all(np.abs(e) > 1e-4)  # and friction does hold it off target
