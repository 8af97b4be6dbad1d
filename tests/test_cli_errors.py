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
from nlhinf import cli
from nlhinf.cli import main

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
        (bytes(range(256)) * 8, "not valid TOML"),
        (b"a = " + b"[" * 100_000 + b"]" * 100_000, "not valid TOML"),
        (b"x = " + b"{y = " * 3000 + b"1" + b"}" * 3000, "not valid TOML"),
        (b"[target]\nq_d = " + b"[" * 60 + b"0.1" + b"]" * 60 + b"\n", "[target] q_d"),
        (b"[" + b"a." * 5000 + b"a]\n", "unknown table"),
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
    assert "\x1b" not in line and "cannot be read" in line


def test_missing_scenario_file_and_a_folder_as_scenario(tmp_path, capsys):
    for path, words in ((tmp_path / "missing.toml", "cannot be read"), (tmp_path, "is a directory")):
        code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o")
        assert code == 2 and words in one_error_line(err, "simulate")
    nothing_written(tmp_path)


# ----------------------------------------------------------------- the handler itself


def test_an_unexpected_exception_is_one_line_unless_debug(tmp_path, capsys, monkeypatch):
    def bug(args):
        raise ZeroDivisionError("a bug in the command")

    monkeypatch.setattr(cli, "_simulate", bug)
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

    monkeypatch.setattr(cli, "_synthesize", interrupted)
    code, out, err = run(capsys, "synthesize")
    assert code == 130 and out == "" and err == ""


def test_a_library_warning_is_one_line(tmp_path, capsys, monkeypatch):
    import warnings

    def noisy(args):
        warnings.warn("something\nspread over lines", RuntimeWarning, stacklevel=2)
        return 0

    monkeypatch.setattr(cli, "_synthesize", noisy)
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
        timeout=120,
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
            timeout=120,
            cwd=tmp_path,
            env={**os.environ, "PYTHONPATH": PYTHONPATH},
        )
    finally:
        os.close(write)
    assert p.returncode == 1 and p.stderr == ""
