"""Every key of the scenario file's schema lands in the Scenario field it must set.

One file gives every key a value of its own (distinct from every other key's and from the
default), each field is then compared with what the file said; keys that exclude each other
(``Fd``/``s``, ``gamma``/``gamma_factor``, ``duration``/the fractions, the friction models, the
controller kinds) get files of their own. The schema itself is read from the loader's own refusal
of an unknown key ("expected one of ..."), so a key added to the schema without a round trip here
fails :func:`test_every_key_of_the_schema_is_round_tripped_here`.
"""

from __future__ import annotations

import re
import textwrap

import pytest

import nlhinf

MAIN = """
[robot]
m11 = 8.1
m12 = 0.71
m22 = 0.63
b = 0.53
g1 = 70.4
g2 = 12.3
torque_limit = [391.0, 137.0]

[friction]
model = "dahl"
fv = [1.11, 1.21]
sigma1 = [101.0, 102.0]
fc = [2.31, 2.41]

[controller]
type = "pid"
kp = [301.0, 302.0]
ki = [41.0, 42.0]
kd = [21.0, 22.0]
tf = 0.013
torque_limit = [381.0, 133.0]
anti_windup = "conditional"
tt = 0.17
gravity = "target"

[design]
rho = 1.61
gamma = 351.0
eps = 0.71
v_bar = 0.061

[target]
q_d = [0.41, -0.42]

[initial]
q = [0.031, -0.032]
v = [0.051, -0.052]
s = [0.0071, -0.0072]
xi = [0.1, 0.2, 0.3, 0.4, 0.5]

[disturbance]
w0 = [0.0011, 0.0012]
w1 = [0.21, 0.22]
w2 = [0.31, 0.32]

[variation]
kind = "random"
seed = 17
fraction = 0.043

[simulation]
horizon = 2.7
dt = 0.0005
control_every = 3
state_bound = 777.0

[move]
velocity_fraction = 0.37
torque_fraction = 0.49

[implementation]
delay = 2
counts_per_rev = 4096
noise_rms = 0.00013
jitter = 0.07
seed = 23
"""

# table -> key -> (how to read the field from the Scenario, the value the file gave)
EXPECTED = {
    "robot": {
        "m11": (lambda s: s.plant.arm.m11, 8.1),
        "m12": (lambda s: s.plant.arm.m12, 0.71),
        "m22": (lambda s: s.plant.arm.m22, 0.63),
        "b": (lambda s: s.plant.arm.b, 0.53),
        "g1": (lambda s: s.plant.arm.g1, 70.4),
        "g2": (lambda s: s.plant.arm.g2, 12.3),
        "torque_limit": (lambda s: s.plant.torque_limit, (391.0, 137.0)),
    },
    "friction": {
        "model": (lambda s: type(s.plant.friction).__name__, "DahlFriction"),
        "fv": (lambda s: s.plant.friction.fv, (1.11, 1.21)),
        "sigma1": (lambda s: s.plant.friction.sigma1, (101.0, 102.0)),
        "fc": (lambda s: s.plant.friction.fc, (2.31, 2.41)),
    },
    "controller": {
        "type": (lambda s: s.controller, "pid"),
        "kp": (lambda s: s.controller_params["kp"], (301.0, 302.0)),
        "ki": (lambda s: s.controller_params["ki"], (41.0, 42.0)),
        "kd": (lambda s: s.controller_params["kd"], (21.0, 22.0)),
        "tf": (lambda s: s.controller_params["tf"], 0.013),
        "torque_limit": (lambda s: s.controller_params["torque_limit"], (381.0, 133.0)),
        "anti_windup": (lambda s: s.controller_params["anti_windup"], "conditional"),
        "tt": (lambda s: s.controller_params["tt"], 0.17),
        "gravity": (lambda s: s.controller_params["gravity"], "target"),
    },
    "design": {
        "rho": (lambda s: s.rho, 1.61),
        "gamma": (lambda s: s.gamma, 351.0),
        "eps": (lambda s: s.eps, 0.71),
        "v_bar": (lambda s: s.v_bar, 0.061),
    },
    "target": {"q_d": (lambda s: s.q_d, (0.41, -0.42))},
    "initial": {
        "q": (lambda s: s.q0, (0.031, -0.032)),
        "v": (lambda s: s.v0, (0.051, -0.052)),
        "s": (lambda s: s.s0, (0.0071, -0.0072)),
        "xi": (lambda s: s.xi0, (0.1, 0.2, 0.3, 0.4, 0.5)),
    },
    # (w0, w1, w2), each per joint, in that order (formulation §8: w0 on y, w1 on the torque, w2 on ṡ)
    "disturbance": {
        "w0": (lambda s: s.disturbance[0:2], (0.0011, 0.0012)),
        "w1": (lambda s: s.disturbance[2:4], (0.21, 0.22)),
        "w2": (lambda s: s.disturbance[4:6], (0.31, 0.32)),
    },
    "variation": {
        "kind": (lambda s: s.variation, "random"),
        "seed": (lambda s: s.seed, 17),
        "fraction": (lambda s: s.fraction, 0.043),
    },
    "simulation": {
        "horizon": (lambda s: s.horizon, 2.7),
        "dt": (lambda s: s.dt, 0.0005),
        "control_every": (lambda s: s.control_every, 3),
        "state_bound": (lambda s: s.state_bound, 777.0),
    },
    "move": {
        "velocity_fraction": (lambda s: s.move.velocity_fraction, 0.37),
        "torque_fraction": (lambda s: s.move.torque_fraction, 0.49),
    },
    "implementation": {
        "delay": (lambda s: s.implementation.delay, 2),
        "counts_per_rev": (lambda s: s.implementation.counts_per_rev, 4096),
        "noise_rms": (lambda s: s.implementation.noise_rms, 0.00013),
        "jitter": (lambda s: s.implementation.jitter, 0.07),
        "seed": (lambda s: s.implementation.seed, 23),
    },
}

