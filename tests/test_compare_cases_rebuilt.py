"""The comparison's cases, rebuilt here from their definitions and compared entry by entry.

The definitions (nlhinf.study.compare's docstring, formulation §8): on the paper's plant with its
40 N m actuator limit, from q(0) = 0 to q_d = (0.1, 0.3), case 1 is the nominal plant without
disturbance; case 2 has every component of w = (w0, w1, w2) at 0.1 and the plant with every
coefficient (arm and friction) multiplied by 1.05 ("+5 %") or 0.95 ("−5 %"). The sensor-noise row
is white noise of the spec's ``noise_rms`` on the measurement channel w0 only (y = q + w0), from
equilibrium (q = q_d, the controller's equilibrium state), the noise drawn from
``default_rng(seed + 1)``; its value is the worst joint's rms of u = τ − G(q_d).

Here the plants are built coefficient by coefficient (not with ``Plant.varied``), the disturbances
and noise by hand, every contender simulated on its own, and the final error and peak torque
computed from the trajectories; a case built with the wrong sign of its variation or noise on
another channel changes these numbers.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

import nlhinf

HORIZON, DT, SEED = 1.0, 1e-3, 7
Q_D = np.array([0.1, 0.3])
LIMIT = 40.0  # N m, the paper's actuator


def compare_function():
    """nlhinf's compare(), from the one place this file imports it."""
    return importlib.import_module("nlhinf.study.compare").compare


@pytest.fixture(scope="module")
def result():
    return compare_function()(None, mc=2, horizon=HORIZON, mc_horizon=0.2, l2_horizon=0.5, dt=DT, seed=SEED)


def plant_scaled(factor: float) -> nlhinf.Plant:
    """The paper's plant with every arm and friction coefficient times ``factor`` (limit kept)."""
    arm = nlhinf.TwoLinkArm()
    arm = nlhinf.TwoLinkArm(**{k: getattr(arm, k) * factor for k in ("m11", "m12", "m22", "b", "g1", "g2")})
    fr = nlhinf.DahlFriction()
    fr = nlhinf.DahlFriction(**{k: tuple(np.asarray(getattr(fr, k)) * factor) for k in ("fv", "sigma1", "fc")})
    return nlhinf.Plant(arm, fr, torque_limit=(LIMIT, LIMIT))


CASES = {
    "case 1": (1.0, None),
    "case 2 (+5 %)": (1.05, np.full(6, 0.1)),
    "case 2 (−5 %)": (0.95, np.full(6, 0.1)),
}


def test_the_cases_are_the_three_defined_here(result):
    assert set(result.cases) == set(CASES)
    assert all(set(result.cases[name]) == {c.key for c in result.contenders} for name in CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_each_case_of_each_contender_is_its_definition_run_here(result, name):
    factor, w = CASES[name]
    plant = plant_scaled(factor)
    w0 = np.zeros(2) if w is None else w[:2]
    for c in result.contenders:
        res = nlhinf.simulate_batch(
            [plant], c.controller, horizon=HORIZON, dt=DT, q0=np.zeros(2), disturbances=None if w is None else [w]
        )
        entry = result.cases[name][c.key]
        assert entry["diverged"] == bool(res.diverged[0]), c.key
        if res.diverged[0]:
            continue
        q_end = res.x[0, -1, :2] + Q_D
        # |q(T) − (q_d − w0)|: the reachable target (no output feedback gets closer than w0)
        final = np.abs(q_end - (Q_D - w0))
        # Same closed loop, same C++ arithmetic (a batch of one vs one run of a batch of three):
        # equal to round-off of the metric's own sums.
        assert entry["final_error"] == pytest.approx(float(final.max()), rel=1e-9, abs=1e-15), c.key
        assert entry["final_error_per_joint"] == pytest.approx(final.tolist(), rel=1e-9, abs=1e-15), c.key
        assert entry["final_to_q_d"] == pytest.approx(np.abs(q_end - Q_D).tolist(), rel=1e-9, abs=1e-15), c.key
        assert entry["floor"] == pytest.approx(np.abs(w0).tolist(), abs=0), c.key
        assert entry["peak_tau"] == pytest.approx(float(np.max(np.abs(res.tau[0]))), rel=1e-12), c.key
        m = nlhinf.analysis.metrics.response_metrics(res, np.zeros(2))
        assert entry["iae"] == pytest.approx(float(np.sum(m["iae"][0])), rel=1e-9), c.key
        assert entry["overshoot_pct"] == pytest.approx(float(np.max(m["overshoot_pct"][0])), rel=1e-9, abs=1e-12)
        st, mine = entry["settling_time"], float(np.max(m["settling_time"][0]))
        assert (math.isinf(st) and math.isinf(mine)) or st == pytest.approx(mine, abs=DT), c.key


def test_the_sensor_noise_row_is_noise_on_w0_from_equilibrium(result):
    spec = nlhinf.default_spec()
    rms, n = spec.requirements.noise_rms, 2
    steps = int(round(min(spec.requirements.noise_horizon, 0.5) / DT))
    noise = rms * np.random.default_rng(SEED + 1).standard_normal((steps, n))
    plant = plant_scaled(1.0)
    for channel in ("w0", "w1"):
        w = np.zeros((steps, 3 * n))
        col = {"w0": 0, "w1": n}[channel]
        w[:, col : col + n] = noise
        for c in result.contenders:
            res = nlhinf.simulate_batch(
                [plant],
                c.controller,
                horizon=steps * DT,
                dt=DT,
                q0=Q_D,
                disturbances=[w],
                controller_state0=np.asarray(c.controller.equilibrium_state, dtype=float),
            )
            value = math.inf if res.diverged[0] else float(np.sqrt(np.mean(res.u[0, :-1] ** 2, axis=0)).max())
            if channel == "w0":
                assert result.noise[c.key] == pytest.approx(value, rel=1e-12), c.key
            else:  # the same noise on the torque channel gives another number: the test can tell
                assert result.noise[c.key] != pytest.approx(value, rel=1e-6), c.key
