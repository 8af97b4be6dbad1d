"""Fuzzing the command line: generated argument vectors for every command (issue #13).

Options get hostile values (nan, inf, 1e309, 1e-320, huge integers, empty strings, NUL, long
strings, other options, paths to a file, a folder, a dangling link, a bad scenario), in any
number and order, with unknown options and stray tokens. The rule, in-process via
``nlhinf.cli.main``: exit 0 with complete output, or exit 1/2 with one line
``nlhinf[ <command>]: error: ...``, or argparse's own --help (exit 0); never a traceback, and
the fixture files in the working folder are untouched. Work that would take long (the paper
study, runs of more than 5000 steps) is replaced by a sentinel raised when it is reached, so a
vector either is refused before the work or reaches it with nothing written.
"""

import json
import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import nlhinf.study.paper as paper
from nlhinf.cli import main

SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
FUZZ = settings(
    max_examples=int(120 * SCALE), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


class ReachedWork(BaseException):
    """Long work was reached (all the checks before it passed)."""


@pytest.fixture
def no_long_work(monkeypatch):
    real_run = paper.run_case

    def study(*args, **kwargs):
        raise ReachedWork("reproduce")

    def short_run(scenario, controller=None):
        if scenario.horizon / scenario.dt > 20000:  # longer than the paper's case
            raise ReachedWork("a long run")
        return real_run(scenario, controller)

    monkeypatch.setattr(paper, "reproduce", study)
    monkeypatch.setattr(paper, "run_case", short_run)


FIXTURES = {
    "f.txt": "a file\n",
    "good.toml": "[simulation]\nhorizon = 0.01\n",
    "bad.toml": "[robot]\nm11 = 'x'\n",
    "div.toml": "[initial]\nq = [100.0, -100.0]\n[simulation]\nhorizon = 20.0\n",
    "d/trajectory.npz": "the user's file\n",
    "d/notes.txt": "notes\n",
}

HOSTILE_PATHS = st.sampled_from(
    [
        "f.txt",
        "d",
        "link",
        "missing.toml",
        "bad.toml",
        "div.toml",
        ".",
        "",
        "\x00",
        "x" * 300,
        "f.txt/below",
        "d/trajectory.npz",
        "o/../f.txt",
    ]
)
NUMBERS = st.one_of(
    st.sampled_from(
        [
            "0",
            "1",
            "-1",
            "1e-320",
            "5e-324",
            "1e308",
            "1e309",
            "nan",
            "-nan",
            "inf",
            "-inf",
            "0x10",
            "1_000",
            " 1",
            "1.5",
            "350",
            "20",
            "1e-100",
            "1e100",
            "2147483648",
            "9" * 400,
            "0.01",
            "0.001",
            "1e-4",
            "+5%",
            "-5%",
            "random",
            "json",
            "txt",
            "1",
            "2",
            "3",
            "--force",
            "-h",
        ]
    ),
    st.floats().map(repr),
    st.integers(-(2**70), 2**70).map(str),
    st.text(max_size=6),
)


def option(*plausible, hostile=NUMBERS, nargs=1):
    return st.sampled_from(plausible), hostile, nargs


FLAG = (None, None, 0)
OUT = option("o", "o2", "o/sub/dir", hostile=HOSTILE_PATHS)
OPTIONS = {
    "simulate": {
        "--case": option("1", "2"),
        "--horizon": option("0.01", "0.02", "0.005"),
        "--dt": option("0.001", "0.0005", "0.002"),
        "--out": OUT,
        "--force": FLAG,
        "--plot": FLAG,
        "": option("good.toml", hostile=HOSTILE_PATHS),
    },
    "synthesize": {
        "--rho": option("1.45", "2"),
        "--gamma": option("350", "500", "90"),
        "--eps": option("0.8", "0"),
        "--v-bar": option("0.05", "0.2"),
        "--q-d": option("0.1", "0.3", "-0.2", nargs=2),
        "--plant": option("good.toml", hostile=HOSTILE_PATHS),
        "--rtol": option("1e-4", "1e-3"),
        "--no-gamma-star": FLAG,
        "--format": option("json", "txt"),
        "--out": option("o.json", "o/d.txt", hostile=HOSTILE_PATHS),
    },
    "reproduce": {
        "--out": OUT,
        "--force": FLAG,
        "--horizon": option("0.01", "20"),
        "--dt": option("0.001"),
        "--variation": option("+5%", "-5%", "random"),
        "--seed": option("0", "7"),
    },
}


@st.composite
def argv(draw):
    """A command with some of its options, plausible values, and 0-2 hostile changes: a value,
    the number of values, an unknown option or a stray token."""
    command = draw(st.sampled_from(sorted(OPTIONS) * 6 + ["", "bogus", "--help", "-h", "--debug-typo"]))
    options = OPTIONS.get(command, {})
    chosen = draw(st.lists(st.sampled_from(sorted(options)), unique=True, max_size=5)) if options else []
    bad = set(draw(st.lists(st.sampled_from(chosen), unique=True, max_size=2))) if chosen else set()
    args = [command] if command else []
    for name in chosen:
        plausible, hostile, nargs = options[name]
        args += [name] if name else []
        if nargs:
            count = draw(st.sampled_from([0, nargs + 1])) if name in bad and draw(st.booleans()) else nargs
            args += [draw(hostile if name in bad else plausible) for _ in range(count)]
    if draw(st.integers(0, 5)) == 0:
        position = draw(st.integers(0, len(args)))
        args.insert(position, draw(st.sampled_from(["--bogus", "-x", "--", "--out=", "--force=1", "extra"]) | NUMBERS))
    return args


def listing(folder: Path) -> dict:
    """Every file below folder with its content, but the fresh output folders (o..., x...)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None
        for p in sorted(folder.rglob("*"))
        if not str(p.relative_to(folder)).startswith(("o", "x", "results"))
    }


def target_of(args):
    target = None
    for i, a in enumerate(args[:-1]):
        if a == "--out":
            target = args[i + 1]
    return target


def replaceable(args) -> set:
    """What a successful command may write: synthesize its --out file, simulate its files in --out."""
    target = target_of(args)
    if target is None:
        return set()
    if args[0] == "synthesize":
        return {os.path.normpath(target)}
    names = ["trajectory.npz", "trajectory.csv", "summary.json", "trajectory.png"]
    return {os.path.normpath(os.path.join(target, n)) for n in names}


def check_output(args, out):
    """Exit 0: the output is complete."""
    command, target = args[0], target_of(args)
    if command == "synthesize":
        if target is None:
            if "txt" in args:
                numbers = [float(v) for v in out.split()]
                if len(numbers) == 72:
                    assert all(math.isfinite(v) for v in numbers)
                    return
            design = json.loads(out)
            assert all(math.isfinite(v) for row in design["P"] + design["Z"] for v in row)
        else:
            assert Path(target).is_file()
    elif command == "simulate":
        folder = Path(target or "results/simulate")
        assert np.all(np.isfinite(np.load(folder / "trajectory.npz")["q"]))
        json.loads((folder / "summary.json").read_text())


@FUZZ
@given(argv())
def test_generated_argument_vectors(capsys, no_long_work, args):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, text in FIXTURES.items():
            (tmp / name).parent.mkdir(exist_ok=True)
            (tmp / name).write_text(text)
        (tmp / "link").symlink_to(tmp / "nowhere" / "x")
        before = listing(tmp)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            try:
                code = main(args)
            except SystemExit as exc:  # argparse's --help
                assert exc.code == 0 and ("-h" in args or "--help" in args)
                code = "help"
            except ReachedWork:
                code = "work"
            out, err = capsys.readouterr()
            event(f"{next((a for a in args if a in OPTIONS), '(no command)')}: {code}")
            assert "Traceback" not in err and "Traceback" not in out
            if code == 0:
                assert err == ""
                check_output(args, out)
            elif code in (1, 2):
                lines = err.splitlines()
                assert len(lines) == 1, err
                assert re.match(r"nlhinf( (reproduce|synthesize|simulate))?: error: \S", lines[0]), err
                assert len(lines[0]) < 2100
            else:
                assert code in ("help", "work"), f"exit {code}: {err}"
            after, replaced = listing(tmp), replaceable(args) if code == 0 else set()
            # the user's files are untouched whatever happened; a success may only write its output
            assert {k: v for k, v in after.items() if k in before and k not in replaced} == {
                k: v for k, v in before.items() if k not in replaced
            }
            if code != 0:
                assert after == before
                assert not [p for p in tmp.rglob(".nlhinf-*")]
        finally:
            os.chdir(cwd)
