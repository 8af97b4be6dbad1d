"""Issue #13, class 2: multi-file output is all or nothing, and a user's files are never lost.

A command's files all appear in --out or none does, whatever fails: the work, a move into
place (the files moved before it are taken out again), SIGTERM/SIGINT while the files are
staged or moved. Files of the same name are refused without --force; with --force the
originals come back if the output fails. Unrelated files in --out are untouched, and no
temporary file or folder is left anywhere. Signals are sent to real subprocesses, paused at a
known point by the NLHINF_TEST_PAUSE hook.
"""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import nlhinf
import nlhinf._files as files
from conftest import CLI_FROM_A_SHELL, HANG_GUARD
from nlhinf.cli import main

PYTHONPATH = str(Path(nlhinf.__file__).resolve().parents[1])
SIMULATE = ["trajectory.csv", "trajectory.npz", "summary.json"]


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def listing(folder: Path) -> dict:
    """Every file below folder (hidden ones too) with its content."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


def user_folder(tmp_path) -> Path:
    """--out holding the user's own files: one unrelated, two with the names simulate writes."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("the user's notes\n")
    (out / "summary.json").write_text('{"the user": "summary"}\n')
    (out / "trajectory.csv").write_text("the user's table\n")
    return out


def complete_simulate_output(out: Path):
    data = np.load(out / "trajectory.npz")
    assert data["t"][-1] == pytest.approx(0.02)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "paper case 1"
    assert (out / "trajectory.csv").read_text().startswith("t,")


# ----------------------------------------------------------------- refusing to replace


def test_same_name_files_are_refused_without_force_and_replaced_with_it(tmp_path, capsys):
    out = user_folder(tmp_path)
    before = listing(tmp_path)
    code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", out)
    assert code == 2 and "--force" in err and "exists" in err
    assert listing(tmp_path) == before

    code, stdout, _ = run(capsys, "simulate", "--horizon", "0.02", "--out", out, "--force")
    assert code == 0 and "replaced" in stdout
    complete_simulate_output(out)
    assert (out / "notes.txt").read_text() == "the user's notes\n"
    assert sorted(p.name for p in out.iterdir()) == sorted(SIMULATE + ["notes.txt"])


def test_reproduce_does_not_replace_a_users_report(tmp_path, capsys):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "report.md").write_text("# my own report\n")
    code, _, err = run(capsys, "reproduce", "--out", out)
    assert code == 2 and "report.md" in err and "--force" in err
    assert listing(tmp_path) == {"paper": None, "paper/report.md": b"# my own report\n"}


def test_a_folder_of_the_same_name_is_never_replaced(tmp_path, capsys):
    """The issue's ``mkdir -p o/trajectory.npz``: refused before any work, with or without --force."""
    out = tmp_path / "o"
    (out / "trajectory.npz").mkdir(parents=True)
    (out / "trajectory.npz" / "inside").write_text("kept\n")
    before = listing(tmp_path)
    for force in ([], ["--force"]):
        code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", out, *force)
        assert code == 2 and "trajectory.npz" in err and "folder" in err
        assert listing(tmp_path) == before


# ----------------------------------------------------------------- failures while writing


@pytest.mark.parametrize("force", [False, True])
def test_a_failing_move_takes_back_the_files_moved_before_it(tmp_path, capsys, monkeypatch, force):
    out = user_folder(tmp_path) if force else tmp_path / "o"
    before = listing(tmp_path)
    real_move, calls = files._move, []

    def failing_second_move(src, dst, replace):
        calls.append(dst.name)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", str(dst))
        real_move(src, dst, replace)

    monkeypatch.setattr(files, "_move", failing_second_move)
    code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", out, *(["--force"] if force else []))
    assert len(calls) == 2  # one file was in place when the second move failed
    assert code == 1 and "no space left on device" in err.lower() and calls[1] in err
    assert listing(tmp_path) == before  # the first file taken out again, the user's originals back


def test_a_conflict_appearing_while_staging_is_refused_and_rolled_back(tmp_path, capsys, monkeypatch):
    """Another program creates a folder of one of the names between the first check and the
    moves: the files moved before it are taken out again."""
    out = user_folder(tmp_path)
    (out / "summary.json").unlink()
    (out / "trajectory.csv").unlink()

    def conflict(where, detail="", until=None):
        if where == "stage":
            (out / "trajectory.npz").mkdir()

    monkeypatch.setattr(files, "_pause", conflict)
    code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", out)
    assert code == 2 and "trajectory.npz" in err
    assert listing(tmp_path) == {"o": None, "o/notes.txt": b"the user's notes\n", "o/trajectory.npz": None}


def test_a_failure_while_staging_leaves_nothing(tmp_path, capsys, monkeypatch):
    def full_disk(self, path):
        Path(path).write_text("half a tab")
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(nlhinf.SimulationResult, "to_csv", full_disk)
    code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", tmp_path / "new" / "o")
    assert code == 1 and "trajectory.csv" in err
    assert listing(tmp_path) == {}  # not even the folders it created


