"""Every key of the campaign file's schema lands in the Campaign field it must set.

As for scenarios and specs: one file with a distinct value per key, each field compared with
what the file said and with the default; the schema of each fixed table is read from the
loader's refusal of an unknown key. The scenario tables of a campaign file go through the
scenario loader (tests/test_scenario_keys_round_trip.py); two of their keys are checked here to
show they reach the campaign's scenario.
"""

from __future__ import annotations

import re
import textwrap

import pytest

import nlhinf

MAIN = """
[campaign]
name = "round trip"
runs = 37
seed = 11
chunk_runs = 9

[controller]
type = "pid"
kp = [301.0, 302.0]
ki = [41.0, 42.0]
kd = [21.0, 22.0]
tf = 0.013

[initial]
q = [0.031, -0.032]

[simulation]
horizon = 0.7

[uncertain]
"*" = "±4%"
"arm.m11" = { pct = 7 }
"friction.fc" = { dist = "normal", sigma_pct = 2, pct = 6 }
"initial.q[1]" = { range = [-0.02, 0.03] }

[[disturbances]]
kind = "step"
channel = "w1"
joints = [1]
amplitude = [0.1, 0.4]
at = [0.2, 0.3]
name = "kick"

[[disturbances]]
kind = "sinusoid"
channel = "w2"
amplitude = 0.05
frequency = [0.5, 2.5]

[[disturbances]]
kind = "noise"
channel = "w0"
amplitude = [0.0, 0.002]
band = [1.5, 30.0]

[[disturbances]]
kind = "constant"
channel = "w1"
joints = [0]
amplitude = [0.2, 0.6]

[metrics]
settling_band = 0.03
settling_tol = 0.001
rho = 1.9

[failure]
final_error = 0.011
"peak_tau[1]" = 57.0

[summary]
worst = 4
rank_by = "final_error"

[worst_case]
metric = "overshoot_pct"
population = 12
generations = 7
seeded_from = 3
seed = 13
tol = 0.002
"""


def load(tmp_path, text=MAIN):
    path = tmp_path / "c.toml"
    path.write_text(textwrap.dedent(text))
    return nlhinf.load_campaign(path)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    return load(tmp_path_factory.mktemp("campaign"))


def test_campaign_controller_metrics_summary_and_worst_case_keys(campaign):
    c = campaign
    default = nlhinf.Campaign()
    got = {
        "name": c.name,
        "runs": c.runs,
        "seed": c.seed,
        "chunk_runs": c.chunk_runs,
        "settling_band": c.settling_band,
        "settling_tol": c.settling_tol,
        "rho": c.rho,
        "worst": c.worst,
        "rank_by": c.rank_by,
    }
    expected = {
        "name": "round trip",
        "runs": 37,
        "seed": 11,
        "chunk_runs": 9,
        "settling_band": 0.03,
        "settling_tol": 0.001,
        "rho": 1.9,
        "worst": 4,
        "rank_by": "final_error",
    }
    assert got == expected
    for key, value in expected.items():
        assert getattr(default, key) != value, key
    wc = c.worst_case
    got_wc = {k: getattr(wc, k) for k in ("metric", "population", "generations", "seeded_from", "seed", "tol")}
    expected_wc = {
        "metric": "overshoot_pct",
        "population": 12,
        "generations": 7,
        "seeded_from": 3,
        "seed": 13,
        "tol": 0.002,
    }
    assert got_wc == expected_wc
    default_wc = type(wc)()  # WorstCaseOptions' defaults
    for key, value in expected_wc.items():
        assert getattr(default_wc, key) != value, key
    assert c.failure == {"final_error": 0.011, "peak_tau[1]": 57.0}


def test_controller_keys(campaign):
    assert campaign.controller == "pid"
    p = campaign.controller_params
    assert tuple(p["kp"]) == (301.0, 302.0) and tuple(p["ki"]) == (41.0, 42.0) and tuple(p["kd"]) == (21.0, 22.0)
    assert p["tf"] == 0.013


def test_the_scenario_tables_reach_the_campaigns_scenario(campaign):
    assert campaign.scenario.q0 == (0.031, -0.032)
    assert campaign.scenario.horizon == 0.7