# Keys round-tripped by the files of their own below (they exclude a key of MAIN).
ELSEWHERE = {
    "friction": {"sigma0", "sigma2", "fs", "vs", "phi1", "phi2", "phi3"},
    "design": {"gamma_factor", "weights"},
    "initial": {"Fd"},
    "move": {"duration"},
}
# Keys of a URDF arm only (refused for the built-in arm: tests/test_urdf.py reads them).
URDF_ONLY = {"robot": {"urdf", "joints", "locked", "gravity"}, "true_friction": "*"}


def load(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return nlhinf.load_scenario(path)


def as_tuple(v):
    return tuple(v) if isinstance(v, (list, tuple)) else v


@pytest.fixture(scope="module")
def main_scenario(tmp_path_factory):
    return load(tmp_path_factory.mktemp("keys"), MAIN)


@pytest.mark.parametrize("table, key", [(t, k) for t, keys in EXPECTED.items() for k in keys])
def test_each_key_of_the_file_sets_its_field(main_scenario, table, key):
    read, value = EXPECTED[table][key]
    assert as_tuple(read(main_scenario)) == value


def test_the_default_of_every_field_differs_from_the_files_value():
    """Else a key ignored by the loader would pass the round trip (the default being equal)."""
    default = nlhinf.Scenario(move=nlhinf.study.move_table.MoveSpec())
    for table, keys in EXPECTED.items():
        for key, (read, value) in keys.items():
            if table == "controller" and key != "type":  # pid's own defaults (filled in at construction)
                assert as_tuple(nlhinf.Scenario(controller="pid").controller_params[key]) != value, key
                continue
            if (table, key) == ("friction", "model"):
                continue  # dahl is the default: test_lugre_and_sigmoid_friction_keys sets the others
            if table == "initial" and key == "xi":
                assert default.xi0 is None
                continue
            assert as_tuple(read(default)) != value, (table, key)


def schema_keys(tmp_path, table) -> set[str]:
    """The keys the loader accepts in ``table``, from its refusal of an unknown key."""
    text = MAIN if table != "true_friction" else MAIN + "\n[true_friction]\nmodel = 'dahl'\n"
    body = f"\n[{table}]\nno_such_key_here = 1\n"
    text = (
        re.sub(rf"\n\[{table}\]\n", f"\n[{table}]\nno_such_key_here = 1\n", text)
        if f"[{table}]" in text
        else text + body
    )
    with pytest.raises(nlhinf.ScenarioError) as info:
        load(tmp_path, text)
    msg = str(info.value)
    m = re.search(r"expected one of (.*)$", msg)
    assert m, msg
    return {k.strip() for k in m.group(1).split(",")}


@pytest.mark.parametrize(
    "table",
    [
        "robot",
        "friction",
        "design",
        "target",
        "initial",
        "disturbance",
        "variation",
        "simulation",
        "move",
        "implementation",
    ],
)
def test_every_key_of_the_schema_is_round_tripped_here(tmp_path, table):
    accepted = schema_keys(tmp_path, table)
    covered = set(EXPECTED.get(table, {})) | ELSEWHERE.get(table, set()) | set(URDF_ONLY.get(table, set()))
    assert accepted <= covered, f"[{table}] keys without a round trip: {sorted(accepted - covered)}"


def test_lugre_and_sigmoid_friction_keys(tmp_path):
    lugre = MAIN.replace(
        'model = "dahl"\nfv = [1.11, 1.21]\nsigma1 = [101.0, 102.0]\nfc = [2.31, 2.41]',
        'model = "lugre"\nsigma0 = [1e4, 1.1e4]\nsigma1 = [101.0, 102.0]\nsigma2 = [0.41, 0.42]\n'
        "fc = [2.31, 2.41]\nfs = [3.1, 3.2]\nvs = [0.011, 0.012]",
    )
    f = load(tmp_path, lugre).plant.friction
    assert type(f).__name__ == "LuGreFriction"
    got = {k: tuple(getattr(f, k)) for k in ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")}
    assert got == {
        "sigma0": (1e4, 1.1e4),
        "sigma1": (101.0, 102.0),
        "sigma2": (0.41, 0.42),
        "fc": (2.31, 2.41),
        "fs": (3.1, 3.2),
        "vs": (0.011, 0.012),
    }
    sigmoid = MAIN.replace(
        'model = "dahl"\nfv = [1.11, 1.21]\nsigma1 = [101.0, 102.0]\nfc = [2.31, 2.41]',
        'model = "sigmoid"\nphi1 = [2.1, 2.2]\nphi2 = [31.0, 32.0]\nphi3 = [0.51, 0.52]\nfv = [1.11, 1.21]',
    ).replace("s = [0.0071, -0.0072]\n", "")
    f = load(tmp_path, sigmoid, "sig.toml").plant.friction
    assert type(f).__name__ == "SigmoidFriction"
    got = {k: tuple(getattr(f, k)) for k in ("phi1", "phi2", "phi3", "fv")}
    assert got == {"phi1": (2.1, 2.2), "phi2": (31.0, 32.0), "phi3": (0.51, 0.52), "fv": (1.11, 1.21)}


def test_fd_is_the_dahl_friction_state(tmp_path):
    s = load(tmp_path, MAIN.replace("s = [0.0071, -0.0072]", "Fd = [0.0081, -0.0082]"))
    assert s.s0 == (0.0081, -0.0082)
    assert s.v0 == (0.051, -0.052)  # not the velocity (the "friction state stored as v0")


def test_gamma_factor_and_weights(tmp_path):
    s = load(tmp_path, MAIN.replace("gamma = 351.0", "gamma_factor = 1.7"))
    assert s.gamma_factor == 1.7
    assert s.gamma == nlhinf.Scenario().gamma  # left at its default
    weights = (
        "\n[design.weights]\nu = 0.0041\nv = [1.3, 1.4]\ni = 11.0\nnoise = 0.0017\n"
        "torque = [0.9, 0.8]\nfriction = 310.0\ndelta = 0.019\n"
    )
    s = load(tmp_path, MAIN.replace("gamma = 351.0\n", "") + weights, "w.toml")
    w = s.weights
    assert (as_tuple(w.u), as_tuple(w.v), as_tuple(w.i), as_tuple(w.noise)) in [
        ((0.0041, 0.0041), (1.3, 1.4), (11.0, 11.0), (0.0017, 0.0017)),
        (0.0041, (1.3, 1.4), 11.0, 0.0017),
    ]
    assert as_tuple(w.torque) == (0.9, 0.8)
    assert as_tuple(w.friction) in [(310.0, 310.0), 310.0]
    assert w.delta == 0.019
    assert w.e is None and s.rho == 1.61  # e left out: ρ
    assert s.gamma_factor == 2.0  # weights without gamma: γ = 2γ* (the module's rule)
    s = load(
        tmp_path, MAIN.replace("gamma = 351.0\n", "").replace("rho = 1.61\n", "") + weights + "e = 71.0\n", "e.toml"
    )
    assert as_tuple(s.weights.e) in [(71.0, 71.0), 71.0]


def test_move_duration(tmp_path):
    s = load(tmp_path, MAIN.replace("velocity_fraction = 0.37\ntorque_fraction = 0.49", "duration = 1.9"))
    assert s.move.duration == 1.9


KIND_TABLES = {
    "pd_gravity": "kp = [301.0, 302.0]\nkd = [21.0, 22.0]\ntf = 0.013\ntorque_limit = [381.0, 133.0]",
    "friction_observer": "kp = [301.0, 302.0]\nkd = [21.0, 22.0]\ntf = 0.013\nko = 7.5\ntorque_limit = [381.0, 133.0]",
    "adrc": "omega_o = 61.0\nomega_c = 9.5\ntorque_limit = [381.0, 133.0]",
}


@pytest.mark.parametrize("kind", sorted(KIND_TABLES))
def test_each_controller_kinds_keys_set_its_params(tmp_path, kind):
    body = KIND_TABLES[kind]
    text = re.sub(r"\[controller\]\n(?:.+\n)+?\n", f'[controller]\ntype = "{kind}"\n{body}\n\n', MAIN)
    text = re.sub(r"xi = .*\n", "", text)
    s = load(tmp_path, text)
    assert s.controller == kind
    defaults = nlhinf.Scenario(controller=kind).controller_params
    for line in body.splitlines():
        key, value = (p.strip() for p in line.split("="))
        given = eval(value)  # the literal written above  # noqa: S307
        assert as_tuple(s.controller_params[key]) in (as_tuple(given), (given,) * 2), key
        assert as_tuple(defaults[key]) not in (as_tuple(given), (given,) * 2), key
    # every key the kind has was given a value here
    assert set(s.controller_params) == {line.split("=")[0].strip() for line in body.splitlines()}