def test_staged_output_directly(tmp_path):
    out = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError):
        with files.staged_output(out) as tmp:
            (tmp / "x.txt").write_text("x")
            raise RuntimeError("the work failed")
    assert listing(tmp_path) == {}
    with files.staged_output(out, names=["x.txt"]) as tmp:
        (tmp / "x.txt").write_text("x")
    assert listing(tmp_path) == {"a": None, "a/b": None, "a/b/x.txt": b"x"}
    with pytest.raises(files.OutputError, match="x.txt"):
        with files.staged_output(out, names=["x.txt"], replace=False):
            pass
    with pytest.raises(files.OutputError, match="x.txt"):  # not announced in names: refused at the move
        with files.staged_output(out, replace=False) as tmp:
            (tmp / "x.txt").write_text("y")
    assert listing(tmp_path) == {"a": None, "a/b": None, "a/b/x.txt": b"x"}


def test_staged_output_in_a_thread(tmp_path):
    """Signal handlers are for the main thread only: a worker thread still writes all or nothing."""
    errors = []

    def work():
        try:
            with files.staged_output(tmp_path / "o") as tmp:
                (tmp / "x").write_text("x")
            with files.staged_output(tmp_path / "o") as tmp:
                (tmp / "y").write_text("y")
                raise ValueError("failed")
        except ValueError:
            pass
        except BaseException as exc:  # noqa: BLE001
            errors.append(exc)

    thread = threading.Thread(target=work)
    thread.start()
    thread.join(60)
    assert not errors and listing(tmp_path) == {"o": None, "o/x": b"x"}
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_synthesize_out_file(tmp_path, capsys):
    target = tmp_path / "real.json"
    link = tmp_path / "link.json"
    link.symlink_to(target)
    target.write_text("old\n")
    code, _, err = run(capsys, "synthesize", "--no-gamma-star", "--out", link)  # issue #23 class 3
    assert code == 2 and "link.json': exists; not replaced without --force" in err
    code, _, _ = run(capsys, "synthesize", "--no-gamma-star", "--out", link, "--force")
    # the link itself is replaced; its target (which could be anywhere) is never written through
    assert code == 0 and not link.is_symlink() and json.loads(link.read_text())["gamma"] == 350.0
    assert target.read_text() == "old\n"
    link.unlink()
    link.symlink_to(target)
    (tmp_path / "dangling.json").symlink_to(tmp_path / "missing" / "x.json")
    for path, culprit, words in (
        (tmp_path / "dangling.json", "dangling.json", "symbolic link"),
        (tmp_path, str(tmp_path), "is a folder"),
        (tmp_path / "real.json" / "sub.json", "real.json", "not a folder"),
    ):
        code, _, err = run(capsys, "synthesize", "--no-gamma-star", "--out", path)
        assert code == 2 and f"{culprit}'" in err and words in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling.json", "link.json", "real.json"]


def test_a_device_or_fifo_is_never_replaced(tmp_path, capsys):
    """``synthesize --out /dev/null`` as root would have renamed a file over the device node."""
    fifo = tmp_path / "design.json"
    os.mkfifo(fifo)
    code, _, err = run(capsys, "synthesize", "--no-gamma-star", "--out", fifo)
    assert code == 2 and "not a regular file" in err
    out = tmp_path / "o"
    out.mkdir()
    os.mkfifo(out / "summary.json")
    code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", out, "--force")
    assert code == 2 and "summary.json" in err and "not a regular file" in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["design.json", "o", "summary.json"]
    assert all(p.is_fifo() for p in (fifo, out / "summary.json"))


def test_output_files_have_the_permissions_of_new_files(tmp_path, capsys):
    """Not mkstemp's 0600: a design or a result is as readable as any file the user creates."""
    mask = os.umask(0o022)
    try:
        assert run(capsys, "synthesize", "--no-gamma-star", "--out", tmp_path / "d.json")[0] == 0
        assert run(capsys, "simulate", "--horizon", "0.02", "--out", tmp_path / "o")[0] == 0
    finally:
        os.umask(mask)
    for path in (tmp_path / "d.json", tmp_path / "o" / "summary.json", tmp_path / "o" / "trajectory.npz"):
        assert path.stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "o").stat().st_mode & 0o777 == 0o755


