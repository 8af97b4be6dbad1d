"""nlhinf.simulate_batch: bit-identical to single runs, thread-count independent, divergence
reported per run, arguments checked (issue #5). Timing lives in bench/, not here."""

import numpy as np
import pytest

import nlhinf
from conftest import Q_D, spd_matrix
from nlhinf import _core
from nlhinf.errors import DivergenceError, ParameterError

HORIZON, DT = 0.4, 1e-3
STEPS = int(round(HORIZON / DT))
FIELDS = ("t", "q", "v", "Fd", "xi", "u", "tau", "z", "w")
RHO = 1.45  # ρ of z = [u; ρ e] for the stand-in design (from_matrices has no design ρ)


@pytest.fixture(scope="module")
def regulator():
    return nlhinf.HinfRegulator.from_matrices(
        nlhinf.Plant(), Q_D, spd_matrix(1, scale=3.0), spd_matrix(2, scale=2.0), 350.0
    )


@pytest.fixture(scope="module")
def plants():
    nominal = nlhinf.Plant()
    return [nominal, nominal.varied("+5%"), nominal.varied("-5%")] + [
        nominal.varied("random", seed=s) for s in range(3)
    ]


def _per_run_inputs(runs):
    rng = np.random.default_rng(7)
    q0 = rng.uniform(-0.2, 0.2, size=(runs, 2))
    per_step = rng.normal(scale=0.05, size=(STEPS, 6))
    disturbances = [None, np.full(6, 0.1), per_step, lambda t: np.full(6, 0.05 * np.sin(t))]
    disturbances = (disturbances * runs)[:runs]
    return q0, disturbances


def _get(result, name):
    return result.performance_output(RHO) if name == "z" else getattr(result, name)


def _assert_same(single, batched, fields=FIELDS):
    for name in fields:
        a, b = _get(single, name), _get(batched, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), f"{name} differs from the single run"


@pytest.mark.parametrize("control_every", [1, 3])
def test_batch_is_bit_identical_to_single_runs_for_any_thread_count(plants, regulator, control_every):
    runs = len(plants)
    q0, disturbances = _per_run_inputs(runs)
    v0 = np.array([0.1, -0.2])
    batches = {
        th: nlhinf.simulate_batch(
            plants,
            regulator,
            horizon=HORIZON,
            dt=DT,
            control_every=control_every,
            q0=q0,
            v0=v0,
            disturbances=disturbances,
            threads=th,
        )
        for th in (1, 2, 4)
    }
    for i, plant in enumerate(plants):
        single = nlhinf.simulate(
            plant,
            regulator,
            horizon=HORIZON,
            dt=DT,
            control_every=control_every,
            q0=q0[i],
            v0=v0,
            disturbance=disturbances[i],
        )
        for batch in batches.values():
            _assert_same(single, batch[i])
    b1 = batches[1]
    assert isinstance(b1, nlhinf.SimulationResult) and b1.batch and len(b1) == runs
    assert b1.q.shape == (runs, STEPS + 1, 2) and b1.xi.shape == (runs, STEPS + 1, 6)
    assert not b1.diverged.any() and (b1.rows == STEPS + 1).all() and b1.errors == [None] * runs
    assert b1.ok.tolist() == list(range(runs))
    assert batches[1].threads == 1 and batches[2].threads == 2 and batches[4].threads == 4
    for th in (2, 4):
        for name in ("q", "v", "Fd", "xi", "u", "tau", "z"):
            assert np.array_equal(_get(b1, name), _get(batches[th], name)), (name, th)
    assert [r.t.shape for r in b1] == [(STEPS + 1,)] * runs  # iteration gives the runs


def test_shared_disturbance_and_controller_state0_and_default_threads(plants, regulator):
    w = np.full(6, 0.1)
    xi0 = np.linspace(-0.01, 0.01, 6)
    batch = nlhinf.simulate_batch(
        plants[:3], regulator, horizon=HORIZON, dt=DT, disturbances=w, controller_state0=xi0, q0=(0.05, 0.1)
    )
    assert 1 <= batch.threads <= 3 and len(batch) == 3
    for i in range(3):
        single = nlhinf.simulate(
            plants[i], regulator, horizon=HORIZON, dt=DT, disturbance=w, controller_state0=xi0, q0=(0.05, 0.1)
        )
        _assert_same(single, batch[i])
        np.testing.assert_array_equal(batch[i].xi[0], xi0)
    assert np.array_equal(regulator.state, np.zeros(6)), "the caller's regulator is left alone"
    stacked = np.random.default_rng(3).normal(scale=0.05, size=(2, STEPS, 6))  # (runs, steps, 6): one per run
    batch = nlhinf.simulate_batch(plants[:2], regulator, horizon=HORIZON, dt=DT, disturbances=stacked, threads=2)
    for i in range(2):
        _assert_same(nlhinf.simulate(plants[i], regulator, horizon=HORIZON, dt=DT, disturbance=stacked[i]), batch[i])
    # one controller state per run
    per_run = np.random.default_rng(4).normal(scale=0.01, size=(2, 6))
    batch = nlhinf.simulate_batch(plants[:2], regulator, horizon=HORIZON, dt=DT, controller_state0=per_run)
    for i in range(2):
        _assert_same(
            nlhinf.simulate(plants[i], regulator, horizon=HORIZON, dt=DT, controller_state0=per_run[i]), batch[i]
        )


