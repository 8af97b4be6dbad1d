"""Implementation effects (issue #19 item 5, nlhinf.sim.implementation): each effect against an
independent construction, the one option set in every study, and hostile values refused cleanly.

- quantization: the controller receives exactly round(y·(N/2π))·(2π/N) of y = q + w0 (numpy),
  and replaying those measurements through a copy of the controller gives the applied torques;
- delay: the applied torque sequence is the replayed (undelayed) controller output shifted by d
  ticks, the equilibrium torque before;
- noise: y − q − w0 has the rms asked for (a χ² bound), the seed reproduces it, another seed
  does not, a batch's run i is the single run with seed + i;
- jitter: tick times within ±J·T of k·T, intervals within [(1 − 2J)T, (1 + 2J)T], and the plant
  integrated over the real intervals (DOP853 on the oracle's dynamics over the recorded times);
- the ideal option set leaves the loop bit-identical.
"""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import nlhinf
from nlhinf import Implementation, ParameterError, simulate, simulate_batch
from nlhinf.errors import CampaignError, ScenarioError, SpecError
from nlhinf.sim.implementation import KEYS
from nlhinf.study.scenario import scenario_from_dict
from oracle import reference as ref

Q_D = np.array(nlhinf.PAPER_Q_DESIRED)
TWO_PI = 2.0 * np.pi


def pd():
    return nlhinf.PDGravity(nlhinf.Plant(), Q_D, kp=300.0, kd=40.0)


def paper_regulator():
    return nlhinf.HinfRegulator(nlhinf.Problem.paper().synthesize(350.0))


def replay(controller, y, dt, every=1):
    """The torques a fresh copy of the controller computes from the measurements y at the tick rows
    (reset at the first), clipped to the paper plant's actuator (none: the default plant has none)."""
    twin = controller.copy()
    twin.reset(y[0])
    return np.array([np.array(twin.step(y[k], dt * every)) for k in range(0, len(y), every)])


# ----------------------------------------------------------------------------- quantization


@pytest.mark.parametrize("counts", [2**10, 2**14, 2**18])
def test_the_controller_receives_the_quantized_position_exactly(counts):
    w = np.concatenate([[3e-4, -2e-4], np.zeros(4)])  # a sensor bias: quantized with the position
    r = simulate(nlhinf.Plant(), pd(), horizon=0.5, implementation={"counts_per_rev": counts}, disturbance=w)
    raw = (r.q + w[:2]) * (counts / TWO_PI)
    assert np.all(np.abs(raw - np.floor(raw) - 0.5) > 1e-9)  # no ties: round-half rules agree
    expected = np.round(raw) * (TWO_PI / counts)
    assert np.array_equal(r.y, expected)  # exact: the same two products, the same rounding
    # and these are what the controller saw: replaying them gives the applied torques (no limit)
    assert np.array_equal(replay(pd(), r.y, r.dt), r.tau)


def test_quantization_changes_the_loop_and_stays_within_half_a_count():
    ideal = simulate(nlhinf.Plant(), pd(), horizon=0.5)
    coarse = simulate(nlhinf.Plant(), pd(), horizon=0.5, implementation=Implementation(counts_per_rev=2**10))
    step = TWO_PI / 2**10
    assert np.max(np.abs(coarse.y - coarse.q)) <= step / 2 * (1 + 1e-12)
    assert np.max(np.abs(coarse.q - ideal.q)) > 1e-5  # a coarse encoder is felt
    assert np.array_equal(ideal.y, ideal.q)


# ----------------------------------------------------------------------------- delay


