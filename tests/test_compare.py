"""nlhinf compare: it writes its files (small, fast settings), all or nothing; its numbers agree
with independent recomputations (a case's settling time by a plain loop, an L2 ratio by hand);
the committed tuned designs belong to the default spec; bad arguments give named errors."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

import nlhinf
from nlhinf.cli import main
from nlhinf.study import compare as cmp
from nlhinf.tuning import default_spec, load_spec, spec_to_toml, tune
from nlhinf.tuning.record import DEFAULT_TUNED, load_tuned, tuned_record

FAST = dict(mc=3, horizon=2.0, mc_horizon=1.0, l2_horizon=1.0)


@pytest.fixture(scope="module")
def tuned_file(tmp_path_factory):
    """Tuned designs of a quick version of the default spec (budget 6 per family)."""
    spec = replace(default_spec(), budget=6, horizon=2.0)
    results = [tune(None, spec, name) for name in ("hinf_paper", "pid", "pd_gravity", "friction_observer")]
    path = tmp_path_factory.mktemp("tuned") / "tuned.json"
    path.write_text(json.dumps(tuned_record(results, "test fixture")))
    return path


@pytest.fixture(scope="module")
def small(tuned_file):
    return cmp.compare(tuned=tuned_file, **FAST)


def test_compare_writes_its_files(tmp_path, small):
    out = tmp_path / "cmp"
    written = small.write(out)
    assert sorted(p.name for p in written) == sorted(p.name for p in out.iterdir())
    assert {p.name for p in out.iterdir()} == {"comparison.md", "comparison.json", "cases.png", "cases_first_2s.png",
                                               "monte_carlo.png"}
    data = json.loads((out / "comparison.json").read_text())
    keys = [k for k, _ in cmp.CONTENDERS]
    assert list(data["contenders"]) == keys
    assert set(data["cases"]) == {"case 1", "case 2 (+5 %)", "case 2 (−5 %)"}
    assert all(set(rows) == set(keys) for rows in data["cases"].values())
    assert set(data["l2_from_equilibrium"]) == set(keys) and set(data["sensor_noise_rms_torque"]) == set(keys)
    md = (out / "comparison.md").read_text()
    for _, label in cmp.CONTENDERS:
        assert label in md
    assert "## Conclusions" in md and "Where an H∞ design is best" in md
    for name in ("cases.png", "cases_first_2s.png", "monte_carlo.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_case_settling_time_matches_a_plain_recomputation(small):
    spec = default_spec()
    for c in small.contenders:
        run = nlhinf.simulate(spec.plant.varied("+5%"), c.controller, horizon=FAST["horizon"], q0=(0.0, 0.0),
                              disturbance=np.full(6, 0.1))
        target = np.array([0.1, 0.3]) - 0.1
        worst = 0.0
        for j, step in enumerate((0.1, 0.3)):
            outside = [k for k in range(len(run.t)) if abs(run.q[k, j] - target[j]) > 0.02 * step]
            if outside:
                worst = max(worst, math.inf if outside[-1] == len(run.t) - 1 else run.t[outside[-1] + 1])
        assert small.cases["case 2 (+5 %)"][c.key]["settling_time"] == worst, c.key
        np.testing.assert_array_equal(small.trajectories["case 2 (+5 %)"][c.key].x, run.x)


def test_an_l2_ratio_by_hand(small):
    # the w1-pulse experiment of PD + gravity: √(Σ|z|² dt / Σ|w|² dt), z = [τ − G(q_d); 1.45 (q − q_d)]
    c = next(c for c in small.contenders if c.key == "pd_gravity")
    dt, steps = 1e-3, int(FAST["l2_horizon"] / 1e-3)
    w = cmp.l2_disturbances(dt, steps, 2, cmp.L2_AMPLITUDE, 0)["pulse w1"]
    run = nlhinf.simulate(default_spec().plant, c.controller, horizon=FAST["l2_horizon"], q0=(0.1, 0.3), disturbance=w,
                          controller_state0=[0.1, 0.3])
    G = np.asarray(nlhinf.TwoLinkArm().gravity(np.array([0.1, 0.3])))
    z2 = np.sum((run.tau[:-1] - G) ** 2) + 1.45**2 * np.sum((run.q[:-1] - [0.1, 0.3]) ** 2)
    assert small.l2["pd_gravity"]["experiments"]["pulse w1"] == pytest.approx(math.sqrt(z2 / np.sum(w**2)), rel=1e-12)


def test_the_equilibrium_state_is_an_equilibrium(small):
    plant = default_spec().plant
    for c in small.contenders:
        run = nlhinf.simulate(plant, c.controller, horizon=0.5, q0=(0.1, 0.3),
                              controller_state0=cmp.equilibrium_state(c.controller))
        assert np.max(np.abs(run.u)) < 1e-12, c.key
        assert np.max(np.abs(run.e)) < 1e-12, c.key


def test_monte_carlo_plants_skip_refused_draws_and_are_seeded():
    base = nlhinf.Plant(torque_limit=40.0)
    plants, used, skipped = cmp.monte_carlo_plants(base, 30, seed=5, fraction=0.2)
    assert len(plants) == 30 and used[0] >= 5
    assert sorted(used + skipped) == list(range(5, 5 + len(used) + len(skipped)))
    for p, s in zip(plants, used):
        assert p == base.varied("random", seed=s, fraction=0.2)
    for s in skipped:
        with pytest.raises(nlhinf.ParameterError):
            base.varied("random", seed=s, fraction=0.2)


def test_writing_is_all_or_nothing(tmp_path, small, monkeypatch):
    from nlhinf.study import compare_report

    def broken(result):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(compare_report, "monte_carlo_figure", broken)
    with pytest.raises(RuntimeError):
        small.write(tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir()] == []


def test_the_committed_tuned_designs_belong_to_the_default_spec():
    spec, params, record = load_tuned(DEFAULT_TUNED)
    assert spec == default_spec()
    assert set(params) >= {"hinf_paper", "pid", "pd_gravity", "friction_observer"}
    assert record["spec"]["tuner"]["budget"] == default_spec().budget
    for name, entry in record["families"].items():
        assert entry["evaluations"] == default_spec().budget, name
    # what the file says each design achieves is what evaluating it now gives
    from nlhinf.tuning import build, evaluate

    for name, p in params.items():
        ev = evaluate(build(name, p, spec), spec, p)
        assert ev.binding == record["families"][name]["binding"], name
        assert ev.meets_spec == record["families"][name]["meets_spec"], name
        for k, v in record["families"][name]["margins"].items():
            assert (v is None and ev.margins[k] == -math.inf) or ev.margins[k] == pytest.approx(v, rel=1e-9, abs=1e-12)


def test_cli_compare_writes_and_reports(tmp_path, tuned_file, capsys):
    out = tmp_path / "c"
    argv = ["compare", "--tuned", str(tuned_file), "--out", str(out), "--mc", "2", "--horizon", "1",
            "--mc-horizon", "1", "--l2-horizon", "1"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "PID tuned" in text and "wrote" in text
    assert (out / "comparison.md").exists() and (out / "comparison.json").exists()


@pytest.mark.parametrize("extra, where", [
    (["--tuned", "MISSING"], "no such tuned-designs file"),
    (["--tuned", "X", "--retune"], "--tuned"),
    (["--mc", "0"], "mc"),
    (["--horizon", "-1"], "horizon"),
    (["--horizon", "1.0005"], "horizon"),
    (["--mc-fraction", "1.5"], "mc_fraction"),
    (["--seed", "-3"], "seed"),
])
def test_cli_compare_errors_are_one_line_and_leave_nothing(tmp_path, capsys, extra, where):
    extra = [str(tmp_path / e) if e in ("MISSING", "X") else e for e in extra]
    out = tmp_path / "never"
    assert main(["compare", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert where in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_tuned_file_that_is_not_one(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    for text, where in (("{not json", "not JSON"), ('{"format": "other"}', "not a tuned-designs file"),
                        ('{"format": "nlhinf-tuned/1", "spec_toml": "[tuner]\\nbudget = 0\\n", "families": {}}',
                         "[tuner] budget")):
        bad.write_text(text)
        assert main(["compare", "--tuned", str(bad), "--out", str(tmp_path / "o")]) == 2
        assert where in capsys.readouterr().err


def test_spec_toml_of_the_record_reads_back(tuned_file, tmp_path):
    spec, params, record = load_tuned(tuned_file)
    (tmp_path / "s.toml").write_text(record["spec_toml"])
    assert load_spec(tmp_path / "s.toml") == spec
    assert spec_to_toml(spec) == record["spec_toml"]


def test_retune_runs_the_same_tuner(tmp_path):
    result = cmp.compare(retune=True, budget=3, **FAST)
    assert result.provenance["tuned"].startswith("on the fly") and result.provenance["budget"] == 3
    assert [c.key for c in result.contenders] == [k for k, _ in cmp.CONTENDERS]


def test_bad_python_arguments_are_named():
    with pytest.raises(TypeError, match="tuned"):
        cmp.compare(tuned=123, **FAST)
    with pytest.raises(TypeError, match="mc"):
        cmp.compare(mc=True)
    with pytest.raises(nlhinf.ParameterError, match="dt"):
        cmp.compare(dt=0.0)
    from nlhinf.analysis.metrics import response_metrics

    run = nlhinf.simulate(nlhinf.Plant(), nlhinf.PDGravity(nlhinf.Plant(), (0.1, 0.3), kp=10.0, kd=1.0), horizon=0.01)
    with pytest.raises(nlhinf.ParameterError, match="q0"):
        response_metrics(run, (0.0, 0.0, 0.0))
    with pytest.raises(nlhinf.ParameterError, match="band"):
        response_metrics(run, (0.0, 0.0), band=1.5)
    with pytest.raises(TypeError, match="result"):
        response_metrics("run", (0.0, 0.0))
