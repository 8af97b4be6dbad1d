"""The Python faces of the controllers (nlhinf.control): what they print, their state sizes,
their refusals and the tracking move's pieces, each against its definition."""

from __future__ import annotations

import numpy as np
import pytest

import nlhinf
from nlhinf.control.registry import get_kind, read_params
from nlhinf.control.tracking import Move, Tracking
from nlhinf.errors import ParameterError

QD = (0.1, 0.3)


@pytest.fixture(scope="module")
def design():
    return nlhinf.Problem.paper().synthesize(350.0)


def test_the_regulators_repr_names_exactly_the_options_away_from_their_defaults(design):
    assert repr(nlhinf.HinfRegulator(design)) == "HinfRegulator(gamma=350, q_d=[0.1, 0.3])"
    r = nlhinf.HinfRegulator(design, initial_estimate="measurement", friction_compensation=True)
    assert repr(r) == (
        "HinfRegulator(gamma=350, q_d=[0.1, 0.3], initial_estimate='measurement', friction_compensation)"
    )


@pytest.mark.parametrize("i, per_joint", [(0.0, 3), (10.0, 4)])
def test_the_weighted_kinds_state_size_without_building_is_the_built_controllers(i, per_joint):
    """(e, v, s) per joint, plus the integral state when W_i > 0 (formulation §10)."""
    kind = get_kind("hinf_weighted")
    plant = nlhinf.Plant(torque_limit=(40.0, 40.0))
    params = {"i": i}
    built = kind.make(plant, QD, params)
    assert kind.check(plant, QD, params) == len(built.state_labels) == per_joint * plant.dof


def test_the_weighted_kind_refuses_gamma_factor_at_most_one_by_its_name():
    with pytest.raises(ParameterError) as info:
        get_kind("hinf_weighted").check(nlhinf.Plant(torque_limit=(40.0, 40.0)), QD, {"gamma_factor": 1.0})
    assert info.value.name == "gamma_factor" and info.value.value == 1.0


def test_a_number_too_large_for_a_float_is_refused_by_its_key():
    with pytest.raises(ParameterError) as info:
        read_params(get_kind("pd_gravity"), {"kp": 10**400, "kd": 1.0}, 2)
    assert info.value.name == "kp" and "finite" in info.value.rule


def test_the_feed_forward_without_friction_is_the_rigid_body_torque_alone():
    """friction=False: M(r) r̈ + C(r, ṙ) ṙ + G(r), the same for any friction of the model."""
    move = Move((0.0, 0.0), QD, 1.5)
    t = np.linspace(0.0, 1.5, 7)
    a = move.feedforward(nlhinf.Plant(), t, friction=False)
    heavy = nlhinf.Plant(nlhinf.TwoLinkArm(), nlhinf.DahlFriction(fv=(9.0, 9.0), sigma1=(500.0, 500.0), fc=(7.0, 7.0)))
    np.testing.assert_array_equal(move.feedforward(heavy, t, friction=False), a)
    assert not np.array_equal(move.feedforward(heavy, t, friction=True), a)  # the test can tell


@pytest.mark.parametrize("name", ["velocity_fraction", "torque_fraction"])
@pytest.mark.parametrize("value", [0.0, 1.5])
def test_move_timed_refuses_a_fraction_by_its_name(name, value):
    with pytest.raises(ParameterError) as info:
        Move.timed(nlhinf.Plant(torque_limit=(40.0, 40.0)), (0.0, 0.0), QD, **{name: value})
    assert info.value.name == name and info.value.value == value


def test_at_period_keeps_the_tracking_options(design):
    move = Move((0.0, 0.0), QD, 1.5)
    reg = nlhinf.HinfRegulator(design, torque_limit=30.0)
    # a tracking limit of 3 N m binds from the first step (the regulator's own is 30)
    t = Tracking(reg, move, feedforward=False, friction_feedforward=True, torque_limit=3.0)
    u = t.at_period(2e-3)
    assert isinstance(u, Tracking)
    # the options are behaviour: the re-built loop equals the one built with them at that period
    same = Tracking(reg.at_period(2e-3), move, feedforward=False, friction_feedforward=True, torque_limit=3.0)
    plant = nlhinf.Plant(torque_limit=(40.0, 40.0))
    a = nlhinf.simulate(plant, u, horizon=0.3, dt=2e-3, q0=np.zeros(2))
    b = nlhinf.simulate(plant, same, horizon=0.3, dt=2e-3, q0=np.zeros(2))
    np.testing.assert_array_equal(a.tau, b.tau)
    assert np.max(np.abs(a.tau)) <= 3.0
    for other in (Tracking(reg.at_period(2e-3), move, torque_limit=3.0), Tracking(reg.at_period(2e-3), move)):
        c = nlhinf.simulate(plant, other, horizon=0.3, dt=2e-3, q0=np.zeros(2))
        assert not np.array_equal(a.tau, c.tau)  # the flags and the limit each change the run


