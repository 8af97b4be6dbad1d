"""Parity of the C++ core with the plain-numpy reference, to 1e-12 relative.

The reference (nlhinf.reference) is written independently from the formulation; both sides
implement the same algorithm, so they may differ only by floating-point rounding.
"""

import numpy as np
import pytest

import nlhinf
from nlhinf import _core
from nlhinf import reference as ref
from nlhinf.core import core_plant

from conftest import Q_D, spd_matrix

RTOL = 1e-12


def close(a, b, rtol=RTOL):
    """Relative agreement measured against the size of the reference values."""
    a, b = np.asarray(a), np.asarray(b)
    scale = max(1.0, float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rtol * scale


PLANTS = [nlhinf.PlantParams(), nlhinf.PlantParams().varied("random", seed=7),
          nlhinf.PlantParams().varied("-5%")]
rng = np.random.default_rng(2024)
SAMPLES = [(rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2), rng.uniform(-1, 1, 6))
           for _ in range(20)]


@pytest.mark.parametrize("params", PLANTS)
def test_arm_and_friction_parity(params):
    cpp = core_plant(params)
    for q, v, F, w in SAMPLES:
        assert close(cpp.mass(q), ref.mass_matrix(params.arm, q))
        assert close(cpp.coriolis(q, v), ref.coriolis_matrix(params.arm, q, v))
        assert close(cpp.gravity(q), ref.gravity(params.arm, q))
        assert close(cpp.gravity_jacobian(q), ref.gravity_jacobian(params.arm, q))
        assert close(cpp.potential_energy(q), ref.potential_energy(params.arm, q))
        assert close(cpp.friction_torque(v, F), ref.friction_torque(params.friction, v, F))
        assert close(cpp.dahl_rate(v, F, w[4:]), ref.dahl_rate(params.friction, v, F, w[4:]))


@pytest.mark.parametrize("params", PLANTS)
def test_plant_rhs_and_rk4_step_parity(params):
    cpp = core_plant(params)
    for q, v, F, w in SAMPLES:
        x = np.concatenate([q - Q_D, v, F])
        tau = ref.gravity(params.arm, Q_D) + w[2:4] * 10
        assert close(cpp.rhs(Q_D, x, tau, w), ref.plant_rhs(params, Q_D, x, tau, w))
        expected = ref.rk4_step(lambda s: ref.plant_rhs(params, Q_D, s, tau, w), x, 1e-3)
        assert close(cpp.rk4_step(Q_D, x, tau, w, 1e-3), expected)


def test_regulator_rhs_control_and_step_parity(plant, spd_pair):
    P, Z = spd_pair
    reg = nlhinf.Regulator(P=P, Z=Z, gamma=7.0, q_d=Q_D, nominal=plant)
    for q, v, F, w in SAMPLES:
        xi = np.concatenate([0.3 * (q - Q_D), v, F])
        y = q + w[:2]
        assert close(reg.rhs(xi, y), ref.regulator_rhs(plant, Q_D, P, Z, 7.0, xi, y))
        assert close(reg.control(xi), ref.regulator_control(plant, Q_D, P, xi))
        reg.reset(xi)
        u = reg.step(y, 2e-3)
        assert close(u, ref.regulator_control(plant, Q_D, P, xi))
        expected = ref.rk4_step(lambda s: ref.regulator_rhs(plant, Q_D, P, Z, 7.0, s, y), xi, 2e-3)
        assert close(reg.state, expected)


def test_closed_loop_rhs_parity(spd_pair):
    P, Z = spd_pair
    true_plant = nlhinf.PlantParams().varied("+5%")
    nominal = nlhinf.PlantParams()
    reg = nlhinf.Regulator(P=P, Z=Z, gamma=350.0, q_d=Q_D, nominal=nominal)
    for q, v, F, w in SAMPLES:
        X = np.concatenate([q - Q_D, v, F, 0.5 * (q - Q_D), 0.9 * v, 1.1 * F])
        got = _core.closed_loop_rhs(core_plant(true_plant), reg._core, X, w)
        assert close(got, ref.closed_loop_rhs(true_plant, nominal, Q_D, P, Z, 350.0, X, w))


@pytest.mark.parametrize("control_every, disturbance", [(1, None), (4, "constant"), (2, "per-step")])
def test_closed_loop_trajectory_parity_20s(control_every, disturbance):
    """A whole 20 s closed loop (paper's start, q(0) = 0) agrees to 1e-12 relative."""
    P, Z = spd_matrix(3, scale=4.0), spd_matrix(4, scale=2.0)
    dt, horizon = 1e-3, 20.0
    steps = int(round(horizon / dt))
    nominal = nlhinf.PlantParams()
    true_plant = nominal if disturbance is None else nominal.varied("+5%")
    if disturbance == "constant":
        w = np.full(6, 0.1)
    elif disturbance == "per-step":
        t = np.arange(steps) * dt
        w = 0.1 * np.column_stack([np.sin((k + 1) * t) for k in range(6)])
    else:
        w = None
    reg = nlhinf.Regulator(P=P, Z=Z, gamma=350.0, q_d=Q_D, nominal=nominal, rho=1.45)
    got = nlhinf.simulate(true_plant, reg, horizon=horizon, dt=dt, control_every=control_every, disturbance=w)
    x0 = np.concatenate([-Q_D, np.zeros(4)])
    want = ref.simulate(true_plant, nominal, Q_D, P, Z, 350.0, 1.45, x0, np.zeros(6), dt, steps,
                        control_every=control_every, disturbance=w)
    assert got.t.shape == (steps + 1,)
    assert close(got.t, want["t"])
    assert close(got.x, want["x"])
    assert close(got.xi, want["xi"])
    assert close(got.u, want["u"])
    assert close(got.tau, want["tau"])
    assert close(got.z, want["z"])
    # the loop really moved: parity of a trajectory that stays put would prove little
    assert np.max(np.abs(got.x[:, 2:4])) > 1e-3
