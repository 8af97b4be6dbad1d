"""Fuzzing ``nlhinf simulate <scenario.toml>`` with generated scenario documents (issue #13).

Documents mix plausible values (so that many runs succeed) with hostile ones in any table and
key: extreme floats, nan/inf, huge integers, booleans, strings, dates, arrays of the wrong
length, nested arrays and inline tables, unknown tables and keys; plus raw bytes and mutated
documents. The rule for every document, run in-process through ``nlhinf.cli.main``:

- exit 0, and --out holds exactly the three files, complete and finite; or
- exit 2 (refused input) or 1 (failed run: divergence, numerical failure) with one line
  ``nlhinf simulate: error: ...`` naming the key, table, path or quantity at fault;
- never a traceback, never another status, never a file or temporary folder left on failure.
"""

import datetime as dt
import json
import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from nlhinf.cli import main

SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
FUZZ = settings(
    max_examples=int(70 * SCALE), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
OUTPUT = ["summary.json", "trajectory.csv", "trajectory.npz"]


# ----------------------------------------------------------------- a small TOML writer


def toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (dt.datetime, dt.date, dt.time)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def document(tables: dict) -> str:
    return "".join(
        f"[{name}]\n" + "".join(f"{key} = {toml(v)}\n" for key, v in keys.items()) + "\n"
        for name, keys in tables.items()
    )


# ----------------------------------------------------------------- values


def around(x, low=0.5, high=2.0):
    return st.floats(x * low, x * high)


def pair(elements):
    return st.lists(elements, min_size=2, max_size=2)


hostile_scalar = st.one_of(
    st.floats(),
    st.sampled_from([5e-324, 1e-320, 1e-300, 1e300, 1.7976931348623157e308, -0.0, -1.0, 0.0]),
    st.integers(-(2**70), 2**70),
    st.sampled_from([2**31, 2**63 - 1, -(2**63)]),
    st.booleans(),
    st.text(max_size=8),
    st.just("x" * 5000),
    st.datetimes(),
    st.dates(),
    st.times(),
)
hostile = st.recursive(
    hostile_scalar,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(min_size=1, max_size=3), inner, max_size=2),
    max_leaves=8,
)

PLAUSIBLE = {
    "robot": {
        "m11": around(8.77, 0.9, 1.5),
        "m12": around(0.76),
        "m22": around(0.62, 0.9, 2.0),
        "b": around(0.51),
        "g1": around(74.48),
        "g2": around(6.174),
        "torque_limit": st.one_of(st.floats(5, 200), pair(st.floats(5, 200))),
    },
    "friction": {
        "model": st.sampled_from(["dahl", "lugre"]),
        "fv": pair(st.floats(0, 2)),
        "sigma1": pair(st.floats(0.5, 2)),
        "fc": pair(st.floats(0.5, 6)),
        "sigma0": pair(st.floats(1e3, 1e5)),
        "sigma2": pair(st.floats(0, 2)),
        "fs": pair(st.floats(6, 8)),
        "vs": pair(st.floats(0.005, 0.1)),
    },
    "controller": {  # every kind of the registry; a key of another kind is refused by name
        "type": st.sampled_from(["hinf", "pd_gravity", "pid", "friction_observer", "adrc"]),
        "kp": st.one_of(st.floats(0, 200), pair(st.floats(0, 200))),
        "kd": st.floats(0, 50),
        "ki": st.floats(0, 100),
        "tf": st.floats(0.001, 0.1),
        "omega_o": st.one_of(st.floats(1, 3000), pair(st.floats(1, 3000))),
        "omega_c": st.floats(0.5, 100),
    },
    "design": {
        "rho": st.floats(0.5, 3),
        "gamma": st.floats(150, 1000),
        "eps": st.floats(0, 2),
        "v_bar": st.floats(0.02, 0.5),
    },
    "target": {"q_d": pair(st.floats(-1, 1))},
    "initial": {
        "q": pair(st.floats(-1, 1)),
        "v": pair(st.floats(-1, 1)),
        "s": pair(st.floats(-1, 1)),
        "Fd": pair(st.floats(-1, 1)),
        "xi": st.lists(st.floats(-0.1, 0.1), min_size=6, max_size=6),
    },
    "disturbance": {
        "w0": pair(st.floats(-0.2, 0.2)),
        "w1": pair(st.floats(-0.2, 0.2)),
        "w2": pair(st.floats(-0.2, 0.2)),
    },
    "variation": {
        "kind": st.sampled_from(["none", "+5%", "-5%", "random"]),
        "seed": st.integers(0, 1000),
        "fraction": st.floats(0, 0.2),
    },
    "simulation": {
        "horizon": st.sampled_from([0.005, 0.01, 0.02, 0.05]),
        "dt": st.sampled_from([1e-3, 5e-4, 2e-3]),
        "control_every": st.integers(1, 5),
        "state_bound": st.floats(10, 1e6),
    },
}
# Hostile values of the step count are kept to those that are refused or quick to run.
HOSTILE = {
    ("simulation", "horizon"): st.one_of(
        st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e308, 5e-324, 0.0105, "20", True, [0.01], 1e-320]),
        st.floats(1e-3, 20.0),
    ),
    ("simulation", "dt"): st.one_of(
        st.sampled_from([math.nan, math.inf, 0.0, -1e-3, 1e-320, 1e308, 3e-3, True, "1e-3", 2**63 - 1]),
        st.floats(1e-5, 1.0),
    ),
}


