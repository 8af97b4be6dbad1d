"""Every key of the tuning spec's schema lands in the Spec field it must set.

As for scenarios (tests/test_scenario_keys_round_trip.py): one file with a distinct value per
key, each field compared with what the file said and with the default (which must differ, else
an ignored key would pass); the schema is read from the loader's refusal of an unknown key. A
spec's seed stored under another key (the issue's example: [plants] seed vs [tuner] seed) fails
here, as the two seeds have different values.
"""

from __future__ import annotations

import ast
import re
import textwrap

import pytest

import nlhinf

SCENARIO = """
[robot]
m11 = 8.1
g1 = 70.4

[friction]
model = "dahl"
fv = [1.11, 1.21]
"""

MAIN = """
name = "round trip"

[requirements]
settling_time = 1.7
overshoot = 7.5
peak_torque = 61.0
final_error = 0.0041
band = 0.031
rest_speed = 0.017
noise_torque = 0.23
noise_rms = 0.00021
noise_horizon = 1.3
period_margin = 1.9

[plant]
scenario = "plant.toml"
torque_limit = [71.0, 53.0]

[target]
q_d = [0.43, -0.44]
q0 = [0.021, -0.022]

[plants]
corners = 0.037
random = 3
fraction = 0.027
seed = 19

[[case]]
name = "quiet"
w = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[[case]]
name = "loud"
w = [0.0011, 0.0012, 0.21, 0.22, 0.31, 0.32]

[simulation]
horizon = 3.5
dt = 0.0005
control_every = 2

[implementation]
delay = 2
counts_per_rev = 4096
noise_rms = 0.00013
jitter = 0.07
seed = 23

[tuner]
budget = 77
seed = 29
families = ["pid", "pd_gravity"]
"""

EXPECTED = {
    "": {"name": (lambda s: s.name, "round trip")},
    "requirements": {
        "settling_time": (lambda s: s.requirements.settling_time, 1.7),
        "overshoot": (lambda s: s.requirements.overshoot, 7.5),
        "peak_torque": (lambda s: s.requirements.peak_torque, 61.0),
        "final_error": (lambda s: s.requirements.final_error, 0.0041),
        "band": (lambda s: s.requirements.band, 0.031),
        "rest_speed": (lambda s: s.requirements.rest_speed, 0.017),
        "noise_torque": (lambda s: s.requirements.noise_torque, 0.23),
        "noise_rms": (lambda s: s.requirements.noise_rms, 0.00021),
        "noise_horizon": (lambda s: s.requirements.noise_horizon, 1.3),
        "period_margin": (lambda s: s.requirements.period_margin, 1.9),
    },
    "plant": {
        # the scenario file's arm and friction (its other coefficients stay the paper's)
        "scenario": (
            lambda s: (s.plant.arm.m11, s.plant.arm.g1, tuple(s.plant.friction.fv)),
            (8.1, 70.4, (1.11, 1.21)),
        ),
        "torque_limit": (lambda s: tuple(s.plant.torque_limit), (71.0, 53.0)),
    },
    "target": {
        "q_d": (lambda s: s.q_d, (0.43, -0.44)),
        "q0": (lambda s: s.q0, (0.021, -0.022)),
    },
    "plants": {
        "corners": (lambda s: s.corners, 0.037),
        "random": (lambda s: s.random, 3),
        "fraction": (lambda s: s.fraction, 0.027),
        "seed": (lambda s: s.seed, 19),
    },
    "case": {
        "name": (lambda s: tuple(c.name for c in s.cases), ("quiet", "loud")),
        "w": (lambda s: s.cases[1].w, (0.0011, 0.0012, 0.21, 0.22, 0.31, 0.32)),
    },
    "simulation": {
        "horizon": (lambda s: s.horizon, 3.5),
        "dt": (lambda s: s.dt, 0.0005),
        "control_every": (lambda s: s.control_every, 2),
    },
    "implementation": {
        "delay": (lambda s: s.implementation.delay, 2),
        "counts_per_rev": (lambda s: s.implementation.counts_per_rev, 4096),
        "noise_rms": (lambda s: s.implementation.noise_rms, 0.00013),
        "jitter": (lambda s: s.implementation.jitter, 0.07),
        "seed": (lambda s: s.implementation.seed, 23),
    },
    "tuner": {
        "budget": (lambda s: s.budget, 77),
        "seed": (lambda s: s.tuner_seed, 29),
        "families": (lambda s: s.families, ("pid", "pd_gravity")),
    },
}
# Round-tripped by files of their own: robot excludes scenario; [move] (tests/test_spec_move.py
# checks the resolved move; here its keys reach it).
ELSEWHERE = {"plant": {"robot"}}


def load(tmp_path, text, name="spec.toml"):
    (tmp_path / "plant.toml").write_text(textwrap.dedent(SCENARIO))
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return nlhinf.load_spec(path)


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    return load(tmp_path_factory.mktemp("spec"), MAIN)


@pytest.mark.parametrize("table, key", [(t, k) for t, keys in EXPECTED.items() for k in keys])
def test_each_key_of_the_file_sets_its_field(spec, table, key):
    read, value = EXPECTED[table][key]
    assert read(spec) == value


@pytest.mark.parametrize("table, key", [(t, k) for t, keys in EXPECTED.items() for k in keys])
def test_the_default_differs_from_the_files_value(table, key):
    read, value = EXPECTED[table][key]
    assert read(nlhinf.default_spec()) != value


def known_keys(tmp_path, table) -> set[str]:
    text = re.sub(rf"\n\[{table}\]\n", f"\n[{table}]\nno_such_key_here = 1\n", MAIN)
    assert text != MAIN
    with pytest.raises(nlhinf.SpecError) as info:
        load(tmp_path, text)
    m = re.search(r"known: (\[.*\])", str(info.value))
    assert m, str(info.value)
    return set(ast.literal_eval(m.group(1)))


@pytest.mark.parametrize(
    "table", ["requirements", "plant", "target", "plants", "simulation", "implementation", "tuner"]
)
def test_every_key_of_the_schema_is_round_tripped_here(tmp_path, table):
    covered = set(EXPECTED[table]) | ELSEWHERE.get(table, set())
    missing = known_keys(tmp_path, table) - covered
    assert not missing, f"[{table}] keys without a round trip: {sorted(missing)}"


def test_the_top_level_tables_are_those_round_tripped_here(tmp_path):
    with pytest.raises(nlhinf.SpecError) as info:
        load(tmp_path, MAIN + "\n[no_such_table]\nx = 1\n")
    known = set(ast.literal_eval(re.search(r"known: (\[.*\])", str(info.value)).group(1)))
    assert known <= set(EXPECTED) - {""} | {"name", "move"}, known


def test_the_move_keys_reach_the_move(tmp_path):
    s = load(tmp_path, MAIN.replace("[tuner]", "[move]\nduration = 1.9\n\n[tuner]"))
    assert s.move.duration == 1.9
    assert tuple(s.move.q0) == (0.021, -0.022) and tuple(s.move.q_d) == (0.43, -0.44)


def test_plant_robot_sets_the_robot(tmp_path):
    six = "[0.1, -0.2, 0.3, -0.1, 0.2, 0.05]"
    text = f"""
[plant]
robot = "ur5"

[target]
q_d = {six}
q0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[[case]]
name = "still"
w = {[0.0] * 18}
"""
    s = load(tmp_path, text)
    assert s.robot == "ur5"
    assert s.plant.dof == 6 and s.true_friction is not None  # the identified friction of the arm
    assert nlhinf.default_spec().robot is None
