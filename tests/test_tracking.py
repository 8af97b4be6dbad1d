"""Point-to-point moves: the minimum-jerk reference, its timing from the limits, the tracking
wrapper (tracking.hpp) against a numpy construction of its law, and the [move] table."""

from __future__ import annotations

import numpy as np
import pytest

import nlhinf
from nlhinf.control.tracking import PEAK_SPEED, Move, Tracking, minimum_jerk, tracking
from nlhinf.errors import ParameterError
from nlhinf.study.move_table import MoveSpec, read_move
from nlhinf.study.scenario import ScenarioError, scenario_from_dict

Q0, QD, T = np.array([0.0, 0.0]), np.array([0.1, 0.3]), 0.8


def test_minimum_jerk_boundary_conditions_and_peak():
    r, dr, ddr = minimum_jerk(Q0, QD, T, np.array([0.0, T, 2 * T, T / 2]))
    np.testing.assert_array_equal(r[0], Q0)
    np.testing.assert_allclose(r[1], QD, rtol=0, atol=1e-15)  # s(1) = 10 − 15 + 6 = 1 in floating point
    np.testing.assert_array_equal(r[2], QD)
    np.testing.assert_array_equal(dr[[0, 1, 2]], 0.0)
    np.testing.assert_array_equal(ddr[[0, 2]], 0.0)
    np.testing.assert_allclose(ddr[1], 0.0, atol=1e-12)
    # the peak speed 15/8 |Δq|/T at the midpoint (the closed form the timing rule uses)
    np.testing.assert_allclose(dr[3], PEAK_SPEED * (QD - Q0) / T, rtol=1e-14)
    np.testing.assert_allclose(r[3], (Q0 + QD) / 2, rtol=1e-14)


def test_minimum_jerk_derivatives_match_finite_differences():
    t = np.linspace(0.01, T - 0.01, 50)
    h = 1e-6
    r_p, dr_p, _ = minimum_jerk(Q0, QD, T, t + h)
    r_m, dr_m, _ = minimum_jerk(Q0, QD, T, t - h)
    _, dr, ddr = minimum_jerk(Q0, QD, T, t)
    # central differences: error O(h² |r'''|) ~ 1e-12 plus rounding ~ 1e-16/h = 1e-10
    np.testing.assert_allclose((r_p - r_m) / (2 * h), dr, atol=1e-8)
    np.testing.assert_allclose((dr_p - dr_m) / (2 * h), ddr, atol=1e-7)


def _pd(plant, q_d=QD):
    return nlhinf.PDGravity(plant, q_d, kp=[200.0, 80.0], kd=[20.0, 8.0], tf=0.01)


def test_core_reference_is_the_minimum_jerk_profile():
    plant = nlhinf.Plant(torque_limit=40.0)
    c = Tracking(_pd(plant), Move(tuple(Q0), tuple(QD), T))
    for t in (0.0, 0.13, 0.4, 0.77, 1.5):
        got = c._core.reference(t)
        want = minimum_jerk(Q0, QD, T, [t])
        for g, w in zip(got, want):
            np.testing.assert_allclose(g, w[0], rtol=1e-13, atol=1e-15)


def test_tracking_torque_is_the_law_of_tracking_hpp():
    """τ = sat(τ_PD+G(y − r + q_d) + M(r) r̈ + C(r, ṙ) ṙ + G(r) − G(q_d) + fv ṙ + FC sign ṙ), built in numpy."""
    plant = nlhinf.Plant(torque_limit=40.0)
    arm, fr = plant.arm, plant.friction
    kp, kd, tf = np.array([200.0, 80.0]), np.array([20.0, 8.0]), np.array([0.01, 0.01])
    move = Move(tuple(Q0), tuple(QD), T)
    c = Tracking(_pd(plant), move, friction_feedforward=True)
    dt = 1e-3
    rng = np.random.default_rng(3)
    y_f = None
    for k in range(400):
        t = k * dt
        y = rng.uniform(-0.2, 0.4, 2)
        r, dr, ddr = (a[0] for a in minimum_jerk(Q0, QD, T, [t]))
        y_in = y - r + QD
        if y_f is None:
            y_f = y_in.copy()  # the inner filter starts at its first measurement
            c.reset(y)
        v_hat = (y_in - y_f) / tf
        tau_in = np.clip(arm.gravity(y_in) + kp * (QD - y_in) - kd * v_hat, -40.0, 40.0)
        ff = arm.mass(r) @ ddr + arm.coriolis(r, dr) @ dr + arm.gravity(r) - arm.gravity(QD)
        ff += np.asarray(fr.fv) * dr + np.asarray(fr.fc) * np.sign(dr)
        want = np.clip(tau_in + ff, -40.0, 40.0)
        got = c.step(y, dt)
        # the same operations in a different order: rounding of sums of a few terms of ~40 N m
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-11)
        y_f = y_in + (y_f - y_in) * np.exp(-dt / tf)
    assert c.state[-1] == pytest.approx(400 * dt, rel=1e-12)  # the move's clock


def test_without_feedforward_the_inner_sees_the_shifted_measurement():
    plant = nlhinf.Plant(torque_limit=40.0)
    move = Move(tuple(Q0), tuple(QD), T)
    c = Tracking(_pd(plant), move, feedforward=False)
    inner = _pd(plant)
    for k in range(50):
        y = np.array([0.01 * k, -0.02 * k])
        r = minimum_jerk(Q0, QD, T, [k * 1e-3])[0][0]
        np.testing.assert_array_equal(c.step(y, 1e-3), inner.step(y - r + QD, 1e-3))


