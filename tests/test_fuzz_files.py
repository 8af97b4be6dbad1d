"""Fuzzing the files the package reads and writes (issue #23): every reader, every writer.

Generators, one per class of the issue:

- class 1, files that are not regular files: a FIFO, a folder, a device, a symbolic link to one
  of them, a file over the size cap, given to each reader (scenario, spec, tuned designs,
  campaign) under generated names;
- class 2, messages that lose the file's name: generated paths (deep, long, odd characters)
  holding a document with one error (a TOML syntax error, a byte that is not UTF-8) at a
  generated line: the message names the file and that line;
- class 3, outputs that replace a user's files (synthesize, simulate, tune): an output path
  (with ``missing/..`` segments) whose target is already taken by a file, a symbolic link to a
  file outside, a dangling link, a folder or a FIFO, with and without ``--force``: only a file or
  link is replaced, only with ``--force``, a link's target never, and ``a/../b`` means ``b``;
- classes 4 and 5, errors that name a derived quantity or escape as internal errors: the
  committed tuned-designs file with a generated hostile value (nan, inf, ±1e308, an int beyond
  float range, a string, a deep list, an object, null, a bool) put at, or a key removed from or
  added to, a generated place; spec and campaign documents with hostile values in generated
  keys: each is read, or refused naming the file's key that was changed, never another error;
- class 8, campaign integrity: a chunk file with generated damage (bytes flipped or overwritten
  at generated places, truncated or extended at a generated length, another chunk's bytes): the
  store's check names a fault, or the file still reads back to exactly the chunk written.

The rule for each: exit 2 at once, one line naming the file (its name is never cut), the place
where there is one, nothing written.
"""

import json
import math
import os
import signal
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nlhinf.cli import main

SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
FUZZ = settings(
    max_examples=int(40 * SCALE), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

#: For the commands that start slowly (identify, a URDF scenario): fewer examples.
FEW = settings(FUZZ, max_examples=int(15 * SCALE))

READERS = {
    "scenario": (lambda p, out: ["simulate", p, "--out", out], "simulate"),
    "spec": (lambda p, out: ["tune", p, "--print-spec"], "tune"),
    "tuned": (lambda p, out: ["compare", "--tuned", p, "--out", out], "compare"),
    "campaign": (lambda p, out: ["campaign", p, "--out", out], "campaign"),
}


def refused(capsys, kind, path, out) -> str:
    """Run the reader of ``kind`` on path: exit 2 within 20 s, one error line (returned)."""

    def hung(signum, frame):
        raise TimeoutError(f"hung reading {path}")

    argv, command = READERS[kind]
    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    try:
        code = main([str(a) for a in argv(path, out)])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    _, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"nlhinf {command}: error: "), err
    assert "Traceback" not in err and len(lines[0]) <= 400
    return lines[0]


# a path component: short or long, with spaces, dots, non-ASCII letters (never '/' or NUL)
component = st.text(
    st.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="/\\\x00"), min_size=1, max_size=60
).filter(lambda c: c not in (".", "..") and len(c.encode()) <= 200)
folders = st.lists(component, max_size=4)


def shown_name(name: str) -> str:
    """What of a file name a message must show: all of it, or its start for a name longer
    than nlhinf.errors.NAME_SHOWN characters (as written in a quoted path)."""
    written = repr(name)[1:-1]
    return written if len(written) <= 100 else written[:40]


def make_folder(root: Path, parts) -> Path:
    folder = root.joinpath(*parts) if parts else root
    folder.mkdir(parents=True, exist_ok=True)
    return folder


# ----------------------------------------------------------------- class 1


def make_node(root: Path, path: Path, node: str) -> Path:
    """``path`` made as ``node``: a FIFO, a folder, a link to a device, to a FIFO or to a folder
    (under ``root``), or ("oversized") a regular file a megabyte over the cap."""
    if node in ("fifo", "link-to-fifo"):
        os.mkfifo(root / "fifo")
    if node == "fifo":
        os.mkfifo(path)
    elif node == "folder":
        path.mkdir()
    elif node == "device":
        path.symlink_to("/dev/zero")
    elif node == "link-to-fifo":
        path.symlink_to(root / "fifo")
    elif node == "link-to-folder":
        path.symlink_to(root)
    else:
        with open(path, "wb") as fh:  # sparse: a megabyte of NULs over the cap, instantly
            fh.truncate(1_000_001 + len(path.name))
    return path


