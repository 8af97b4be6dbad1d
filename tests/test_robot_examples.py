"""The built-in real arms: the UR5's friction assumption, the Dahl fit to a sigmoid (its least
squares optimality, its dynamic response against an ODE solver), the examples and their files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nlhinf
from nlhinf.errors import ParameterError
from nlhinf.models.robot_examples import PANDA_SIGMOID, dahl_response, fit_dahl, ur5_sigmoid
from nlhinf.models.static_friction import sigmoid

DOCS = Path(__file__).resolve().parents[1] / "docs" / "robots"


def test_ur5_friction_is_the_panda_class_mean_scaled_by_rated_torque():
    p = ur5_sigmoid([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
    large = sum(PANDA_SIGMOID["phi1"][:4]) / 4 / 87.0 * 150.0
    small = sum(PANDA_SIGMOID["phi1"][4:]) / 3 / 12.0 * 28.0
    np.testing.assert_allclose(p["phi1"], [large] * 3 + [small] * 3, rtol=1e-14)
    np.testing.assert_allclose(p["phi2"][0], sum(PANDA_SIGMOID["phi2"][:4]) / 4, rtol=1e-14)
    assert p["phi3"] == (0.0,) * 6


def test_fit_of_a_nearly_coulomb_sigmoid_recovers_its_level_and_viscous_slope():
    """φ2 = 1e4 s/rad, φ3 = 0: the sigmoid is (φ1/2) tanh(φ2 v/2) + fv v, i.e. Coulomb + viscous
    except for |v| ≲ 1e-3 rad/s, about one grid step of 2001 on 2 rad/s: the fit must return
    FC = φ1/2 and fv to that grid's weight, ~1e-3 relative (1e-2 allowed)."""
    true = nlhinf.SigmoidFriction(phi1=[1.0, 0.6], phi2=[1e4, 1e4], phi3=[0.0, 0.0], fv=[0.2, 0.05])
    fit = fit_dahl(true, [2.0, 2.0])
    np.testing.assert_allclose(fit.model.fc, [0.5, 0.3], rtol=1e-2)
    np.testing.assert_allclose(fit.model.fv, [0.2, 0.05], rtol=1e-2)
    assert np.all(fit.steady_rms < 1e-2 * np.asarray(fit.model.fc))


def test_steady_state_fit_is_a_least_squares_optimum():
    """With the bounds inactive, the residual of a linear least-squares fit is orthogonal to its
    basis (sign v, v): checked on the Panda's joints (relative to |basis|·|F|, rounding ~1e-12)."""
    v_max = np.array([2.175] * 4 + [2.61] * 3)
    fit = fit_dahl(nlhinf.SigmoidFriction(**PANDA_SIGMOID), v_max)
    for j in range(7):
        side = np.linspace(v_max[j] / 2001, v_max[j], 2001)
        v = np.concatenate([-side[::-1], side])
        f = sigmoid(v, PANDA_SIGMOID["phi1"][j], PANDA_SIGMOID["phi2"][j], PANDA_SIGMOID["phi3"][j], 0.0)
        basis = np.column_stack([np.sign(v), v])
        r = basis @ [fit.model.fc[j], fit.model.fv[j]] - f
        assert np.all(np.abs(basis.T @ r) <= 1e-9 * np.linalg.norm(basis, axis=0) * np.linalg.norm(f))
        np.testing.assert_allclose(fit.steady_rms[j], np.sqrt(np.mean(r**2)), rtol=1e-12)
    # σ1 keeps the Dahl decay σ1 v_max / FC within one 1 ms step (DAHL_SPEED_LIMIT = 1)
    bound = np.asarray(fit.model.fc) / (v_max * 1e-3)
    assert np.all(np.asarray(fit.model.sigma1) <= bound * (1 + 1e-12))
    # below its bound a fitted σ1 is the grid's optimum: 2 % either way costs more
    t = np.linspace(0.0, 4.0, 4000, endpoint=False)
    vs = v_max * ((t / t[-1]) * np.sin(2 * np.pi * t))[:, None]
    target = sigmoid(vs, *(np.asarray(PANDA_SIGMOID[k]) for k in ("phi1", "phi2", "phi3")), 0.0) - fit.model.fv * vs
    inside = np.asarray(fit.model.sigma1) < bound * (1 - 1e-9)
    for scale in (0.98, 1.02):
        fd = dahl_response(vs, t[1], np.asarray(fit.model.sigma1) * scale, fit.model.fc)
        worse = np.sqrt(np.mean((fd - target) ** 2, axis=0))
        assert np.all(worse[inside | (scale < 1)] > fit.dynamic_rms[inside | (scale < 1)])


