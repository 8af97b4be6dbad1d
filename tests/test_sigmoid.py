"""The stateless sigmoid friction (friction/sigmoid.hpp, Gaz et al. RA-L 2019) as a plant's friction:
parity with an independent numpy/scipy evaluation, its slope at rest against finite differences, a
closed loop against scipy's solve_ivp of the same ODE, scenario files, the batch, URDF arms, bad
values, and the designs that need a friction state refusing it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import expit

import nlhinf
from nlhinf import _core
from nlhinf.study.scenario import load_scenario, scenario_from_dict, scenario_to_toml

PHI1, PHI2, PHI3, FV = (0.54615, 0.87224), (5.1181, 9.0657), (0.039533, 0.025882), (0.3, 0.1)


def oracle_torque(v, phi1=PHI1, phi2=PHI2, phi3=PHI3, fv=FV):
    """τ_f from scipy's logistic (expit), written from the paper's formula."""
    p1, p2, p3, f = (np.asarray(a, dtype=float) for a in (phi1, phi2, phi3, fv))
    return p1 * expit(p2 * (v + p3)) - p1 * expit(p2 * p3) + f * v


def sigmoid_plant(**kw) -> nlhinf.Plant:
    return nlhinf.Plant(friction=nlhinf.SigmoidFriction(phi1=PHI1, phi2=PHI2, phi3=PHI3, fv=FV), **kw)


def test_torque_matches_an_independent_evaluation_and_never_overflows():
    f = nlhinf.SigmoidFriction(phi1=PHI1, phi2=PHI2, phi3=PHI3, fv=FV)
    rng = np.random.default_rng(3)
    speeds = np.concatenate([rng.normal(0.0, 0.3, 200), [0.0, -PHI3[0], 1e3, -1e3, 1e150, -1e150, 1e300, -1e300]])
    for v1 in speeds:
        v = np.array([v1, -0.5 * v1])
        s_dot, F = f.evaluate(v, np.zeros(2), np.array([7.0, -7.0]))
        assert np.all(np.isfinite(F)), v
        np.testing.assert_array_equal(s_dot, 0.0)  # no state; w2 drives nothing
        # both sides round σ to a few ulps of its value ≤ 1, then scale by φ1 and add fv·v
        scale = np.asarray(PHI1) + np.asarray(FV) * np.abs(v)
        np.testing.assert_allclose(F, oracle_torque(v), rtol=0, atol=1e-14 * float(np.max(scale)))
    # the asymmetric Coulomb levels (q̇ → ±∞ without the viscous part)
    g = nlhinf.SigmoidFriction(phi1=PHI1, phi2=PHI2, phi3=PHI3)
    assert g.fv == (0.0, 0.0)
    _, F_up = g.evaluate(np.full(2, 1e6), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(F_up, np.asarray(PHI1) * (1 - expit(np.asarray(PHI2) * np.asarray(PHI3))), rtol=1e-15)


def test_slope_at_rest_matches_finite_differences():
    f = nlhinf.SigmoidFriction(phi1=PHI1, phi2=PHI2, phi3=PHI3, fv=FV)
    blocks = f.linear_blocks(0.05)
    h = 1e-5  # central difference: truncation ~ h²·|F'''| ≈ 1e-10·φ1φ2³, rounding ~ 1e-16·φ1/h ≈ 1e-11
    F_plus = f.evaluate(np.full(2, h), np.zeros(2), np.zeros(2))[1]
    F_minus = f.evaluate(np.full(2, -h), np.zeros(2), np.zeros(2))[1]
    np.testing.assert_allclose(blocks["torque_v"], (F_plus - F_minus) / (2 * h), rtol=1e-7)
    for key in ("rate_v", "rate_s", "torque_s", "torque_w2", "rate_w2"):
        np.testing.assert_array_equal(blocks[key], 0.0)  # no state, nothing else enters


@pytest.mark.parametrize(
    "key, value, rule",
    [
        ("phi1", (-0.1, 0.8), ">= 0"),
        ("phi2", (0.0, 9.0), "> 0"),
        ("phi2", (-1.0, 9.0), "> 0"),
        ("phi3", (np.nan, 0.0), "finite"),
        ("phi1", (np.nan, 0.8), "finite"),
        ("fv", (0.1, np.inf), "finite"),
        ("fv", (0.1, -1.0), ">= 0"),
    ],
)
def test_bad_values_name_their_key(key, value, rule):
    values = dict(phi1=PHI1, phi2=PHI2, phi3=PHI3, fv=FV) | {key: value}
    with pytest.raises(nlhinf.ParameterError, match=rule) as err:
        nlhinf.SigmoidFriction(**values)
    assert err.value.name == key


def test_lengths_must_agree():
    with pytest.raises(nlhinf.ParameterError, match="same number") as err:
        nlhinf.SigmoidFriction(phi1=(0.5, 0.8, 0.1), phi2=PHI2, phi3=PHI3, fv=FV)
    assert err.value.name == "phi1"


def test_closed_loop_matches_solve_ivp_of_the_same_ode():
    """PD + gravity at 1 ms on the sigmoid plant; the recorded torques, held over each sample,
    drive scipy's DOP853 on ẋ = (v, M⁻¹(τ − C v − G − τ_f(v))) with τ_f from the oracle."""
    plant = sigmoid_plant()
    q_d = np.array(nlhinf.PAPER_Q_DESIRED)
    ctrl = nlhinf.PDGravity(plant, q_d, kp=(40.0, 20.0), kd=(8.0, 4.0))
    r = nlhinf.simulate(plant, ctrl, horizon=1.0, dt=1e-3, q0=(-0.3, 0.6), v0=(0.5, -0.2))
    arm = plant.arm

    def rhs(_t, z, tau):
        q, v = z[:2], z[2:]
        return np.concatenate([v, np.linalg.solve(arm.mass(q), tau - arm.bias(q, v) - oracle_torque(v))])

    z = np.concatenate([r.q[0], r.v[0]])
    worst = 0.0
    for k in range(len(r.t) - 1):
        z = solve_ivp(rhs, (r.t[k], r.t[k + 1]), z, args=(r.tau[k],), method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]
        worst = max(worst, float(np.max(np.abs(z - np.concatenate([r.q[k + 1], r.v[k + 1]])))))
    # RK4 at 1 ms on a smooth field (τ_f'' ~ φ1φ2² ≈ 70 N m s²/rad²): local error ~ 1e-13, summed
    # over 1000 steps ≲ 1e-10 (measured 4.2e-11); DOP853 at rtol 1e-11 adds less
    assert worst < 1e-9, worst
    np.testing.assert_array_equal(r.s, 0.0)  # the friction-state slots stay 0
    assert r.labels()["s"] == ["unused1", "unused2"]
    assert abs(r.e[-1]).max() < 0.5 * abs(r.e[0]).max()  # and the loop did move towards q_d