@FUZZ
@given(
    kind=st.sampled_from(sorted(READERS)),
    node=st.sampled_from(["fifo", "folder", "device", "link-to-fifo", "link-to-folder", "oversized"]),
    parts=folders,
    name=component,
)
def test_files_that_are_not_regular_or_too_large(capsys, kind, node, parts, name):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        path = make_node(root, make_folder(root / "in", parts) / name, node)
        line = refused(capsys, kind, path, root / "out")
        expected = {
            "fifo": "is a FIFO",
            "link-to-fifo": "is a FIFO",
            "folder": "is a folder",
            "link-to-folder": "is a folder",
            "device": "is a device",
            "oversized": "more than 1000000 bytes",
        }[node]
        assert expected in line, line
        assert shown_name(name) in line, line
        assert not (root / "out").exists()


#: Readers that are given a path and open the file themselves (Pinocchio the URDF, identify its
#: log): (argv of the command for a path, the words of the refusal by node kind).
PATH_READERS = {
    "urdf in a scenario": (
        lambda p, root: ["simulate", scenario_naming_urdf(p, root), "--out", root / "out"],
        "simulate",
        "[robot] urdf",
    ),
    "identify --robot": (
        lambda p, root: ["identify", log_file(root), "--robot", p, "--out", root / "out"],
        "identify",
        "--robot=",
    ),
    "identify log": (lambda p, root: ["identify", p, "--out", root / "out"], "identify", "LOG="),
}
PATH_NODE_WORDS = {
    "fifo": ("FIFO",),
    "link-to-fifo": ("FIFO",),
    "folder": ("folder", "directory"),
    "link-to-folder": ("folder", "directory"),
    "device": ("device",),
}


def scenario_naming_urdf(path: Path, root: Path) -> Path:
    scenario = root / "scenario.toml"
    quoted = '"' + str(path).replace("\\", "\\\\").replace('"', '\\"') + '"'  # a TOML basic string
    scenario.write_text(f"[robot]\nurdf = {quoted}\n[simulation]\nhorizon = 0.01\n", encoding="utf-8")
    return scenario


def log_file(root: Path) -> Path:
    log = root / "log.csv"
    log.write_text("t,q_1,q_2,tau_1,tau_2\n" + "".join(f"{k * 1e-3},0,0,0,0\n" for k in range(50)))
    return log


@FEW
@given(
    reader=st.sampled_from(sorted(PATH_READERS)),
    node=st.sampled_from(sorted(PATH_NODE_WORDS)),
    parts=folders,
    name=component,
)
def test_files_other_libraries_open_are_checked_before(capsys, reader, node, parts, name):
    """Issue #23 class 1 for the files read by path: a FIFO given as the URDF hung in Pinocchio
    (and /dev/zero was read without end); the log reader of identify. Refused at once, naming
    the user's key or option, the kind of node and the file's name (class 2)."""
    argv, command, key = PATH_READERS[reader]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        path = make_node(root, make_folder(root / "in", parts) / name, node)
        line = run_to_refusal(capsys, argv(path, root), command, path)
        assert key in line and any(w in line for w in PATH_NODE_WORDS[node]), line
        assert shown_name(name) in line, line
        assert not (root / "out").exists()


def run_to_refusal(capsys, argv, command: str, path) -> str:
    """main(argv): exit 2 within 20 s with one error line (returned)."""

    def hung(signum, frame):
        raise TimeoutError(f"hung reading {path}")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    try:
        code = main([str(a) for a in argv])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    _, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"nlhinf {command}: error: "), err
    assert "Traceback" not in err and len(lines[0]) <= 400
    return lines[0]


@FEW
@given(reader=st.sampled_from(sorted(PATH_READERS)), parts=folders, name=component)
def test_a_missing_file_read_by_path_is_named_whole(capsys, reader, parts, name):
    """Class 2 for the same readers: a long path to a file that is not there keeps its name."""
    argv, command, key = PATH_READERS[reader]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        path = make_folder(root / "in", parts) / name
        line = run_to_refusal(capsys, argv(path, root), command, path)
        assert key in line and "no such" in line and shown_name(name) in line, line


# ----------------------------------------------------------------- class 2