def test_uncertain_keys(campaign):
    par = campaign.parameters
    assert set(par) == {"*", "arm.m11", "friction.fc", "initial.q[1]"}
    assert par["*"].pct == 4 and par["*"].dist == "uniform"
    assert par["arm.m11"].pct == 7
    assert par["friction.fc"].dist == "normal" and par["friction.fc"].sigma_pct == 2 and par["friction.fc"].pct == 6
    assert (par["initial.q[1]"].lo, par["initial.q[1]"].hi) == (-0.02, 0.03)
    # and the knobs of the plan: the most specific pattern wins
    plan = campaign.plan()
    box = {k.name: (k.lo, k.hi) for k in plan.knobs}
    m11 = nlhinf.Plant().arm.m11
    assert box["arm.m11"] == pytest.approx((m11 * 0.93, m11 * 1.07), rel=1e-12)
    m22 = nlhinf.Plant().arm.m22
    assert box["arm.m22"] == pytest.approx((m22 * 0.96, m22 * 1.04), rel=1e-12)
    assert box["initial.q[1]"] == (-0.02, 0.03)


def test_disturbance_keys(campaign):
    step, sine, noise, const = campaign.disturbances
    assert type(step).__name__ == "StepDisturbance"
    assert (step.channel, tuple(step.joints), tuple(step.amplitude), tuple(step.at), step.name) == (
        "w1",
        (1,),
        (0.1, 0.4),
        (0.2, 0.3),
        "kick",
    )
    assert type(sine).__name__ == "SinusoidDisturbance"
    assert (sine.channel, tuple(sine.amplitude), tuple(sine.frequency)) == ("w2", (0.05, 0.05), (0.5, 2.5))
    assert type(noise).__name__ == "NoiseDisturbance"
    assert (noise.channel, tuple(noise.amplitude), tuple(noise.band)) == ("w0", (0.0, 0.002), (1.5, 30.0))
    assert type(const).__name__ == "ConstantDisturbance"
    assert (const.channel, tuple(const.joints), tuple(const.amplitude)) == ("w1", (0,), (0.2, 0.6))


def schema_keys(tmp_path, table) -> set[str]:
    text = re.sub(rf"\n\[{table}\]\n", f"\n[{table}]\nno_such_key_here = 1\n", MAIN)
    assert text != MAIN
    with pytest.raises(nlhinf.CampaignError) as info:
        load(tmp_path, text)
    m = re.search(r"expected one of (.*)$", str(info.value))
    assert m, str(info.value)
    return {k.strip() for k in m.group(1).split(",")}


COVERED = {
    "campaign": {"name", "runs", "seed", "chunk_runs"},
    "metrics": {"settling_band", "settling_tol", "rho"},
    "summary": {"worst", "rank_by"},
    "worst_case": {"metric", "population", "generations", "seeded_from", "seed", "tol"},
    "controller": {"type", "kp", "ki", "kd", "tf", "torque_limit", "anti_windup", "tt", "gravity"},
}


@pytest.mark.parametrize("table", ["campaign", "metrics", "summary", "worst_case", "controller"])
def test_every_key_of_the_schema_is_round_tripped_here(tmp_path, table):
    missing = schema_keys(tmp_path, table) - COVERED[table]
    assert not missing, f"[{table}] keys without a round trip: {sorted(missing)}"


DISTURBANCE_KEYS = {  # kind -> the keys round-tripped in test_disturbance_keys (entry of MAIN)
    "step": (1, {"kind", "channel", "joints", "amplitude", "at", "name"}),
    "sinusoid": (2, {"kind", "channel", "joints", "amplitude", "frequency", "name"}),
    "noise": (3, {"kind", "channel", "joints", "amplitude", "band", "name"}),
    "constant": (4, {"kind", "channel", "joints", "amplitude", "name"}),
}


@pytest.mark.parametrize("kind", sorted(DISTURBANCE_KEYS))
def test_the_disturbance_keys_of_the_schema(tmp_path, kind):
    entry, covered = DISTURBANCE_KEYS[kind]
    parts = MAIN.split("[[disturbances]]")
    parts[entry] = parts[entry].replace(f'kind = "{kind}"', f'kind = "{kind}"\nno_such_key_here = 1')
    with pytest.raises(nlhinf.CampaignError) as info:
        load(tmp_path, "[[disturbances]]".join(parts))
    msg = str(info.value)
    assert f"entry {entry}: no_such_key_here" in msg, msg
    accepted = {k.strip() for k in re.search(r"expected one of (.*)$", msg).group(1).split(",")}
    assert accepted <= covered, sorted(accepted - covered)
    # joints and name of the entries that do not give them: every joint, no name
    if kind in ("sinusoid", "noise"):
        d = load(tmp_path).disturbances[entry - 1]
        assert d.joints is None and d.name is None
