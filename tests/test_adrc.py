"""Linear ADRC (nlhinf.ADRC, cpp/include/nlhinf/control/adrc.hpp): the C++ step against an
independent numpy implementation of the same discrete ESO and law, the closed loop against the
ideal ADRC loop, anti-windup at the torque limit, and its [controller] table in scenario files."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

import nlhinf
from nlhinf.study.scenario import ScenarioError, load_scenario, scenario_from_dict, scenario_to_toml

UNIT = nlhinf.TwoLinkArm(m11=1.0, m12=0.0, m22=1.0, b=0.0, g1=0.0, g2=0.0)  # M = I, G = 0: two double integrators


def unit_plant(limit=None):
    return nlhinf.Plant(UNIT, torque_limit=limit)


class NumpyADRC:
    """The same controller from its equations, with the ZOH discretization from scipy's expm of
    the augmented matrix [[A, B, L], [0, 0, 0]] h (not the header's closed form)."""

    def __init__(self, plant, q_d, omega_o, omega_c, limit, h):
        self.arm, self.q_d = plant.arm, np.asarray(q_d, float)
        n = len(self.q_d)
        self.b0 = 1.0 / np.diag(np.asarray(self.arm.mass(self.q_d)))
        self.wo, self.wc = np.broadcast_to(omega_o, n).astype(float), np.broadcast_to(omega_c, n).astype(float)
        self.limit = np.broadcast_to(limit, n).astype(float)
        self.disc = []
        for w in self.wo:
            b1, b2, b3 = 3 * w, 3 * w**2, w**3
            big = np.zeros((5, 5))
            big[:3, :3] = [[-b1, 1, 0], [-b2, 0, 1], [-b3, 0, 0]]
            big[:3, 3] = [0, 1, 0]  # a = b0 u enters ż2
            big[:3, 4] = [b1, b2, b3]
            e = expm(big * h)
            self.disc.append((e[:3, :3], e[:3, 3], e[:3, 4]))
        self.z = None

    def step(self, y):
        y = np.asarray(y, float)
        if self.z is None:
            self.z = np.stack([y, np.zeros_like(y), np.zeros_like(y)])  # rows ẑ1, ẑ2, ẑ3
        g = np.asarray(self.arm.gravity(y))
        u = (self.wc**2 * (self.q_d - self.z[0]) - 2 * self.wc * self.z[1] - self.z[2]) / self.b0
        tau = np.clip(u + g, -self.limit, self.limit)
        a = self.b0 * (tau - g)
        for i, (phi, ga, gy) in enumerate(self.disc):
            self.z[:, i] = phi @ self.z[:, i] + ga * a[i] + gy * y[i]
        return tau


@pytest.mark.parametrize("h", [1e-3, 2e-4])
def test_the_step_is_the_numpy_implementation_of_the_same_discrete_eso_and_law(h):
    plant = nlhinf.Plant(torque_limit=(40.0, 6.0))  # the paper's arm: G and a coupled M(q_d)
    q_d = (0.1, 0.3)
    wo, wc = np.array([400.0, 900.0]), np.array([25.0, 40.0])  # ω_o h up to 0.9: both branches of φ
    adrc = nlhinf.ADRC(plant, q_d, omega_o=wo, omega_c=wc)
    oracle = NumpyADRC(plant, q_d, wo, wc, (40.0, 6.0), h)
    rng = np.random.default_rng(3)
    saturated = 0
    y = np.zeros(2)
    for _ in range(400):
        y = y + rng.normal(0, 2e-3, 2) + 1e-3 * np.array([1.0, 3.0])  # a noisy drift to the target
        tau, expected = adrc.step(y, h), oracle.step(y)
        saturated += int(np.any(np.abs(expected) == (40.0, 6.0)))
        # τ ~ 40 N m and ẑ3 ~ ω_o³·(estimation error): relative rounding of expm against the
        # closed form is ~1e-13 of each (their difference, not the physics, sets the tolerance)
        np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-9 * 40.0)
        z = adrc.state.reshape(3, 2)
        for r in range(3):
            np.testing.assert_allclose(z[r], oracle.z[r], rtol=1e-8, atol=1e-8 * np.max(np.abs(oracle.z[r])) + 1e-14)
    assert saturated > 10  # the limit took part
    np.testing.assert_allclose(adrc.b0, 1.0 / np.diag(plant.arm.mass(np.array(q_d))), rtol=1e-15)


