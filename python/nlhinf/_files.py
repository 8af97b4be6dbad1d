"""The package's one file reader and its one output writer.

Reading (:func:`read_text`, :func:`read_toml`, :func:`read_json`): only a regular file is read
(a folder, FIFO, device or socket is refused at once: opening never blocks), at most
``max_bytes`` of it, counted while reading (a file that grows, or a size that ``stat`` does not
tell, cannot get past it); a decoding or syntax error names the file and the line and column.
Every failure is the caller's :class:`~nlhinf.errors.FileError` kind, its message starting with
the path as :func:`shown_path` writes it.

Writing result files all or nothing.

A command that writes several files either leaves every one of them or none, and never touches
a file it did not mean to write:

- the files are staged in a hidden temporary folder inside the output folder (so the final
  moves are renames within one file system), then moved in one by one;
- if a move fails, or SIGTERM/SIGINT arrives at any point before the last move, the files
  already moved are taken out again and any file that ``replace=True`` displaced is put back;
- a file of the same name is replaced only with ``replace=True`` (the CLI's ``--force``), a
  folder, device or FIFO of the same name never; an output path that is a file or a dangling
  symbolic link is refused before anything is written (:class:`OutputError`).

While files are staged, SIGTERM (and SIGINT, if Python's own handler is in place) is turned into
an exception so the clean-up runs: SIGINT raises KeyboardInterrupt as usual, SIGTERM raises
:class:`Terminated`, a ``SystemExit`` with code 143, so a program that does not catch it still
ends quietly with the status of a process killed by SIGTERM.
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import shutil
import signal
import stat
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from .errors import FileError, shown_path  # re-exported: the readers and writers name paths with it

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: Files the package reads (scenarios, specs, campaigns, tuned designs) are at most this large.
MAX_FILE_BYTES = 1_000_000

#: Prefix of the temporary folders and files (hidden; removed on success and on failure).
TEMP_PREFIX = ".nlhinf-"

#: Test hook: ``NLHINF_TEST_PAUSE=<stage|commit>:<folder>`` makes the writer create
#: ``<folder>/paused`` when all files are staged ("stage") or after the first file was moved in
#: ("commit"), then wait (at most 60 s) until ``<folder>/resume`` exists, so a test can send a
#: signal or change the output folder at a known point.
PAUSE_ENV = "NLHINF_TEST_PAUSE"


class OutputError(OSError):
    """An output path cannot be used as asked: the message names the path and why (exists and
    is not a folder, a dangling symbolic link, a file of the same name and no ``replace``, a
    folder of the same name, permission denied, ...). Nothing was written."""

    def __str__(self) -> str:
        return str(self.strerror)


class Terminated(SystemExit):
    """SIGTERM arrived while output was being written; raised once nothing is left behind.

    A ``SystemExit`` (code 128 + the signal number): uncaught, the program ends quietly with the
    status a shell reports for a process killed by that signal.
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(128 + signum)

    def __str__(self) -> str:
        return f"terminated by {signal.Signals(self.signum).name}"


_shown = shown_path


# ------------------------------------------------------------------------------- reading


def kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def regular_file_fault(path, what: str, max_bytes: int) -> str | None:
    """Why ``path`` cannot be given to a reader that opens it itself (a library reading a
    ``what``), in the words of :func:`read_bytes`; None when it is a regular file of at most
    ``max_bytes`` (by ``stat``, following links: a FIFO or device would block or never end)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return f"no such {what}"
    except (OSError, ValueError) as exc:
        return f"the {what} cannot be read ({(getattr(exc, 'strerror', None) or str(exc)).lower()})"
    if not stat.S_ISREG(st.st_mode):
        return f"is {kind_of(st.st_mode)}, not a {what}; only regular files are read"
    if st.st_size > max_bytes:
        return f"more than {max_bytes} bytes, more than a {what} may have"
    return None


def read_bytes(path, what: str, error: type[FileError] = FileError, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (a ``what``: "scenario file", ...), at most
    ``max_bytes``.

    Raises
    ------
    FileError (the kind ``error``)
        No such file, not readable, not a regular file (folder, FIFO, device, socket: refused
        without blocking), or larger than ``max_bytes`` (counted while reading).
    """
    where = shown_path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)  # non-blocking: opening a FIFO without a writer returns at once
    except FileNotFoundError:
        raise error(f"{where}: no such {what}") from None
    except IsADirectoryError:
        raise error(f"{where}: is a folder, not a {what}") from None
    except (OSError, ValueError) as exc:  # permission, a loop of links, a name too long, NUL
        reason = getattr(exc, "strerror", None) or str(exc)
        raise error(f"{where}: the {what} cannot be read ({reason.lower()})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(f"{where}: is {kind_of(mode)}, not a {what}; only regular files are read")
        parts, size = [], 0
        while True:
            part = os.read(fd, min(1 << 16, max_bytes + 1 - size))
            if not part:
                break
            parts.append(part)
            size += len(part)
            if size > max_bytes:
                raise error(f"{where}: more than {max_bytes} bytes, more than a {what} may have")
        return b"".join(parts)
    except OSError as exc:
        raise error(f"{where}: the {what} cannot be read ({(exc.strerror or str(exc)).lower()})") from None
    finally:
        os.close(fd)


def _line_col(data: bytes, offset: int) -> str:
    line = data.count(b"\n", 0, offset) + 1
    column = offset - data.rfind(b"\n", 0, offset)  # 1-based: rfind is -1 on the first line
    return f"line {line}, column {column}"


def read_text(path, what: str, error: type[FileError] = FileError, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file (see :func:`read_bytes`); a byte that is not UTF-8 is
    refused naming its line and column."""
    data = read_bytes(path, what, error, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{shown_path(path)}: not UTF-8 text (at {_line_col(data, exc.start)})") from None


def read_toml(path, what: str, error: type[FileError] = FileError, max_bytes: int = MAX_FILE_BYTES) -> dict:
    """The tables of a TOML file (see :func:`read_text`); a syntax error names line and column."""
    text = read_text(path, what, error, max_bytes)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # its message ends "(at line L, column C)"
        raise error(f"{shown_path(path)}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{shown_path(path)}: not valid TOML: nested too deeply") from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise error(f"{shown_path(path)}: not valid TOML: {str(exc).split(';')[0]}") from None


def read_json(path, what: str, error: type[FileError] = FileError, max_bytes: int = MAX_FILE_BYTES):
    """The value of a JSON file (see :func:`read_text`); a syntax error names line and column.
    NaN and Infinity (not JSON, but written by some tools) are read as floats: the caller's
    schema refuses them naming their key."""
    text = read_text(path, what, error, max_bytes)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        at = f"line {exc.lineno}, column {exc.colno}"
        raise error(f"{shown_path(path)}: not valid JSON: {exc.msg} (at {at})") from None
    except ValueError as exc:
        raise error(f"{shown_path(path)}: not valid JSON: {exc}") from None
    except RecursionError:
        raise error(f"{shown_path(path)}: not valid JSON: nested too deeply") from None


# ------------------------------------------------------------------------------- signals


class _SignalGuard:
    """SIGINT/SIGTERM as exceptions while files are staged; held back (``deferred``) while files
    are moved or cleaned up, and raised afterwards. Only the main thread can install handlers;
    a handler the program installed itself (or SIG_IGN) is left alone."""

    def __init__(self):
        self.previous: dict = {}
        self.deferred = False
        self.pending: int | None = None

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig, ours in (
            (signal.SIGTERM, (signal.SIG_DFL,)),
            (signal.SIGINT, (signal.SIG_DFL, signal.default_int_handler)),
        ):
            try:
                old = signal.getsignal(sig)
                if old in ours:
                    signal.signal(sig, self._handle)
                    self.previous[sig] = old
            except (ValueError, OSError):  # not the main interpreter, or an unusual platform
                pass
        return self

    def __exit__(self, *exc):
        for sig, old in self.previous.items():
            signal.signal(sig, old)
        self.previous.clear()
        return False

    def _handle(self, signum, frame):
        if self.deferred:
            if self.pending is None:
                self.pending = signum
            return
        raise self.exception(signum)

    @staticmethod
    def exception(signum: int) -> BaseException:
        return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)

    def raise_pending(self) -> None:
        if self.pending is not None:
            signum, self.pending = self.pending, None
            raise self.exception(signum)


def _pause(where: str, detail: str = "", until=None) -> None:
    """The test hook (see PAUSE_ENV): nothing unless the variable names this point. The pause
    also ends when ``until()`` becomes true (a held-back signal arrived)."""
    spec = os.environ.get(PAUSE_ENV, "")
    point, _, folder = spec.partition(":")
    if point != where or not folder:
        return
    # written whole, then renamed: a test that sees "paused" never reads it half-written
    Path(folder, "paused.tmp").write_text(detail)
    os.replace(Path(folder, "paused.tmp"), Path(folder, "paused"))
    deadline = time.monotonic() + 60.0
    while not Path(folder, "resume").exists() and time.monotonic() < deadline and not (until and until()):
        time.sleep(0.01)


# ------------------------------------------------------------------------------- checks


def _is_real_dir(path: Path) -> bool:
    """A folder itself (not a symbolic link to one)."""
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode)
    except OSError:
        return False


def check_output_dir(out_dir, names=(), replace: bool = False) -> list[str]:
    """Raise :class:`OutputError` if files ``names`` cannot be written into the folder
    ``out_dir`` as asked (it need not exist); return the names that exist there (which
    ``replace=True`` would replace). Called before long work, so a refusal comes at once; the
    writer checks again when it moves the files in."""
    if str(out_dir) == "":  # Path("") is ".": writing into the working folder needs "."
        raise OutputError(errno.ENOENT, "'': an empty path; give the folder to write (. for this one)")
    out = Path(out_dir)
    try:
        if out.is_symlink() and not out.exists():
            raise OutputError(
                errno.ENOENT, f"{_shown(out)}: is a symbolic link to {_shown(os.readlink(out))}, which does not exist"
            )
        if out.exists() and not out.is_dir():
            raise OutputError(errno.ENOTDIR, f"{_shown(out)}: exists and is not a folder")
        for ancestor in out.parents:
            if ancestor.exists() or ancestor.is_symlink():
                if not ancestor.is_dir():
                    raise OutputError(errno.ENOTDIR, f"{_shown(out)}: {_shown(ancestor)} is not a folder")
                break
        if not out.is_dir():
            return []
        for name in names:
            _check_target(out / name, replace)
        return [name for name in names if os.path.lexists(out / name)]
    except OutputError:
        raise
    except OSError as exc:  # e.g. a name too long, a loop of symbolic links
        raise _as_output_error(exc, out, "use it as the output folder") from None


def check_output_file(path) -> None:
    """Raise :class:`OutputError` if the file ``path`` cannot be written by
    :func:`write_text_atomic` (a folder, a dangling symbolic link, a parent that is a file)."""
    if str(path) == "":  # Path("") is ".": the user gave no file at all
        raise OutputError(errno.ENOENT, "'': an empty path; give the file to write")
    p = Path(path)
    try:
        if p.is_symlink() and not p.exists():
            raise OutputError(
                errno.ENOENT, f"{_shown(p)}: is a symbolic link to {_shown(os.readlink(p))}, which does not exist"
            )
        if p.is_dir():
            raise OutputError(errno.EISDIR, f"{_shown(p)}: is a folder, not a file")
        if _is_special(p):  # /dev/null, a FIFO: a rename would replace the node itself
            raise OutputError(
                errno.EEXIST, f"{_shown(p)}: is not a regular file (without --out the output goes to standard output)"
            )
    except OutputError:
        raise
    except OSError as exc:
        raise _as_output_error(exc, p, "use it as the output file") from None
    check_output_dir(p.parent)


def check_output_target(path, replace: bool = False) -> None:
    """Raise :class:`OutputError` if the file ``path`` exists and may not be replaced: a folder
    or a device/FIFO never, a file or symbolic link only with ``replace`` (``--force``). Called
    before long work; the writer checks again."""
    _check_target(Path(path), replace)


def _is_special(path: Path) -> bool:
    """A device, FIFO or socket (through symbolic links): never replaced by a file."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _check_target(target: Path, replace: bool) -> None:
    if not os.path.lexists(target):
        return
    if _is_real_dir(target):
        raise OutputError(errno.EISDIR, f"{_shown(target)}: exists and is a folder; it is not replaced")
    if _is_special(target):
        raise OutputError(errno.EEXIST, f"{_shown(target)}: exists and is not a regular file; it is not replaced")
    if not replace:
        raise OutputError(errno.EEXIST, f"{_shown(target)}: exists; not replaced without --force")


def _as_output_error(exc: OSError, path, doing: str) -> OutputError:
    reason = exc.strerror or type(exc).__name__
    return OutputError(exc.errno or errno.EIO, f"{_shown(path)}: cannot {doing} ({reason.lower()})")


def make_dirs(out: Path) -> list[Path]:
    """Create out and its missing parents; return the folders created, outermost first."""
    try:
        return _make_missing_dirs(out)
    except OutputError:
        raise
    except OSError as exc:
        raise _as_output_error(exc, out, "use it as the output folder") from None


def _lexical_after_missing(path: Path) -> Path:
    """``path`` with each ``..`` that follows a folder that does not exist taken lexically
    (``a/../b`` is ``b``, and no ``a`` is created): the kernel would refuse it, the user means
    ``b``. A ``..`` after an existing folder (maybe a symbolic link) is left to the kernel."""
    parts = path.parts
    kept: list[str] = []
    for part in parts:
        if part == ".." and kept and kept[-1] not in ("..", path.anchor) and not os.path.lexists(Path(*kept)):
            kept.pop()
        else:
            kept.append(part)
    return Path(*kept) if kept else Path(".")


def _make_missing_dirs(out: Path) -> list[Path]:
    missing = []
    p = out
    while not p.exists():
        if p.is_symlink():
            raise OutputError(
                errno.ENOENT, f"{_shown(p)}: is a symbolic link to {_shown(os.readlink(p))}, which does not exist"
            )
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    created = []
    try:
        for d in reversed(missing):
            os.mkdir(d)
            created.append(d)
    except OSError as exc:
        _remove_dirs(created)
        raise _as_output_error(exc, d, "create the folder") from None
    if not out.is_dir():
        raise OutputError(errno.ENOTDIR, f"{_shown(out)}: exists and is not a folder")
    return created


def _remove_dirs(created: list[Path]) -> None:
    for d in reversed(created):
        try:
            os.rmdir(d)  # only if empty: never anything of the user's
        except OSError:
            pass


# ------------------------------------------------------------------------------- moving


def _move(src: Path, dst: Path, replace: bool) -> None:
    """Move one staged entry to dst. Without ``replace`` it never overwrites: a hard link then
    unlink fails atomically if dst appeared meanwhile (rename on file systems without links)."""
    if replace or src.is_dir():
        if not replace and os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, "exists", str(dst))
        os.replace(src, dst)
        return
    try:
        os.link(src, dst, follow_symlinks=False)
    except FileExistsError:
        raise
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK, errno.ENOSYS):
            raise
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, "exists", str(dst)) from None
        os.replace(src, dst)
        return
    os.unlink(src)