def test_state_carries_the_clock_and_set_state_checks_it():
    plant = nlhinf.Plant(torque_limit=40.0)
    c = Tracking(_pd(plant), Move(tuple(Q0), tuple(QD), T))
    assert c.state_labels[-1] == "t_ref"
    c.set_state([0.0, 0.0, 0.5])
    np.testing.assert_array_equal(c.state, [0.0, 0.0, 0.5])
    with pytest.raises(ParameterError, match="clock"):
        c.set_state([0.0, 0.0, -0.1])
    np.testing.assert_array_equal(c.state, [0.0, 0.0, 0.5])  # refused: unchanged


def test_tracking_refuses_a_move_to_another_target_and_bad_arguments():
    plant = nlhinf.Plant(torque_limit=40.0)
    with pytest.raises(ParameterError, match="move.q_d"):
        Tracking(_pd(plant), Move((0.0, 0.0), (0.2, 0.3), T))
    with pytest.raises(TypeError, match="move"):
        Tracking(_pd(plant), (Q0, QD, T))
    with pytest.raises(TypeError, match="feedforward"):
        Tracking(_pd(plant), Move(tuple(Q0), tuple(QD), T), feedforward=1)
    with pytest.raises(ParameterError, match="duration"):
        Move((0.0, 0.0), (0.1, 0.3), 0.0)
    with pytest.raises(ParameterError, match="duration"):
        Move((0.0, 0.0), (0.1, 0.3), float("inf"))


def test_feedforward_shrinks_the_tracking_error_and_the_move_ends_at_rest():
    """On the 2-DOF arm, PD + gravity tracking a fast move: the model's inverse dynamics as
    feed-forward must cut the peak tracking error |q − r| (a property that fails if it is wrong)."""
    plant = nlhinf.Plant(torque_limit=40.0)
    move = Move(tuple(Q0), tuple(QD), 0.4)
    errors = {}
    for ff in (False, True):
        run = nlhinf.simulate(plant, Tracking(_pd(plant), move, feedforward=ff, friction_feedforward=ff), horizon=3.0)
        r = minimum_jerk(Q0, QD, 0.4, run.t)[0]
        errors[ff] = np.max(np.abs(run.q - r))
    assert errors[True] < 0.5 * errors[False]


def test_timed_move_respects_the_limits_and_is_shortest_by_five_percent():
    ex = nlhinf.robot_example("ur5")
    q0 = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    q_d = q0 + 0.5
    move = Move.timed(ex.model, q0, q_d)
    t = np.linspace(0.0, move.duration, 2001)
    _, dr, _ = move.at(t)
    v_lim = ex.model.arm.velocity_limit
    assert np.all(np.abs(dr) <= 0.5 * v_lim * (1 + 1e-12))
    tau = np.abs(move.feedforward(ex.model, t))
    # checked on 201 samples; between samples the smooth τ_ff can exceed it by a sliver
    assert np.all(tau <= 0.5 * ex.model.limits * 1.01)
    shorter = Move(tuple(q0), tuple(q_d), move.duration / 1.05)
    _, dr_s, _ = shorter.at(t / 1.05)
    tau_s = np.abs(shorter.feedforward(ex.model, t / 1.05))
    assert np.any(np.abs(dr_s) > 0.5 * v_lim) or np.any(tau_s > 0.5 * ex.model.limits)


def test_tracking_picks_the_friction_feedforward_by_family():
    plant = nlhinf.Plant(torque_limit=40.0)
    move = Move(tuple(Q0), tuple(QD), T)
    assert not np.any(tracking(_pd(plant), move)._core.fc)
    fo = nlhinf.FrictionObserverPD(plant, QD, kp=[200.0, 80.0], kd=[20.0, 8.0])
    np.testing.assert_array_equal(tracking(fo, move)._core.fc, plant.friction.fc)


@pytest.mark.parametrize(
    "table, match",
    [
        ({"speed": 1.0}, r"\[move\] 'speed': unknown key"),
        ({"duration": -1.0}, r"\[move\] duration: must be a finite time > 0"),
        ({"duration": "fast"}, r"\[move\] duration: expected a time"),
        ({"duration": True}, r"\[move\] duration: expected a time"),
        ({"velocity_fraction": 1.5}, r"\[move\] velocity_fraction: must be a number in \(0, 1\]"),
        ({"duration": 1.0, "torque_fraction": 0.3}, r"\[move\] torque_fraction: only with duration = \"auto\""),
    ],
)
def test_move_table_errors_name_the_key(table, match):
    with pytest.raises(ScenarioError, match=match):
        read_move(table, ScenarioError)


def test_move_table_reads_back():
    spec = read_move({"velocity_fraction": 0.4}, ScenarioError)
    assert spec == MoveSpec(None, 0.4, 0.5)
    import tomllib

    assert read_move(tomllib.loads("\n".join(spec.to_toml_lines()))["move"], ScenarioError) == spec


def test_scenario_with_a_move_tracks_it():
    s = scenario_from_dict(
        {
            "robot": {"torque_limit": 40.0},
            "controller": {"type": "pd_gravity", "kp": [200.0, 80.0], "kd": [20.0, 8.0]},
            "move": {"duration": 0.8},
            "simulation": {"horizon": 2.0},
        }
    )
    c = s.make_controller()
    assert isinstance(c, Tracking) and c.move == Move((0.0, 0.0), s.q_d, 0.8)
    with pytest.raises(ScenarioError, match=r"\[true_friction\]: only for a URDF arm"):
        scenario_from_dict({"true_friction": {"model": "dahl"}})