def test_a_constant_disturbance_per_run_gives_the_single_runs(plants, regulator):
    # each run its own constant w (or none): the batch holds them as one level per run (issue #22),
    # and every run, its w rows included, is still the single run
    levels = [None, np.full(6, 0.1), np.linspace(-0.1, 0.1, 6)]
    batch = nlhinf.simulate_batch(plants[:3], regulator, horizon=HORIZON, dt=DT, disturbances=levels, threads=2)
    for i in range(3):
        _assert_same(nlhinf.simulate(plants[i], regulator, horizon=HORIZON, dt=DT, disturbance=levels[i]), batch[i])
    assert batch.w.shape == (3, STEPS + 1, 6)


def test_without_controller_state0_each_run_starts_at_its_own_measurement(plants):
    # Regression: the batch used to set every run's controller state from an empty array when no
    # controller_state0 was given. PD + gravity makes the start visible: its filter state must be
    # y(0) = q0 + w0 of the run, and the first torque has no derivative kick.
    pd = nlhinf.PDGravity(plants[0], Q_D, kp=100.0, kd=50.0)
    q0 = np.array([[0.0, 0.0], [0.2, -0.1], [-0.3, 0.4]])
    w = [None, np.array([0.01, -0.02, 0, 0, 0, 0]), None]
    batch = nlhinf.simulate_batch(plants[:3], pd, horizon=0.01, dt=DT, q0=q0, disturbances=w, threads=2)
    for i in range(3):
        y0 = Q_D + (q0[i] - Q_D) + (0.0 if w[i] is None else w[i][:2])  # y = q_d + e + w0, as measured
        np.testing.assert_array_equal(batch.controller_state[i, 0], y0)
        np.testing.assert_allclose(batch.tau[i, 0], plants[0].arm.gravity(y0) + 100.0 * (Q_D - y0), rtol=1e-14)
        _assert_same(
            nlhinf.simulate(plants[i], pd, horizon=0.01, dt=DT, q0=q0[i], disturbance=w[i]),
            batch[i],
            ("x", "controller_state", "u", "tau"),
        )


def test_a_diverging_run_is_reported_and_the_others_finish(plants, regulator):
    bound = 5.0
    kick = np.zeros(6)
    kick[2:4] = 400.0  # a huge torque disturbance w1 in run 1 only
    disturbances = [None, kick, None]
    batch = nlhinf.simulate_batch(
        plants[:3], regulator, horizon=HORIZON, dt=DT, disturbances=disturbances, state_bound=bound, threads=2
    )
    assert batch.diverged.tolist() == [False, True, False]
    err = batch.errors[1]
    assert isinstance(err, DivergenceError) and err.run == 1
    assert str(err).startswith("run 1: simulation diverged at t = ")
    assert batch.errors[0] is None and batch.ok.tolist() == [0, 2]
    with pytest.raises(DivergenceError) as single:
        nlhinf.simulate(plants[1], regulator, horizon=HORIZON, dt=DT, disturbance=kick, state_bound=bound)
    assert single.value.time == err.time and single.value.component == err.component
    assert str(err) == f"run 1: {single.value}"
    assert np.array_equal(single.value.last_state, err.last_state)
    rows = batch.rows[1]
    assert 0 < rows < STEPS + 1 and rows == round(err.time / DT)
    assert np.isfinite(batch.q[1, :rows]).all() and np.isnan(batch.q[1, rows:]).all()
    assert np.all(np.abs(batch.v[1, :rows]) <= bound)
    with pytest.raises(DivergenceError, match="run 1"):
        batch[1]
    with pytest.raises(DivergenceError, match="run 1"):
        batch.raise_if_diverged()
    for i in (0, 2):
        _assert_same(nlhinf.simulate(plants[i], regulator, horizon=HORIZON, dt=DT, state_bound=bound), batch[i])


