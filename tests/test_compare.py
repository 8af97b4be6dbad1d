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
from nlhinf.tuning.tune import equilibrium_state

FAST = dict(mc=3, horizon=2.0, mc_horizon=1.0, l2_horizon=1.0)


@pytest.fixture(scope="module")
def tuned_file(tmp_path_factory):
    """Tuned designs of a quick version of the default spec (budget 6 per family)."""
    spec = replace(default_spec(), budget=6, horizon=2.0)
    results = [tune(None, spec, name) for name, _ in cmp.CONTENDERS[1:]]  # every tuned contender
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
    assert {p.name for p in out.iterdir()} == {
        "comparison.md",
        "comparison.json",
        "cases.png",
        "cases_first_2s.png",
        "monte_carlo.png",
    }
    data = json.loads((out / "comparison.json").read_text())
    keys = [k for k, _ in cmp.CONTENDERS]
    assert list(data["contenders"]) == keys
    assert set(data["cases"]) == {"case 1", "case 2 (+5 %)", "case 2 (−5 %)"}
    assert all(set(rows) == set(keys) for rows in data["cases"].values())
    assert set(data["l2_from_equilibrium"]) == set(keys) and set(data["sensor_noise_rms_torque"]) == set(keys)
    md = (out / "comparison.md").read_text()
    for _, label in cmp.CONTENDERS:
        assert label in md
    assert "## Conclusions" in md and "Where H∞ tuned (weighted, integral action) is best" in md
    assert "## Issue #10's targets" in md and "## Computational cost" in md
    for name in ("cases.png", "cases_first_2s.png", "monte_carlo.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_case_settling_time_matches_a_plain_recomputation(small):
    spec = default_spec()
    for c in small.contenders:
        run = nlhinf.simulate(
            spec.plant.varied("+5%"), c.controller, horizon=FAST["horizon"], q0=(0.0, 0.0), disturbance=np.full(6, 0.1)
        )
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
    run = nlhinf.simulate(
        default_spec().plant,
        c.controller,
        horizon=FAST["l2_horizon"],
        q0=(0.1, 0.3),
        disturbance=w,
        controller_state0=[0.1, 0.3],
    )
    G = np.asarray(nlhinf.TwoLinkArm().gravity(np.array([0.1, 0.3])))
    z2 = np.sum((run.tau[:-1] - G) ** 2) + 1.45**2 * np.sum((run.q[:-1] - [0.1, 0.3]) ** 2)
    assert small.l2["pd_gravity"]["experiments"]["pulse w1"] == pytest.approx(math.sqrt(z2 / np.sum(w**2)), rel=1e-12)


def test_the_equilibrium_state_is_an_equilibrium(small):
    plant = default_spec().plant
    for c in small.contenders:
        run = nlhinf.simulate(
            plant, c.controller, horizon=0.5, q0=(0.1, 0.3), controller_state0=equilibrium_state(c.controller)
        )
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
    assert set(params) == {k for k, _ in cmp.CONTENDERS[1:]}  # every tuned contender of the registry
    assert record["spec"]["tuner"]["budget"] == default_spec().budget
    for name, entry in record["families"].items():
        assert entry["evaluations"] == default_spec().budget, name
    # what the file says each design achieves is what evaluating it now gives
    from nlhinf.tuning import build, evaluate

    for name, p in params.items():
        ctrl = build(name, p, spec)
        ev = evaluate(ctrl, spec, p)
        assert ev.binding == record["families"][name]["binding"], name
        assert ev.meets_spec == record["families"][name]["meets_spec"], name
        for k, v in record["families"][name]["margins"].items():
            assert (v is None and ev.margins[k] == -math.inf) or ev.margins[k] == pytest.approx(v, rel=1e-9, abs=1e-12)


def _ours(result):
    return next(c for c in result.contenders if c.key == cmp.OURS)


def test_issue_targets_read_the_numbers(small):
    targets = {t["target"]: t for t in cmp.issue_targets(small)}
    assert len(targets) == 7
    ours = {name: rows["hinf_weighted"] for name, rows in small.cases.items()}
    c1 = ours["case 1"]
    mc = small.monte_carlo
    expect = {
        "case 1: 2 % settling time": (c1["settling_time"], 1.5),
        "case 1: overshoot": (c1["overshoot_pct"], 10.0),
        "case 1: final error abs(q − q_d)": (c1["final_error"], 1e-4),
        "case 2 (+5 %): final abs(q − q_d + w0)": (ours["case 2 (+5 %)"]["final_error"], 5e-3),
        "case 2 (−5 %): final abs(q − q_d + w0)": (ours["case 2 (−5 %)"]["final_error"], 5e-3),
        "Monte Carlo: worst IAE no worse than the tuned PID's": (
            max(mc["hinf_weighted"]["runs"]["iae"]),
            max(mc["pid"]["runs"]["iae"]),
        ),
    }
    for name, (value, limit) in expect.items():
        t = targets[name]
        assert t["value"] == value and t["limit"] == limit, name
        assert t["met"] == (value <= limit), name
        assert t["by"] == (None if t["met"] else value / limit), name
    mc = targets["Monte Carlo ±20 %: stable runs"]
    assert mc["value"] == small.monte_carlo["hinf_weighted"]["at_rest_fraction"] and mc["met"] == (mc["value"] == 1.0)
    # the horizon of the small comparison (2 s) is not the targets' 20 s: the report says so
    assert "measured at 2 s, not at the target's 20 s" in targets["case 1: overshoot"]["note"]
    # case 1's final error, recomputed from a plain run of the same controller
    run = nlhinf.simulate(default_spec().plant, _ours(small).controller, horizon=FAST["horizon"], q0=(0.0, 0.0))
    assert targets["case 1: final error abs(q − q_d)"]["value"] == pytest.approx(
        np.max(np.abs(run.q[-1] - [0.1, 0.3])), rel=1e-9
    )


def test_the_targets_statement_follows_the_numbers(small):
    import copy

    from nlhinf.study.compare_report import markdown

    good = copy.copy(small)
    good.cases = copy.deepcopy(small.cases)
    good.monte_carlo = copy.deepcopy(small.monte_carlo)
    good.settings = {**small.settings, "horizon": 20.0}
    ours = good.cases["case 1"]["hinf_weighted"]
    ours.update(settling_time=1.2, overshoot_pct=4.0, final_error=5e-5)
    for name in ("case 2 (+5 %)", "case 2 (−5 %)"):
        good.cases[name]["hinf_weighted"]["final_error"] = 1e-3
    mc = good.monte_carlo["hinf_weighted"]
    mc["at_rest_fraction"] = 1.0
    mc["runs"]["iae"] = [0.5 * v for v in good.monte_carlo["pid"]["runs"]["iae"]]
    assert all(t["met"] for t in good.targets())
    assert all(t["note"] == "" for t in good.targets()[:5])
    assert "**All 7 of issue #10's targets are met by H∞ tuned (weighted, integral action).**" in markdown(good)
    ours["overshoot_pct"] = 12.0
    mc["runs"]["iae"][1] = 2 * max(good.monte_carlo["pid"]["runs"]["iae"])
    text = markdown(good)
    assert "meets 5 of issue #10's 7 targets and misses 2:" in text
    assert "case 1: overshoot 12 % against ≤ 10 % (1.2× the limit)" in text
    assert "| case 1: overshoot | ≤ 10 % | 12 % | **no** |" in text
    assert "Monte Carlo: worst IAE no worse than the tuned PID's" in text and "the spec has no IAE requirement" in text
    assert "the spec requires ≤ 5 %" in text


def test_cost_and_where_ours_loses_are_reported(small):
    from nlhinf.study.compare_report import conclusions

    assert set(small.cost) == {k for k, _ in cmp.CONTENDERS}
    assert small.cost["hinf_weighted"]["states"] == 8 and small.cost["pd_gravity"]["states"] == 2
    assert small.cost["adrc"]["states"] == 6  # (ẑ1, ẑ2, ẑ3) per joint
    for k, c in small.cost.items():
        assert c["design_seconds"] >= 0 and c["case_1_run_seconds"] > 0, k
    lines = conclusions(small)
    assert any(line.startswith("Where H∞ tuned (weighted, integral action) loses") for line in lines)
    # the Monte Carlo distributions are ranked too, not only the 95th-percentile settling
    for measure in (
        "Monte Carlo median settling",
        "Monte Carlo 95th-percentile overshoot",
        "Monte Carlo 95th-percentile final error",
    ):
        assert any(measure in line for line in lines), measure
    assert any(line.startswith("Against the best tuned baseline on each measure") for line in lines)
    # the Monte Carlo's IAE up to 1 s uses the IAE's own rule: with 1 s runs it is the whole IAE
    for k, m in small.monte_carlo.items():
        np.testing.assert_allclose(m["runs"]["iae_first_second"], m["runs"]["iae"], rtol=1e-12, err_msg=k)
    iae_note = next(t["note"] for t in small.targets() if "IAE" in t["target"])
    assert "over the first 1 s ours is lower on" in iae_note
    data = small.summary()
    assert data["issue_10_targets"] == small.targets() and len(data["issue_10_targets"]) == 7
    assert set(data["computational_cost"]) == set(small.cost)


def test_a_loss_to_a_numerical_zero_is_not_given_a_ratio():
    from nlhinf.study.compare_report import _ratio

    # 0.16 mrad against a PID's 5e-17 rad of rounding: a ratio of 3e12 would say nothing
    assert "numerical zero" in _ratio(1.6e-4, 5e-17, True, "rad") and "×" not in _ratio(1.6e-4, 5e-17, True, "rad")
    assert _ratio(1.6e-4, 8e-5, True, "rad") == ", 2×"  # a real error keeps its ratio
    assert _ratio(0.5, 0.25, True, "s") == ", 2×"
    assert _ratio(1.25, 2.5e-6, True, "N m") == ", 5e+05×"  # only angles have a numerical zero
    assert _ratio(0.5, 1.0, False, "") == ", 2×"  # higher is better: best / ours


def test_cli_compare_writes_and_reports(tmp_path, tuned_file, capsys):
    out = tmp_path / "c"
    argv = [
        "compare",
        "--tuned",
        str(tuned_file),
        "--out",
        str(out),
        "--mc",
        "2",
        "--horizon",
        "1",
        "--mc-horizon",
        "1",
        "--l2-horizon",
        "1",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "PID tuned" in text and "wrote" in text
    assert "issue #10's targets for H∞ tuned (weighted, integral action):" in text
    # the settling table's columns line up, whatever the length of a contender's label
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("settling time"))
    table = lines[start : start + 1 + len(cmp.CONTENDERS)]
    assert [line.split("  ")[0].strip() for line in table[1:]] == [label for _, label in cmp.CONTENDERS]
    assert len({len(line) for line in table}) == 1, table
    # and the sampled-data margins follow, one row per contender, lined up
    start = next(i for i, line in enumerate(lines) if line.startswith("sampled data"))
    rows = lines[start + 1 : start + 1 + len(cmp.CONTENDERS)]
    assert [line.split("  ")[0].strip() for line in rows] == [label for _, label in cmp.CONTENDERS]
    assert len({len(line) for line in rows}) == 1, rows
    assert (out / "comparison.md").exists() and (out / "comparison.json").exists()


@pytest.mark.parametrize(
    "extra, where",
    [
        (["--tuned", "MISSING"], "no such tuned-designs file"),
        (["--tuned", "X", "--retune"], "--tuned"),
        (["--mc", "0"], "mc"),
        (["--horizon", "-1"], "horizon"),
        (["--horizon", "1.0005"], "horizon"),
        (["--mc-fraction", "1.5"], "mc_fraction"),
        (["--seed", "-3"], "seed"),
    ],
)
def test_cli_compare_errors_are_one_line_and_leave_nothing(tmp_path, capsys, extra, where):
    extra = [str(tmp_path / e) if e in ("MISSING", "X") else e for e in extra]
    out = tmp_path / "never"
    assert main(["compare", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert where in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_tuned_file_that_is_not_one(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    for text, where in (
        ("{not json", "not valid JSON: Expecting property name enclosed in double quotes (at line 1, column 2)"),
        ('{"format": "other"}', "not a tuned-designs file"),
        ('{"format": "nlhinf-tuned/1", "spec_toml": "[tuner]\\nbudget = 0\\n", "families": {}}', "[tuner] budget"),
    ):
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


def test_the_sampled_data_margins_of_every_contender_are_reported(small):
    # The numbers are nlhinf.analysis.sampled_data.analyze's (checked against closed forms and the
    # simulated loop in test_sampled_data); here: every contender has them, at the comparison's
    # period, the H∞ designs with their peak gain next to γ, and the report and conclusions show them.
    from nlhinf.study.compare_report import conclusions, sampled_markdown

    keys = [k for k, _ in cmp.CONTENDERS]
    assert list(small.sampled) == keys
    hinf = set(cmp.HINF_KEYS)
    for k, m in small.sampled.items():
        assert m["period"] == small.settings["dt"], k
        stable = m["spectral_radius"] < 1
        assert stable == (m["delay_margin"] >= 0), k
        assert (m["spectral_radius_delayed"] < 1) == (m["delay_margin"] >= 1), k
        if stable:
            assert m["largest_stable_period"] >= m["period"], k
        assert (m["peak_gain"] is not None) == (k in hinf) == (m["gamma"] is not None), k
    ours = _ours(small)
    assert small.sampled[cmp.OURS]["gamma"] == pytest.approx(ours.controller.gamma)
    section = sampled_markdown(small)
    assert section[1].startswith("## Sampled-data margins at the design period T = 1 ms")
    rows = [line for line in section if line.startswith("| ") and not line.startswith("| contender")]
    assert [r.split(" | ")[0][2:] for r in rows] == [c.label for c in small.contenders]
    assert all(r.count("—") == 3 for r, c in zip(rows, small.contenders) if c.key not in hinf)
    from nlhinf.study.compare_report import markdown

    assert "\n".join(section) in markdown(small)
    lines = conclusions(small)
    assert any("largest stable period with one extra sample of delay" in line for line in lines)
    assert any("delay margin" in line for line in lines)
    assert small.summary()["sampled_data_margins"].keys() == small.sampled.keys()


def test_the_as_implemented_rows_are_the_loop_as_implemented(small):
    """The realistic and 20 N m rows (issue #19) by a plain recomputation: the same loop simulated
    on its own with the documented effects, band settling by a plain loop, overshoot, chatter."""
    from nlhinf.study.compare_report import markdown

    spec = default_spec()
    fx = nlhinf.Implementation(delay=1, counts_per_rev=2**18, noise_rms=1e-4, seed=0)  # run 0 of its batch
    weak = replace(spec.plant, torque_limit=(20.0, 20.0))
    q_d = np.array([0.1, 0.3])
    for c in small.contenders:
        for row, plant, effects in (("realistic", spec.plant, fx), ("20 N m actuator", weak, None)):
            run = nlhinf.simulate(plant, c.controller, horizon=FAST["horizon"], q0=(0.0, 0.0), implementation=effects)
            got = small.implemented[row][c.key]
            settle, over = 0.0, 0.0
            for j, step in enumerate((0.1, 0.3)):
                outside = [k for k in range(len(run.t)) if abs(run.q[k, j] - q_d[j]) > 0.02 * step]
                if outside:
                    settle = max(settle, math.inf if outside[-1] == len(run.t) - 1 else run.t[outside[-1] + 1])
                over = max(over, 100.0 * max(0.0, float(np.max(run.q[:, j] - q_d[j]))) / step)
            assert got["settling_time"] == settle, (row, c.key)
            assert got["overshoot_pct"] == pytest.approx(over, rel=1e-12, abs=1e-12), (row, c.key)
            tail = run.tau[len(run.tau) // 2 : -1]
            chatter = float(np.max(np.std(tail, axis=0)))  # rms about the mean
            assert got["torque_rms"] == pytest.approx(chatter, rel=1e-9, abs=1e-15), (row, c.key)
            assert got["peak_tau"] <= (20.0 if plant is weak else 40.0)
    md = markdown(small)
    assert "## As implemented" in md and "20 N m actuator, realistic" in md
    assert small.summary()["as_implemented"].keys() == small.implemented.keys()
