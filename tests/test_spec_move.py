"""Specs with a point-to-point move and a built-in robot: parsing, errors naming the key, the
round trip through TOML, and the tuner's score of a tracking controller against a direct run."""

from __future__ import annotations

import math

import numpy as np
import pytest

import nlhinf
from nlhinf.analysis.metrics import response_metrics
from nlhinf.control.tracking import Move, Tracking
from nlhinf.tuning.spec import SpecError, spec_from_dict, spec_to_toml
from nlhinf.tuning.tune import evaluate

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib


def _spec(**move):
    return spec_from_dict(
        {"move": move or {"duration": 0.5}, "case": [{"name": "quiet", "w": [0.0] * 6}], "plants": {"corners": 0.0}}
    )


def test_spec_move_is_read_and_written_back():
    spec = _spec()
    assert spec.move == Move(spec.q0, spec.q_d, 0.5)
    again = spec_from_dict(tomllib.loads(spec_to_toml(spec)))
    assert again.move == spec.move and again.to_dict() == spec.to_dict()


def test_spec_auto_move_is_timed_on_the_nominal_model():
    spec = _spec(duration="auto", velocity_fraction=1.0)
    assert spec.move == Move.timed(spec.plant, spec.q0, spec.q_d, velocity_fraction=1.0)


@pytest.mark.parametrize(
    "data, match",
    [
        ({"move": {"duration": 0}}, r"\[move\] duration"),
        ({"move": {"length": 1.0}}, r"\[move\] 'length': unknown key"),
        ({"move": 3}, r"\[move\]: expected a table"),
        ({"plant": {"robot": "kuka"}}, r"\[plant\] robot: expected one of 'panda', 'ur5'"),
        ({"plant": {"robot": "ur5", "scenario": "x.toml"}}, r"\[plant\] robot: give \[plant\] scenario or robot"),
    ],
)
def test_spec_errors_name_the_key(data, match):
    with pytest.raises(SpecError, match=match):
        spec_from_dict(data)


def test_the_tuner_scores_the_tracking_loop_it_would_run():
    """evaluate() of a PD + gravity on a spec with a move equals response_metrics of a direct
    simulate of Tracking(pd, move) on the nominal true plant (the same C++ loop: equal exactly)."""
    spec = _spec()
    pd = nlhinf.PDGravity(spec.plant, spec.q_d, kp=[300.0, 100.0], kd=[30.0, 10.0])
    ev = evaluate(pd, spec)
    true = spec.true_plants()[0][1]
    run = nlhinf.simulate(true, Tracking(pd, spec.move), horizon=spec.horizon, q0=spec.q0, state_bound=1e4)
    m = response_metrics(run, spec.q0, band=spec.requirements.band)
    assert ev.values["settling_time"] == pytest.approx(float(np.max(m["settling_time"])), abs=0.0)
    assert ev.values["overshoot"] == pytest.approx(float(np.max(m["overshoot_pct"])), abs=0.0)
    assert math.isfinite(ev.values["noise_torque"])


def _cli(capsys, *argv):
    from nlhinf.cli import main

    code = main([str(a) for a in argv])
    _, err = capsys.readouterr()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return code, err


def test_compare_spec_cli_refuses_bad_input_in_one_line(tmp_path, capsys):
    out = tmp_path / "o"
    code, err = _cli(capsys, "compare", "--spec", tmp_path / "missing.toml", "--out", out)
    assert code == 2 and "missing.toml" in err
    bad = tmp_path / "bad.toml"
    bad.write_text('[move]\nduration = "soon"\n')
    code, err = _cli(capsys, "compare", "--spec", bad, "--out", out)
    assert code == 2 and "[move] duration" in err
    code, err = _cli(capsys, "compare", "--spec", bad, "--out", out, "--mc", "-1")
    assert code == 2 and "--mc" in err
    assert not out.exists()


def test_robot_spec_reads_back_and_runs_the_true_friction():
    """docs/robots/ur5_spec.toml: designs on the fitted Dahl model, true plants with the sigmoid,
    the URDF's efforts as the actuator limits; written and read back unchanged (what a tuned file keeps)."""
    from pathlib import Path

    from nlhinf.tuning.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "docs" / "robots" / "ur5_spec.toml")
    ex = nlhinf.robot_example("ur5")
    assert spec.robot == "ur5" and spec.plant.friction == ex.model.friction
    assert all(p.friction == ex.plant.friction for _, p in spec.true_plants())
    np.testing.assert_array_equal(spec.plant.limits, ex.plant.arm.effort_limit)
    assert spec.move == Move.timed(ex.model, spec.q0, spec.q_d)
    again = spec_from_dict(tomllib.loads(spec_to_toml(spec)))
    assert again.to_dict() == spec.to_dict() and again.move == spec.move


def test_compare_spec_rows_match_direct_runs(tmp_path):
    """compare_spec on the 2-DOF arm with a move (one family, budget 2, 3 Monte Carlo plants): the
    move's measures equal a direct simulate of Tracking on the true plant, the tracking IAE a
    numpy sum of |q − r(t)|; the files are written once and not replaced without replace=True."""
    from nlhinf.study.spec_compare import compare_spec
    from nlhinf.tuning.tune import build

    spec = spec_from_dict(
        {
            "move": {"duration": 0.5},
            "case": [{"name": "quiet", "w": [0.0] * 6}],
            "plants": {"corners": 0.0},
            "tuner": {"budget": 2, "families": ["pd_gravity"]},
            "simulation": {"horizon": 2.0},
        }
    )
    result = compare_spec(spec, mc=3, seed=5)
    row = result.rows["pd_gravity"]
    c = build("pd_gravity", result.params["pd_gravity"], spec)
    run = nlhinf.simulate(spec.true_plants()[0][1], Tracking(c, spec.move), horizon=2.0, q0=spec.q0, state_bound=1e4)
    m = response_metrics(run, spec.q0, band=spec.requirements.band)
    assert row["settling_time"] == float(np.max(m["settling_time"]))
    r = spec.move.at(run.t)[0]
    assert row["tracking_iae"] == pytest.approx(float(np.max(np.abs(run.q - r)[:-1].sum(axis=0) * 1e-3)), rel=1e-12)
    assert 0 <= row["mc_stable"] <= 3 and result.mc_runs == 3
    # the sampled-data margins are the 2-DOF comparison's, for the same controller and period
    from types import SimpleNamespace

    from nlhinf.study.compare import sampled_data_margins

    ref = sampled_data_margins([SimpleNamespace(key="pd", controller=c)], spec.plant, spec.period)["pd"]
    for k in ("largest_stable_period", "largest_stable_period_delayed", "delay_margin"):
        assert row[k] == ref[k], k
    assert ref["delay_margin"] >= 0  # a stable loop at the spec's period: the columns are not "unstable"
    result.write(tmp_path / "out")
    assert (tmp_path / "out" / "comparison.md").read_text().count("| PD + gravity |") == 1
    assert (tmp_path / "out" / "move.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(Exception, match="comparison"):
        result.write(tmp_path / "out")
