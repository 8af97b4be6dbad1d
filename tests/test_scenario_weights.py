"""Scenario files that express the weighted H∞ design: [design.weights] (scalar or per joint,
also inline), gamma_factor, and the regulator's options in [controller] (initial_estimate,
friction_compensation, anti_windup, torque_limit). A file's design is the API's design of the
same numbers; the run of ``nlhinf simulate`` is the API's run; files round-trip through
scenario_to_toml; every bad key gives a ScenarioError naming it (CLI: exit 2, one line)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import nlhinf
from nlhinf.cli import main
from nlhinf.study.paper import run_case
from nlhinf.study.scenario import ScenarioError, load_scenario, scenario_to_toml

Q_D = (0.1, 0.3)
WEIGHTS = {"u": 0.0033, "e": 21.0, "v": 1.0, "i": 10.0, "noise": 1.5e-3, "torque": 0.2, "friction": 300.0}

WEIGHTED = """
[robot]
torque_limit = 40.0

[controller]
type = "hinf"
initial_estimate = "measurement"

[design]
gamma_factor = 2.0

[design.weights]
u = 0.0033
e = 21.0
v = 1.0
i = 10.0
noise = 1.5e-3
torque = 0.2
friction = 300.0

[simulation]
horizon = 0.5
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def weighted(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("w"), WEIGHTED)
    return load_scenario(path)


def test_the_file_is_the_api_weighted_design(weighted):
    s = weighted
    assert s.weights == nlhinf.Weights(**WEIGHTS) and s.gamma_factor == 2.0
    assert s.initial_estimate == "measurement" and not s.friction_compensation and s.anti_windup
    reg = s.make_controller()
    api = nlhinf.weighted_regulator(nlhinf.Plant(torque_limit=40.0), Q_D, {**WEIGHTS, "gamma_factor": 2.0})
    assert reg.integral and len(reg.state_labels) == 8
    np.testing.assert_array_equal(reg.P, api.P)
    np.testing.assert_array_equal(reg.Z, api.Z)
    assert reg.gamma == api.gamma
    np.testing.assert_array_equal(reg.torque_limit, [40.0, 40.0])
    assert reg.initial_estimate == "measurement" and reg.anti_windup
    # the same closed loop, step by step
    a = run_case(s, reg).result
    b = nlhinf.simulate(nlhinf.Plant(torque_limit=40.0), api, horizon=0.5)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.tau, b.tau)
    # the initial estimate at the measurement: ê(0) = y(0) − q_d = −q_d, the rest 0
    np.testing.assert_array_equal(a.controller_state[0], [-0.1, -0.3] + [0.0] * 6)


def test_simulate_cli_runs_the_weighted_scenario(tmp_path, weighted):
    path = write(tmp_path, WEIGHTED)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    data = np.load(out / "trajectory.npz")
    run = run_case(weighted).result
    np.testing.assert_array_equal(data["q"], run.q)
    np.testing.assert_array_equal(data["tau"], run.tau)


def test_per_joint_and_inline_weights_and_defaults(tmp_path):
    per_joint = WEIGHTED.replace("e = 21.0", "e = [21.0, 30.0]").replace("u = 0.0033", "u = [0.0033, 0.004]")
    s = load_scenario(write(tmp_path, per_joint))
    assert s.weights.e == (21.0, 30.0) and s.weights.u == (0.0033, 0.004)
    np.testing.assert_array_equal(s.problem().joint_weights.e, [21.0, 30.0])
    inline = (
        "[robot]\ntorque_limit = 40.0\n[design]\ngamma_factor = 2.0\nweights = {"
        + ", ".join(f"{k} = {v!r}" for k, v in WEIGHTS.items())
        + "}\n"
    )
    t = load_scenario(write(tmp_path, inline, "inline.toml"))
    assert t.weights == nlhinf.Weights(**WEIGHTS)
    # weights without gamma or gamma_factor: γ = 2 γ*; keys left out are the paper's, e left out is ρ
    u = load_scenario(write(tmp_path, "[design]\nrho = 3.0\n[design.weights]\ni = 5.0\n", "few.toml"))
    assert u.gamma_factor == 2.0
    jw = u.problem().joint_weights
    np.testing.assert_array_equal(jw.e, [3.0, 3.0])
    np.testing.assert_array_equal(jw.i, [5.0, 5.0])
    np.testing.assert_array_equal(jw.noise, [1.0, 1.0])
    # gamma_factor on the paper's problem: γ = factor·γ*
    p = load_scenario(write(tmp_path, "[design]\ngamma_factor = 3.0\n", "paper.toml"))
    d = p.design()
    star = p.problem().gamma_iteration().gamma_star
    assert d.gamma == pytest.approx(3.0 * star, rel=1e-12)


