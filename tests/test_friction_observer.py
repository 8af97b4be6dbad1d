"""nlhinf.FrictionObserverPD: parity with the numpy oracle (tests/oracle/baselines.py) to 1e-12
for Dahl and (stiff and soft) LuGre observers, the exact observer update against a fine
integration, F̂ converging to the true friction while the joint moves, the integral action of
the correction gain, and named errors."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))

import nlhinf  # noqa: E402
from oracle import baselines as ob  # noqa: E402  (plain numpy, independent of nlhinf)
from oracle import reference as ref  # noqa: E402

Q_D = np.array([0.1, 0.3])
RTOL = 1e-12


def close(a, b, rtol=RTOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = max(1.0, float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rtol * scale


STIFF_LUGRE = nlhinf.LuGreFriction()  # σ0 = 1e5: the observer is stiff while sliding
SOFT_LUGRE = nlhinf.LuGreFriction(
    sigma0=(20.0, 10.0), sigma1=(3.0, 2.0), sigma2=(1.0, 1.2), fc=(5.0, 1.0), fs=(6.0, 1.5), vs=(0.1, 0.1)
)
FRICTIONS = {"dahl": nlhinf.DahlFriction(), "lugre_stiff": STIFF_LUGRE, "lugre_soft": SOFT_LUGRE}
GAINS = dict(kp=(400.0, 40.0), kd=(40.0, 4.0), tf=(0.005, 0.01))


@pytest.mark.parametrize("friction", FRICTIONS)
@pytest.mark.parametrize("ko", [0.0, 3.0])
def test_step_sequence_matches_the_oracle(friction, ko):
    fr = FRICTIONS[friction]
    model = nlhinf.Plant(friction=fr, torque_limit=40.0)
    fo = nlhinf.FrictionObserverPD(model, Q_D, **GAINS, ko=ko)
    oracle = ob.FrictionObserverOracle(model.arm, fr, Q_D, **GAINS, ko=ko, limit=40.0)
    t = np.arange(600) * 1e-3
    ys = np.stack([0.1 + 0.2 * np.sin(2 * t), 0.3 * np.cos(7 * t)], axis=1)  # velocity reversals included
    oracle.reset(ys[0])
    for k, y in enumerate(ys):
        state = fo.state.copy()
        tau = fo.step(y, 1e-3)
        assert close(tau, oracle.step(y, 1e-3)), k
        assert close(fo.state, oracle.state), k
        v_hat, F_hat = fo.estimate(state, y, 1e-3)  # what the step just used
        want_v, want_F, _ = oracle.estimate(y, 1e-3, state=state)
        assert close(v_hat, want_v) and close(F_hat, want_F)
    assert np.all(np.isfinite(fo.state))


def test_closed_loop_matches_the_oracle_on_the_dahl_plant():
    model = nlhinf.Plant(torque_limit=40.0)
    true = model.varied("-5%")
    w = np.full(6, 0.1)
    fo = nlhinf.FrictionObserverPD(model, Q_D, **GAINS, ko=(5.0, 2.0))
    dt, steps = 1e-3, 800
    run = nlhinf.simulate(true, fo, horizon=steps * dt, dt=dt, control_every=2, disturbance=w)
    oracle = ob.FrictionObserverOracle(model.arm, model.friction, Q_D, **GAINS, ko=(5.0, 2.0), limit=40.0)
    want = ob.closed_loop(
        true,
        oracle,
        Q_D,
        np.concatenate([-Q_D, [0, 0, 0, 0]]),
        dt,
        steps,
        tau_eq=ref.gravity(model.arm, Q_D),
        torque_limit=40.0,
        control_every=2,
        disturbance=w,
    )
    for name, got in (("x", run.x), ("c", run.controller_state), ("u", run.u), ("tau", run.tau)):
        assert close(got, want[name]), name


@pytest.mark.parametrize("friction", ["dahl", "lugre_stiff"])
def test_the_observer_update_is_the_exact_solution_with_the_velocity_held(friction):
    # One period with y far from y_f (v̂ ≠ 0) from ŝ0, against solve_ivp of ŝ' = rate(v̂, ŝ) + b.
    fr = FRICTIONS[friction]
    model = nlhinf.Plant(friction=fr)
    tf, h, ko = 0.01, 2e-3, 4.0
    fo = nlhinf.FrictionObserverPD(model, Q_D, kp=0.0, kd=0.0, tf=tf, ko=ko)
    s0 = np.array([0.5, -0.3]) if friction == "dahl" else np.array([2e-5, -1e-5])
    y_f, y = np.array([0.0, 0.3]), np.array([0.001, 0.2995])
    fo.set_state(np.concatenate([y_f, s0]))
    fo.step(y, h)
    v_hat = (y - y_f) * (1 - np.exp(-h / tf)) / h
    b = -ko * (y - Q_D)

    def rate(_, s):
        return np.asarray(fr.evaluate(v_hat, s, b)[0])

    exact = solve_ivp(rate, (0.0, h), s0, method="Radau", rtol=1e-12, atol=1e-18).y[:, -1]
    np.testing.assert_allclose(fo.state[2:], exact, rtol=1e-8, atol=1e-16)


def _friction_run(fr, s0, horizon):
    """A run in which the joints keep moving: PD + observer (ko = 0) with sinusoidal torque disturbances."""
    model = nlhinf.Plant(friction=fr, torque_limit=80.0)
    fo = nlhinf.FrictionObserverPD(model, Q_D, kp=(50.0, 5.0), kd=(10.0, 1.0), tf=0.002, ko=0.0, torque_limit=80.0)
    dt = 1e-3
    t = np.arange(int(round(horizon / dt))) * dt
    w = np.zeros((t.size, 6))
    w[:, 2] = 30 * np.sin(2 * np.pi * 0.5 * t)
    w[:, 3] = 3 * np.sin(2 * np.pi * 0.7 * t)
    run = nlhinf.simulate(model, fo, horizon=horizon, dt=dt, q0=Q_D, s0=s0, disturbance=w)
    idx = np.arange(0, t.size, 5)
    F_true = np.array([fr.evaluate(run.v[k], run.s[k], np.zeros(2))[1] for k in idx])
    F_hat = np.array([fo.estimate(run.controller_state[k], run.q[k], dt)[1] for k in idx])
    return run, idx, F_true, F_hat


def test_dahl_estimate_converges_while_the_joints_move():
    # The Dahl observer error decays at the rate σ1|v|/FC (formulation §1 with v̂ ≈ v): from
    # F̂d(0) = 0 against Fd(0) = (1.5, 0.4) it must fall below 20 % of the initial error over the
    # last 5 s of a 20 s run that keeps the joints sliding (|v| up to 2 and 6 rad/s).
    s0 = np.array([1.5, 0.4])
    run, idx, F_true, F_hat = _friction_run(nlhinf.DahlFriction(), s0, 20.0)
    assert np.mean(np.abs(run.v[:, 0]) > 0.2) > 0.8  # moving most of the time
    late = run.t[idx] >= 15.0
    err = np.abs(F_hat - F_true)
    assert np.all(err[late].max(axis=0) < 0.2 * s0)
    assert np.all(err[run.t[idx] < 0.2][0] == pytest.approx(s0, rel=1e-9))  # it did start wrong


def test_lugre_estimate_tracks_the_true_friction_while_sliding():
    # Stiff LuGre (σ0 = 1e5): the bristle state is at its sliding value g(v)/σ0 within
    # milliseconds, so while sliding (|v| > 0.5 rad/s) F̂ must agree with F to 10 % of FC, from an
    # initial error σ0 z(0) = 0.8 FC.
    fr = STIFF_LUGRE
    fc = np.array(fr.fc)
    s0 = 0.8 * fc / np.array(fr.sigma0)
    run, idx, F_true, F_hat = _friction_run(fr, s0, 10.0)
    sliding = (np.abs(run.v[idx]) > 0.5) & (run.t[idx] >= 1.0)[:, None]
    for j in range(2):
        assert sliding[:, j].mean() > 0.5
        rms = np.sqrt(np.mean((F_hat[sliding[:, j], j] - F_true[sliding[:, j], j]) ** 2))
        assert rms < 0.1 * fc[j], (j, rms)


def test_the_correction_gain_gives_integral_action():
    # Dahl plant held at q_d against a constant torque disturbance w1 = (3, 0.5) N m. Without
    # correction (ko = 0) the PD part settles at the offset e = w1/Kp (the joint barely moves, so
    # Fd and F̂d stay equal); with ko = Kp (an integral time constant of 1 s) the error vanishes.
    model = nlhinf.Plant(torque_limit=40.0)
    w1, kp = np.array([3.0, 0.5]), np.array([400.0, 40.0])
    w = np.concatenate([[0, 0], w1, [0, 0]])
    finals = {}
    for ko in (0.0, 1.0):
        fo = nlhinf.FrictionObserverPD(model, Q_D, kp=kp, kd=(40.0, 4.0), tf=0.005, ko=ko * kp)
        finals[ko] = nlhinf.simulate(model, fo, horizon=15.0, q0=Q_D, disturbance=w).e[-1]
    np.testing.assert_allclose(finals[0.0], w1 / kp, rtol=0.02)
    assert np.all(np.abs(finals[1.0]) < 1e-6)


def test_labels_state_and_errors():
    dahl = nlhinf.FrictionObserverPD(nlhinf.Plant(), Q_D, kp=1.0, kd=1.0)
    lugre = nlhinf.FrictionObserverPD(nlhinf.Plant(friction=STIFF_LUGRE), Q_D, kp=1.0, kd=1.0)
    assert dahl.state_labels == ["y_f1", "y_f2", "F_hat1", "F_hat2"]
    assert lugre.state_labels == ["y_f1", "y_f2", "z_hat1", "z_hat2"]
    for name, kwargs in (
        ("kp", dict(kp=-1.0)),
        ("kd", dict(kd=np.inf)),
        ("tf", dict(tf=-0.01)),
        ("ko", dict(ko=(1.0, -1.0))),
        ("torque_limit", dict(torque_limit=-5.0)),
        ("q_d", dict(q_d=(np.nan, 0.0))),
    ):
        args = dict(q_d=Q_D, kp=1.0, kd=1.0)
        args.update(kwargs)
        with pytest.raises(nlhinf.ParameterError) as info:
            nlhinf.FrictionObserverPD(nlhinf.Plant(), args.pop("q_d"), **args)
        assert info.value.name == name
    with pytest.raises(TypeError, match="ko"):
        nlhinf.FrictionObserverPD(nlhinf.Plant(), Q_D, kp=1.0, kd=1.0, ko="3")
    with pytest.raises(TypeError, match="model"):
        nlhinf.FrictionObserverPD(None, Q_D, kp=1.0, kd=1.0)
    with pytest.raises(nlhinf.ParameterError, match="dt"):
        dahl.estimate(dt=0.0)
    with pytest.raises(nlhinf.ParameterError, match="state"):
        dahl.set_state([0.0, 0.0, np.nan, 0.0])
