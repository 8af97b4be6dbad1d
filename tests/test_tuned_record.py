"""The record `nlhinf tune --out` writes (nlhinf.tuning.record.tuned_record): when and with what
it was produced, each entry against where it comes from."""

from __future__ import annotations

import platform
import sys
from dataclasses import replace
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy
import pytest
import scipy

import nlhinf
from nlhinf.tuning.record import tuned_record
from nlhinf.tuning.spec import Case, Requirements, Spec


@pytest.fixture(scope="module")
def record():
    spec = Spec(
        name="record",
        plant=nlhinf.Plant(torque_limit=40.0),
        requirements=Requirements(settling_time=2.0, overshoot=20.0, peak_torque=40.0, final_error=5e-3),
        corners=0.0,
        cases=(Case("still", (0.0,) * 6),),
        horizon=1.0,
        budget=6,
        families=("pd_gravity",),
    ).checked()
    before = datetime.now(timezone.utc).replace(microsecond=0)
    result = nlhinf.tune(None, replace(spec, budget=6), "pd_gravity")
    rec = tuned_record([result], "nlhinf tune --test")
    after = datetime.now(timezone.utc)
    return rec, before, after


def test_the_date_is_the_utc_time_of_writing_in_iso_8601(record):
    rec, before, after = record
    when = datetime.strptime(rec["date_utc"], "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=timezone.utc)
    assert before <= when <= after + timedelta(seconds=1)


def test_the_versions_are_those_of_this_process(record):
    rec, _, _ = record
    assert rec["versions"] == {
        "nlhinf": nlhinf.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
    assert rec["produced_by"] == "nlhinf tune --test"
    assert list(rec["families"]) == ["pd_gravity"]


def test_no_results_is_refused():
    with pytest.raises(nlhinf.SpecError, match="no tuned families to record"):
        tuned_record([], "x")


def test_the_total_time_is_the_families_sum_to_the_hundredth(record):
    rec, _, _ = record
    seconds = [entry["seconds"] for entry in rec["families"].values()]
    assert rec["seconds_total"] == round(sum(seconds), 2)
    assert isinstance(rec["seconds_total"], float)  # seconds to the hundredth, not whole seconds


@pytest.mark.parametrize("given, shown", [(5, "5"), ("kp", "'kp'"), ({"kp": 1.0}, "['kp']")])
def test_family_params_that_are_not_the_familys_names_are_refused_showing_what_was_given(given, shown):
    from nlhinf.tuning.families import get_family
    from nlhinf.tuning.record import family_params

    family = get_family("pd_gravity")
    names = sorted(p.name for p in family.parameters)
    with pytest.raises(nlhinf.SpecError) as info:
        family_params(family, given, "tuned.pd_gravity")
    assert str(info.value) == f"tuned.pd_gravity: has {shown}; the family's parameters are {names}"


@pytest.mark.parametrize(
    "key, value, box",
    [("omega", 100.0, "[2, 80] rad/s (closed-loop natural"), ("zeta", 0.1, "[0.3, 3] (damping ratio)")],
)
def test_a_family_parameter_outside_its_box_is_refused_with_the_box_and_its_unit_if_any(key, value, box):
    from nlhinf.tuning.families import get_family
    from nlhinf.tuning.record import family_params

    given = {"omega": 20.0, "zeta": 1.0, "tf": 0.01, key: value}
    with pytest.raises(nlhinf.SpecError) as info:
        family_params(get_family("pd_gravity"), given, "tuned.pd_gravity")
    assert str(info.value).startswith(f"tuned.pd_gravity.{key} = {value!r}: must be a number in the family's box {box}")


def test_a_file_that_is_not_a_tuned_record_is_refused_naming_the_file(tmp_path, monkeypatch):
    import json

    from nlhinf.tuning.record import FORMAT, load_tuned

    monkeypatch.chdir(tmp_path)  # a short relative path: a long one is shown shortened in the middle
    path = Path("tuned.json")
    path.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(nlhinf.SpecError) as info:
        load_tuned(path)
    # the file as shown_path shows a path: quoted, as repr does
    assert str(info.value) == f'{str(path)!r}: not a tuned-designs file (expected "format": "{FORMAT}")'


@pytest.fixture
def committed():
    import json

    from nlhinf.tuning.record import DEFAULT_TUNED

    return json.loads(DEFAULT_TUNED.read_text())


def write(tmp_path, record):
    import json

    path = tmp_path / "tuned.json"
    path.write_text(json.dumps(record))
    return path


def test_the_records_spec_is_rewritten_from_its_spec_toml(tmp_path, committed):
    from nlhinf.tuning.record import load_tuned

    committed["spec"] = {**committed["spec"], "name": "stale"}
    spec, _, record = load_tuned(write(tmp_path, committed))
    assert record["spec"] == spec.to_dict() and record["spec"]["name"] != "stale"


def test_a_bad_spec_toml_is_named_as_spec_toml(tmp_path, committed):
    from nlhinf.tuning.record import load_tuned

    committed["spec_toml"] += "\n[no_such_table]\nx = 1\n"
    with pytest.raises(nlhinf.SpecError) as info:
        load_tuned(write(tmp_path, committed))
    assert "spec_toml: unknown table or key 'no_such_table'" in str(info.value)


def test_a_familys_parameter_outside_its_box_is_a_spec_error_naming_the_file_and_key(tmp_path, committed, monkeypatch):
    from nlhinf.tuning.record import load_tuned

    committed["families"]["pd_gravity"]["params"]["omega"] = 1000.0
    monkeypatch.chdir(tmp_path)  # a short relative path: a long one is shown shortened in the middle
    path = write(Path("."), committed)
    with pytest.raises(nlhinf.SpecError) as info:
        load_tuned(path)
    assert str(info.value).startswith(f"{str(path)!r}: families.pd_gravity.params.omega = 1000.0: must be a number")