def _commit(tmp: Path, out: Path, replace: bool, guard: _SignalGuard) -> None:
    """Move every staged entry of tmp into out; on any failure or a held-back signal, undo."""
    entries = sorted(p for p in tmp.iterdir() if p.name != ".displaced")
    displaced_dir = tmp / ".displaced"
    moved: list = []  # (our file at the target or None, the original it displaced or None, the target)
    try:
        for k, src in enumerate(entries):
            guard.raise_pending()
            dst = out / src.name
            _check_target(dst, replace)  # again: it may have appeared since the first check
            backup = None
            if os.path.lexists(dst):
                displaced_dir.mkdir(exist_ok=True)
                backup = displaced_dir / src.name
                os.replace(dst, backup)
                moved.append((None, backup, dst))  # restore the original if the move below fails
            try:
                _move(src, dst, replace)
            except FileExistsError:
                raise OutputError(
                    errno.EEXIST, f"{_shown(dst)}: appeared while the files were written; not replaced"
                ) from None
            except OSError as exc:  # e.g. a full disk: the run failed, the input was fine
                raise OSError(exc.errno, f"cannot move the file into place ({exc.strerror or exc})", str(dst)) from None
            if backup is not None:
                moved.pop()
            moved.append((dst, backup, dst))
            if k == 0:
                _pause("commit", str(tmp), until=lambda: guard.pending is not None)
        guard.raise_pending()
    except BaseException:
        _roll_back(moved)
        raise