def test_batch_runs_sigmoid_plants():
    plants = [sigmoid_plant(), sigmoid_plant().scaled(1.05)]
    ctrl = nlhinf.PDGravity(plants[0], nlhinf.PAPER_Q_DESIRED, kp=(40.0, 20.0), kd=(8.0, 4.0))
    batch = nlhinf.simulate_batch(plants, ctrl, horizon=0.3, dt=1e-3)
    one = nlhinf.simulate(plants[1], ctrl, horizon=0.3, dt=1e-3)
    np.testing.assert_array_equal(batch.x[1], one.x)  # the same C++ loop: bit-identical


def test_designs_that_need_a_friction_state_refuse_it():
    plant = sigmoid_plant()
    with pytest.raises(nlhinf.ParameterError, match="needs a friction model with a state") as err:
        nlhinf.Problem(plant, q_d=nlhinf.PAPER_Q_DESIRED)
    assert err.value.name == "plant.friction"
    with pytest.raises(nlhinf.ParameterError, match="needs a friction model with a state") as err:
        nlhinf.FrictionObserverPD(plant, nlhinf.PAPER_Q_DESIRED, kp=40.0, kd=8.0, tf=0.01, ko=0.0)
    assert err.value.name == "model.friction"
    assert set(_core.family(plant.friction._core)) == {"Plant"}
    # a design on a Dahl model (the paper's) runs on the sigmoid plant
    reg = nlhinf.HinfRegulator(nlhinf.Problem(nlhinf.Plant(), q_d=nlhinf.PAPER_Q_DESIRED).synthesize(350.0))
    r = nlhinf.simulate(plant, reg, horizon=1.0)
    assert np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.tau))


SCENARIO = """
[friction]
model = "sigmoid"
phi1 = [0.5, 0.8]
phi2 = [5.0, 9.0]
phi3 = [0.04, -0.02]
fv = [0.3, 0.1]

[controller]
type = "pd_gravity"
kp = [40.0, 20.0]
kd = [8.0, 4.0]

[simulation]
horizon = 0.2
"""


def test_scenario_round_trip(tmp_path):
    path = tmp_path / "sigmoid.toml"
    path.write_text(SCENARIO)
    s = load_scenario(path)
    assert s.plant.friction == nlhinf.SigmoidFriction(
        phi1=(0.5, 0.8), phi2=(5.0, 9.0), phi3=(0.04, -0.02), fv=(0.3, 0.1)
    )
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert load_scenario(again).plant == s.plant
    r = nlhinf.simulate(s.true_plant(), s.make_controller(), horizon=s.horizon, dt=s.dt)
    assert np.all(np.isfinite(r.x))


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("phi1", [-0.5, 0.8], r"\[friction\] phi1: every entry must be >= 0"),
        ("phi2", [0.0, 9.0], r"\[friction\] phi2: every entry must be > 0"),
        ("phi3", ["x", 0.0], r"\[friction\] phi3"),
        ("sigma0", [1.0, 1.0], r"\[friction\] sigma0: not a parameter of the sigmoid model"),
    ],
)
def test_scenario_bad_values_name_the_key(key, value, message):
    data = {"friction": {"model": "sigmoid", "phi1": [0.5, 0.8], "phi2": [5.0, 9.0], "phi3": [0.0, 0.0], key: value}}
    with pytest.raises(nlhinf.ScenarioError, match=message):
        scenario_from_dict(data | {"controller": {"type": "pd_gravity", "kp": [1.0, 1.0], "kd": [1.0, 1.0]}})