def _closed_loop(omega_o, omega_c, h, horizon, d, r):
    """A unit-inertia joint q̈ = τ + d (exact ZOH double integrator) under the ADRC; returns t, q."""
    adrc = nlhinf.ADRC(unit_plant(), (r, 0.0), omega_o=omega_o, omega_c=omega_c)
    q, v = np.zeros(2), np.zeros(2)
    qs = [q[0]]
    for _ in range(int(round(horizon / h))):
        tau = adrc.step(q, h)
        acc = tau + np.array([d, 0.0])
        q, v = q + h * v + 0.5 * h * h * acc, v + h * acc
        qs.append(q[0])
    return np.arange(len(qs)) * h, np.array(qs)


def test_closed_loop_step_approaches_the_ideal_adrc_loop_for_a_fast_observer():
    """With ẑ3 = f the loop is q̈ = ω_c²(r − q) − 2ω_c q̇: q = r(1 − e^{−ω_c t}(1 + ω_c t)) whatever
    the constant disturbance d. The observer's lag adds an error that vanishes as ω_o/ω_c grows."""
    r, d, wc, h = 0.1, 0.5, 5.0, 1e-4
    errors = []
    for ratio in (10.0, 20.0, 40.0):
        t, q = _closed_loop(ratio * wc, wc, h, 3.0, d, r)
        ideal = r * (1 - np.exp(-wc * t) * (1 + wc * t))
        errors.append(np.max(np.abs(q - ideal)))
    # the estimate of f lags by ~3/ω_o: its effect on q is about d·3/ω_o·(1/ω_c) (the loop's
    # static gain from an acceleration error to q is 1/ω_c²; the error lasts ~3/ω_o)
    for ratio, err in zip((10.0, 20.0, 40.0), errors):
        assert err <= d * 3.0 / (ratio * wc) / wc, (ratio, err)
    assert errors[1] < 0.6 * errors[0] and errors[2] < 0.6 * errors[1]  # and it shrinks with ω_o
    # the disturbance is rejected: no offset at the end
    assert abs(q[-1] - r) < 1e-3 * r


class WoundNumpyADRC(NumpyADRC):
    """The same ADRC with its ESO driven by the torque it asked for (no anti-windup): the contrast."""

    def step(self, y):
        y = np.asarray(y, float)
        if self.z is None:
            self.z = np.stack([y, np.zeros_like(y), np.zeros_like(y)])
        u = (self.wc**2 * (self.q_d - self.z[0]) - 2 * self.wc * self.z[1] - self.z[2]) / self.b0
        for i, (phi, ga, gy) in enumerate(self.disc):
            self.z[:, i] = phi @ self.z[:, i] + ga * self.b0[i] * u[i] + gy * y[i]
        return np.clip(u, -self.limit, self.limit)


def _spring_run(step, estimate, k, c, h, horizon):
    """A damped spring q̈ = −k q − c q̇ + τ (f = −k q − c q̇) under a controller; returns q, τ, ẑ3 and f."""
    q, v = np.zeros(2), np.zeros(2)
    z3, f = [], []
    for _ in range(int(round(horizon / h))):
        tau = step(q)
        force = -k * q - c * v
        q, v = q + h * v + 0.5 * h * h * (tau + force), v + h * (tau + force)
        z3.append(estimate()[0])
        f.append(force[0])
    return q, tau, np.array(z3), np.array(f)


