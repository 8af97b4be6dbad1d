"""Fuzzing the files the package reads and writes (issue #23): every reader, every writer.

Generators, one per class of the issue:

- class 1, files that are not regular files: a FIFO, a folder, a device, a symbolic link to one
  of them, a file over the size cap, given to each reader (scenario, spec, tuned designs,
  campaign) under generated names;
- class 2, messages that lose the file's name: generated paths (deep, long, odd characters)
  holding a document with one error (a TOML syntax error, a byte that is not UTF-8) at a
  generated line: the message names the file and that line;

The rule for each: exit 2 at once, one line naming the file (its name is never cut), the place
where there is one, nothing written.
"""

import os
import signal
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nlhinf.cli import main

SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
FUZZ = settings(
    max_examples=int(40 * SCALE), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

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
    than nlhinf._files.NAME_SHOWN characters (as written in a quoted path)."""
    written = repr(name)[1:-1]
    return written if len(written) <= 100 else written[:40]


def make_folder(root: Path, parts) -> Path:
    folder = root.joinpath(*parts) if parts else root
    folder.mkdir(parents=True, exist_ok=True)
    return folder


# ----------------------------------------------------------------- class 1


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
        folder = make_folder(root / "in", parts)
        path = folder / name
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
                fh.truncate(1_000_001 + len(name))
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