def test_scenario_hinf_on_a_sigmoid_plant_names_the_rule():
    data = {"friction": {"model": "sigmoid"}}
    with pytest.raises(nlhinf.ScenarioError, match="needs a friction model with a state"):
        scenario_from_dict(data)


def test_urdf_arm_with_sigmoid_friction():
    pytest.importorskip("nlhinf._urdf")
    arm = nlhinf.UrdfArm.from_urdf(Path(__file__).parent / "data" / "two_link_arm.urdf")  # a planar 2-link arm
    plant = nlhinf.Plant(arm, nlhinf.SigmoidFriction(phi1=PHI1, phi2=PHI2, phi3=PHI3, fv=FV))
    assert type(plant._core).__name__ == "UrdfSigmoidPlant"
    ctrl = nlhinf.PDGravity(plant, (0.1, 0.3), kp=(40.0, 20.0), kd=(8.0, 4.0))
    r = nlhinf.simulate(plant, ctrl, horizon=0.5, dt=1e-3, v0=(0.5, -0.2))
    # the same torques on the built-in arm with the same dynamics would need its coefficients; here
    # the friction is checked: the URDF plant's rate at a state equals M⁻¹(τ − bias − τ_f)
    x = r.x[100]
    tau = r.tau[100]
    q = x[:2] + np.array([0.1, 0.3])
    expected = np.linalg.solve(arm.mass(q), tau - arm.bias(q, x[2:4]) - oracle_torque(x[2:4]))
    np.testing.assert_allclose(plant.rhs((0.1, 0.3), x, tau, np.zeros(6))[2:4], expected, rtol=1e-10, atol=1e-12)
    batch = nlhinf.simulate_batch([plant, plant], ctrl, horizon=0.5, dt=1e-3, v0=(0.5, -0.2))
    np.testing.assert_array_equal(batch.x[0], r.x)


def test_pid_on_a_sigmoid_plant_removes_the_offset():
    plant = sigmoid_plant()
    ctrl = nlhinf.PID(plant, nlhinf.PAPER_Q_DESIRED, kp=(60.0, 30.0), ki=(40.0, 20.0), kd=(10.0, 5.0))
    r = nlhinf.simulate(plant, ctrl, horizon=6.0, dt=1e-3)
    assert np.all(np.isfinite(r.x))
    assert abs(r.e[-1]).max() < 5e-2 * abs(r.e[0]).max()  # converging (the integral acts slowly)


def test_urdf_scenario_with_sigmoid_friction(tmp_path):
    pytest.importorskip("nlhinf._urdf")
    urdf = Path(__file__).parent / "data" / "two_link_arm.urdf"
    path = tmp_path / "urdf_sigmoid.toml"
    path.write_text(
        f'[robot]\nurdf = "{urdf}"\n\n[target]\nq_d = [0.1, 0.3]\n\n'
        '[friction]\nmodel = "sigmoid"\nphi1 = 0.5\nphi2 = [5.0, 9.0]\nphi3 = 0.0\nfv = 0.1\n\n'
        '[controller]\ntype = "pd_gravity"\nkp = [40.0, 20.0]\nkd = [8.0, 4.0]\n\n[simulation]\nhorizon = 0.1\n'
    )
    s = load_scenario(path)
    assert s.plant.friction == nlhinf.SigmoidFriction(phi1=(0.5, 0.5), phi2=(5.0, 9.0), phi3=(0.0, 0.0), fv=(0.1, 0.1))
    assert type(s.plant._core).__name__ == "UrdfSigmoidPlant"
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert load_scenario(again).plant.friction == s.plant.friction
    r = nlhinf.simulate(s.true_plant(), s.make_controller(), horizon=s.horizon, dt=s.dt)
    assert np.all(np.isfinite(r.x))


def test_family_gives_the_classes_of_each_friction_model_and_names_a_wrong_one():
    for model, roles in (
        (nlhinf.DahlFriction(), {"Plant", "HinfRegulator", "FrictionObserverPD"}),
        (nlhinf.LuGreFriction(), {"Plant", "HinfRegulator", "FrictionObserverPD"}),
        (nlhinf.SigmoidFriction(), {"Plant"}),
    ):
        classes = _core.family(model._core)
        assert set(classes) == roles
        assert isinstance(nlhinf.Plant(friction=model)._core, classes["Plant"])
    with pytest.raises(TypeError, match="friction: must be a friction model of nlhinf._core, got TwoLinkArm"):
        _core.family(_core.TwoLinkArm(m11=1.0, m12=0.1, m22=0.5, b=0.2, g1=1.0, g2=0.5))
    with pytest.raises(TypeError, match=r"plant: must be a plant of the core \(.*TwoLinkSigmoidPlant\), got str"):
        _core.simulate("not a plant", None, np.zeros(6), 1e-3, 1)