@FUZZ
@given(
    kind=st.sampled_from(sorted(READERS)),
    parts=folders,
    name=component,
    good_lines=st.integers(0, 30),
    fault=st.sampled_from(["toml", "utf8", "json"]),
)
def test_the_message_names_the_file_and_the_line(capsys, kind, parts, name, good_lines, fault):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        path = make_folder(root / "in", parts) / name
        if kind == "tuned":  # JSON: good lines are members of an object, then a broken member
            body = "".join(f'  "k{i}": {i},\n' for i in range(good_lines))
            bad = '  "x": \xe9,\n' if fault == "utf8" else '  "x": nan,\n'  # both invalid
            text = "{\n" + body + bad + '  "y": 1\n}\n'
            data = text.encode("latin-1" if fault == "utf8" else "utf-8")
            line_no, column = good_lines + 2, 8
        else:
            body = "".join(f"# comment {i}\n" for i in range(good_lines))
            bad = "x = = 1\n" if fault != "utf8" else "# caf\xe9\n"
            data = (body + bad).encode("latin-1" if fault == "utf8" else "utf-8")
            line_no, column = good_lines + 1, (5 if fault != "utf8" else 6)
        path.write_bytes(data)
        line = refused(capsys, kind, path, root / "out")
        assert shown_name(name) in line, line
        assert f"line {line_no}, column {column}" in line, line
        assert not (root / "out").exists()


# ----------------------------------------------------------------- class 3


def snapshot(root: Path) -> dict:
    """Every entry under root: a link's target, a file's bytes, a folder or FIFO by kind."""
    out = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        if p.is_symlink():
            out[key] = ("link", os.readlink(p))
        elif p.is_fifo():
            out[key] = ("fifo",)
        elif p.is_dir():
            out[key] = ("dir",)
        else:
            out[key] = ("file", p.read_bytes())
    return out


#: A spec that one PD family tunes in well under a second (for the outputs of ``tune --out``).
TINY_SPEC = """
[requirements]
settling_time = 0.2
noise_horizon = 0.2
[plants]
corners = 0.0
random = 0
[[case]]
name = "c"
w = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[simulation]
horizon = 0.3
[tuner]
budget = 4
families = ["pd_gravity"]
"""


@FUZZ
@given(
    command=st.sampled_from(["synthesize", "simulate", "tune"]),
    taken=st.sampled_from([None, "file", "link-outside", "dangling", "folder", "fifo"]),
    force=st.booleans(),
    detours=st.lists(st.sampled_from(["missing", "gone", "x y"]), max_size=2),
    parts=st.lists(component, max_size=2),
)
def test_outputs_replace_nothing_of_the_users_without_force(capsys, command, taken, force, detours, parts):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "outside").mkdir()
        (root / "outside" / "precious.txt").write_text("the user's\n")
        final = make_folder(root / "work", parts)
        given_path = final  # with detours: final/missing/../gone/../<name>, meaning final/<name>
        for d in detours:
            given_path = given_path / d / ".."
        name = {"synthesize": "design.json", "simulate": "o", "tune": "tuned.json"}[command]
        target = final / "o" / "summary.json" if command == "simulate" else final / name
        if command == "simulate":
            (final / "o").mkdir()
        if taken == "file":
            target.write_text("mine\n")
        elif taken == "link-outside":
            target.symlink_to(root / "outside" / "precious.txt")
        elif taken == "dangling":
            target.symlink_to(root / "outside" / "nothing-here")
        elif taken == "folder":
            target.mkdir()
        elif taken == "fifo":
            os.mkfifo(target)
        argv = [command, "--out", str(given_path / name)] + (["--force"] if force else [])
        argv += {
            "synthesize": ["--no-gamma-star"],
            "simulate": ["--horizon", "0.01"],
            "tune": [str(root / "spec.toml")],
        }[command]
        (root / "spec.toml").write_text(TINY_SPEC)
        before = snapshot(root)
        code = main(argv)
        _, err = capsys.readouterr()
        assert (root / "outside" / "precious.txt").read_text() == "the user's\n"  # never written through
        replaceable = (
            taken is None
            or (force and taken in ("file", "link-outside"))
            or (command == "simulate" and force and taken == "dangling")
        )
        if replaceable:
            assert code == 0, err
            assert target.is_file() and not target.is_symlink()
            assert not any((final / d).exists() for d in detours)  # the detours' folders were not made
        else:
            assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
            assert snapshot(root) == before


# ----------------------------------------------------------------- classes 4 and 5

import copy  # noqa: E402

import pytest  # noqa: E402

