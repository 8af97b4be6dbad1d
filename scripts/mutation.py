#!/usr/bin/env python3
"""Mutation testing of nlhinf (issue #14): does the test suite catch a wrong implementation?

Too slow for CI (tens of minutes to hours on 2 cores); run it by hand, see tests/MUTATION.md.
The sources under cpp/ and python/nlhinf/ must match git's HEAD: a run refuses to start
otherwise (naming the files), so that a mutant left behind by a killed run is never measured as
the original.

    python scripts/mutation.py cpp      [--all | --only ID|FILE ...] [--fresh] [--no-python]
    python scripts/mutation.py python   [--sample N] [--seed S] [--max-children N] [--fresh]
                                        [--modules FILE ...] [--dry-run] [--no-recheck]
                                        [--retest-survivors]
    python scripts/mutation.py recheck  [NAMES ...] | --new-tests FILE|TEST-ID ...
    python scripts/mutation.py report   [--diffs]
    python scripts/mutation.py list
    python scripts/mutation.py restore

cpp
    The scripted source mutations of the C++ core (scripts/mutation_cpp_list.py: file, exact
    original text, replacement, description; DEFAULT_SET unless --all or --only). For each:
    apply it, build the header's own test executable (own build dir build/mutation/cpp,
    -DNLHINF_TESTS=ON -DNLHINF_PYTHON=OFF -DNLHINF_BENCH=OFF, -O1 to keep the rebuilds short;
    the results are IEEE-identical to -O3 without -ffast-math) and run it; if it passes, build
    everything and run ctest; record killed / survived / build-failure (a mutant that does not
    compile does not count). For the mutants the C++ tests miss, rebuild the in-place Python
    extension (build/mutation/py, -O1, it writes python/nlhinf/_core*.so) and run the whole
    Python suite. The mutated file is always restored (finally, and on SIGINT/SIGTERM/SIGHUP
    with the signals held while it is written back; a build is stopped with its whole process
    tree); a backup in build/mutation/backup/ covers SIGKILL (`restore`), and the in-place
    extension that was there before is put back. Results accumulate in
    build/mutation/cpp_results.json (a mutant already measured with the same texts is skipped
    unless --fresh). One C++ run at a time (build/mutation/cpp.lock).

python
    mutmut 3 on the Python modules listed in [tool.mutmut] of pyproject.toml. mutmut 3 needs
    the package under src/, so the script stages a tree build/mutation/mutmut/ = {src/nlhinf (a
    copy of python/nlhinf with the compiled extension), tests/ (no hypothesis database),
    pyproject.toml}, lets mutmut generate the mutants and learn which tests reach which function,
    draws --sample mutants per module (random.Random(--seed); --modules: of those modules only,
    e.g. design/hinf.py; mutmut still generates them all) and has mutmut test only those
    (per mutant the tests that reach the mutated function, pytest -x). Then `recheck`.

recheck
    mutmut misses kills by tests that read a module-scoped fixture built during another test:
    each survivor is run again against the whole files of the tests that reach its function.
    With --new-tests: the survivors against test files (or test ids) of today's tests/, after
    they pass on the staged package without a mutant (tests added for the survivors).

report
    Score per module (C++: the C++ tests alone and the whole suite; Python: mutmut, recheck and
    with the new tests) and the surviving mutants, from the stored results.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "cpp" / "include" / "nlhinf"
WORK = ROOT / "build" / "mutation"
CPP_BUILD = WORK / "cpp"
PY_BUILD = WORK / "py"
BACKUP = WORK / "backup"
CPP_RESULTS = WORK / "cpp_results.json"
STAGE = WORK / "mutmut"
PY_RESULTS = WORK / "python_results.json"

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutation_cpp_list import CPP_MUTANTS, DEFAULT_SET  # noqa: E402

#: Python test modules run against a C++ mutant the C++ tests missed: the whole suite.
PY_SUITE = ["tests"]
#: Wall-clock limits [s].
BUILD_TIMEOUT = 3600
CTEST_TIMEOUT = 900
PYTEST_TIMEOUT = 2400


# ----------------------------------------------------------------------------- utilities


def venv_python() -> str:
    return os.environ.get("NLHINF_MUTATION_PYTHON", sys.executable)


def tool(name: str) -> str:
    """cmake/ninja/mutmut next to the interpreter (a venv's bin), else from PATH."""
    cand = Path(venv_python()).parent / name
    return str(cand) if cand.exists() else name


def descendants(pid: int) -> list[tuple[int, int]]:
    """(pid, process group) of every live descendant of pid, from /proc."""
    children: dict[int, list[tuple[int, int]]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append((int(stat.parent.name), int(fields[2])))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child[0])
    return out


def stop_group(p: subprocess.Popen) -> None:
    """Stops the child and everything under it: SIGTERM to its process group and to the group of
    every descendant, SIGKILL to what is left after 10 s. Ninja puts each compiler in a process
    group of its own, and a compiler that outlived its ninja would write a mutant's object file
    after the source was restored."""
    groups = {p.pid} | {g for _, g in descendants(p.pid)}
    pids = [d for d, _ in descendants(p.pid)]
    for sig in (signal.SIGTERM, signal.SIGKILL):
        now = descendants(p.pid)
        groups |= {g for _, g in now}
        pids += [d for d, _ in now if d not in pids]
        for g in groups:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(g, sig)
        deadline = time.time() + 10
        while time.time() < deadline and (p.poll() is None or any(_alive(d) for d in pids)):
            time.sleep(0.1)
        if p.poll() is not None and not any(_alive(d) for d in pids):
            return


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for its parent does not write files any more)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def run(cmd, *, cwd=None, timeout=None, env=None, log=None) -> tuple[int, str]:
    """Runs cmd in its own process group; on timeout stops that group. Returns (rc, output);
    rc = -9 on timeout."""
    with subprocess.Popen(
        cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    ) as p:
        try:
            out, _ = p.communicate(timeout=timeout)
            rc = p.returncode
        except subprocess.TimeoutExpired:
            with signals_held():
                stop_group(p)
            out, _ = p.communicate()
            rc = -9
        except BaseException:  # Ctrl-C / SIGTERM: stop what we started, then propagate
            with signals_held():
                stop_group(p)
                p.communicate()
            raise
    if log is not None:
        Path(log).write_text(out)
    return rc, out


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def install_signal_handlers() -> None:
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, _raise_interrupt)