def _roll_back(moved) -> None:
    """Take our files out again and put displaced originals back (best effort, last first)."""
    for ours, backup, target in reversed(moved):
        try:
            if ours is not None and os.path.lexists(ours):
                if _is_real_dir(ours):
                    shutil.rmtree(ours)
                else:
                    os.unlink(ours)
            if backup is not None:
                os.replace(backup, target)
        except OSError:
            pass


@contextmanager
def staged_output(out_dir, *, names=(), replace: bool = False):
    """``with staged_output(out) as tmp:`` write files into tmp; when the block ends they are
    moved into out (created if needed), all of them or, on any error or signal, none.

    Parameters
    ----------
    out_dir : path
        The output folder.
    names : iterable of str
        The files the block will write, checked before it runs (a refusal then costs nothing);
        every file is checked again when it is moved in.
    replace : bool
        Replace files of the same name in out (the originals come back if the output as a whole
        fails); default: refuse them (a user's file is replaced only when asked, ``--force``). A
        folder of the same name is never replaced, a symbolic link is replaced itself (never
        written through).

    Raises
    ------
    OutputError
        The output folder cannot be used or a target exists (see the module docstring).
    Terminated, KeyboardInterrupt
        SIGTERM / SIGINT arrived; nothing was left behind.
    """
    out = _lexical_after_missing(Path(out_dir))
    check_output_dir(out, names, replace)
    with _SignalGuard() as guard:
        created = make_dirs(out)
        try:
            tmp = Path(tempfile.mkdtemp(prefix=TEMP_PREFIX + "staging-", dir=out))
        except OSError as exc:
            _remove_dirs(created)
            raise _as_output_error(exc, out, "write into the folder") from None
        try:
            try:
                yield tmp
            except OSError as exc:  # name the file the user will look for, not its staged copy
                if exc.filename is None or not str(exc.filename).startswith(str(tmp) + os.sep):
                    raise
                final = out / Path(exc.filename).relative_to(tmp)
                try:
                    renamed = type(exc)(exc.errno, exc.strerror or str(exc), str(final))
                except Exception:  # noqa: BLE001 - an OSError subclass of another signature
                    raise exc from None
                raise renamed from exc
            _pause("stage", str(tmp))
            guard.deferred = True
            _commit(tmp, out, replace, guard)
        except BaseException:
            guard.deferred = True
            shutil.rmtree(tmp, ignore_errors=True)
            _remove_dirs(created)
            raise
        shutil.rmtree(tmp, ignore_errors=True)  # empty, or the displaced originals
    guard.raise_pending()  # a signal during the final clean-up: the files are complete


