"""SimulationResult's derived numbers computed independently from its own arrays."""

import math

import numpy as np
import pytest

import nlhinf
from conftest import Q_D


def pd_run(disturbance, horizon=0.02):
    plant = nlhinf.Plant()
    pd = nlhinf.PDGravity(plant, Q_D, kp=50.0, kd=5.0)
    return nlhinf.simulate(plant, pd, horizon=horizon, dt=1e-3, disturbance=disturbance, q0=Q_D + 0.01)


def test_energy_ratio_is_the_rectangle_rule_on_the_held_rows():
    w = np.linspace(0.01, 0.06, 6)
    r = pd_run(w)
    rho = 0.7
    z = np.hstack([r.u, rho * (r.q - r.q_d)])[:-1]
    expected = math.sqrt(np.sum(z**2) / np.sum(r.w[:-1] ** 2))
    assert r.energy_ratio(rho) == pytest.approx(expected, rel=1e-13)


def test_energy_ratio_is_inf_without_a_warning_when_it_overflows():
    # Found by the scenario fuzzer: w0 = 6.9e-156 makes ∫|w|² subnormal, |z|²/|w|² overflows.
    tiny = np.zeros(6)
    tiny[1] = 6.908158119975116e-156
    assert pd_run(tiny).energy_ratio(1.0) == math.inf  # filterwarnings = error: no RuntimeWarning
    assert pd_run(np.zeros(6)).energy_ratio(1.0) == math.inf
