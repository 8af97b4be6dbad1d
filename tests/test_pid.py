"""nlhinf.PID: parity with the numpy oracle (tests/oracle/baselines.py) to 1e-12, hand-worked
first steps (no derivative kick), anti-windup under saturation, the simulator and the batch, and
named errors for every bad argument."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import nlhinf  # noqa: E402
from oracle import baselines as ob  # noqa: E402  (plain numpy, independent of nlhinf)
from oracle import reference as ref  # noqa: E402

Q_D = np.array([0.1, 0.3])
RTOL = 1e-12  # parity: |a − b| ≤ RTOL · max(1, max|b|)


def close(a, b, rtol=RTOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = max(1.0, float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rtol * scale


GAINS = dict(kp=(900.0, 60.0), ki=(3000.0, 200.0), kd=(90.0, 6.0), tf=(0.01, 0.004))


def plant(limit=40.0):
    return nlhinf.Plant(torque_limit=limit)


@pytest.mark.parametrize("anti_windup", ["back_calculation", "conditional", "none"])
@pytest.mark.parametrize("gravity", ["measured", "target", "none"])
def test_step_sequence_matches_the_oracle(anti_windup, gravity):
    # a measured sequence that drives both joints in and out of the 40 N m limit
    model = plant()
    pid = nlhinf.PID(model, Q_D, **GAINS, anti_windup=anti_windup, tt=(0.05, 0.2), gravity=gravity)
    oracle = ob.PIDOracle(
        model.arm, Q_D, **GAINS, limit=40.0, anti_windup=anti_windup, tt=(0.05, 0.2), gravity_mode=gravity
    )
    rng = np.random.default_rng(3)
    t = np.arange(400) * 2e-3
    ys = np.stack(
        [
            0.15 * np.sin(3 * t) + 0.01 * rng.standard_normal(t.size),
            0.4 * np.cos(5 * t) + 0.01 * rng.standard_normal(t.size),
        ],
        axis=1,
    )
    oracle.reset(ys[0])
    saturated = 0
    for y in ys:
        tau = pid.step(y, 2e-3)
        want = oracle.step(y, 2e-3)
        assert close(tau, want), (tau, want)
        assert close(pid.state, oracle.state)
        saturated += int(np.any(np.abs(want) == 40.0))
    assert 20 < saturated < len(ys)  # the sequence exercised both regimes


def test_first_step_has_no_derivative_kick_and_is_worked_by_hand():
    # y(0) far from q_d: τ(0) = G(y0) + Kp (q_d − y0) + 0 − Kd·0, whatever Kd (v̂(0) = 0).
    arm = nlhinf.TwoLinkArm()
    y0 = np.array([0.05, 0.2])
    G = np.array([74.48 * np.sin(0.05) + 6.174 * np.sin(0.25), 6.174 * np.sin(0.25)])  # formulation §1
    for kd in (0.0, 1e4):
        pid = nlhinf.PID(plant(np.inf), Q_D, kp=(100.0, 10.0), ki=(50.0, 5.0), kd=kd)
        tau = pid.step(y0, 1e-3)
        np.testing.assert_allclose(tau, G + np.array([100.0, 10.0]) * (Q_D - y0), rtol=1e-14, atol=1e-14)
    # integral after one period: I = h Ki e (no saturation); y_f unchanged (y held at y_f)
    np.testing.assert_allclose(pid.integral, 1e-3 * np.array([50.0, 5.0]) * (Q_D - y0), rtol=1e-14)
    np.testing.assert_array_equal(pid.state[:2], y0)
    np.testing.assert_allclose(pid.equilibrium_torque, np.asarray(arm.gravity(Q_D)), rtol=1e-15)


def test_back_calculation_first_step_worked_by_hand():
    # joint 1 saturated: τ_u = G1(0) + 900·0.1 = 90 > 40, I1 = h Ki e + (1 − e^{−h/tt})(40 − 90)
    pid = nlhinf.PID(plant(), Q_D, kp=(900.0, 60.0), ki=(3000.0, 200.0), kd=(90.0, 6.0), tt=0.1)
    tau = pid.step((0.0, 0.0), 1e-3)
    assert tau[0] == 40.0
    G2 = 0.0  # G(0) = 0
    assert tau[1] == pytest.approx(G2 + 60.0 * 0.3, rel=1e-15)
    assert pid.integral[0] == pytest.approx(1e-3 * 3000.0 * 0.1 + (1 - np.exp(-1e-3 / 0.1)) * (40.0 - 90.0), rel=1e-13)
    assert pid.integral[1] == pytest.approx(1e-3 * 200.0 * 0.3, rel=1e-13)


@pytest.mark.parametrize("control_every", [1, 3])
@pytest.mark.parametrize("case", ["step", "disturbed"])
def test_closed_loop_matches_the_oracle(control_every, case):
    model = plant()
    true = model.varied("+5%") if case == "disturbed" else model
    w = np.full(6, 0.1) if case == "disturbed" else None
    pid = nlhinf.PID(model, Q_D, **GAINS, anti_windup="back_calculation", tt=0.05)
    dt, steps = 1e-3, 900
    run = nlhinf.simulate(true, pid, horizon=steps * dt, dt=dt, control_every=control_every, disturbance=w)
    oracle = ob.PIDOracle(model.arm, Q_D, **GAINS, limit=40.0, anti_windup="back_calculation", tt=0.05)
    want = ob.closed_loop(
        true,
        oracle,
        Q_D,
        np.concatenate([-Q_D, [0, 0, 0, 0]]),
        dt,
        steps,
        tau_eq=ref.gravity(model.arm, Q_D),
        torque_limit=40.0,
        control_every=control_every,
        disturbance=w,
    )
    for name, got in (("x", run.x), ("c", run.controller_state), ("u", run.u), ("tau", run.tau)):
        assert close(got, want[name]), name
    if case == "step":
        assert np.max(np.abs(run.tau)) == 40.0  # the limit was reached


def test_integrator_stays_bounded_while_the_torque_sits_at_its_limit():
    # Joint 1 cannot hold q_d1 = 0.5 with 5 N m (G1 needs ≈ 40): τ1 sits at +5 all run.
    limit = (5.0, 40.0)
    true = nlhinf.Plant(torque_limit=limit)
    q_d = np.array([0.5, 0.3])
    kw = dict(kp=(200.0, 60.0), ki=(400.0, 200.0), kd=(20.0, 6.0), tf=0.01, torque_limit=limit)
    runs = {}
    for aw in ("back_calculation", "conditional", "none"):
        pid = nlhinf.PID(true, q_d, **kw, anti_windup=aw, tt=0.1)
        runs[aw] = nlhinf.simulate(true, pid, horizon=10.0, q0=(0.0, 0.0))
    h, ki, kp, kd, tt = 1e-3, 400.0, 200.0, 20.0, 0.1
    for aw, r in runs.items():
        assert np.all(r.tau[200:, 0] == 5.0), aw  # saturated throughout (after the first 0.2 s)
    e = q_d[0] - runs["back_calculation"].q[:, 0]
    assert np.all(e > 0.3)  # far from the target all along
    # back-calculation: the fixed point of I ← I + h Ki e + β(τ − τ_u), β = 1 − e^{−h/Tt}, is
    # τ_u − τ = h Ki e / β, so |I| ≤ L + |g| + Kp|e| + Kd|v̂| + h Ki |e| / β with g = G1(y) ≤ 74.48 + 6.174
    beta = 1 - np.exp(-h / tt)
    bound = 5.0 + 74.48 + 6.174 + kp * np.max(e) + kd * 1.0 + h * ki * np.max(e) / beta
    I_bc = runs["back_calculation"].controller_state[:, 2]
    assert np.max(np.abs(I_bc)) < bound
    half = len(I_bc) // 2  # no growth trend (the joint swings under the constant 5 N m, so I follows e)
    assert np.max(np.abs(I_bc[half:])) <= 1.05 * np.max(np.abs(I_bc[200:half]))
    # conditional integration: frozen while pushing into the limit
    I_ci = runs["conditional"].controller_state[:, 2]
    assert np.ptp(I_ci[200:]) == 0.0
    # none: winds up as Ki ∫ e dt (≥ 400 · 0.3 · 9.8 s ≈ 1176 N m), far beyond the bound
    I_none = runs["none"].controller_state[:, 2]
    assert I_none[-1] > ki * 0.3 * 9.8 > 3 * np.max(np.abs(I_bc))


def test_batch_equals_single_runs_and_leaves_the_controller_alone():
    model = plant()
    pid = nlhinf.PID(model, Q_D, **GAINS)
    before = pid.state.copy()
    plants = [model, model.varied("-5%")]
    batch = nlhinf.simulate_batch(plants, pid, horizon=1.0, disturbances=[None, np.full(6, 0.1)], threads=2)
    for i, (p, w) in enumerate(zip(plants, [None, np.full(6, 0.1)])):
        single = nlhinf.simulate(p, pid, horizon=1.0, disturbance=w)
        np.testing.assert_array_equal(batch[i].x, single.x)
        np.testing.assert_array_equal(batch[i].controller_state, single.controller_state)
    np.testing.assert_array_equal(pid.state, before)
    assert batch.controller_labels == ("y_f1", "y_f2", "I1", "I2")


def test_real_time_step_refuses_a_non_finite_measurement_and_keeps_its_state():
    pid = nlhinf.PID(plant(), Q_D, **GAINS)
    pid.step((0.0, 0.0), 1e-3)
    state = pid.state.copy()
    with pytest.raises(nlhinf.ControllerFault):
        pid.step((2e6, 0.0), 1e-3)  # beyond state_bound = 1e6
    with pytest.raises(nlhinf.ControllerFault, match="y1"):  # a measurement that is not finite
        pid.step((np.nan, 0.0), 1e-3)
    np.testing.assert_array_equal(pid.state, state)
    twin = pid.copy()
    twin.step((0.01, 0.0), 1e-3)
    np.testing.assert_array_equal(pid.state, state)  # the copy is independent
    pid.reset()
    assert not np.any(pid.integral)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(kp=-1.0), "kp"),
        (dict(ki=(1.0, -1.0)), "ki"),
        (dict(kd=np.nan), "kd"),
        (dict(tf=0.0), "tf"),
        (dict(tt=0.0), "tt"),
        (dict(tt=-np.inf), "tt"),
        (dict(torque_limit=0.0), "torque_limit"),
        (dict(torque_limit=np.nan), "torque_limit"),
        (dict(anti_windup="clamp"), "anti_windup"),
        (dict(gravity="G(y)"), "gravity"),
        (dict(q_d=(0.1, np.inf)), "q_d"),
        (dict(kp=(1.0, 2.0, 3.0)), "kp"),
    ],
)
def test_bad_values_raise_a_named_parameter_error(kwargs, name):
    args = dict(q_d=Q_D, kp=1.0, ki=1.0, kd=1.0)
    args.update(kwargs)
    q_d = args.pop("q_d")
    with pytest.raises(nlhinf.ParameterError) as info:
        nlhinf.PID(plant(), q_d, **args)
    assert info.value.name == name


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(kp=True), "kp"),
        (dict(ki="1"), "ki"),
        (dict(kd=1j), "kd"),
        (dict(anti_windup=1), "anti_windup"),
        (dict(gravity=None), "gravity"),
    ],
)
def test_bad_types_raise_a_type_error_naming_the_argument(kwargs, name):
    args = dict(kp=1.0, ki=1.0, kd=1.0)
    args.update(kwargs)
    with pytest.raises(TypeError, match=name):
        nlhinf.PID(plant(), Q_D, **args)
    with pytest.raises(TypeError, match="model"):
        nlhinf.PID("plant", Q_D, kp=1.0, ki=1.0, kd=1.0)


def test_infinite_tracking_time_is_a_plain_integrator():
    a = nlhinf.PID(plant(), Q_D, **GAINS, anti_windup="back_calculation", tt=np.inf)
    b = nlhinf.PID(plant(), Q_D, **GAINS, anti_windup="none")
    for y in ((0.0, 0.0), (0.02, 0.05), (0.05, 0.1)):
        np.testing.assert_array_equal(a.step(y, 1e-3), b.step(y, 1e-3))
    np.testing.assert_array_equal(a.state, b.state)