def test_anti_windup_keeps_the_disturbance_estimate_bounded_while_saturated():
    """A target beyond what the limit can hold against a spring: the joint comes to rest at
    q = limit/k with τ at the limit for the whole run. The ESO, driven by the applied torque, keeps
    ẑ3 on the true f = −k q − c q̇ (bounded by it, up to the observer's lag); driven by the torque
    it asked for, ẑ3 winds up by orders of magnitude."""
    k, c, limit, h = 50.0, 5.0, 2.0, 1e-3
    adrc = nlhinf.ADRC(unit_plant(limit), (0.5, 0.0), omega_o=200.0, omega_c=20.0)
    q, tau, z3, f = _spring_run(lambda y: adrc.step(y, h), lambda: adrc.state[4:], k, c, h, 10.0)
    assert tau[0] == limit  # still saturated at the end
    assert abs(q[0] - limit / k) < 1e-6 * limit / k  # at rest where the limit holds the spring
    # ẑ3 lags f by ~3/ω_o; f changes at most by k|q̇| + c|q̈| per second (≲ 30 N m/s here)
    assert np.max(np.abs(z3)) <= np.max(np.abs(f)) + 30.0 * 3.0 / 200.0
    assert abs(z3[-1] - f[-1]) < 1e-6 * limit
    wound = WoundNumpyADRC(unit_plant(limit), (0.5, 0.0), 200.0, 20.0, limit, h)
    _, _, z3_wound, _ = _spring_run(wound.step, lambda: wound.z[2], k, c, h, 10.0)
    assert np.max(np.abs(z3_wound)) > 100 * np.max(np.abs(f))


def test_equilibrium_state_is_at_rest():
    adrc = nlhinf.ADRC(nlhinf.Plant(torque_limit=40.0), (0.1, 0.3), omega_o=100.0, omega_c=20.0)
    adrc.set_state(adrc.equilibrium_state)
    tau = adrc.step((0.1, 0.3), 1e-3)
    np.testing.assert_allclose(tau, adrc.equilibrium_torque, rtol=1e-12)
    np.testing.assert_allclose(adrc.state, adrc.equilibrium_state, atol=1e-12)


def test_bad_arguments_name_themselves():
    plant = nlhinf.Plant()
    for kw, name in (({"omega_o": 0.0}, "omega_o"), ({"omega_c": -1.0}, "omega_c"), ({"omega_o": math.nan}, "omega_o")):
        args = {"omega_o": 100.0, "omega_c": 10.0} | kw
        with pytest.raises(nlhinf.ParameterError, match=name):
            nlhinf.ADRC(plant, (0.1, 0.3), **args)
    with pytest.raises(nlhinf.ParameterError, match="torque_limit"):
        nlhinf.ADRC(plant, (0.1, 0.3), omega_o=100.0, omega_c=10.0, torque_limit=-1.0)


# ------------------------------------------------------------------------------ scenario files


def test_every_adrc_key_round_trips_through_a_scenario_file(tmp_path):
    table = {"type": "adrc", "omega_o": [150.0, 300.0], "omega_c": 20.0, "torque_limit": [30.0, 8.0]}
    s = scenario_from_dict({"controller": table, "simulation": {"horizon": 0.05}})
    assert s.controller == "adrc" and s.controller_params == {
        "omega_o": (150.0, 300.0),
        "omega_c": 20.0,
        "torque_limit": (30.0, 8.0),
    }
    path = tmp_path / "again.toml"
    path.write_text(scenario_to_toml(s))
    again = load_scenario(path)
    assert again.controller == "adrc" and again.controller_params == s.controller_params
    c = again.make_controller()
    assert isinstance(c, nlhinf.ADRC)
    np.testing.assert_array_equal(c.omega_o, [150.0, 300.0])
    np.testing.assert_array_equal(c.omega_c, [20.0, 20.0])
    np.testing.assert_array_equal(c.torque_limit, [30.0, 8.0])


