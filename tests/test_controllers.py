"""Every controller with every friction model through the same code path (sim/simulate.hpp and
sim/batch.hpp behind nlhinf.simulate and nlhinf.simulate_batch).

Controllers: the H∞ regulator designed on the paper's Dahl plant, the H∞ regulator designed on
a (soft) LuGre plant, PD + gravity; plants: Dahl and the stiff default LuGre. For each pair the
single run agrees with the oracle's sampled loop to 1e-12 relative, and run i of a batch is
bit-identical to the single run at 1 and 2 threads. (A controller defined in a test itself
cannot be run by the C++ simulator from Python — it accepts the core's controllers only; that
case belongs to the C++ tests, tests/cpp.)
"""

import numpy as np
import pytest

import nlhinf
from conftest import Q_D, SOFT_LUGRE, close
from oracle import reference as ref

HORIZON, DT, CE = 0.5, 1e-3, 2
STEPS = int(round(HORIZON / DT))


@pytest.fixture(scope="module")
def controllers():
    dahl_design = nlhinf.Problem.paper().synthesize(350.0)
    lugre_problem = nlhinf.Problem(nlhinf.Plant(friction=nlhinf.LuGreFriction(**SOFT_LUGRE)), Q_D)
    lugre_design = lugre_problem.synthesize(2.0 * lugre_problem.gamma_iteration().gamma_star)
    pd_model = nlhinf.Plant()
    gains = dict(kp=(150.0, 40.0), kd=(30.0, 3.0), tf=0.01)
    built = {
        "hinf-dahl-design": (
            nlhinf.HinfRegulator(dahl_design),
            lambda: ref.HinfController(dahl_design.plant, Q_D, dahl_design.P, dahl_design.Z, 350.0),
        ),
        "hinf-lugre-design": (
            nlhinf.HinfRegulator(lugre_design),
            lambda: ref.HinfController(lugre_design.plant, Q_D, lugre_design.P, lugre_design.Z, lugre_design.gamma),
        ),
        "pd-gravity": (
            nlhinf.PDGravity(pd_model, Q_D, **gains),
            lambda: ref.PDGravityController(pd_model.arm, Q_D, gains["kp"], gains["kd"], gains["tf"]),
        ),
    }
    return built


PLANTS = {"dahl": nlhinf.Plant(), "lugre": nlhinf.Plant(friction=nlhinf.LuGreFriction())}
CASES = [(c, p) for c in ("hinf-dahl-design", "hinf-lugre-design", "pd-gravity") for p in PLANTS]


def disturbance(plant, seed):
    """A per-step disturbance of each model's scale: w0 1 mrad, w1 0.1 N m, w2 0.1 N m/s (Dahl)
    or 1e-5 rad/s (LuGre: the bristle rate)."""
    rng = np.random.default_rng(seed)
    w2_scale = 1e-5 if ref.is_lugre(plant.friction) else 0.1
    return rng.normal(size=(STEPS, 6)) * np.repeat([1e-3, 0.1, w2_scale], 2)


def componentwise_close(a, b, rtol=1e-12):
    """max_t |a − b| ≤ rtol · max_t |b| for every column."""
    return bool(np.all(np.max(np.abs(a - b), axis=0) <= rtol * np.max(np.abs(b), axis=0)))


@pytest.mark.parametrize("controller, plant", CASES)
def test_simulate_agrees_with_the_oracle(controllers, controller, plant):
    ctrl, make_oracle = controllers[controller]
    true_plant = PLANTS[plant]
    w = disturbance(true_plant, 1)
    got = nlhinf.simulate(true_plant, ctrl, horizon=HORIZON, dt=DT, control_every=CE, disturbance=w)
    want = ref.simulate(
        true_plant, make_oracle(), np.concatenate([-Q_D, np.zeros(4)]), DT, STEPS, control_every=CE, disturbance=w
    )
    assert close(got.x[:, :4], want["x"][:, :4])
    # the friction states (LuGre z ~ 1e-5) and the controller states (a LuGre design's ŝ) are
    # compared per component, relative to each component's size over the run
    assert componentwise_close(got.s, want["x"][:, 4:])
    assert componentwise_close(got.controller_state, want["c"])
    assert close(got.u, want["u"]) and close(got.tau, want["tau"])
    # labels follow the plant's friction and the controller
    assert got.friction_state == ("z" if plant == "lugre" else "F")
    assert got.controller_labels == tuple(ctrl.state_labels)
    assert np.max(np.abs(got.v)) > 0.1  # it moved


@pytest.mark.parametrize("controller, plant", CASES)
def test_batch_runs_are_the_single_runs(controllers, controller, plant):
    ctrl, _ = controllers[controller]
    base = PLANTS[plant]
    plants = [base, base.varied("+5%"), base.varied("random", seed=4)]
    q0 = np.array([[0.0, 0.0], [0.05, 0.1], [-0.1, 0.2]])
    ws = [None, disturbance(base, 2), disturbance(base, 3)]
    state_before = ctrl.state.copy()
    batches = {
        th: nlhinf.simulate_batch(
            plants, ctrl, horizon=HORIZON, dt=DT, control_every=CE, q0=q0, disturbances=ws, threads=th
        )
        for th in (1, 2)
    }
    for th, batch in batches.items():
        assert batch.threads == th and not batch.diverged.any()
        for i, p in enumerate(plants):
            single = nlhinf.simulate(p, ctrl, horizon=HORIZON, dt=DT, control_every=CE, q0=q0[i], disturbance=ws[i])
            for name in ("t", "x", "controller_state", "u", "tau", "w"):
                assert np.array_equal(getattr(batch[i], name), getattr(single, name)), (name, th, i)
    np.testing.assert_array_equal(ctrl.state, state_before)  # the caller's controller is left alone