def mutant_id(k: int) -> str:
    file = CPP_MUTANTS[k][0]
    stem = Path(file).stem
    n = sum(1 for f, *_ in CPP_MUTANTS[: k + 1] if f == file)
    return f"{stem}.{n}"


def mutant_key(m) -> str:
    return hashlib.sha1("\0".join(m).encode()).hexdigest()[:12]


def load(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


def save(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, ensure_ascii=False))
    tmp.replace(path)


def git_state() -> str:
    rc, head = run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT)
    rc2, dirty = run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT)
    return head.strip() + (" (+ uncommitted changes)" if dirty.strip() else "")


# ----------------------------------------------------------------------------- mutating a file

#: The sources a run mutates (C++ core) or copies (Python package): they must match git's HEAD.
SOURCES = ["cpp", "python/nlhinf"]
HELD = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
_STARTED = False  # set once the sources were found clean: only then may the run have mutated them


@contextlib.contextmanager
def signals_held():
    """SIGINT/SIGTERM/SIGHUP wait until the block is done (a file half restored is worse than late)."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def modified_sources(paths: list[str] | None = None) -> list[str]:
    """Files under cpp/ and python/nlhinf/ (or paths) that differ from HEAD (staged or not)."""
    paths = paths or SOURCES
    rc, _ = run(["git", "diff", "--quiet", "HEAD", "--", *paths], cwd=ROOT)
    if rc == 0:
        return []
    rc, out = run(["git", "diff", "--name-only", "HEAD", "--", *paths], cwd=ROOT)
    return out.split() or [f"(git diff failed with status {rc})"]


CPP_LOCK = WORK / "cpp.lock"


def live_pid(path: Path) -> int | None:
    """The pid written in path, if that process is alive."""
    try:
        pid = int(path.read_text().strip() or "0")
    except (OSError, ValueError):
        return None
    if pid <= 0:
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return pid


def require_clean_sources(paths: list[str] | None = None) -> None:
    """Refuses to start on modified sources: a mutant left applied by a run that was killed
    outright (SIGKILL, a machine restart) would otherwise be measured as the original.

    The `cpp` command checks cpp/ and python/nlhinf/, holds build/mutation/cpp.lock (one C++
    run at a time) and clears the backups of a killed run; the `python` command copies
    python/nlhinf/ only, so it checks that alone and leaves the C++ run's backups alone."""
    cpp = paths is None
    if cpp:
        other = live_pid(CPP_LOCK)
        if other is not None and other != os.getpid():
            sys.exit(f"another C++ mutation run (pid {other}) is going on: wait for it to finish")
    files = modified_sources(paths)
    if files:
        left = [f for f in files if (BACKUP / f).exists()]
        msg = "refusing to run: these sources differ from git's HEAD:\n  " + "\n  ".join(files)
        if left:
            msg += (
                "\na killed run left a mutant applied in " + ", ".join(left) + " (its original is in "
                "build/mutation/backup/): `python scripts/mutation.py restore` puts it back"
            )
        msg += "\ncommit or stash your changes (mutants are measured against committed sources)"
        sys.exit(msg)
    extension_in_use(refuse=True)
    if not cpp:
        return
    WORK.mkdir(parents=True, exist_ok=True)
    CPP_LOCK.write_text(str(os.getpid()))
    # Clean sources: any backup left by a killed run is the committed text; drop it.
    if BACKUP.exists():
        shutil.rmtree(BACKUP)
    global _STARTED
    _STARTED = True


def restore_leftovers() -> list[str]:
    """Puts back any file a killed run left mutated (from build/mutation/backup/); returns them."""
    restored = []
    if not BACKUP.exists():
        return restored
    with signals_held():
        for b in sorted(BACKUP.rglob("*")):
            if b.is_file():
                target = ROOT / b.relative_to(BACKUP)
                shutil.copyfile(b, target)
                b.unlink()
                restored.append(str(target.relative_to(ROOT)))
    return restored


@contextlib.contextmanager
def mutated(file: Path, original: str, replacement: str):
    """The file with the mutant applied for the duration of the block; restored in any case
    (exception, SIGINT/SIGTERM/SIGHUP, which main() turns into KeyboardInterrupt), with the
    signals held while it is written back. A backup in build/mutation/backup/ covers SIGKILL."""
    text = file.read_text()
    if text.count(original) != 1:
        raise LookupError(f"{file.relative_to(ROOT)}: the original text occurs {text.count(original)} times, not once")
    backup = BACKUP / file.relative_to(ROOT)
    with signals_held():
        backup.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(file, backup)
        file.write_text(text.replace(original, replacement))
    try:
        yield
    finally:
        with signals_held():
            file.write_text(text)
            backup.unlink(missing_ok=True)


# ----------------------------------------------------------------------------- C++ mutants


