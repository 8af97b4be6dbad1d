"""Issue #13, class 1 (and the CLI side of class 3): no input gives a CLI user a traceback.

Every failure is one line ``nlhinf <command>: error: <what>`` on stderr naming the argument,
scenario key or path at fault, with a documented exit status (2: the input was refused; 1: the
run failed, e.g. divergence, or an internal error; 130: interrupted), quoting at most a short
prefix of any value, and leaving nothing written. The CLI runs in-process (``main(argv)``);
two subprocess runs check the real command line.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import nlhinf
from conftest import HANG_GUARD
from nlhinf._files import shown_path
from nlhinf.cli import main
from nlhinf.commands import simulate as simulate_command
from nlhinf.commands import synthesize as synthesize_command

PYTHONPATH = str(Path(nlhinf.__file__).resolve().parents[1])


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str, command: str) -> str:
    """The single error line (asserting there is exactly one, and no traceback)."""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line, got:\n{err}"
    prefix = f"nlhinf {command}: error: " if command else "nlhinf: error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def nothing_written(folder: Path, keep=()):
    """Only the entries in keep (the user's own) are in folder: no output, no temporary files."""
    assert sorted(p.name for p in folder.iterdir()) == sorted(keep)


def scenario(tmp_path, text: str, name="s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ----------------------------------------------------------------- the list (class 1)


def test_diverging_run_is_exit_1_naming_time_and_state(tmp_path, capsys):
    path = scenario(tmp_path, "[initial]\nq = [100.0, -100.0]\n")
    code, out, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
    assert code == 1
    line = one_error_line(err, "simulate")
    assert "diverged" in line
    assert re.search(r"t = \d+(\.\d+)? s", line), line  # when
    assert re.search(r"state (e|v|F|xi_\w)\w*\d = ", line), line  # which state component
    assert re.search(r"last state within the bound: e1 = \S+, e2 = ", line)  # and where it was
    nothing_written(tmp_path, keep=["s.toml"])


@pytest.mark.parametrize("kind", ["file", "dangling symlink"])
def test_out_that_cannot_be_a_folder_is_refused(tmp_path, capsys, kind):
    out = tmp_path / "o"
    if kind == "file":
        out.write_text("the user's file\n")
    else:
        out.symlink_to(tmp_path / "missing" / "target")
    code, _, err = run(capsys, "simulate", "--horizon", "0.01", "--out", out)
    assert code == 2
    line = one_error_line(err, "simulate")
    assert str(out) in line
    assert ("not a folder" if kind == "file" else "symbolic link") in line
    nothing_written(tmp_path, keep=["o"])
    if kind == "file":
        assert out.read_text() == "the user's file\n"


def test_read_only_folder_is_refused(tmp_path, capsys):
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        if os.access(parent, os.W_OK):
            pytest.skip("this user can write into a read-only folder (root)")
        code, _, err = run(capsys, "simulate", "--horizon", "0.01", "--out", parent / "o")
        assert code == 2
        line = one_error_line(err, "simulate")
        assert str(parent / "o") in line and "permission denied" in line.lower()
        assert list(parent.iterdir()) == []
    finally:
        parent.chmod(0o755)


def test_permission_denied_while_creating_the_folder_is_refused(tmp_path, capsys, monkeypatch):
    """The read-only-folder case for any user (root ignores modes): mkdir refused by the OS."""
    import nlhinf._files as files

    def refuse(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(files.os, "mkdir", refuse)
    code, _, err = run(capsys, "simulate", "--horizon", "0.01", "--out", tmp_path / "a" / "b")
    assert code == 2
    line = one_error_line(err, "simulate")
    assert "permission denied" in line.lower() and str(tmp_path / "a") in line
    nothing_written(tmp_path)


@pytest.mark.parametrize(
    "content, words",
    [
        (bytes(range(256)) * 8, "not UTF-8 text (at line 2, column 118)"),  # 0x80 after 10 + 117 bytes
        (b"a = " + b"[" * 100_000 + b"]" * 100_000, "not valid TOML"),
        (b"x = " + b"{y = " * 3000 + b"1" + b"}" * 3000, "not valid TOML"),
        (b"[target]\nq_d = " + b"[" * 60 + b"0.1" + b"]" * 60 + b"\n", "[target] q_d"),
        (b"[" + b"a." * 5000 + b"a]\n", "unknown table"),
        (b"[simulation]\nhorizon = 1" + b"0" * 5000 + b"\n", "not valid TOML: Exceeds the limit (4300 digits)"),
    ],
)
def test_binary_or_deeply_nested_scenario_is_refused(tmp_path, capsys, content, words):
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
    assert code == 2
    line = one_error_line(err, "simulate")
    assert words in line
    nothing_written(tmp_path, keep=["s.toml"])


PD = '[controller]\ntype = "pd_gravity"\nkp = 100.0\nkd = 20.0\n'
PID = '[controller]\ntype = "pid"\nkp = 100.0\nki = 10.0\nkd = 20.0\n'


@pytest.mark.parametrize(
    "text, words",
    [
        ("[simulation]\ndt = 1e-320\n", ["[simulation]", "dt"]),
        ("[simulation]\nhorizon = 1e308\n", ["[simulation] horizon"]),
        ("[simulation]\ncontrol_every = 2147483648\n", ["[simulation] control_every", "2147483648"]),
        ("[simulation]\ncontrol_every = 99999999999999999999999\n", ["[simulation] control_every"]),
        ("[simulation]\nhorizon = inf\n", ["[simulation] horizon", "finite"]),
        ("[simulation]\ndt = nan\n", ["[simulation] dt", "finite"]),
        ("[simulation]\ndt = 1979-05-27T07:32:00Z\n", ["[simulation] dt", "number"]),
        ("[design]\ngamma = 1e300\n", ["[design] gamma"]),
        ("[design]\nrho = 1e300\n", ["[design] rho"]),
        # [design] is checked when the controller is not designed from it too (ρ weights the summary)
        (f"{PD}[design]\nrho = -1.0\n", ["[design] rho", "> 0"]),
        (f"{PID}[design]\neps = -0.5\n", ["[design] eps", ">= 0"]),
        (f'{PD}[friction]\nmodel = "sigmoid"\n[design]\nrho = 0.0\n', ["[design] rho"]),
        ("[friction]\nfv = [1.0, 2.0, 3.0]\n", ["[friction] fv"]),
        ("[friction]\nfc = [1e-300, 1.0]\n", ["plant"]),
        ('[variation]\nkind = "random"\nseed = -1\n', ["[variation] seed"]),
        ("[initial]\nq = [true, 0.0]\n", ["[initial] q[0]", "number"]),
    ],
)
def test_extreme_scenario_values_are_refused_by_name(tmp_path, capsys, text, words):
    path = scenario(tmp_path, text)
    code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
    assert code == 2
    line = one_error_line(err, "simulate")
    for word in words:
        assert word in line
    nothing_written(tmp_path, keep=["s.toml"])


@pytest.mark.parametrize(
    "argv, words",
    [
        (["simulate", "--dt", "1e-320"], ["--dt"]),
        (["simulate", "--horizon", "1e308"], ["--horizon"]),
        (["simulate", "--horizon", "nan"], ["--horizon", "finite"]),
        (["simulate", "--horizon", "0.0105", "--dt", "0.001"], ["--horizon", "multiple"]),
        (["synthesize", "--gamma", "1e300", "--no-gamma-star"], ["--gamma"]),
        (["synthesize", "--gamma", "1e-300", "--no-gamma-star"], ["--gamma"]),
        (["synthesize", "--rho", "1e300", "--no-gamma-star"], ["--rho"]),
        (["synthesize", "--rtol", "2"], ["--rtol"]),
        (["synthesize", "--gamma", "20", "--no-gamma-star"], ["γ"]),
        (["synthesize", "--v-bar", "0", "--no-gamma-star"], ["v_bar"]),
        (["reproduce", "--variation", "random", "--seed", "-1"], ["--seed"]),
        (["reproduce", "--seed", "-1"], ["--seed"]),
        (["reproduce", "--dt", "1e-5"], ["--dt"]),
        (["reproduce", "--seed", "1.5"], ["--seed", "integer"]),
        (["simulate", "--case", "3"], ["--case"]),
        (["simulate", "--bogus"], ["--bogus"]),
    ],
)
def test_extreme_arguments_are_refused_by_name(tmp_path, capsys, argv, words):
    out = ["--out", str(tmp_path / "o")] if argv[0] != "synthesize" else []
    code, _, err = run(capsys, *argv, *out)
    assert code == 2
    line = one_error_line(err, argv[0])
    for word in words:
        assert word in line
    nothing_written(tmp_path)


@pytest.mark.parametrize("argv", [[], ["bogus"], ["--debug"]])
def test_no_command_or_an_unknown_one(capsys, argv):
    code, _, err = run(capsys, *argv)
    assert code == 2
    one_error_line(err, "")


def test_a_huge_value_is_quoted_short(tmp_path, capsys):
    """The issue's 50 MB value: the file is refused by its size, unread; a value that fits the size
    limit is quoted by a short prefix only; so are huge arguments."""
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(50_000_000)
    code, _, err = run(capsys, "simulate", big, "--out", tmp_path / "o")
    assert code == 2 and "bytes" in one_error_line(err, "simulate") and len(err) < 400

    path = scenario(tmp_path, '[robot]\nm11 = "' + "x" * 900_000 + '"\n')
    code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
    assert code == 2 and "[robot] m11" in one_error_line(err, "simulate") and len(err) < 400

    for argv in (
        ["simulate", "--horizon", "9" * 100_000],
        ["simulate", "--dt", "x" * 100_000],
        ["simulate", "--out", "o" * 100_000],
        ["simulate", "--variation-typo", "y" * 100_000],
        ["reproduce", "--variation", "z" * 100_000],
    ):
        code, _, err = run(capsys, *argv)
        assert code == 2
        one_error_line(err, argv[0])
        assert len(err) < 600, err[:200]
    nothing_written(tmp_path, keep=["big.toml", "s.toml"])


def test_control_characters_and_nul_in_arguments(tmp_path, capsys):
    code, _, err = run(capsys, "simulate", "--out", "a\x00b")
    assert code == 2 and "NUL" in one_error_line(err, "simulate")
    code, _, err = run(capsys, "simulate", tmp_path / "no\x1b[2Jsuch\nfile.toml", "--out", tmp_path / "o")
    assert code == 2
    line = one_error_line(err, "simulate")
    assert "\x1b" not in line and "no such scenario file" in line


def test_missing_scenario_file_and_a_folder_as_scenario(tmp_path, capsys):
    for path, words in ((tmp_path / "missing.toml", "no such scenario file"), (tmp_path, "is a folder")):
        code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
        assert code == 2 and words in one_error_line(err, "simulate")
    nothing_written(tmp_path)


# ----------------------------------------------------------------- the handler itself


def test_an_unexpected_exception_is_one_line_unless_debug(tmp_path, capsys, monkeypatch):
    def bug(args):
        raise ZeroDivisionError("a bug in the command")

    monkeypatch.setattr(simulate_command, "run", bug)
    code, _, err = run(capsys, "simulate", "--out", tmp_path / "o")
    assert code == 1
    line = one_error_line(err, "simulate")
    assert "internal error" in line and "ZeroDivisionError" in line and "--debug" in line
    with pytest.raises(ZeroDivisionError):
        main(["simulate", "--debug", "--out", str(tmp_path / "o")])
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "simulate", "--out", str(tmp_path / "o")])


def test_keyboard_interrupt_is_exit_130_quietly(tmp_path, capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(synthesize_command, "run", interrupted)
    code, out, err = run(capsys, "synthesize")
    assert code == 130 and out == "" and err == ""


def test_a_library_warning_is_one_line(tmp_path, capsys, monkeypatch):
    import warnings

    def noisy(args):
        warnings.warn("something\nspread over lines", RuntimeWarning, stacklevel=2)
        return 0

    monkeypatch.setattr(synthesize_command, "run", noisy)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        code, _, err = run(capsys, "synthesize")
    assert code == 0
    assert err == "nlhinf synthesize: warning: RuntimeWarning: something spread over lines\n"


def test_help_still_exits_0(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--help"])
    assert info.value.code == 0 and "--force" in capsys.readouterr().out


# ----------------------------------------------------------------- the real command line


def _cli(*argv, cwd, **env):
    return subprocess.run(
        [sys.executable, "-m", "nlhinf.cli", *map(str, argv)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
        env={**os.environ, "PYTHONPATH": PYTHONPATH, **env},
    )


def test_subprocess_divergence_and_refusal_have_no_traceback(tmp_path):
    scenario(tmp_path, "[initial]\nq = [100.0, -100.0]\n")
    p = _cli("simulate", "s.toml", "--out", "o", cwd=tmp_path)
    assert p.returncode == 1 and p.stdout == ""
    one_error_line(p.stderr, "simulate")
    (tmp_path / "f").write_text("")
    p = _cli("simulate", "--horizon", "0.01", "--out", "f", cwd=tmp_path)
    assert p.returncode == 2
    one_error_line(p.stderr, "simulate")
    nothing_written(tmp_path, keep=["s.toml", "f"])


def test_subprocess_closed_stdout_is_quiet(tmp_path):
    """A reader that goes away (``nlhinf synthesize | head -0``): no BrokenPipeError traceback."""
    read, write = os.pipe()
    os.close(read)
    try:
        p = subprocess.run(
            [sys.executable, "-m", "nlhinf.cli", "synthesize", "--no-gamma-star"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=HANG_GUARD,
            cwd=tmp_path,
            env={**os.environ, "PYTHONPATH": PYTHONPATH},
        )
    finally:
        os.close(write)
    assert p.returncode == 1 and p.stderr == ""


# ----------------------------------------------------------------- issue #23, classes 1-2: files read

#: Every file a command reads, with the command line that reads it first (nothing else is slow).
READERS = {
    "scenario": lambda p, out: ["simulate", p, "--out", out],
    "spec": lambda p, out: ["tune", p, "--print-spec"],
    "tuned": lambda p, out: ["compare", "--tuned", p, "--out", out],
    "campaign": lambda p, out: ["campaign", p, "--out", out],
}
COMMAND = {"scenario": "simulate", "spec": "tune", "tuned": "compare", "campaign": "campaign"}


def _refused_at_once(capsys, kind, path, out):
    """Exit 2 within 20 s (a FIFO that were opened blocking would hang: the alarm ends that)."""
    import signal

    def hung(signum, frame):
        raise TimeoutError(f"{kind} reader hung on {path}")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    try:
        code, _, err = run(capsys, *READERS[kind](path, out))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert code == 2, err
    return one_error_line(err, COMMAND[kind])


@pytest.mark.parametrize("kind", sorted(READERS))
def test_only_regular_files_are_read(tmp_path, capsys, kind):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    (tmp_path / "folder.toml").mkdir()
    (tmp_path / "link.toml").symlink_to(fifo)
    for path, what in (
        (fifo, "is a FIFO"),
        (tmp_path / "link.toml", "is a FIFO"),
        ("/dev/zero", "is a device"),
        ("/dev/null", "is a device"),
        (tmp_path / "folder.toml", "is a folder"),
    ):
        line = _refused_at_once(capsys, kind, path, tmp_path / "o")
        # the path as messages show it (a long tmp_path, e.g. under pytest-xdist, is shortened in
        # the middle; the file name stays whole)
        assert what in line and shown_path(path) in line and "only regular files are read" in line
        assert os.path.basename(str(path)) in line
    nothing_written(tmp_path, keep=["fifo.toml", "folder.toml", "link.toml"])


def test_the_size_cap_holds_while_reading(tmp_path):
    """The reader counts what it reads: a file whose size stat() does not tell (/proc: 0 bytes)
    is still cut at the cap, and a regular file one byte over the cap is refused."""
    from nlhinf._files import FileError, read_bytes

    assert os.stat("/proc/self/maps").st_size == 0
    with pytest.raises(FileError, match="more than 100 bytes"):
        read_bytes("/proc/self/maps", "test file", max_bytes=100)
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * 1_000_001)
    with pytest.raises(nlhinf.ScenarioError, match="more than 1000000 bytes"):
        nlhinf.load_scenario(big)
    big.write_bytes(b"#" * 1_000_000)  # at the cap: read (a comment, the paper's case)
    assert nlhinf.load_scenario(big).q_d == nlhinf.paper_case(1).q_d


@pytest.mark.parametrize("kind", sorted(READERS))
def test_a_long_path_keeps_the_file_name_and_the_place(tmp_path, capsys, kind):
    folder = tmp_path / ("long path " * 8) / "home-user-projects" / "robot-experiments-2026"
    folder.mkdir(parents=True)
    name = "the-one-i-edited.json" if kind == "tuned" else "the-one-i-edited.toml"
    path = folder / name
    if kind == "tuned":
        path.write_text('{\n  "format": "nlhinf-tuned/1",\n  "families": {,}\n}\n')
        place = "line 3, column 16"  # the comma, after '  "families": {' (15 characters)
    else:
        path.write_text("[simulation]\nhorizon = 1.0\ndt = = 2\n")
        place = "line 3, column 6"  # the second '='
    line = _refused_at_once(capsys, kind, path, tmp_path / "o")
    assert f"{name}'" in line and place in line, line
    assert str(tmp_path)[:20] in line and len(line) < 300  # the start too, shortened in the middle


def test_a_byte_that_is_not_utf8_is_named_by_line_and_column(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_bytes(b"[simulation]\nhorizon = 1.0 # caf\xe9\n")
    line = _refused_at_once(capsys, "scenario", path, tmp_path / "o")
    assert "not UTF-8 text (at line 2, column 20)" in line  # 'horizon = 1.0 # caf' is 19 bytes


def test_file_errors_are_siblings_under_one_base():
    """Issue #18 item 2: ScenarioError, SpecError and CampaignError share errors.FileError (a
    ValueError) and none catches another; the old import places still give the same classes."""
    from nlhinf.errors import FileError
    from nlhinf.study.campaign.uncertainty import CampaignError
    from nlhinf.study.scenario import ScenarioError
    from nlhinf.tuning.spec import SpecError

    kinds = (ScenarioError, SpecError, CampaignError)
    assert kinds == (nlhinf.ScenarioError, nlhinf.SpecError, nlhinf.CampaignError)
    for kind in kinds:
        assert issubclass(kind, FileError) and issubclass(kind, ValueError)
        assert [other for other in kinds if issubclass(kind, other)] == [kind]


# ----------------------------------------------------------------- issue #23, classes 4-5: what the user wrote


def _tuned_file(tmp_path, change):
    """The committed tuned-designs file with one change (a function of the parsed record)."""
    import copy
    import json

    from nlhinf.tuning.record import DEFAULT_TUNED

    record = copy.deepcopy(json.loads(DEFAULT_TUNED.read_text()))
    change(record)
    path = tmp_path / "tuned.json"
    path.write_text(json.dumps(record))  # json writes nan as NaN, as a careless tool would
    return path


def _param(family, key, value):
    return lambda r: r["families"][family]["params"].__setitem__(key, value)


@pytest.mark.parametrize(
    "change, words",
    [
        (
            _param("pd_gravity", "omega", float("nan")),
            "families.pd_gravity.params.omega = nan: expected a finite number",
        ),
        (
            _param("pd_gravity", "zeta", -0.9),
            "families.pd_gravity.params.zeta = -0.9: must be a number in the family's box [0.3, 3]",
        ),
        (
            _param("hinf_paper", "gamma_ratio", 0.5),
            "families.hinf_paper.params.gamma_ratio = 0.5: must be a number in the family's box [1.01, 10]",
        ),
        (
            _param("pid", "omega", 1e308),
            "families.pid.params.omega = 1e+308: must be a number in the family's box [2, 80] rad/s",
        ),
        (_param("pid", "omega", 10**400), "families.pid.params.omega = 1000"),  # an int beyond float range
        (_param("pid", "kp", 1.0), "families.pid.params: has ['alpha_ratio', 'kp', 'omega', 'tf', 'zeta']"),
        (lambda r: r["families"]["pid"].pop("meets_spec"), "families.pid.meets_spec: missing"),
        (lambda r: r.pop("spec_toml"), "spec_toml: missing"),
        (
            lambda r: r["families"].__setitem__("bogus", r["families"]["pid"]),
            "families.bogus: unknown controller family",
        ),
        (lambda r: r.__setitem__("extra", 1), "'extra': unknown key"),
        (lambda r: r.__setitem__("spec_toml", "[tuner]\nbudget = 0\n"), "spec_toml: [tuner] budget"),
        (
            lambda r: r["families"]["pid"].__setitem__("values", [[[[1]]]] * 2),
            "families.pid.values = [[[[1]]], [[[1]]]]: expected an object",
        ),
    ],
)
def test_a_tuned_file_is_checked_whole_and_named_by_its_keys(tmp_path, capsys, change, words):
    path = _tuned_file(tmp_path, change)
    code, _, err = run(capsys, "compare", "--tuned", path, "--out", tmp_path / "o")
    assert code == 2
    line = one_error_line(err, "compare")
    assert "tuned.json'" in line and words in line, line
    assert "internal error" not in line and "kd=" not in line


def test_a_tuned_file_with_a_deeply_nested_value_is_refused(tmp_path, capsys):
    path = tmp_path / "tuned.json"
    path.write_text('{"format": "nlhinf-tuned/1", "x": ' + "[" * 100_000 + "]" * 100_000 + "}")
    line = _refused_at_once(capsys, "tuned", path, tmp_path / "o")
    assert "not valid JSON: nested too deeply" in line


@pytest.mark.parametrize(
    "text, words",
    [
        ("[simulation]\ndt = 0\n", "[simulation] dt: expected a finite number > 0, got 0.0"),
        (
            "[simulation]\ndt = 0.003\n",
            "[requirements] noise_horizon = 2.0 with [simulation] dt = 0.003: must be a whole multiple of dt=0.003",
        ),
        (
            '[[case]]\nname = "big"\nw = [1e308, 0, 0, 0, 0, 0]\n',
            "[[case]] w (case 'big') = [1e+308, 0.0, 0.0, 0.0, 0.0, 0.0]: every entry must be below 10000",
        ),
    ],
)
def test_a_spec_error_names_the_key_written(tmp_path, capsys, text, words):
    path = scenario(tmp_path, text, "spec.toml")
    code, _, err = run(capsys, "tune", path, "--print-spec")
    assert code == 2 and words in one_error_line(err, "tune")


def test_a_run_time_argument_error_names_the_scenario_key(tmp_path, capsys):
    """simulate()'s controller_state0 is the scenario's [initial] xi, its q0 the [initial] q."""
    for text, words in (
        (
            "[initial]\nxi = [1e7, 0, 0, 0, 0, 0]\n",
            "[initial] xi = [10000000.0, 0.0, 0.0, 0.0, 0.0, 0.0]: must lie within state_bound=1e+06",
        ),
        ("[initial]\nq = [2e6, 0]\n", "[initial] q = "),
    ):
        path = scenario(tmp_path, text + "[simulation]\nhorizon = 0.01\n")
        code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
        line = one_error_line(err, "simulate")
        assert code == 2 and words in line and "controller_state0" not in line, line


def test_the_python_campaign_takes_the_files_defaults():
    """Campaign(controller="pd_gravity", controller_params={kp, kd}) gets the file's tf = 0.01 (it
    failed with a bare KeyError 'tf'), and plans the same campaign (digest) as the file."""
    from nlhinf.study.campaign.spec import campaign_from_dict

    api = nlhinf.Campaign(controller="pd_gravity", controller_params={"kp": 200.0, "kd": 20.0}, runs=4).plan()
    table = {"controller": {"type": "pd_gravity", "kp": 200.0, "kd": 20.0}, "campaign": {"runs": 4}}
    file = campaign_from_dict(table).plan()
    # tf: the registry keeps one value for every joint as one number, as the file reads it
    assert api.controller_params["tf"] == 0.01 and api.digest == file.digest
    with pytest.raises(nlhinf.CampaignError, match=r"\[controller\] kd: required"):
        nlhinf.Campaign(controller="pd_gravity", controller_params={"kp": 200.0}).plan()