@pytest.mark.parametrize("delay", [1, 2, 5])
@pytest.mark.parametrize("every", [1, 3])
def test_the_applied_torque_is_the_computed_one_shifted_by_the_delay(delay, every):
    ctrl = paper_regulator()
    plant = nlhinf.Plant(torque_limit=(40.0, 40.0))
    r = simulate(plant, ctrl, horizon=0.6, dt=1e-3 / every, control_every=every, implementation={"delay": delay})
    computed = np.clip(replay(ctrl, r.y, r.dt, every), -40.0, 40.0)
    idle = np.clip(ctrl.equilibrium_torque, -40.0, 40.0)
    ticks = r.tau[::every]
    assert np.array_equal(ticks[:delay], np.tile(idle, (delay, 1)))
    assert np.array_equal(ticks[delay:], computed[: len(ticks) - delay])
    assert np.array_equal(r.u, r.tau - ctrl.equilibrium_torque)
    # held between ticks
    for i in range(1, every):
        assert np.array_equal(r.tau[i::every], r.tau[::every][: len(r.tau[i::every])])


def test_one_sample_of_delay_slows_the_loop_down():
    ctrl = paper_regulator()
    ideal = simulate(nlhinf.Plant(), ctrl, horizon=1.0)
    late = simulate(nlhinf.Plant(), ctrl, horizon=1.0, implementation={"delay": 1})
    assert np.array_equal(late.tau[0], ctrl.equilibrium_torque)  # before the first computed torque
    assert np.array_equal(late.tau[1], ideal.tau[0])  # the first computed torque, one tick late
    assert not np.array_equal(late.x, ideal.x)


# ----------------------------------------------------------------------------- noise


def noise_of(r):
    return r.y - r.q


def test_the_sensor_noise_has_its_rms_and_is_reproduced_by_its_seed():
    rms, steps = 1e-4, 20000
    fx = Implementation(noise_rms=rms, seed=11)
    r = simulate(nlhinf.Plant(), pd(), horizon=steps * 1e-3, implementation=fx, q0=Q_D)
    n = noise_of(r)
    samples = n.size
    # the sample variance of N(0, σ²) has relative standard deviation √(2/N): 5 of them
    assert abs(np.mean(n**2) / rms**2 - 1.0) < 5 * math.sqrt(2.0 / samples)
    assert abs(np.mean(n)) < 5 * rms / math.sqrt(samples)
    assert abs(np.corrcoef(n[:, 0], n[:, 1])[0, 1]) < 5 / math.sqrt(steps)  # joints independent
    assert abs(np.corrcoef(n[:-1, 0], n[1:, 0])[0, 1]) < 5 / math.sqrt(steps)  # white
    again = simulate(nlhinf.Plant(), pd(), horizon=steps * 1e-3, implementation=fx, q0=Q_D)
    assert np.array_equal(again.y, r.y) and np.array_equal(again.x, r.x)
    other = simulate(nlhinf.Plant(), pd(), horizon=steps * 1e-3, implementation={"noise_rms": rms, "seed": 12}, q0=Q_D)
    assert np.max(np.abs(noise_of(other) - n)) > rms