def configure_cpp() -> None:
    if (CPP_BUILD / "build.ninja").exists():
        return
    rc, out = run(
        [
            tool("cmake"),
            "-S",
            str(ROOT),
            "-B",
            str(CPP_BUILD),
            "-G",
            "Ninja",
            "-DCMAKE_BUILD_TYPE=Mutation",
            "-DCMAKE_CXX_FLAGS_MUTATION=-O1",
            "-DNLHINF_TESTS=ON",
            "-DNLHINF_PYTHON=OFF",
            "-DNLHINF_BENCH=OFF",
            f"-DCMAKE_MAKE_PROGRAM={tool('ninja')}",
        ]
    )
    if rc != 0:
        sys.exit("configuring the C++ test build failed:\n" + out)


def configure_py() -> None:
    if (PY_BUILD / "build.ninja").exists():
        return
    rc, pyb = run([venv_python(), "-m", "pybind11", "--cmakedir"])
    rc, out = run(
        [
            tool("cmake"),
            "-S",
            str(ROOT),
            "-B",
            str(PY_BUILD),
            "-G",
            "Ninja",
            "-DCMAKE_BUILD_TYPE=Mutation",
            "-DCMAKE_CXX_FLAGS_MUTATION=-O1 -DNDEBUG -DEIGEN_NO_DEBUG",
            "-DNLHINF_TESTS=OFF",
            "-DNLHINF_PYTHON=ON",
            "-DNLHINF_BENCH=OFF",
            f"-DPython_EXECUTABLE={venv_python()}",
            f"-Dpybind11_DIR={pyb.strip()}",
            f"-DCMAKE_MAKE_PROGRAM={tool('ninja')}",
        ]
    )
    if rc != 0:
        sys.exit("configuring the Python extension build failed:\n" + out)


#: The test executable of each header's own tests, tried first: most mutants die there, and one
#: test file builds in a fifth of the time of all five (each includes the whole core).
FIRST_TARGET = {
    "arm": "test_models",
    "friction": "test_models",
    "plant.hpp": "test_models",
    "sim": "test_simulation",
    "control/hinf_regulator.hpp": "test_controllers",
    "control/pd_gravity.hpp": "test_controllers",
    "control": "test_baselines",
}


def first_target(file: str) -> str:
    for prefix in sorted(FIRST_TARGET, key=len, reverse=True):
        if file == prefix or file.startswith(prefix + "/"):
            return FIRST_TARGET[prefix]
    return "test_models"


def build(dir_: Path, log: Path, target: str | None = None) -> int:
    rc, _ = run(
        [tool("cmake"), "--build", str(dir_), "-j", os.environ.get("NLHINF_MUTATION_JOBS", "2")]
        + (["--target", target] if target else []),
        timeout=BUILD_TIMEOUT,
        log=log,
    )
    return rc


def gtest(target: str, log: Path) -> tuple[int, list[str]]:
    """One test executable of the C++ build; (status, failed tests)."""
    rc, out = run([str(CPP_BUILD / "tests" / "cpp" / target)], cwd=CPP_BUILD, timeout=300, log=log)
    return rc, sorted(set(re.findall(r"^\[  FAILED  \] (\S+?)(?:,| \(|$)", out, flags=re.M)))


def ctest(log: Path) -> tuple[int, list[str]]:
    rc, out = run(
        [tool("ctest"), "--test-dir", str(CPP_BUILD), "-j", "2", "--timeout", "300", "--output-on-failure"],
        timeout=CTEST_TIMEOUT,
        log=log,
    )
    failed = re.findall(r"^\s*\d+ - (\S+) \(", out, flags=re.M)
    return rc, failed


def pytest_suite(log: Path) -> tuple[int, list[str]]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    rc, out = run(
        [venv_python(), "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *PY_SUITE],
        cwd=ROOT,
        timeout=PYTEST_TIMEOUT,
        env=env,
        log=log,
    )
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, flags=re.M)
    return rc, failed


SAVED_EXT = WORK / "saved_extension"


def extension_in_use(refuse: bool = False) -> int | None:
    """The pid of the run whose mutant extension is in python/nlhinf (IN_USE marker), if any."""
    marker = SAVED_EXT / "IN_USE"
    if not marker.exists():
        return None
    try:
        pid = int(marker.read_text().strip() or "0")
    except ValueError:
        pid = 0
    alive = False
    if pid > 0:
        try:
            os.kill(pid, 0)
            alive = True
        except ProcessLookupError:
            alive = False
        except PermissionError:
            alive = True
    if refuse:
        if alive:
            sys.exit(
                f"another mutation run (pid {pid}) is testing C++ mutants with the Python suite: "
                "python/nlhinf/_core*.so is a mutant's; wait for it to finish"
            )
        sys.exit(
            "a killed mutation run left a mutant's extension in python/nlhinf/_core*.so: "
            "`python scripts/mutation.py restore` puts the saved one back"
        )
    return pid


def restore_extension() -> bool:
    """Puts the saved python/nlhinf/_core*.so back after a killed run; True if it did."""
    marker = SAVED_EXT / "IN_USE"
    if not marker.exists():
        return False
    with signals_held():
        for so in (ROOT / "python" / "nlhinf").glob("_core*.so"):
            so.unlink()
        for so in SAVED_EXT.glob("_core*.so"):
            shutil.copy2(so, ROOT / "python" / "nlhinf" / so.name)
        marker.unlink()
    return True


@contextlib.contextmanager
def inplace_extension_kept():
    """Keeps a copy of python/nlhinf/_core*.so and puts it back afterwards (IN_USE holds our pid
    meanwhile, so that a concurrent `python` run does not stage a mutant's extension)."""
    SAVED_EXT.mkdir(parents=True, exist_ok=True)
    for so in SAVED_EXT.glob("_core*.so"):
        so.unlink()
    originals = list((ROOT / "python" / "nlhinf").glob("_core*.so"))
    with signals_held():
        for so in originals:
            shutil.copy2(so, SAVED_EXT / so.name)
        (SAVED_EXT / "IN_USE").write_text(str(os.getpid()))
    try:
        yield
    finally:
        restore_extension()