def test_a_failing_write_of_one_file_leaves_nothing(tmp_path, capsys, monkeypatch):
    (tmp_path / "d.json").write_text("the old design\n")

    def full_disk(src, dst, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", full_disk)  # the move that replaces (--force)
    monkeypatch.setattr(files.os, "link", full_disk)  # the move that never replaces
    code, _, err = run(capsys, "synthesize", "--no-gamma-star", "--out", tmp_path / "sub" / "d.json")
    assert code == 1 and "no space left" in err.lower() and "d.json" in err
    code, _, err = run(capsys, "synthesize", "--no-gamma-star", "--out", tmp_path / "d.json", "--force")
    assert code == 1
    assert listing(tmp_path) == {"d.json": b"the old design\n"}


# ----------------------------------------------------------------- signals (subprocesses)


def _start(tmp_path, where, *argv):
    hook = tmp_path / "hook"
    hook.mkdir()
    env = {**os.environ, "PYTHONPATH": PYTHONPATH, files.PAUSE_ENV: f"{where}:{hook}"}
    proc = subprocess.Popen(
        [*CLI_FROM_A_SHELL, *map(str, argv)],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + HANG_GUARD
    while not (hook / "paused").exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the writer did not reach the pause: {proc.communicate()}")
        time.sleep(0.01)
    return proc, hook


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_while_staging_leaves_nothing(tmp_path, sig, status):
    parent = tmp_path / "parent"
    parent.mkdir()
    (parent / "unrelated.txt").write_text("u\n")
    proc, hook = _start(tmp_path, "stage", "simulate", "--horizon", "0.02", "--out", parent / "o")
    staged = Path((hook / "paused").read_text())
    assert sorted(p.name for p in staged.iterdir()) == sorted(SIMULATE)  # partial output exists now
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=HANG_GUARD)
    assert proc.returncode == status and err == "" and "wrote" not in out
    assert listing(parent) == {"unrelated.txt": b"u\n"}  # no temporary folder, no --out folder


def test_sigterm_while_moving_restores_the_originals(tmp_path):
    out = user_folder(tmp_path)
    before = listing(out)
    proc, hook = _start(tmp_path, "commit", "simulate", "--horizon", "0.02", "--out", out, "--force")
    # the first file (in name order) is in place, the user's one of that name set aside
    assert json.loads((out / "summary.json").read_text())["scenario"] == "paper case 1"
    proc.send_signal(signal.SIGTERM)  # held back while a file moves; the pause ends when it arrives
    _, err = proc.communicate(timeout=HANG_GUARD)
    assert proc.returncode == 143 and err == ""
    assert listing(out) == before


# ----------------------------------------------------------------- issue #23, class 3


def test_an_existing_out_file_is_replaced_only_with_force(tmp_path, capsys):
    mine = tmp_path / "mine.json"
    mine.write_text("my notes\n")
    for argv in (["synthesize", "--no-gamma-star"], ["tune", "--budget", "1"]):  # tune: refused before tuning
        code, _, err = run(capsys, *argv, "--out", mine)
        assert code == 2 and "mine.json': exists; not replaced without --force" in err
        assert mine.read_text() == "my notes\n"
    assert run(capsys, "synthesize", "--no-gamma-star", "--out", mine, "--force")[0] == 0
    assert json.loads(mine.read_text())["gamma"] == 350.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.json"]


def test_compare_never_replaces_a_users_file_without_force(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "comparison.md").write_text("my own comparison\n")
    code, _, err = run(capsys, "compare", "--out", out, "--mc", "1")
    assert code == 2 and "comparison.md': exists; not replaced without --force" in err
    assert listing(tmp_path) == {"o": None, "o/comparison.md": b"my own comparison\n"}


def test_the_comparison_writer_refuses_and_replaces_as_told(tmp_path, monkeypatch):
    """CompareResult.write is staged_output with the compare files: nothing of the user's goes
    without replace=True, and then every file is the new one."""
    from nlhinf.study import compare as compare_mod

    out = tmp_path / "o"
    out.mkdir()
    (out / "comparison.json").write_text("mine\n")
    result = object.__new__(compare_mod.ComparisonResult)
    monkeypatch.setattr(compare_mod.ComparisonResult, "summary", lambda self: {"new": True})
    monkeypatch.setattr("nlhinf.study.compare_report.markdown", lambda r: "new\n")

    class Figure:
        def savefig(self, path, dpi):
            Path(path).write_bytes(b"png")

    for name in ("cases_figure", "monte_carlo_figure"):
        monkeypatch.setattr(f"nlhinf.study.compare_report.{name}", lambda r, **kw: Figure())
    monkeypatch.setattr("matplotlib.pyplot.close", lambda fig: None)
    with pytest.raises(files.OutputError, match="comparison.json"):
        result.write(out)
    assert listing(tmp_path) == {"o": None, "o/comparison.json": b"mine\n"}
    result.write(out, replace=True)
    assert json.loads((out / "comparison.json").read_text()) == {"new": True}
    assert sorted(p.name for p in out.iterdir()) == sorted(compare_mod.FILES)


def test_out_through_a_missing_folder_and_dot_dot(tmp_path, capsys):
    """``--out a/../b`` with no ``a``: the user means ``b`` (and no ``a`` is left behind)."""
    code, _, err = run(capsys, "simulate", "--horizon", "0.02", "--out", tmp_path / "a" / ".." / "b")
    assert code == 0, err
    assert sorted(listing(tmp_path)) == ["b", "b/summary.json", "b/trajectory.csv", "b/trajectory.npz"]
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")  # an existing link: '..' is the kernel's (its target's parent)
    code, _, err = run(capsys, "synthesize", "--no-gamma-star", "--out", tmp_path / "link" / ".." / "d.json")
    assert code == 0 and (tmp_path / "d.json").is_file()
