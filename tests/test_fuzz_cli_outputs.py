"""Fuzzing where the commands write (issue #23, class 3): generated ``--out`` targets for
``compare``, ``tune``, ``campaign``, ``identify`` and ``excite``.

Each command gets every ``--out`` of a hostile set — a new folder, a nested new one, a folder
holding the user's files under the names the command writes, the same through a link to a folder
elsewhere, a regular file, a FIFO, a dangling link, ``a/../b``, a file as a parent, ``''``, NUL,
300 characters, ``.`` — without ``--force`` and, where it can matter, with it (every combination: the set is small,
and a sample would leave some out). The rule, in process through ``nlhinf.cli.main``:

- exit 0: the command's files are at the target, nothing else of the user's changed, and with
  ``--force`` only the user's files of the names it writes were replaced;
- otherwise one line ``nlhinf <command>: error: ...`` (exit 1 or 2) and nothing changed at all,
  no temporary file left;
- never a traceback, never a hang (a FIFO is never opened).

The long work (the comparison's runs, the tuning, the identification, the trajectory optimization)
is replaced by its result, computed once by the real function with small settings, so the real
writers run for every case; so does every figure's file, but without drawing its pixels
(``savefig`` writes a stub: what is tested is where files go, not what a figure shows). The
campaign runs for real (four 50 ms runs) on one in-process Dask client shared by the cases.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import re
import tempfile
from pathlib import Path

import pytest

import nlhinf
from nlhinf.cli import main
from nlhinf.commands.excite import FILES as EXCITE_FILES
from nlhinf.identify.outputs import output_names
from nlhinf.study.compare import FILES as COMPARE_FILES

#: The campaign runner's module (one place: the campaign may move between layers).
RUNNER = "nlhinf.study.campaign.runner"

#: The names any of the commands writes, all present in the user's folders d/ and ext/.
USER_NAMES = (
    "comparison.md",
    "comparison.json",
    "cases.png",
    "report.md",
    "parameters.json",
    "campaign.toml",
    "trajectory.csv",
    "excitation.md",
    "summary.md",
    "summary.json",
)
CAMPAIGN = """\
[campaign]
name = "output fuzz"
runs = 4
seed = 3
[simulation]
horizon = 0.05
[uncertain]
"arm.m11" = "±5%"
"""
FOLDER_TARGETS = ["o", "o2/sub/dir", "o3/../o4"]
FILE_TARGETS = ["o.json", "o2/sub/t.json", "o3/../o4.json"]
HOSTILE = [
    "d",
    "dlink",
    "d/notes.txt",
    "f.txt",
    "fifo",
    "link",
    "o/../f.txt",
    "f.txt/below",
    "",
    "\x00",
    "x" * 300,
    ".",
]


@pytest.fixture(scope="module")
def results():
    """The real results of the long work, with small settings (computed once)."""
    from nlhinf.identify import synthetic_log
    from nlhinf.identify.excitation import exciting_trajectory
    from nlhinf.identify.pipeline import identify
    from nlhinf.study.compare import compare
    from nlhinf.tuning import default_spec, tune_families

    log = synthetic_log(nlhinf.TwoLinkArm(m11=9.0), nlhinf.LuGreFriction(), duration=6.0, seed=1).log
    return {
        "compare": compare(None, mc=2, horizon=0.5, mc_horizon=0.2, l2_horizon=0.3),
        "tune": tune_families(default_spec(), ["pd_gravity"], budget=2),
        "identify": identify(log, "two-link", friction=("coulomb-viscous", "dahl"), inertia=True),
        "excite": exciting_trajectory(
            nlhinf.TwoLinkArm(), duration=10.0, restarts=1, iterations=5, harmonics=3, base_frequency=0.1
        ),
    }


@pytest.fixture(scope="module")
def dask_client():
    from dask.distributed import Client

    client = Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None)
    yield client
    client.close()


@pytest.fixture
def fast_work(results, dask_client, monkeypatch):
    # by module object: the name nlhinf.identify is also the package's function
    for module, name, key in (
        ("nlhinf.study.compare", "compare", "compare"),
        ("nlhinf.tuning", "tune_families", "tune"),
        ("nlhinf.identify.pipeline", "identify", "identify"),
        ("nlhinf.identify.excitation", "exciting_trajectory", "excite"),
    ):
        real = getattr(importlib.import_module(module), name)
        # wraps: the signature stays the real one (excite's parser reads its defaults from it)
        fake = functools.wraps(real)(lambda *a, _key=key, **k: results[_key])
        monkeypatch.setattr(importlib.import_module(module), name, fake)

    def stub_savefig(self, path, *args, **kwargs):
        Path(path).write_bytes(b"a figure")

    monkeypatch.setattr("matplotlib.figure.Figure.savefig", stub_savefig)

    @contextlib.contextmanager
    def shared(*args, **kwargs):
        yield dask_client

    monkeypatch.setattr(importlib.import_module(RUNNER), "dask_client", shared)


def written_names(command: str, results) -> tuple:
    """The files a successful command writes into its --out folder (campaign: anything, as its
    folder must have been new or empty)."""
    if command == "compare":
        return COMPARE_FILES
    if command == "identify":
        return output_names(results["identify"])
    if command == "excite":
        return EXCITE_FILES
    return ()


#: The targets where --force can change the outcome (something is there already).
OCCUPIED = {"d", "dlink", "d/notes.txt", "f.txt", "fifo", "link", "."}
COMMANDS = {
    "compare": ["compare", "--mc", "2"],
    "tune": ["tune", "--family", "pd_gravity"],
    "campaign": ["campaign", "c.toml"],
    "identify": ["identify", "log.csv"],
    "excite": ["excite"],
}


def vectors():
    for command, args in COMMANDS.items():
        for target in (FILE_TARGETS if command == "tune" else FOLDER_TARGETS) + HOSTILE:
            yield [*args, "--out", target]
            if command != "campaign" and target in OCCUPIED:  # the campaign has no --force
                yield [*args, "--out", target, "--force"]


def listing(folder: Path) -> dict:
    """Every entry below folder (links not followed, a FIFO never opened): its bytes, 'dir',
    'fifo' or 'link -> target'."""
    found = {}
    for root, dirs, names in os.walk(folder):
        for name in dirs + names:
            p = Path(root) / name
            key = str(p.relative_to(folder))
            if p.is_symlink():
                found[key] = f"link -> {os.readlink(p)}"
            elif p.is_dir():
                found[key] = "dir"
            elif p.is_fifo():
                found[key] = "fifo"
            else:
                found[key] = p.read_bytes()
    return found


def make_fixtures(tmp: Path):
    (tmp / "f.txt").write_text("a file\n")
    for folder in ("d", "ext"):
        (tmp / folder).mkdir()
        (tmp / folder / "notes.txt").write_text("notes\n")
        for name in USER_NAMES:
            (tmp / folder / name).write_text(f"the user's {name}\n")
    (tmp / "dlink").symlink_to(tmp / "ext")
    (tmp / "link").symlink_to(tmp / "nowhere" / "x")
    os.mkfifo(tmp / "fifo")
    (tmp / "c.toml").write_text(CAMPAIGN)
    (tmp / "log.csv").write_text("t,q_1,q_2,tau_1,tau_2\n")  # never read: identify is replaced


def check_success(args, tmp: Path, before: dict, after: dict, results):
    """Exit 0: the output is where --out says, and only what the command writes changed."""
    command, target = args[0], args[args.index("--out") + 1]
    where = Path(os.path.realpath(tmp / target))
    if command == "tune":
        assert where.is_file() and where.read_text().startswith("{")
        allowed = {where}
    else:
        assert where.is_dir()
        names = written_names(command, results)
        assert all((where / n).is_file() for n in names), sorted(os.listdir(where))
        allowed = {where / n for n in names}
    for key in set(before) | set(after):
        if before.get(key) == after.get(key):
            continue
        real = Path(os.path.realpath(tmp / key))
        if key not in before:  # new: at or below the target, or a folder leading to it
            leading = after[key] == "dir" and real in where.parents
            assert real == where or where in real.parents or leading, f"{key} written outside --out"
        else:  # changed or removed: only a file of the command's names, and only with --force
            assert "--force" in args and real in allowed, f"{key} changed"


@pytest.mark.parametrize("args", list(vectors()), ids=repr)
def test_out_targets(capsys, fast_work, results, args):
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        make_fixtures(tmp)
        before = listing(tmp)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            try:
                code = main(args)
            except SystemExit as exc:  # argparse's own usage errors exit 2
                code = exc.code
            out, err = capsys.readouterr()
            assert "Traceback" not in out + err
            after = listing(tmp)
            if code == 0:
                assert args[args.index("--out") + 1] != "", "an empty --out is refused"
                check_success(args, tmp, before, after, results)
            else:
                assert code in (1, 2), f"exit {code}: {err}"
                lines = err.strip().splitlines()
                assert lines and re.match(rf"nlhinf( {args[0]})?: error: \S", lines[-1]), err
                assert len([ln for ln in lines if "error:" in ln]) == 1, err
                assert after == before
        finally:
            os.chdir(cwd)


def test_the_generator_reaches_every_outcome(results, fast_work, capsys, tmp_path):
    """The fixtures make both outcomes reachable for every command: a new target works, the user's
    folder of the same names is refused without --force (the campaign's: not empty)."""
    make_fixtures(tmp_path)
    os.chdir(tmp_path)
    for args in (
        ["compare"],
        ["tune", "--family", "pd_gravity"],
        ["campaign", "c.toml"],
        ["identify", "log.csv"],
        ["excite"],
    ):
        new = f"new-{args[0]}" + (".json" if args[0] == "tune" else "")
        assert main([*args, "--out", new]) == 0, capsys.readouterr().err
        capsys.readouterr()
        used = "f.txt" if args[0] == "tune" else "d"
        assert main([*args, "--out", used]) == 2
        assert "error:" in capsys.readouterr().err