def cmd_cpp(args) -> None:
    WORK.mkdir(parents=True, exist_ok=True)
    (WORK / "logs").mkdir(exist_ok=True)
    require_clean_sources()
    results = load(CPP_RESULTS)
    configure_cpp()
    ids = [mutant_id(k) for k in range(len(CPP_MUTANTS))]
    unknown = [i for i in DEFAULT_SET + args.only if i not in ids and not any(m[0] == i for m in CPP_MUTANTS)]
    if unknown:
        sys.exit(f"unknown mutant ids or files: {unknown} (see `mutation.py list`)")
    if args.only:
        selected = [k for k in range(len(CPP_MUTANTS)) if ids[k] in args.only or CPP_MUTANTS[k][0] in args.only]
    elif args.all:
        selected = list(range(len(CPP_MUTANTS)))
    else:
        selected = [k for k in range(len(CPP_MUTANTS)) if ids[k] in DEFAULT_SET]
    print(f"baseline: building and running the C++ tests on the unmutated core ({git_state()})", flush=True)
    if (
        build(CPP_BUILD, WORK / "logs" / "baseline_build.log") != 0
        or ctest(WORK / "logs" / "baseline_ctest.log")[0] != 0
    ):
        sys.exit("the unmutated core does not pass its C++ tests: see build/mutation/logs/baseline_*.log")
    for k in selected:
        mid, m = mutant_id(k), CPP_MUTANTS[k]
        file, original, replacement, description = m
        key = mutant_key(m)
        old = results.get(mid)
        if old and old.get("key") == key and not args.fresh and old.get("cpp"):
            continue
        entry = dict(key=key, file=file, description=description, original=original, replacement=replacement)
        t0 = time.time()
        print(f"[{mid}] {description} ...", end=" ", flush=True)
        try:
            with mutated(CORE / file, original, replacement):
                # First the header's own test executable; only if all its tests pass, every test.
                target = first_target(file)
                if build(CPP_BUILD, WORK / "logs" / f"{mid}.build.log", target) != 0:
                    entry["cpp"] = "build-failure"
                else:
                    rc, failed = gtest(target, WORK / "logs" / f"{mid}.{target}.log")
                    if rc == 0:
                        if build(CPP_BUILD, WORK / "logs" / f"{mid}.build.log") != 0:
                            entry["cpp"] = "build-failure"
                            rc = None
                        else:
                            rc, failed = ctest(WORK / "logs" / f"{mid}.ctest.log")
                    if rc is not None:
                        entry["cpp"] = "killed" if rc != 0 else "survived"
                        entry["cpp_killed_by"] = failed[:5] if rc != -9 else ["(timeout)"]
        except LookupError as exc:
            entry["cpp"] = "stale"
            entry["error"] = str(exc)
        entry["cpp_seconds"] = round(time.time() - t0, 1)
        entry["measured"] = git_state()
        results[mid] = entry
        save(CPP_RESULTS, results)
        print(entry["cpp"], f"({entry['cpp_seconds']:.0f} s)", flush=True)
    if not args.no_python:
        python_phase(results, selected, args.fresh)
    # Leave the C++ build matching the restored sources.
    build(CPP_BUILD, WORK / "logs" / "final_build.log")
    print_cpp_report(results)


def python_phase(results: dict, selected: list[int], fresh: bool) -> None:
    todo = [
        k
        for k in selected
        if results.get(mutant_id(k), {}).get("cpp") == "survived"
        and (
            fresh
            or results[mutant_id(k)].get("python") is None
            or results[mutant_id(k)].get("python_key") != results[mutant_id(k)]["key"]
        )
    ]
    if not todo:
        return
    configure_py()
    with inplace_extension_kept():
        print("baseline: the Python suite with the unmutated -O1 extension", flush=True)
        if build(PY_BUILD, WORK / "logs" / "py_baseline_build.log") != 0:
            sys.exit("the unmutated extension does not build: see build/mutation/logs/py_baseline_build.log")
        rc, failed = pytest_suite(WORK / "logs" / "py_baseline_pytest.log")
        if rc != 0:
            sys.exit(
                f"the unmutated package fails its Python suite ({failed}): "
                "see build/mutation/logs/py_baseline_pytest.log"
            )
        for k in todo:
            mid, m = mutant_id(k), CPP_MUTANTS[k]
            entry = results[mid]
            t0 = time.time()
            print(f"[{mid}] (python suite) {m[3]} ...", end=" ", flush=True)
            with mutated(CORE / m[0], m[1], m[2]):
                if build(PY_BUILD, WORK / "logs" / f"{mid}.pybuild.log") != 0:
                    entry["python"] = "build-failure"
                else:
                    rc, failed = pytest_suite(WORK / "logs" / f"{mid}.pytest.log")
                    entry["python"] = "killed" if rc != 0 else "survived"
                    entry["python_killed_by"] = failed[:5] if rc != -9 else ["(timeout)"]
            entry["python_key"] = entry["key"]
            entry["python_seconds"] = round(time.time() - t0, 1)
            save(CPP_RESULTS, results)
            print(entry["python"], f"({entry['python_seconds']:.0f} s)", flush=True)
        build(PY_BUILD, WORK / "logs" / "py_final_build.log")


def cpp_module(file: str) -> str:
    return file


def cpp_scores(results: dict):
    """Per file: (counted, killed by ctest, killed by the whole suite, build failures)."""
    rows = {}
    for k, m in enumerate(CPP_MUTANTS):
        e = results.get(mutant_id(k))
        r = rows.setdefault(m[0], [0, 0, 0, 0, 0])
        if not e or e.get("key") != mutant_key(m) or "cpp" not in e:
            r[4] += 1  # not measured
            continue
        if e["cpp"] == "build-failure":
            r[3] += 1
            continue
        if e["cpp"] == "stale":
            r[4] += 1
            continue
        r[0] += 1
        if e["cpp"] == "killed":
            r[1] += 1
            r[2] += 1
        elif e.get("python") == "killed":
            r[2] += 1
    return rows