def test_a_move_refuses_a_target_of_another_length_by_its_name():
    with pytest.raises(ParameterError) as info:
        Move((0.0, 0.0), (0.1,), 1.0)
    assert info.value.name == "q_d"


def test_a_move_no_speed_makes_feasible_is_refused_naming_q_d():
    """Gravity alone beyond the fraction of the limit along the move (4 N m at 0.5 of it)."""
    with pytest.raises(ParameterError) as info:
        Move.timed(nlhinf.Plant(torque_limit=(4.0, 4.0)), (0.0, 0.0), QD)
    assert info.value.name == "q_d" and "cannot hold the move" in info.value.rule


def test_the_hinf_kind_without_a_design_says_where_the_design_comes_from():
    with pytest.raises(ParameterError) as info:
        get_kind("hinf").make(nlhinf.Plant(), QD, {})
    assert info.value.name == "design"
    assert info.value.rule == 'type = "hinf" is built from the [design] table: give design=Design'


@pytest.mark.parametrize("period", [2e-3, 5e-4])
def test_from_matrices_builds_the_regulator_for_the_period_it_is_given(design, period):
    """From the design's own P, Z and γ with the same options, the regulator is the
    constructor's: same period, same torques step after step."""
    kw = dict(integrator="exponential", period=period)
    a = nlhinf.HinfRegulator(design, **kw)
    b = nlhinf.HinfRegulator.from_matrices(design.plant, design.q_d, design.P, design.Z, design.gamma, **kw)
    assert a.period == b.period == period
    y = np.array([0.02, 0.05])
    np.testing.assert_array_equal([a.step(y, period) for _ in range(5)], [b.step(y, period) for _ in range(5)])


def test_the_hinf_kinds_description_is_what_the_regulator_was_built_with(design):
    kind = get_kind("hinf")
    params = {
        "design": design,
        "initial_estimate": "measurement",
        "friction_compensation": True,
        "anti_windup": False,
        "torque_limit": 30.0,
    }
    c = kind.make(design.plant, QD, params)
    assert kind.describe(c) == {
        "gamma": 350.0,
        "initial_estimate": "measurement",
        "friction_compensation": True,
        "anti_windup": False,
        "torque_limit": [30.0, 30.0],
    }


def test_the_weighted_kinds_description_is_what_it_was_built_with():
    kind = get_kind("hinf_weighted")
    plant = nlhinf.Plant(torque_limit=(40.0, 40.0))
    c = kind.make(plant, QD, {"torque_limit": 35.0, "gamma_factor": 3.0})
    d = kind.describe(c)
    assert set(d) == {"gamma", "regulator_speed", "torque_limit", "anti_windup", "delta"}
    assert d["torque_limit"] == [35.0, 35.0] and d["anti_windup"] is True
    assert d["gamma"] == c.gamma == c.design.gamma  # the design's γ = gamma_factor·γ*
    assert d["regulator_speed"] == c.design.regulator_speed > 0
    assert d["delta"] == nlhinf.Weights().delta


def test_at_period_of_a_regulator_from_matrices_keeps_its_other_options(design):
    m = (design.plant, design.q_d, design.P, design.Z, design.gamma)
    kw = dict(integrator="exponential", torque_limit=30.0, friction_compensation=True)
    moved = nlhinf.HinfRegulator.from_matrices(*m, period=2e-3, **kw).at_period(1e-3)
    built = nlhinf.HinfRegulator.from_matrices(*m, period=1e-3, **kw)
    assert moved.period == 1e-3 and moved.torque_limit.tolist() == [30.0, 30.0] and moved.friction_compensation
    y = np.array([0.02, 0.05])
    np.testing.assert_array_equal([moved.step(y, 1e-3) for _ in range(5)], [built.step(y, 1e-3) for _ in range(5)])


def test_the_gain_properties_read_the_core_and_say_so():
    pd = nlhinf.PDGravity(nlhinf.Plant(), QD, kp=[200.0, 80.0], kd=[20.0, 8.0], tf=0.01)
    assert np.asarray(pd.kp).tolist() == [200.0, 80.0] and np.asarray(pd.kd).tolist() == [20.0, 8.0]
    assert type(pd).kp.__doc__ == "The controller's kp (per joint)."


def test_the_weighted_familys_parameters_carry_the_units_of_formulation_10():
    """z = (W_u u, W_e e, W_v q̇, W_i ∫e) is dimensionless with u in N m (scaled), e in rad, q̇ in
    rad/s; W_n scales w0 into y [rad]; W_f is a friction-state weight (no unit)."""
    from nlhinf.tuning.families import get_family

    units = {p.name: p.unit for p in get_family("hinf_weighted").parameters}
    assert units == {"u": "", "e": "1/rad", "v": "s/rad", "i": "1/(rad s)", "noise": "rad", "friction": ""}
    assert [k.name for k in get_kind("hinf_weighted").keys] == [
        "u",
        "e",
        "v",
        "i",
        "noise",
        "friction",
        "torque",
        "gamma_factor",
        "torque_limit",
    ]