import nlhinf  # noqa: E402
from nlhinf.errors import FileError  # noqa: E402
from nlhinf.study.campaign.spec import campaign_from_dict  # noqa: E402
from nlhinf.tuning.families import FAMILIES  # noqa: E402
from nlhinf.tuning.record import DEFAULT_TUNED, load_tuned  # noqa: E402
from nlhinf.tuning.spec import spec_from_dict  # noqa: E402

TUNED = json.loads(DEFAULT_TUNED.read_text())

hostile = st.one_of(
    st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 0, -1, 10**400, True, None, "", "x"]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.recursive(st.integers(0, 3), lambda inner: st.lists(inner, max_size=3), max_leaves=20),
    st.dictionaries(st.sampled_from(["a", "params", "omega"]), st.integers(0, 3), max_size=2),
)


def places(value, path=()):
    """Every key path of a parsed JSON value."""
    yield path
    if isinstance(value, dict):
        for k, v in value.items():
            yield from places(v, path + (k,))


TUNED_PLACES = [p for p in places(TUNED) if p and p[0] != "spec"]  # spec: a copy of spec_toml, rewritten


def set_at(record, path, value):
    node = record
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


@FUZZ
@given(place=st.sampled_from(TUNED_PLACES), action=st.sampled_from(["set", "remove", "add"]), value=hostile)
def test_tuned_files_are_read_or_refused_by_the_key(place, action, value):
    record = copy.deepcopy(TUNED)
    node = record
    for k in place[:-1]:
        node = node[k]
    if action == "set":
        node[place[-1]] = value
    elif action == "remove":
        del node[place[-1]]
    elif isinstance(node[place[-1]], dict):
        node[place[-1]]["extra_key"] = value
    else:
        node["extra_key"] = value
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tuned.json"
        path.write_text(json.dumps(record))
        try:
            spec, params, loaded = load_tuned(path)
        except nlhinf.SpecError as exc:
            message = str(exc)
            assert "tuned.json" in message, message
            changed = "extra_key" if action == "add" else str(place[-1])
            named = [str(k) for k in place] + ["extra_key", "spec_toml", "format", "tuned-designs file"]
            assert any(k in message for k in named), (changed, message)
            return
    # read: then every family's parameters are its own, finite and in its box (an independent check)
    for name, p in params.items():
        family = FAMILIES[name]
        assert sorted(p) == sorted(q.name for q in family.parameters)
        for q in family.parameters:
            assert math.isfinite(p[q.name]) and q.low <= p[q.name] <= q.high
    for entry in loaded["families"].values():
        assert isinstance(entry["meets_spec"], bool) and isinstance(entry["violated"], list)


SPEC_KEYS = {
    "requirements": ["settling_time", "overshoot", "peak_torque", "final_error", "band", "noise_horizon"],
    "target": ["q_d", "q0"],
    "plants": ["corners", "random", "fraction", "seed"],
    "simulation": ["horizon", "dt", "control_every"],
    "tuner": ["budget", "seed", "families"],
}


@FUZZ
@given(
    changes=st.lists(
        st.sampled_from(sorted(SPEC_KEYS)).flatmap(lambda t: st.tuples(st.just(t), st.sampled_from(SPEC_KEYS[t]))),
        min_size=1,
        max_size=3,
    ),
    values=st.lists(hostile.filter(lambda v: v is not None), min_size=3, max_size=3),
)
def test_spec_documents_are_read_or_refused_by_the_key(changes, values):
    data: dict = {}
    for (table, key), value in zip(changes, values):
        data.setdefault(table, {})[key] = value
    try:
        spec_from_dict(data)
    except nlhinf.SpecError as exc:
        message = str(exc)
        assert any(f"[{t}] {k}" in message for t, k in changes), (data, message)
    except ValueError as exc:  # a ParameterError from a model would be a message in the API's names
        pytest.fail(f"{type(exc).__name__}: {exc} for {data}")


CAMPAIGN_KEYS = {
    "campaign": ["runs", "seed", "chunk_runs", "name"],
    "controller": ["kp", "kd", "tf"],
    "metrics": ["settling_band", "settling_tol", "rho"],
    "failure": ["final_error", "iae"],
    "summary": ["worst", "rank_by"],
}