def pct(a, b) -> str:
    return f"{100.0 * a / b:5.1f} %" if b else "   –  "


def print_cpp_report(results: dict, out=sys.stdout) -> None:
    rows = cpp_scores(results)
    print("\nC++ core: mutants (compiling), killed by the C++ tests, killed by the whole suite", file=out)
    tot = [0, 0, 0, 0, 0]
    for file, r in rows.items():
        tot = [a + b for a, b in zip(tot, r)]
        extra = f"  ({r[3]} not compiling)" if r[3] else ""
        extra += f"  ({r[4]} not measured)" if r[4] else ""
        print(f"  {file:34s} {r[0]:3d}  ctest {pct(r[1], r[0])}  suite {pct(r[2], r[0])}{extra}", file=out)
    print(
        f"  {'total':34s} {tot[0]:3d}  ctest {pct(tot[1], tot[0])}  suite {pct(tot[2], tot[0])}"
        f"  ({tot[3]} not compiling, {tot[4]} not measured)",
        file=out,
    )
    surv = [
        (mutant_id(k), m) for k, m in enumerate(CPP_MUTANTS) if results.get(mutant_id(k), {}).get("cpp") == "survived"
    ]
    if surv:
        print("\nC++ mutants the C++ tests miss (python: the whole suite's verdict):", file=out)
        for mid, m in surv:
            print(f"  {mid:24s} python={results[mid].get('python', '?'):9s} {m[3]}", file=out)


# ----------------------------------------------------------------------------- Python (mutmut)


def mutmut_config() -> dict:
    import tomllib

    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]


def stage_tree(fresh: bool) -> None:
    """build/mutation/mutmut = src/nlhinf + tests + pyproject.toml (mutmut 3 wants src/)."""
    extension_in_use(refuse=True)
    if fresh and STAGE.exists():
        shutil.rmtree(STAGE)
    src = STAGE / "src" / "nlhinf"
    # The staged copy is refreshed whenever the package or the tests changed (mutmut keeps its
    # own results in mutants/ and re-tests what changed).
    if src.exists():
        shutil.rmtree(src)
    shutil.copytree(ROOT / "python" / "nlhinf", src, ignore=shutil.ignore_patterns("__pycache__"))
    if not list(src.glob("_core*.so")):
        sys.exit("python/nlhinf has no compiled extension: build it first (see docs / notes)")
    if (STAGE / "tests").exists():
        shutil.rmtree(STAGE / "tests")
    shutil.copytree(ROOT / "tests", STAGE / "tests", ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
    # No example database in the staged copy: a failing example saved while testing one mutant
    # would otherwise be replayed against the next ones (verdicts depending on the order).
    with open(STAGE / "tests" / "conftest.py", "a") as f:
        f.write(CONFTEST_NO_DATABASE)
    shutil.copy2(ROOT / "pyproject.toml", STAGE / "pyproject.toml")
    # The robot examples' files some tests read (tests/test_spec_move.py: docs/robots/ur5_spec.toml);
    # `also_copy` in [tool.mutmut] puts them into mutmut's mutants/ tree.
    if (STAGE / "docs").exists():
        shutil.rmtree(STAGE / "docs")
    shutil.copytree(ROOT / "docs" / "robots", STAGE / "docs" / "robots")


STATS_ONLY = "__mutation_py_stats_only__"
CONFTEST_NO_DATABASE = (
    "\n\n# Added by scripts/mutation.py in the staged copy only.\n"
    "import hypothesis as _hypothesis\n\n"
    "_hypothesis.settings.register_profile('mutation', database=None)\n"
    "_hypothesis.settings.load_profile('mutation')\n"
)


def mutmut(args: list[str], env: dict, *, check: bool = True, capture: bool = False) -> tuple[int, str]:
    """mutmut in the staged tree, in its own process group (SIGINT, then SIGKILL, on our way out)."""
    cmd = [tool("mutmut"), *args]
    shown = " ".join(cmd if len(cmd) < 8 else [*cmd[:5], f"... ({len(cmd) - 5} names)"])
    print("running", shown, "in", STAGE.relative_to(ROOT), flush=True)
    out_opt = subprocess.PIPE if capture else None
    with subprocess.Popen(
        cmd, cwd=STAGE, env=env, start_new_session=True, stdout=out_opt, stderr=subprocess.STDOUT, text=True
    ) as p:
        try:
            out, _ = p.communicate()
        except BaseException:
            with signals_held():
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGINT)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(timeout=30)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
            raise
    if check and p.returncode != 0:
        sys.exit(f"mutmut {args[0]} failed (status {p.returncode})" + (":\n" + out[-3000:] if out else ""))
    return p.returncode, out or ""


def mutant_modules() -> dict[str, str]:
    """Every generated mutant's name -> its module (from mutmut's per-file meta data)."""
    names = {}
    for meta in sorted((STAGE / "mutants").rglob("*.py.meta")):
        module = str(meta.relative_to(STAGE / "mutants").with_suffix("")).removeprefix("src/")
        for name in json.loads(meta.read_text()).get("exit_code_by_key", {}):
            names[name] = module
    return names


def _is_module(module: str, given: str) -> bool:
    """module (nlhinf/design/hinf.py) is the one given as a path relative to the package, to
    python/, or to the staged src/ (design/hinf.py, nlhinf/design/hinf.py, src/nlhinf/design/hinf.py)."""
    given = given.removeprefix("python/").removeprefix("src/")
    return module == given or module == "nlhinf/" + given