def _create_temp_file(folder: Path):
    """A new hidden file in folder, (fd, path), with the permissions of any new file (the umask
    applies: mkstemp's 0600 would make the result private)."""
    for _ in range(100):
        name = folder / f"{TEMP_PREFIX}{secrets.token_hex(8)}.tmp"
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), str(name)
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(folder))


def write_text_atomic(path, text: str, replace: bool = False) -> None:
    """Write one text file via a temporary file in the same folder and a rename. An existing
    file (or symbolic link) of that name is refused (:class:`OutputError`, "not replaced
    without --force") unless ``replace``; then it is replaced itself, a symbolic link never
    written through (its target, maybe outside, is left alone). Nothing is left on an error or
    a signal; the folder is created if needed."""
    path = _lexical_after_missing(Path(path))
    check_output_file(path)
    _check_target(path, replace)
    with _SignalGuard() as guard:
        created = make_dirs(path.parent)
        tmp = None
        try:
            try:
                fd, tmp = _create_temp_file(path.parent)
            except OSError as exc:
                raise _as_output_error(exc, path.parent, "write into the folder") from None
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as fh:
                    fh.write(text)
                guard.deferred = True
                _move(Path(tmp), path, replace)  # without replace: fails if path appeared meanwhile
            except FileExistsError:
                raise OutputError(
                    errno.EEXIST, f"{_shown(path)}: appeared while it was written; not replaced"
                ) from None
            except OSError as exc:  # e.g. a full disk: the run failed, the path was fine
                raise OSError(exc.errno, f"cannot write the file ({exc.strerror or exc})", str(path)) from None
        except BaseException:
            guard.deferred = True
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
            _remove_dirs(created)
            raise
    guard.raise_pending()