@st.composite
def scenario_tables(draw):
    tables = {}
    for table, keys in PLAUSIBLE.items():
        if not draw(st.booleans()):
            continue
        chosen = draw(st.lists(st.sampled_from(sorted(keys)), unique=True, max_size=len(keys)))
        tables[table] = {k: draw(keys[k]) for k in chosen}
    tables.setdefault("simulation", {}).setdefault("horizon", 0.02)
    for _ in range(draw(st.integers(0, 2))):  # the hostile part
        table = draw(st.sampled_from(sorted(PLAUSIBLE) + ["wind"]))
        key = draw(st.sampled_from(sorted(PLAUSIBLE.get(table, {"speed": None})) + ["bogus"]))
        tables.setdefault(table, {})[key] = draw(HOSTILE.get((table, key), hostile))
    return tables


# ----------------------------------------------------------------- the rule


def note(text):
    """hypothesis.event inside a generated example (its statistics), nothing outside one."""
    try:
        event(text)
    except InvalidArgument:
        pass


NAMED = re.compile(r"\[\w+\]|\['.*'\]|γ|plant|diverged at t = \d")  # [table] key, ['odd table'], ...


def check_run(capsys, content: bytes):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "s.toml").write_bytes(content)
        code = main(["simulate", str(tmp / "s.toml"), "--out", str(tmp / "o")])
        out, err = capsys.readouterr()
        note(f"exit {code}")
        assert "Traceback" not in err and "Traceback" not in out
        left = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*"))
        if code == 0:
            assert err == ""
            assert left == ["o"] + [f"o/{name}" for name in OUTPUT] + ["s.toml"]
            data = np.load(tmp / "o" / "trajectory.npz")
            assert data["t"][-1] > 0 and all(np.all(np.isfinite(data[k])) for k in ("t", "q", "v", "s", "u", "tau"))
            rows = (tmp / "o" / "trajectory.csv").read_text().count("\n")
            assert rows == len(data["t"]) + 1  # a header and one line per sample: the file is complete
            json.loads((tmp / "o" / "summary.json").read_text())
            return code, ""
        assert code in (1, 2), f"exit {code}: {err}"
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("nlhinf simulate: error: "), err
        assert NAMED.search(lines[0]) or "s.toml" in lines[0], lines[0]
        assert len(lines[0]) <= 2100
        assert left == ["s.toml"], left  # nothing written, no temporary folder
        return code, lines[0]


@FUZZ
@given(scenario_tables())
def test_generated_scenarios(capsys, tables):
    check_run(capsys, document(tables).encode())


@FUZZ
@given(
    st.one_of(
        st.binary(max_size=300),
        st.tuples(scenario_tables(), st.integers(0, 400), st.binary(min_size=1, max_size=8)).map(
            lambda t: (lambda d: d[: t[1]] + t[2] + d[t[1] :])(document(t[0]).encode())
        ),
    )
)
def test_raw_and_mutated_documents(capsys, content):
    check_run(capsys, content)


def test_the_fuzz_reaches_both_outcomes(capsys):
    """The rule is checked on successes and on each kind of refusal, not only on one."""
    assert check_run(capsys, document({"simulation": {"horizon": 0.01}}).encode())[0] == 0
    assert check_run(capsys, document({"initial": {"q": [100.0, -100.0]}}).encode())[0] == 1
    code, line = check_run(capsys, document({"design": {"gamma": 10.0}, "simulation": {"horizon": 0.01}}).encode())
    assert code == 2 and "γ" in line
    code, line = check_run(capsys, document({"simulation": {"dt": dt.date(2020, 1, 1)}}).encode())
    assert code == 2 and "[simulation] dt" in line