def cmd_python(args) -> None:
    import random

    WORK.mkdir(parents=True, exist_ok=True)
    require_clean_sources(["python/nlhinf"])
    stage_tree(args.fresh)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["NLHINF_FUZZ_SCALE"] = str(args.fuzz_scale)
    # 1. Generate the mutants and let mutmut learn which tests reach which function (its stats
    #    run: the selected tests once, traced). A name that matches no mutant stops it there.
    rc, out = mutmut(["run", "--max-children", str(args.max_children), STATS_ONLY], env, check=False, capture=True)
    (WORK / "logs").mkdir(exist_ok=True)
    (WORK / "logs" / "mutmut_stats.log").write_text(out)
    if "nothing matches" not in out:
        sys.exit(f"mutmut's generation / stats run failed (status {rc}):\n{out[-4000:]}")
    # 2. The estimated time of each mutant's tests (from mutmut's stats file: `mutmut
    #    print-time-estimates` outside `mutmut run` drops every association as stale), the draw.
    stats = json.loads((STAGE / "mutants" / "mutmut-stats.json").read_text())
    tests_of = stats.get("tests_by_mangled_function_name", {})
    duration = stats.get("duration_by_test", {})
    estimate = {}
    for name in mutant_modules():
        tests = tests_of.get(name.partition("__mutmut_")[0], [])
        estimate[name] = sum(duration.get(t, 0.0) for t in tests)
    modules = mutant_modules()
    by_module: dict[str, list[str]] = {}
    for name, module in sorted(modules.items()):
        by_module.setdefault(module, []).append(name)
    if args.modules:
        unknown = [m for m in args.modules if not any(_is_module(mod, m) for mod in by_module)]
        if unknown:
            sys.exit(f"--modules: no mutants in {', '.join(unknown)} (modules: {', '.join(sorted(by_module))})")
        by_module = {mod: n for mod, n in by_module.items() if any(_is_module(mod, m) for m in args.modules)}
    rng = random.Random(args.seed)
    sample = []
    for module, names in sorted(by_module.items()):
        chosen = names if not args.sample or args.sample >= len(names) else sorted(rng.sample(names, args.sample))
        sample += chosen
        est = sum(estimate.get(n, 0.0) for n in chosen)
        print(
            f"  {module:34s} {len(chosen):4d} of {len(names):4d} mutants, tests ≈ {est / 60:5.1f} min (if all survive)"
        )
    total = sum(estimate.get(n, 0.0) for n in sample)
    print(
        f"  sample: {len(sample)} mutants, ≤ {total / 60 / args.max_children:.0f} min with {args.max_children} children"
    )
    save(
        WORK / "python_sample.json",
        dict(
            seed=args.seed, per_module=args.sample, names=sample, population={m: len(n) for m, n in by_module.items()}
        ),
    )
    if args.dry_run:
        return
    # 3. The sampled mutants (those already measured are kept unless --fresh: mutmut re-tests
    #    every name it is given).
    done = {}
    for meta in (STAGE / "mutants").rglob("*.py.meta"):
        done.update(json.loads(meta.read_text()).get("exit_code_by_key", {}))
    todo = [n for n in sample if args.fresh or done.get(n) is None]
    if args.retest_survivors:  # e.g. after adding tests: mutmut re-tests every name it is given
        todo += [n for n in sample if n not in todo and done.get(n) in (0, 5, 33)]
    if todo:
        mutmut(["run", "--max-children", str(args.max_children), *todo], env, check=False)
    collect_python_results(sample)
    if not args.no_recheck:
        recheck_survivors(env)
    print_python_report(load(PY_RESULTS))


def recheck_survivors(env: dict, names: list[str] | None = None) -> None:
    """mutmut runs, per mutant, the tests it saw reach the mutated function in its stats run. A
    test that reads a module- or session-scoped fixture built by an earlier test is not among
    them (the call happened during that earlier test), so mutmut misses kills. This re-runs each
    survivor against the whole test files of the tests that reach the mutated function (pytest
    -x, the mutant selected with MUTANT_UNDER_TEST in mutmut's mutants/ tree) and records the
    verdict as `recheck`; the score counts a mutant killed if either run kills it."""
    results = load(PY_RESULTS)
    stats = json.loads((STAGE / "mutants" / "mutmut-stats.json").read_text())
    tests_of = stats.get("tests_by_mangled_function_name", {})
    files_of = {fn: {t.split("::")[0] for t in tests} for fn, tests in tests_of.items()}
    todo = [n for n, r in results.items() if not n.startswith("_") and r["status"] in ("survived", "no tests")]
    if names is not None:
        todo = [n for n in todo if n in names]
    else:  # not again, and not those a newer test already kills (see retest_with)
        todo = [n for n in todo if "recheck" not in results[n] and results[n].get("new_tests") != "killed"]
    py = venv_python()
    for k, name in enumerate(sorted(todo)):
        files = sorted(files_of.get(name.partition("__mutmut_")[0], set()))
        if not files:
            results[name]["recheck"] = "no tests"
            continue
        e = dict(env, MUTANT_UNDER_TEST=name, PYTHONPATH=str(STAGE / "mutants" / "src"))
        t0 = time.time()
        rc, out = run(
            [py, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *files],
            cwd=STAGE / "mutants",
            env=e,
            timeout=900,
        )
        verdict = {0: "survived", 1: "killed", -9: "timeout"}.get(rc, f"exit {rc}")
        failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, flags=re.M)
        results[name]["recheck"] = verdict
        results[name]["recheck_killed_by"] = failed[:3]
        results[name]["recheck_files"] = files
        save(PY_RESULTS, results)
        print(f"  recheck {k + 1}/{len(todo)} {name}: {verdict} ({time.time() - t0:.0f} s)", flush=True)