@pytest.mark.parametrize(
    "kwargs, exc, name",
    [
        (dict(plants=nlhinf.Plant()), TypeError, "plants"),
        (dict(plants=[]), ParameterError, "plants"),
        (dict(plants=[nlhinf.Plant(), "arm"]), TypeError, r"plants\[1\]"),
        (dict(plants=[nlhinf.Plant(), nlhinf.Plant(friction=nlhinf.LuGreFriction())]), TypeError, r"plants\[1\]"),
        (dict(controller=None), TypeError, "controller"),
        (dict(horizon=0.0105), ParameterError, "horizon"),
        (dict(dt=-1e-3), ParameterError, "dt"),
        (dict(control_every=0), ParameterError, "control_every"),
        (dict(q0=np.zeros(3)), ParameterError, "q0"),
        (dict(q0=np.zeros((3, 2))), ParameterError, "q0"),
        (dict(v0=[[np.nan, 0.0], [0.0, 0.0]]), ParameterError, "v0"),
        (dict(controller_state0=np.zeros(5)), ParameterError, "controller_state0"),
        (dict(disturbances=np.zeros(5)), ParameterError, "disturbances"),
        (dict(disturbances=[None]), ParameterError, "disturbances"),
        (dict(disturbances=[None, np.zeros((3, 6))]), ParameterError, r"disturbances\[1\]"),
        (dict(disturbances=[None, "w"]), TypeError, r"disturbances\[1\]"),
        (dict(state_bound=0.0), ParameterError, "state_bound"),
        (dict(threads=0), ParameterError, "threads"),
        (dict(threads=1.5), TypeError, "threads"),
    ],
)
def test_bad_arguments_name_the_argument(regulator, kwargs, exc, name):
    args = dict(plants=[nlhinf.Plant(), nlhinf.Plant().varied("+5%")], controller=regulator, horizon=0.01, dt=1e-3)
    args.update(kwargs)
    plants, ctrl = args.pop("plants"), args.pop("controller")
    with pytest.raises(exc, match=name):
        nlhinf.simulate_batch(plants, ctrl, **args)


def test_result_index_is_checked(plants, regulator):
    batch = nlhinf.simulate_batch(plants[:2], regulator, horizon=0.01, dt=1e-3)
    assert batch[-1].meta["run"] == 1
    with pytest.raises(ParameterError, match="i="):
        batch[2]
    with pytest.raises(TypeError, match="i="):
        batch[0.0]
    with pytest.raises(TypeError):
        batch[0][0]  # a single run has no runs to index


def test_core_binding_checks_its_arguments(regulator):
    core_ctrl = regulator._core
    plant = nlhinf.Plant()._core
    x0 = np.zeros((2, 6))
    ok = dict(plants=[plant, plant], controller=core_ctrl, x0=x0, dt=1e-3, steps=5)
    assert _core.simulate_batch(**ok)["x"].shape == (2, 6, 6)
    for bad, msg in [
        (dict(x0=np.zeros((3, 6))), "x0"),
        (dict(dt=0.0), "dt"),
        (dict(steps=-1), "steps"),
        (dict(control_every=0), "control_every"),
        (dict(threads=-1), "threads"),
        (dict(plants=[plant, 3]), r"plants\[1\]"),
        (dict(plants=[]), "plants"),
        (dict(controller=plant), "controller"),
        (dict(disturbances=[None]), "disturbances"),
        (dict(disturbances=[None, np.full(6, np.inf)]), r"disturbances\[1\]"),
        (dict(controller_state0=np.zeros((2, 5))), "controller_state0"),
        (dict(state_bound=-1.0), "state_bound"),
    ]:
        with pytest.raises((ValueError, TypeError), match=msg):
            _core.simulate_batch(**{**ok, **bad})


def test_the_refusals_name_the_argument_exactly_and_give_the_rule(regulator):
    plant = nlhinf.Plant()
    with pytest.raises(ParameterError) as err:
        nlhinf.simulate_batch([], regulator, horizon=0.01)
    assert err.value.name == "plants" and err.value.rule == "must hold at least one Plant"
    with pytest.raises(ParameterError) as err:
        nlhinf.simulate_batch([plant], regulator, horizon=0.01, v0=(0.0, 2.0), state_bound=1.0)
    assert err.value.name == "q0/v0/s0" and "state_bound=1" in err.value.rule
    with pytest.raises(ParameterError) as err:
        nlhinf.simulate_batch([plant], regulator, horizon=0.01, disturbances=np.zeros(5))
    assert err.value.name == "disturbances"
    with pytest.raises(ParameterError) as err:
        nlhinf.simulate(plant, regulator, horizon=0.01, v0=(0.0, 2.0), state_bound=1.0)
    assert err.value.name == "v0" and "state_bound=1" in err.value.rule
    nc = len(regulator.state_labels)
    with pytest.raises(ParameterError) as err:
        nlhinf.simulate(plant, regulator, horizon=0.01, controller_state0=np.full(nc, 2.0), state_bound=1.0)
    assert err.value.name == "controller_state0" and "state_bound=1" in err.value.rule
