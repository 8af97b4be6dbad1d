"""nlhinf.tune and ``nlhinf tune``: a feasible spec is met (checked by re-simulating the design and
measuring it independently), an infeasible one names its binding requirement, every family gets
the same optimizer and budget, a new family plugs in, and bad specs and arguments give named
errors (the CLI: one line, exit code 2, no traceback)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

import nlhinf
from nlhinf.cli import main
from nlhinf.tuning import (
    FAMILIES,
    Case,
    Family,
    Parameter,
    Requirements,
    Spec,
    SpecError,
    default_spec,
    get_family,
    load_spec,
    modal_gains,
    register_family,
    spec_from_dict,
    spec_to_toml,
    tune,
)
from nlhinf.tuning import evaluate as evaluate_spec

Q_D = (0.1, 0.3)


def small_spec(**requirements) -> Spec:
    """Nominal plant only, case 1 and a disturbed case, 3 s: quick to evaluate."""
    req = dict(settling_time=2.0, overshoot=20.0, peak_torque=40.0, final_error=5e-3)
    req.update(requirements)
    return Spec(
        name="test",
        plant=nlhinf.Plant(torque_limit=40.0),
        requirements=Requirements(**req),
        corners=0.0,
        cases=(Case("still", (0.0,) * 6), Case("pushed", (0.0, 0.0, 0.5, 0.5, 0.0, 0.0))),
        horizon=3.0,
        budget=30,
        families=("pd_gravity",),
    ).checked()


def independent_measures(run, q0, q_d, w0, band):
    """Settling (2 % of the step around q_d − w0), overshoot [%], final error and peak |τ|, by plain loops."""
    target = np.asarray(q_d) - np.asarray(w0)
    settle, over, final = 0.0, 0.0, 0.0
    for j in range(2):
        step = abs(q_d[j] - q0[j])
        tol = band * step
        last_out = None
        for k in range(len(run.t)):
            if abs(run.q[k, j] - target[j]) > tol:
                last_out = k
        if last_out is not None:
            settle = max(settle, math.inf if last_out == len(run.t) - 1 else run.t[last_out + 1])
        sign = 1.0 if q_d[j] >= q0[j] else -1.0
        over = max(over, max(0.0, max((run.q[:, j] - target[j]) * sign)) / step * 100)
        final = max(final, abs(run.q[-1, j] - target[j]))
    return settle, over, final, float(np.max(np.abs(run.tau)))


def test_a_feasible_spec_is_met_and_the_design_really_meets_it():
    spec = small_spec()
    result = tune(None, spec, "pd_gravity")
    assert result.meets_spec, result.summary()
    assert result.evaluations == spec.budget
    assert all(result.margins[k] >= 0 for k in ("settling_time", "overshoot", "peak_torque", "final_error", "stable"))
    # Re-simulate the returned controller on each run (single runs, the plants without a limit as
    # the tuner's) and measure with plain loops: every requirement holds.
    for label, plant, case in spec.runs():
        run = nlhinf.simulate(
            plant, result.controller, horizon=spec.horizon, dt=spec.dt, q0=spec.q0, disturbance=case.disturbance
        )
        settle, over, final, peak = independent_measures(run, spec.q0, spec.q_d, case.w[:2], spec.requirements.band)
        assert settle <= spec.requirements.settling_time, label
        assert over <= spec.requirements.overshoot, label
        assert final <= spec.requirements.final_error, label
        assert peak <= 40.0 + 1e-9, label
        # and the tuner's own reported worst values are these maxima
        assert result.best.values["settling_time"] >= settle - 1e-12
    gains = result.gains
    assert set(gains) >= {"kp", "kd", "tf"}
    # the gains are the modal formula of the reported parameters (module docstring of families)
    m = np.diag(np.asarray(nlhinf.TwoLinkArm().mass(np.array(Q_D))))
    w, z = gains["omega"], gains["zeta"]
    np.testing.assert_allclose(gains["kp"], m * w**2, rtol=1e-12)
    np.testing.assert_allclose(gains["kd"], 2 * z * w * m, rtol=1e-12)


def test_an_infeasible_settling_time_is_named_as_the_binding_requirement():
    # 0.3 rad on joint 2 in 0.02 s would need q̈ ≥ 2·0.3/0.02² = 1500 rad/s², but 40 N m on
    # m22 = 0.62 kg m² gives at most ~65 rad/s² (joint 1 coupling aside): impossible.
    spec = small_spec(settling_time=0.02)
    result = tune(None, replace(spec, budget=15), "pd_gravity")
    assert not result.meets_spec
    assert result.binding == "settling_time"
    assert result.best.violated[0] == "settling_time"
    assert result.best.values["settling_time"] > 0.02
    assert "does NOT meet" in result.summary() and "binding requirement: settling_time" in result.summary()


def test_an_infeasible_noise_limit_binds():
    # 1e-6 N m rms from 1e-4 rad of sensor noise needs |u/y| ≤ 0.01 N m/rad: no PD that settles does that
    spec = replace(small_spec(noise_torque=1e-6, noise_rms=1e-4), budget=15).checked()
    result = tune(None, spec, "pd_gravity")
    assert result.binding == "noise_torque"
    assert result.best.values["noise_torque"] > 1e-6


def test_an_unreachable_period_margin_binds_and_is_the_analysed_one():
    # stable up to 2 s with one more sample of delay: no PD on this arm does that (its loops turn at
    # 5-50 ms). The reported value is the full analysis's largest stable period with one extra
    # sample of delay (whose loop is checked against closed forms and the simulated loop in
    # test_sampled_data), to the two bisections' 1 %.
    from nlhinf.analysis import sampled_data as sd

    spec = replace(small_spec(period_margin=2000.0), budget=15).checked()
    result = tune(None, spec, "pd_gravity")
    assert result.binding == "period_margin" and not result.meets_spec
    value = result.best.values["period_margin"]
    assert 1.0 < value < 2000.0
    assert result.best.margins["period_margin"] == pytest.approx(value / 2000.0 - 1.0, rel=1e-12)
    full = sd.analyze(result.controller, spec.plant, period=spec.period, t_max=1.0, max_delay=1)
    assert value * spec.period == pytest.approx(full.largest_stable_period_delayed, rel=2e-2)  # both bisected: 1 % each
    assert "period_margin" in result.summary() and "at least 2000" in result.summary()


def test_the_designs_are_built_for_the_specs_period():
    # a period belongs to a design (formulation §11): the tuner builds the weighted H∞ design for
    # dt·control_every, and the baselines run at whatever period they are stepped at
    from nlhinf.tuning import build

    spec = replace(small_spec(), dt=5e-4, control_every=4).checked()
    assert spec.period == pytest.approx(2e-3)
    point = {"u": 0.0033, "e": 21.0, "v": 1.0, "i": 10.0, "noise": 1e-2, "friction": 30.0}
    reg = build("hinf_weighted", point, spec)
    assert reg.period == pytest.approx(2e-3)
    with pytest.raises(nlhinf.ParameterError, match="dt"):
        reg.step((0.0, 0.0), 1e-3)


def test_every_family_gets_the_same_budget_and_a_monotone_history():
    spec = replace(small_spec(), budget=12)
    for name in ("pd_gravity", "pid", "friction_observer", "hinf_paper"):
        r = tune(None, spec, name)
        assert r.evaluations == 12, name
        assert len(r.history) == 12
        assert all(b <= a for a, b in zip(r.history, r.history[1:])), name
        assert r.best.objective == r.history[-1]
        assert r.to_dict()["budget"] == 12


def test_same_seed_same_design_and_evaluate_scores_like_the_tuner():
    spec = replace(small_spec(), budget=12)
    a, b = tune(None, spec, "pid"), tune(None, spec, "pid", seed=0)
    assert a.best.params == b.best.params
    again = evaluate_spec(a.controller, spec, a.best.params)
    assert again.objective == a.best.objective
    assert again.margins == a.best.margins


def test_the_paper_h_infinity_family_cannot_meet_the_default_requirements():
    # The paper's unit input weights give nearly passive designs (issue #10): whatever ρ, ε, v̄, γ/γ*
    # a small search finds, case 2 does not settle near q_d − w0 within the horizon.
    spec = replace(small_spec(), budget=10)
    r = tune(None, spec, "hinf_paper")
    assert not r.meets_spec
    assert r.binding in ("settling_time", "overshoot", "final_error")
    assert r.gains["gamma"] > r.gains["gamma_star"]


def test_a_new_family_plugs_in_with_one_definition():
    def build(p, ctx):
        g = modal_gains(ctx, p["omega"], 1.0)
        return nlhinf.PDGravity(ctx.plant, ctx.q_d, kp=g["kp"], kd=g["kd"], tf=0.005, torque_limit=ctx.torque_limit)

    fam = register_family(
        Family(
            name="test_pd_critically_damped", label="PD ζ = 1", parameters=(Parameter("omega", 2.0, 60.0),), build=build
        )
    )
    try:
        r = tune(None, replace(small_spec(), budget=10), "test_pd_critically_damped")
        assert r.evaluations == 10 and r.family is fam
        assert r.gains == {"omega": r.best.params["omega"]}
        assert get_family("test_pd_critically_damped") is fam
    finally:
        del FAMILIES["test_pd_critically_damped"]


def test_tune_takes_a_problem_or_a_plant():
    spec = replace(small_spec(), budget=6)
    problem = nlhinf.Problem(nlhinf.Plant(), (0.05, 0.2))
    r = tune(problem, spec, "pd_gravity")
    np.testing.assert_array_equal(r.controller.q_d, [0.05, 0.2])
    np.testing.assert_array_equal(r.controller.torque_limit, [40.0, 40.0])  # the spec's actuator
    r = tune(nlhinf.Plant(torque_limit=30.0), spec, "pd_gravity")
    np.testing.assert_array_equal(r.controller.torque_limit, [30.0, 30.0])


@pytest.mark.parametrize(
    "kwargs, exc, name",
    [
        (dict(family="nope"), nlhinf.ParameterError, "family"),
        (dict(budget=0), nlhinf.ParameterError, "budget"),
        (dict(budget=2.5), TypeError, "budget"),
        (dict(seed=-1), nlhinf.ParameterError, "seed"),
    ],
)
def test_bad_arguments_are_named(kwargs, exc, name):
    with pytest.raises(exc, match=name):
        tune(None, small_spec(), **{"family": "pd_gravity", **kwargs})
    with pytest.raises(TypeError, match="problem_or_plant"):
        tune("plant", small_spec())
    with pytest.raises(TypeError, match="spec"):
        tune(None, 42)


# ------------------------------------------------------------------------------ spec files


def write(tmp_path, text, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_the_default_spec_round_trips_through_toml(tmp_path):
    spec = default_spec()
    again = load_spec(write(tmp_path, spec_to_toml(spec)))
    assert again == spec
    assert spec.requirements.settling_time == 1.2 and spec.requirements.final_error == 3e-3
    assert [name for name, _ in spec.true_plants()] == [
        "nominal",
        "+5%",
        "-5%",
        "arm +5%, friction -5%",
        "arm -5%, friction +5%",
    ]
    assert len(spec.runs()) == 10


@pytest.mark.parametrize(
    "text, where",
    [
        ("[requirments]\nsettling_time = 1.0\n", "requirments"),
        ("[requirements]\nsettle = 1.0\n", "settle"),
        ("[requirements]\nsettling_time = 'fast'\n", "[requirements] settling_time"),
        ("[requirements]\nsettling_time = -1.0\n", "[requirements] settling_time"),
        ("[requirements]\novershoot = true\n", "[requirements] overshoot"),
        ("[requirements]\nband = 1.5\n", "[requirements] band"),
        ("[requirements]\nnoise_torque = -1.0\n", "[requirements] noise_torque"),
        ("[requirements]\nperiod_margin = 0.5\n", "[requirements] period_margin"),
        ("[requirements]\nperiod_margin = -3.0\n", "[requirements] period_margin"),
        ("[requirements]\nperiod_margin = inf\n", "[requirements] period_margin"),
        ("[requirements]\nperiod_margin = '3x'\n", "[requirements] period_margin"),
        ("[target]\nq_d = [0.1]\n", "[target] q_d"),
        ("[target]\nq_d = [0.1, nan]\n", "[target] q_d"),
        ("[plants]\ncorners = 1.5\n", "[plants] corners"),
        ("[plants]\nrandom = 2.5\n", "[plants] random"),
        ("[plants]\nrandom = -1\n", "[plants] random"),
        ("[[case]]\nname = 'x'\nw = [0.1, 0.1]\n", "[case] w"),
        ("[[case]]\nname = 'x'\nwind = 3\n", "wind"),
        ("case = 3\n", "[[case]]"),
        ("[simulation]\nhorizon = 1.0005\ndt = 0.001\n", "[simulation] horizon"),
        ("[simulation]\ncontrol_every = 0\n", "[simulation] control_every"),
        ("[tuner]\nbudget = 0\n", "[tuner] budget"),
        ("[tuner]\nfamilies = ['pid', 'lqr']\n", "[tuner] families"),
        ("[tuner]\nfamilies = 'pid'\n", "[tuner] families"),
        ("[plant]\ntorque_limit = -40.0\n", "[plant] torque_limit"),
        ("[plant]\nscenario = 'missing.toml'\n", "[plant] scenario"),
        ("name = 3\n", "name"),
        ("this is not toml", "not valid TOML"),
    ],
)
def test_bad_spec_files_raise_spec_error_naming_the_key(tmp_path, text, where):
    with pytest.raises(SpecError) as info:
        load_spec(write(tmp_path, text))
    assert where in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_empty_and_binary_spec_files(tmp_path):
    with pytest.raises(SpecError, match="no such spec file"):
        load_spec(tmp_path / "absent.toml")
    with pytest.raises(SpecError, match="folder"):
        load_spec(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(SpecError, match="UTF-8"):
        load_spec(tmp_path / "bin.toml")
    assert load_spec(write(tmp_path, "")) == default_spec()  # every key optional
    with pytest.raises(SpecError, match="at least one case"):
        spec_from_dict({"case": []})


def test_a_spec_with_a_scenario_plant(tmp_path):
    write(tmp_path, "[robot]\nm11 = 9.0\n[friction]\nfc = [4.0, 1.0]\n", "plant.toml")
    spec = load_spec(write(tmp_path, "[plant]\nscenario = 'plant.toml'\ntorque_limit = 35.0\n"))
    assert spec.plant.arm.m11 == 9.0 and spec.plant.friction.fc == (4.0, 1.0)
    assert spec.plant.limits.tolist() == [35.0, 35.0]
    assert all(p.torque_limit is None for _, p in spec.true_plants())  # the tuner sees requested torques


# ------------------------------------------------------------------------------ the command


def test_cli_tune_writes_the_designs_and_prints_margins(tmp_path, capsys):
    spec_file = write(tmp_path, spec_to_toml(replace(small_spec(), budget=8, families=("pd_gravity", "pid"))))
    out = tmp_path / "tuned.json"
    assert main(["tune", str(spec_file), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "PD + gravity" in text and "PID" in text and "binding requirement" in text
    record = json.loads(out.read_text())
    assert record["format"] == "nlhinf-tuned/1"
    assert set(record["families"]) == {"pd_gravity", "pid"}
    assert record["families"]["pid"]["evaluations"] == 8
    assert record["produced_by"].startswith("nlhinf tune")
    assert load_spec(write(tmp_path, record["spec_toml"], "again.toml")) == load_spec(spec_file)


def test_cli_tune_family_and_print_spec(tmp_path, capsys):
    spec_file = write(tmp_path, spec_to_toml(replace(small_spec(), budget=5)))
    assert main(["tune", str(spec_file), "--family", "pid", "--budget", "5"]) == 0
    assert "PID" in capsys.readouterr().out
    assert main(["tune", "--print-spec"]) == 0
    printed = capsys.readouterr().out
    assert load_spec(write(tmp_path, printed, "printed.toml")) == default_spec()


@pytest.mark.parametrize(
    "argv, where",
    [
        (["tune", "MISSING.toml"], "no such spec file"),
        (["tune", "--family", "lqr", "--budget", "1"], "family"),
        (["tune", "--budget", "0", "--family", "pid"], "budget"),
    ],
)
def test_cli_tune_errors_are_one_line_with_exit_code_2(tmp_path, capsys, argv, where):
    argv = [a if a != "MISSING.toml" else str(tmp_path / a) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert where in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_cli_tune_bad_spec_file(tmp_path, capsys):
    bad = write(tmp_path, "[requirements]\nsettling_time = 'soon'\n")
    assert main(["tune", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "[requirements] settling_time" in err and "Traceback" not in err


def test_cli_tune_output_that_cannot_be_written(tmp_path, capsys):
    spec_file = write(tmp_path, spec_to_toml(replace(small_spec(), budget=2)))
    assert main(["tune", str(spec_file), "--out", str(tmp_path)]) == 2  # a folder, not a file
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err