def retest_with(env: dict, files: list[str], names: list[str] | None = None) -> None:
    """The survivors of mutmut and the recheck against the given test files of the current tests/
    (tests added since mutmut's stats run): a copy of tests/ as mutants/tests_now, the mutant
    selected with MUTANT_UNDER_TEST; the verdict is recorded as `new_tests`."""
    results = load(PY_RESULTS)
    now = STAGE / "mutants" / "tests_now"
    if now.exists():
        shutil.rmtree(now)
    shutil.copytree(ROOT / "tests", now, ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
    with open(now / "conftest.py", "a") as f:
        f.write(CONFTEST_NO_DATABASE)
    todo = [
        n
        for n, r in results.items()
        if not n.startswith("_") and r["status"] in ("survived", "no tests") and r.get("recheck") != "killed"
    ]
    if names:  # e.g. one module's survivors against that module's new test file
        todo = [n for n in todo if n in names or any(n.startswith(prefix) for prefix in names)]
    rel = ["tests_now/" + f.removeprefix("tests/") for f in files]  # files or test ids
    # The tests must pass on the staged (unmutated) package, which may be older than tests/.
    base = dict(env, MUTANT_UNDER_TEST="", PYTHONPATH=str(STAGE / "mutants" / "src"))
    rc, out = run(
        [venv_python(), "-m", "pytest", "-q", "-p", "no:cacheprovider", *rel],
        cwd=STAGE / "mutants",
        env=base,
        timeout=900,
    )
    if rc != 0:
        sys.exit("the new tests fail on the staged package without a mutant:\n" + out[-3000:])
    for k, name in enumerate(sorted(todo)):
        e = dict(env, MUTANT_UNDER_TEST=name, PYTHONPATH=str(STAGE / "mutants" / "src"))
        t0 = time.time()
        rc, out = run(
            [venv_python(), "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *rel],
            cwd=STAGE / "mutants",
            env=e,
            timeout=900,
        )
        verdict = {0: "survived", 1: "killed", -9: "timeout"}.get(rc, f"exit {rc}")
        results[name]["new_tests"] = verdict
        results[name]["new_tests_killed_by"] = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, flags=re.M)[:3]
        save(PY_RESULTS, results)
        print(f"  new tests {k + 1}/{len(todo)} {name}: {verdict} ({time.time() - t0:.0f} s)", flush=True)
    results.setdefault("_new_tests_runs", []).append(dict(files=files, names=names, measured=git_state()))
    save(PY_RESULTS, results)


def collect_python_results(sample: list[str] | None = None) -> None:
    """Reads mutmut's per-file meta data (exit code per mutant) into python_results.json: the
    sampled mutants only (the others are not checked), with the diffs of the survivors."""
    results = {}
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    keep = None if sample is None else set(sample)
    for meta in sorted((STAGE / "mutants").rglob("*.py.meta")):
        data = json.loads(meta.read_text())
        module = str(meta.relative_to(STAGE / "mutants").with_suffix("")).removeprefix("src/")
        codes = data.get("exit_code_by_key", {})
        durations = data.get("durations_by_key", {})
        for name, code in codes.items():
            if keep is not None and name not in keep:
                continue
            results[name] = dict(module=module, status=status_of(code), exit_code=code, seconds=durations.get(name))
    for name, r in results.items():
        if r["status"] in ("survived", "no tests", "timeout", "suspicious"):
            rc, out = run([tool("mutmut"), "show", name], cwd=STAGE, env=env, timeout=120)
            r["diff"] = out.strip()
    sample_info = load(WORK / "python_sample.json")
    results["_measured"] = git_state()
    results["_population"] = sample_info.get("population", {})
    results["_seed"] = sample_info.get("seed")
    save(PY_RESULTS, results)


def status_of(code) -> str:
    # mutmut 3's mapping of the test run's exit code (see mutmut.__main__.status_by_exit_code).
    return {
        None: "not checked",
        1: "killed",
        3: "killed",
        0: "survived",
        5: "no tests",
        2: "check was interrupted",
        -24: "timeout",
        24: "timeout",
        152: "timeout",
        255: "timeout",
        -11: "segfault",
        -9: "segfault",
        33: "no tests",
        34: "skipped",
        35: "suspicious",
        36: "timeout",
        37: "caught by type check",
    }.get(code, f"exit {code}")


KILLED = ("killed", "timeout", "segfault", "caught by type check")


def python_scores(results: dict):
    """Per module: sampled, killed by mutmut, killed only by the recheck, survivors (of both),
    other (interrupted, suspicious), and killed now counting the tests added since (`new_tests`)."""
    rows = {}
    for name, r in results.items():
        if name.startswith("_"):
            continue
        row = rows.setdefault(r["module"], dict(total=0, mutmut=0, recheck=0, survived=0, other=0, now=0))
        if r["status"] == "not checked":
            continue
        row["total"] += 1
        if r["status"] in KILLED:
            row["mutmut"] += 1
        elif r["status"] in ("survived", "no tests"):
            if r.get("recheck") in ("killed", "timeout"):
                row["recheck"] += 1
            else:
                row["survived"] += 1
                if r.get("new_tests") in ("killed", "timeout"):
                    row["now"] += 1
            continue
        else:
            row["other"] += 1
            continue
    for row in rows.values():
        row["now"] += row["mutmut"] + row["recheck"]
    return rows


def print_python_report(results: dict, out=sys.stdout) -> None:
    rows = python_scores(results)
    if not rows:
        return
    pop = results.get("_population", {})
    print(
        "\nPython (mutmut): sampled of generated; killed by mutmut, + only by the recheck; survivors; other;"
        " score; score with the tests added since (new_tests)",
        file=out,
    )
    tot = dict(total=0, mutmut=0, recheck=0, survived=0, other=0, now=0)
    for mod, r in [*sorted(rows.items()), ("total", None)]:
        if r is None:
            r, pop_n = tot, sum(pop.values())
        else:
            for k in tot:
                tot[k] += r[k]
            pop_n = pop.get(mod, 0)
        counted = r["total"] - r["other"]
        print(
            f"  {mod:32s} {r['total']:4d} of {pop_n:4d}  killed {r['mutmut']:3d} + {r['recheck']:2d}"
            f"  survived {r['survived']:3d}  other {r['other']:2d}"
            f"  score {pct(r['mutmut'] + r['recheck'], counted)}  now {pct(r['now'], counted)}",
            file=out,
        )


def cmd_recheck(args) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["NLHINF_FUZZ_SCALE"] = str(args.fuzz_scale)
    if args.new_tests:
        retest_with(env, args.new_tests, args.names or None)
    else:
        recheck_survivors(env, args.names or None)
    print_python_report(load(PY_RESULTS))


def cmd_report(args) -> None:
    cpp = load(CPP_RESULTS)
    py = load(PY_RESULTS)
    print_cpp_report(cpp)
    print_python_report(py)
    surv = [(n, r) for n, r in py.items() if not n.startswith("_") and r["status"] in ("survived", "no tests")]
    if surv:
        print("\nPython survivors of mutmut (recheck: the verdict of their module's test files):")
        for n, r in sorted(surv):
            print(f"  {n}  ({r['status']}; recheck {r.get('recheck', 'not run')})")
    if args.diffs:
        for n, r in surv:
            print("\n" + r.get("diff", n))


def cmd_restore(args) -> None:
    files = restore_leftovers()
    for f in files:
        print(f"restored {f} from build/mutation/backup/")
    if restore_extension():
        print("restored python/nlhinf/_core*.so from build/mutation/saved_extension/")
    left = modified_sources()
    if left:
        print(
            "still differing from HEAD (not the script's doing, or restored to an older text):\n  " + "\n  ".join(left)
        )
    elif not files:
        print("nothing to restore: the sources match HEAD")


def cmd_list(args) -> None:
    for k, m in enumerate(CPP_MUTANTS):
        print(f"{mutant_id(k):26s} {'*' if mutant_id(k) in DEFAULT_SET else ' '} {m[3]}")
    print(f"\n* = in DEFAULT_SET ({len(DEFAULT_SET)} of {len(CPP_MUTANTS)}), the mutants a plain `cpp` run measures")


def main() -> None:
    install_signal_handlers()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("cpp", help="the C++ mutants")
    c.add_argument("--only", nargs="*", default=[], help="mutant ids (e.g. rk4.2) or files (e.g. sim/rk4.hpp)")
    c.add_argument("--all", action="store_true", help="every listed mutant, not only DEFAULT_SET (hours)")
    c.add_argument("--fresh", action="store_true", help="re-measure mutants already measured")
    c.add_argument("--no-python", action="store_true", help="skip the Python suite for the C++ survivors")
    c.set_defaults(func=cmd_cpp)
    p = sub.add_parser("python", help="mutmut on the Python modules")
    p.add_argument("--max-children", type=int, default=2)
    p.add_argument("--fresh", action="store_true", help="start mutmut from scratch")
    p.add_argument("--sample", type=int, default=30, help="mutants drawn per module (0: all; default 30)")
    p.add_argument("--seed", type=int, default=14, help="seed of the draw (default 14)")
    p.add_argument(
        "--modules",
        nargs="+",
        metavar="FILE",
        help="draw from these modules of [tool.mutmut] only (e.g. design/hinf.py; default: all of them)",
    )
    p.add_argument("--dry-run", action="store_true", help="generate, learn the tests, draw and estimate; run nothing")
    p.add_argument("--no-recheck", action="store_true", help="skip the file-level recheck of mutmut's survivors")
    p.add_argument("--retest-survivors", action="store_true", help="test the sample's survivors again (new tests)")
    p.add_argument(
        "--fuzz-scale",
        type=float,
        default=0.3,
        help="NLHINF_FUZZ_SCALE for the fuzz modules (fewer examples per mutant; default 0.3)",
    )
    p.set_defaults(func=cmd_python)
    rc = sub.add_parser("recheck", help="re-run mutmut's survivors against their module's test files")
    rc.add_argument("names", nargs="*", help="mutant names or name prefixes (default: every survivor)")
    rc.add_argument("--fuzz-scale", type=float, default=0.3)
    rc.add_argument("--new-tests", nargs="+", metavar="FILE", help="instead: survivors vs these files of tests/")
    rc.set_defaults(func=cmd_recheck)
    r = sub.add_parser("report", help="scores and survivors from the stored results")
    r.add_argument("--diffs", action="store_true", help="print the diffs of the Python survivors")
    r.set_defaults(func=cmd_report)
    sub.add_parser("list", help="the C++ mutants").set_defaults(func=cmd_list)
    sub.add_parser("restore", help="put back what a killed run left (mutated source, mutant extension)").set_defaults(
        func=cmd_restore
    )
    args = ap.parse_args()
    if args.func is cmd_restore:
        return cmd_restore(args)
    interrupted = False
    try:
        args.func(args)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if args.func is cmd_cpp and _STARTED:
            # Belt and braces: mutated() restores its file itself; this catches anything left over
            # (a run starts with no backups, so whatever is there is this run's).
            for f in restore_leftovers():
                print(f"restored {f}", file=sys.stderr)
            if extension_in_use() == os.getpid():
                restore_extension()
            left = modified_sources()
            if left:
                print("WARNING: sources differ from HEAD after the run: " + ", ".join(left), file=sys.stderr)
            with contextlib.suppress(OSError):
                CPP_LOCK.unlink()
    if interrupted:
        sys.exit("interrupted: every mutated file was restored")


if __name__ == "__main__":
    main()