def test_a_batch_run_draws_the_noise_of_its_own_seed():
    fx = Implementation(noise_rms=1e-4, counts_per_rev=2**16, delay=1, seed=5)
    plants = [nlhinf.Plant(), nlhinf.Plant().varied("+5%")]
    batch = simulate_batch(plants, pd(), horizon=0.3, implementation=fx, threads=2)
    for i, p in enumerate(plants):
        one = simulate(
            p,
            pd(),
            horizon=0.3,
            implementation=Implementation(noise_rms=1e-4, counts_per_rev=2**16, delay=1, seed=5 + i),
        )
        assert np.array_equal(batch[i].x, one.x) and np.array_equal(batch[i].y, one.y)
    given = simulate_batch(plants, pd(), horizon=0.3, implementation={"noise_rms": 1e-4}, seeds=[9, 9])
    # the same draws on two plants: y − q agrees to the round-off of adding them to different q
    assert np.allclose(given.y[0] - given.q[0], given.y[1] - given.q[1], rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------- jitter


def test_jittered_ticks_stay_within_their_bounds():
    J, T, every = 0.3, 1e-3, 2
    r = simulate(
        nlhinf.Plant(), pd(), horizon=2.0, dt=T / every, control_every=every, implementation={"jitter": J, "seed": 3}
    )
    ticks = r.sample_time[::every]
    k = np.arange(len(ticks))
    offset = ticks - k * T
    assert offset[0] == 0.0
    assert np.max(np.abs(offset)) <= J * T * (1 + 1e-9)
    assert np.max(np.abs(offset)) > 0.9 * J * T  # uniform on ±J·T: 1000 draws reach its ends
    intervals = np.diff(ticks)
    assert np.all(intervals >= (1 - 2 * J) * T * (1 - 1e-9)) and np.all(intervals <= (1 + 2 * J) * T * (1 + 1e-9))
    assert np.all(np.diff(r.sample_time) > 0)
    assert np.array_equal(r.t, np.arange(len(r.t)) * r.dt)  # t stays the nominal grid


def test_under_jitter_the_plant_is_integrated_over_the_real_intervals():
    plant = nlhinf.Plant()
    r = simulate(plant, pd(), horizon=0.4, implementation={"jitter": 0.25, "seed": 1})
    w = np.zeros(6)
    x = r.x[0].copy()
    for k in range(len(r.t) - 1):  # DOP853 over each real interval, the recorded torque held
        sol = solve_ivp(
            lambda _t, s, tau=r.tau[k]: ref.plant_rhs(plant, Q_D, s, tau, w),
            (r.sample_time[k], r.sample_time[k + 1]),
            x,
            method="DOP853",
            rtol=1e-11,
            atol=1e-13,
        )
        x = sol.y[:, -1]
    # RK4 at h ≈ 1 ms on this arm is accurate to ~1e-9 over 0.4 s; integrating the nominal 1 ms
    # instead of the real interval would be off by about v·J·T ≈ 1e-4
    assert np.max(np.abs(x - r.x[-1])) < 1e-7


def test_the_regulator_built_for_its_period_runs_under_jitter_told_the_nominal_period():
    ctrl = nlhinf.HinfRegulator(nlhinf.Problem.paper().synthesize(350.0), integrator="exponential", period=1e-3)
    r = simulate(nlhinf.Plant(), ctrl, horizon=0.5, implementation={"jitter": 0.2})
    assert np.all(np.isfinite(r.x))


# ----------------------------------------------------------------------------- the ideal loop


def test_the_ideal_option_set_leaves_the_loop_bit_identical():
    ctrl = paper_regulator()
    a = simulate(nlhinf.Plant(), ctrl, horizon=0.5)
    for fx in (None, Implementation(), {"delay": 0, "counts_per_rev": 0, "noise_rms": 0.0, "jitter": 0.0, "seed": 4}):
        b = simulate(nlhinf.Plant(), ctrl, horizon=0.5, implementation=fx)
        assert np.array_equal(a.x, b.x) and np.array_equal(a.tau, b.tau) and b.sample_time is None
        assert "implementation" not in b.meta


# ----------------------------------------------------------------------------- every study


def test_a_scenario_file_carries_the_implementation_and_writes_it_back():
    import tomllib

    from nlhinf.study.paper import run_case
    from nlhinf.study.scenario import scenario_to_toml

    s = scenario_from_dict({"implementation": {"delay": 1, "counts_per_rev": 2**18, "noise_rms": 1e-4}})
    assert s.implementation == Implementation(delay=1, counts_per_rev=2**18, noise_rms=1e-4)
    again = scenario_from_dict(tomllib.loads(scenario_to_toml(s)))
    assert again.implementation == s.implementation
    r = replace_horizon(s, 0.2)
    case = run_case(r)
    assert case.result.meta["implementation"]["delay"] == 1


def replace_horizon(s, horizon):
    from dataclasses import replace

    return replace(s, horizon=horizon)


def test_the_tuning_spec_and_a_campaign_take_the_implementation():
    import tomllib

    from nlhinf.study.campaign.spec import campaign_from_dict
    from nlhinf.tuning.spec import default_spec, spec_from_dict, spec_to_toml

    spec = spec_from_dict({"implementation": {"delay": 1, "jitter": 0.1}})
    assert spec.implementation == Implementation(delay=1, jitter=0.1)
    assert spec_from_dict(tomllib.loads(spec_to_toml(spec))).implementation == spec.implementation
    assert default_spec().implementation.ideal and "implementation" not in default_spec().to_dict()
    camp = campaign_from_dict({"campaign": {"runs": 2}, "implementation": {"noise_rms": 1e-4}})
    plan = camp.plan()
    assert plan.implementation == Implementation(noise_rms=1e-4)
    assert plan.description["implementation"]["noise_rms"] == 1e-4


# ----------------------------------------------------------------------------- hostile values


hostile = st.one_of(
    st.floats(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([-1, 0, 1, 2, 64, 65, 2**48, 2**48 + 1, 0.5, 0.4999999, -0.0, 1e-300, math.pi, 3.1416]),
    st.booleans(),
    st.text(max_size=5),
    st.lists(st.integers(), max_size=2),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=1),
)


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(sorted(KEYS) + ["delays", "Jitter"]), value=hostile)
def test_a_hostile_value_works_or_is_refused_naming_its_key(key, value):
    """In a scenario, a spec, a campaign and the API: a value works, or the error names the key."""
    try:
        fx = Implementation(**{key: value}) if key in KEYS else None
    except ParameterError as exc:
        assert exc.name == f"implementation.{key}" and exc.rule
        fx = "refused"
    except TypeError:
        pytest.fail("a wrong type must be a ParameterError naming the field")
    if fx is None:  # an unknown key
        fx = "refused"
    for error, reader in (
        (ScenarioError, lambda t: scenario_from_dict({"implementation": t})),
        (SpecError, lambda t: __import__("nlhinf.tuning.spec", fromlist=["x"]).spec_from_dict({"implementation": t})),
    ):
        try:
            reader({key: value})
            assert fx != "refused", f"{key} = {value!r} was accepted by a file but refused by the API"
        except error as exc:
            assert fx == "refused"
            assert re.search(rf"\[implementation\] '?{re.escape(key)}\b", str(exc)), str(exc)
    try:
        r = simulate(nlhinf.Plant(), pd(), horizon=0.01, implementation={key: value})
        assert fx != "refused" and np.all(np.isfinite(r.x))
    except ParameterError as exc:
        assert fx == "refused" and exc.name == f"implementation.{key}"
    except nlhinf.DivergenceError:  # a noise of radians rms may be a failed run, said as such
        assert key == "noise_rms" and value > 0.1