def test_dahl_response_matches_an_ode_solver():
    """Ḟ = σ1 v − σ1 |v| F / FC along v(t) = 0.8 sin(3t), solved by scipy (RK45, rtol 1e-10);
    dahl_response holds v over each 1e-4 s sample: its error is O(dt·|v̇|·σ1/FC·FC) ~ 1e-4 FC."""
    sigma1, fc, dt = 50.0, 2.0, 1e-4
    t = np.arange(0.0, 3.0, dt)
    v = 0.8 * np.sin(3.0 * (t + dt / 2))  # the mid-sample velocity, held over the sample
    got = dahl_response(v, dt, sigma1, fc)

    def rhs(tt, f):
        vv = 0.8 * np.sin(3.0 * tt)
        return sigma1 * vv - sigma1 * abs(vv) * f / fc

    ref = solve_ivp(rhs, (0.0, t[-1]), [0.0], t_eval=t, rtol=1e-10, atol=1e-12, max_step=1e-3).y[0]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-3 * fc)


def test_fit_refuses_bad_velocity_ranges():
    true = nlhinf.SigmoidFriction()
    for bad in ([1.0], [1.0, 0.0], [1.0, np.inf]):
        with pytest.raises(ParameterError, match="v_max"):
            fit_dahl(true, bad)


@pytest.mark.parametrize("name, n", [("panda", 7), ("ur5", 6)])
def test_robot_example_true_plant_and_design_model(name, n):
    ex = nlhinf.robot_example(name)
    assert ex.plant.dof == ex.model.dof == n
    assert isinstance(ex.plant.friction, nlhinf.SigmoidFriction)
    assert isinstance(ex.model.friction, nlhinf.DahlFriction)
    assert ex.model.friction == ex.fit.model
    np.testing.assert_array_equal(ex.plant.limits, ex.plant.arm.effort_limit)
    if name == "panda":
        for key, values in PANDA_SIGMOID.items():
            assert getattr(ex.plant.friction, key) == values


def test_robot_example_refuses_unknown_names():
    with pytest.raises(ParameterError, match="name"):
        nlhinf.robot_example("kuka")
    with pytest.raises(ParameterError, match="name"):
        nlhinf.robot_example(["ur5"])


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_docs_scenario_carries_the_fit_and_runs_within_the_joint_limits(name):
    """docs/robots/<name>.toml: [friction] is the fitted Dahl model (to the file's 6 significant
    digits), [true_friction] the sigmoid; its move runs without a JointLimitError."""
    s = nlhinf.load_scenario(DOCS / f"{name}.toml")
    ex = nlhinf.robot_example(name)
    for key in ("fv", "sigma1", "fc"):
        np.testing.assert_allclose(getattr(s.plant.friction, key), getattr(ex.model.friction, key), rtol=1e-5)
    assert s.true_friction == ex.plant.friction
    controller = s.make_controller()
    assert isinstance(controller, nlhinf.Tracking)
    run = nlhinf.simulate(s.true_plant(), controller, horizon=s.horizon, q0=s.q0)  # raises JointLimitError if tripped
    assert np.max(np.abs(run.q[-1] - np.asarray(s.q_d))) < 0.01 * 0.5  # settled within 2 % of the 0.5 rad move