@pytest.mark.parametrize(
    "text,words",
    [
        ("omega_c = 10.0", '[controller] omega_o: required for type = "adrc"'),
        ("omega_o = 100.0", '[controller] omega_c: required for type = "adrc"'),
        ("omega_o = 0.0\nomega_c = 10.0", "[controller] omega_o: every entry must be > 0"),
        ("omega_o = 100.0\nomega_c = -1.0", "[controller] omega_c: every entry must be > 0"),
        ("omega_o = nan\nomega_c = 1.0", "[controller] omega_o: must be finite"),
        ('omega_o = "fast"\nomega_c = 1.0', "[controller] omega_o: expected a number"),
        ("omega_o = [1.0]\nomega_c = 1.0", "[controller] omega_o: expected a number or a list of 2"),
        ("omega_o = 9.0\nomega_c = [1.0, true]", "[controller] omega_c[1]: expected a number"),
        ("omega_o = 9.0\nomega_c = 1.0\nkp = 3.0", '[controller] kp: only for type = "pd_gravity"'),
        ("omega_o = 9.0\nomega_c = 1.0\ntorque_limit = 0.0", "[controller] torque_limit: must be > 0"),
    ],
)
def test_bad_adrc_values_name_the_key(tmp_path, capsys, text, words):
    from nlhinf.cli import main

    path = tmp_path / "bad.toml"
    path.write_text('[controller]\ntype = "adrc"\n' + text + "\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert words in str(info.value)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and not out.exists()


# ------------------------------------------------------------------------------ simulate, batch, URDF, campaign


def test_the_batch_is_the_single_run_and_the_loop_settles_the_paper_step():
    plant = nlhinf.Plant(torque_limit=40.0)
    adrc = nlhinf.ADRC(plant, (0.1, 0.3), omega_o=150.0, omega_c=15.0)
    single = nlhinf.simulate(plant, adrc, horizon=3.0, q0=(0.0, 0.0))
    batch = nlhinf.simulate_batch([plant, plant.varied("+5%")], adrc, horizon=3.0, q0=(0.0, 0.0))
    np.testing.assert_array_equal(batch.x[0], single.x)  # deterministic C++ loops: exactly equal
    np.testing.assert_array_equal(batch.controller_state[0], single.controller_state)
    assert np.max(np.abs(single.e[-1])) < 1e-3  # friction and the model's error rejected
    assert np.max(np.abs(batch.x[1, -1, :2])) < 2e-3


def test_on_a_urdf_arm_b0_is_its_inertia_and_it_holds_the_arm():
    from nlhinf.models.urdf import UrdfArm, UrdfSupportError

    try:
        arm = UrdfArm.example("ur5")
    except (UrdfSupportError, nlhinf.ParameterError) as exc:
        pytest.skip(f"no URDF support: {exc}")
    q_d = (0.4, -0.6, 0.8, -0.5, 0.4, 0.3)
    plant = nlhinf.Plant(arm, nlhinf.DahlFriction(fv=[1.0] * 6, sigma1=[20.0] * 6, fc=[1.0] * 6))
    adrc = nlhinf.ADRC(plant, q_d, omega_o=120.0, omega_c=12.0)
    np.testing.assert_allclose(adrc.b0, 1.0 / np.diag(arm.mass(np.array(q_d))), rtol=1e-14)
    run = nlhinf.simulate(plant, adrc, horizon=2.0, dt=1e-3, q0=q_d)
    assert np.max(np.abs(run.e)) < 1e-6  # it starts at q_d at rest with G(q_d) fed forward: nothing moves


def test_a_campaign_file_runs_the_adrc():
    from nlhinf.study.campaign.spec import campaign_from_dict

    c = campaign_from_dict(
        {
            "campaign": {"runs": 2},
            "controller": {"type": "adrc", "omega_o": 150.0, "omega_c": 15.0},
            "simulation": {"horizon": 0.5},
        }
    )
    plan = c.plan()
    built = plan.builder(plan.recipe)
    assert isinstance(built, nlhinf.ADRC)
    np.testing.assert_array_equal(built.omega_o, [150.0, 150.0])