def test_a_campaign_names_the_key_of_a_bad_implementation():
    from nlhinf.study.campaign.spec import campaign_from_dict

    with pytest.raises(CampaignError, match=r"\[implementation\] jitter: must be < 0.5"):
        campaign_from_dict({"implementation": {"jitter": 0.5}})
    with pytest.raises(TypeError, match="implementation="):
        simulate(nlhinf.Plant(), pd(), horizon=0.01, implementation=[1, 2])
    with pytest.raises(ParameterError, match="seeds"):
        simulate_batch([nlhinf.Plant()], pd(), horizon=0.01, seeds=[1, 2])
    with pytest.raises(ParameterError, match=r"seeds\[0\]"):
        simulate_batch([nlhinf.Plant()], pd(), horizon=0.01, seeds=[-1])


def test_the_cli_refuses_a_bad_implementation_table_in_one_line(tmp_path, capsys):
    from nlhinf.cli import main

    path = tmp_path / "s.toml"
    path.write_text("[implementation]\ndelay = 1\njitter = 0.5\n")
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[implementation] jitter" in err[0] and "< 0.5" in err[0], err
    assert not (tmp_path / "out").exists()
    good = "[implementation]\ndelay = 1\ncounts_per_rev = 262144\nnoise_rms = 1e-4\n\n[simulation]\nhorizon = 0.2\n"
    path.write_text(good)
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 0