@FUZZ
@given(
    table=st.sampled_from(sorted(CAMPAIGN_KEYS)),
    data=st.data(),
    value=hostile.filter(lambda v: v is not None),
)
def test_campaign_documents_are_read_or_refused_by_the_key(table, data, value):
    key = data.draw(st.sampled_from(CAMPAIGN_KEYS[table]))
    doc = {"controller": {"type": "pd_gravity", "kp": 200.0, "kd": 20.0}, "campaign": {"runs": 2}}
    doc.setdefault(table, {})[key] = value
    try:
        campaign_from_dict(copy.deepcopy(doc)).plan()
    except FileError as exc:
        assert f"[{table}] {key}" in str(exc), (doc, str(exc))


# ----------------------------------------------------------------- class 8

pytest.importorskip("pyarrow")
from nlhinf.study.campaign.engine import monte_carlo_chunk  # noqa: E402
from nlhinf.study.campaign.store import CampaignStore  # noqa: E402

_CAMPAIGN = nlhinf.Campaign(
    runs=6,
    chunk_runs=3,
    controller="pd_gravity",
    controller_params={"kp": 200.0, "kd": 20.0},
    parameters={"arm.m11": nlhinf.Uncertain.percent(5)},
    scenario=nlhinf.Scenario(horizon=0.05),
)
_PLAN = _CAMPAIGN.plan()
_CHUNKS = [monte_carlo_chunk(_PLAN, *_PLAN.chunk_range(i)) for i in range(_PLAN.chunks)]


def _written_chunks(folder: Path) -> CampaignStore:
    store = CampaignStore(folder, _PLAN)
    store.chunk_dir.mkdir(parents=True)
    for i, chunk in enumerate(_CHUNKS):
        store.write_chunk(i, chunk)
    return store


damage = st.one_of(
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(1, 255), st.integers(1, 8)),
    st.tuples(st.just("truncate"), st.floats(0, 1), st.just(0), st.just(0)),
    st.tuples(st.just("extend"), st.floats(0, 1), st.integers(0, 255), st.integers(1, 64)),
    st.tuples(st.just("other chunk"), st.just(0.0), st.just(0), st.just(0)),
)


@FUZZ
@given(damage=damage)
def test_a_damaged_chunk_is_named_or_reads_back_unchanged(damage):
    import pyarrow.parquet as pq

    kind, where, value, count = damage
    with tempfile.TemporaryDirectory() as tmp:
        store = _written_chunks(Path(tmp) / "out")
        path = store.chunk_path(0)
        original = pq.read_table(path)
        data = bytearray(path.read_bytes())
        at = int(where * (len(data) - 1))
        if kind == "flip":
            for k in range(at, min(at + count, len(data))):
                data[k] ^= value
        elif kind == "truncate":
            data = data[:at]
        elif kind == "extend":
            data += bytes([value]) * count
        else:
            data = bytearray(store.chunk_path(1).read_bytes())
        path.write_bytes(bytes(data))
        reason = store.chunk_fault(0)
        if reason is None:  # unnoticed (e.g. the leading magic, never read): nothing a reader gets has changed
            again = pq.read_table(path)
            assert again.column_names == original.column_names, damage
            for name in original.column_names:
                a = original.column(name).to_numpy(zero_copy_only=False)
                b = again.column(name).to_numpy(zero_copy_only=False)
                same = np.array_equal(a, b, equal_nan=True) if a.dtype.kind == "f" else list(a) == list(b)
                assert same, (damage, name)  # bit for bit, NaN = NaN
        else:
            assert any(w in reason for w in ("damaged", "not a readable", "another campaign")), reason


@FUZZ
@given(
    family=st.sampled_from(sorted(FAMILIES)),
    data=st.data(),
    value=hostile.filter(lambda v: v is not None),
)
def test_a_campaigns_tuned_params_are_read_or_refused_by_the_key(family, data, value):
    """A [controller] type = "tuned" campaign's params, one generated hostile: the key as written
    is named (not the gains it derives), never an OverflowError or a derived name."""
    params = {p.name: (p.low * p.high) ** 0.5 if p.log else (p.low + p.high) / 2 for p in FAMILIES[family].parameters}
    key = data.draw(st.sampled_from(sorted(params)))
    params[key] = value
    doc = {"controller": {"type": "tuned", "family": family, "params": params}, "campaign": {"runs": 2}}
    try:
        campaign_from_dict(copy.deepcopy(doc))
    except FileError as exc:
        assert f"[controller] params.{key}" in str(exc), (doc, str(exc))