def test_controller_options_act(tmp_path):
    text = WEIGHTED.replace(
        'initial_estimate = "measurement"',
        'initial_estimate = "zero"\nfriction_compensation = true\nanti_windup = false\ntorque_limit = [20.0, 10.0]',
    )
    s = load_scenario(write(tmp_path, text))
    reg = s.make_controller()
    assert reg.initial_estimate == "zero" and reg.friction_compensation and not reg.anti_windup
    np.testing.assert_array_equal(reg.torque_limit, [20.0, 10.0])
    r = run_case(s, reg).result
    assert np.max(np.abs(r.tau[:, 0])) <= 20.0 and np.max(np.abs(r.tau[:, 1])) <= 10.0
    assert np.max(np.abs(r.tau[:, 0])) == 20.0  # the step asks for more: it is clipped there
    np.testing.assert_array_equal(r.controller_state[0], np.zeros(8))
    # no limit at all (inf) in the controller, and a limit for PD + gravity
    s = load_scenario(
        write(
            tmp_path,
            WEIGHTED.replace("[robot]\ntorque_limit = 40.0\n", "").replace(
                'type = "hinf"', 'type = "hinf"\ntorque_limit = inf'
            ),
            "inf.toml",
        )
    )
    assert s.torque_limit == math.inf and np.all(np.isinf(s.make_controller().torque_limit))
    pd = load_scenario(
        write(
            tmp_path,
            '[controller]\ntype = "pd_gravity"\nkp = 500.0\nkd = 50.0\ntorque_limit = 7.5\n'
            "[simulation]\nhorizon = 0.2\n",
            "pd.toml",
        )
    )
    r = run_case(pd).result
    assert np.max(np.abs(r.tau)) == 7.5


def test_integral_action_makes_the_controller_state_4n(tmp_path):
    ok = load_scenario(write(tmp_path, WEIGHTED + "[initial]\nxi = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.0]\n"))
    assert ok.xi0 == (0.0,) * 6 + (0.01, 0.0)
    with pytest.raises(ScenarioError, match=r"\[initial\] xi: expected a list of 8 numbers"):
        load_scenario(write(tmp_path, WEIGHTED + "[initial]\nxi = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n", "six.toml"))


@pytest.mark.parametrize(
    "text",
    [
        WEIGHTED,
        WEIGHTED.replace("gamma_factor = 2.0", "gamma = 60000.0").replace("e = 21.0", "e = [21.0, 25.0]"),
        WEIGHTED.replace(
            'initial_estimate = "measurement"',
            "friction_compensation = true\nanti_windup = false\ntorque_limit = [30.0, inf]",
        ),
        "[design]\nrho = 2.0\ngamma_factor = 1.5\n[design.weights]\ni = 4.0\ndelta = 0.001\n",
        '[controller]\ntype = "pd_gravity"\nkp = [500.0, 100.0]\nkd = 50.0\ntorque_limit = 9.0\n',
    ],
)
def test_round_trip(tmp_path, text):
    s = load_scenario(write(tmp_path, text))
    again = load_scenario(write(tmp_path, scenario_to_toml(s), "again.toml"))
    assert replace(again, name=s.name) == s
    assert scenario_to_toml(again) == scenario_to_toml(s)


@pytest.mark.parametrize(
    "text, words",
    [
        ("[design.weights]\nnoise = -1.0\n", "[design] weights.noise: must be > 0"),
        ("[design.weights]\nu = 0.0\n", "[design] weights.u: must be > 0"),
        ("[design.weights]\ni = [1.0, -2.0]\n", "[design] weights.i: every entry must be >= 0"),
        ("[design.weights]\ne = [1.0, 2.0, 3.0]\n", "[design] weights.e: expected a list of 2 numbers"),
        ('[design.weights]\nfriction = "lots"\n', "[design] weights.friction: expected a number"),
        ("[design.weights]\ndelta = 2.0\n", "[design] weights.delta: must be in (0, 1]"),
        ("[design.weights]\ndelta = [0.01, 0.01]\n", "[design] weights.delta: expected a number"),
        ("[design.weights]\nbogus = 1.0\n", "[design] weights.'bogus': unknown key"),
        ('[design]\nweights = "tuned"\n', "[design] weights: expected a table of weights"),
        ("[design]\nrho = 2.0\n[design.weights]\ne = 3.0\n", "[design] weights.e: the error weight is given twice"),
        ("[design]\ngamma = 400.0\ngamma_factor = 2.0\n", "[design] gamma_factor: give gamma"),
        ("[design]\ngamma_factor = 0.9\n", "[design] gamma_factor: must be in [1.001, 1e6]"),
        ("[design]\ngamma_factor = true\n", "[design] gamma_factor: expected a number"),
        ('[controller]\ninitial_estimate = "guess"\n', "[controller] initial_estimate: expected one of 'zero'"),
        ('[controller]\nfriction_compensation = "yes"\n', "[controller] friction_compensation: expected true or false"),
        ("[controller]\nanti_windup = 1\n", "[controller] anti_windup: expected true or false"),
        ("[controller]\ntorque_limit = -1.0\n", "[controller] torque_limit: must be > 0"),
        ("[controller]\ntorque_limit = nan\n", "[controller] torque_limit: must be > 0"),
        (
            "[controller]\ntorque_limit = [1.0, 2.0, 3.0]\n",
            "[controller] torque_limit: expected a number or a list of 2",
        ),
        ("[controller]\ntorque_limit = [1.0, 0.0]\n", "[controller] torque_limit[1]: must be > 0"),
        (
            '[controller]\ntype = "pd_gravity"\nkp = 1.0\nkd = 1.0\ninitial_estimate = "zero"\n',
            '[controller] initial_estimate: only for type = "hinf"',
        ),
    ],
)
def test_bad_keys_are_named(tmp_path, capsys, text, words):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert words in str(info.value)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_regulator_too_fast_for_the_controller_period_is_a_named_failure(tmp_path, capsys):
    # this design's fastest regulator mode is ~780 1/s: fine at 1 ms, too fast for RK4 at
    # dt·control_every = 10 ms (|λ|·T ≈ 7.8 > 2)
    text = WEIGHTED + "control_every = 10\n"
    path = write(tmp_path, text)
    s = load_scenario(path)
    with pytest.raises(nlhinf.errors.RegulatorTooFastError, match="controller period 0.01 s"):
        s.make_controller()
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "too fast" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
