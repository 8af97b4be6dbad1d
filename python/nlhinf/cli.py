"""The ``nlhinf`` command: reproduce the paper's study, synthesize a design, simulate a scenario.

A thin layer over the Python API (nlhinf.study, nlhinf.design, nlhinf.sim).

Every failure is one line on standard error, ``nlhinf <command>: error: <what>``, naming the
argument, scenario key or path at fault and quoting at most a short prefix of its value; the
traceback is shown only with ``--debug``. Exit status:

  0    success
  1    the run failed: the simulation diverged (the message gives the time and the state), a
       numerical failure, an error while writing, or an internal error (a bug: re-run with
       --debug and report the traceback)
  2    the input was refused: bad arguments, a bad scenario file, an output path that cannot
       be used (a file, a dangling symbolic link, a folder without permission, files of the same
       name without --force), or a problem without a design (γ ≤ γ*, infeasible)
  130  interrupted (Ctrl-C); 143: terminated (SIGTERM). Nothing is left half-written.

Output is all or nothing: the files of a command are staged and moved into ``--out`` only when
all of them are complete (see nlhinf._files).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import numpy as np

from ._files import (
    OutputError,
    Terminated,
    shown_path,
)
from .commands.arguments import Refused as _Refused
from .errors import (
    ControllerFault,
    DivergenceError,
    FileError,
    GammaRangeError,
    GammaTooSmallError,
    InfeasibleProblemError,
    ParameterError,
    SynthesisError,
)
from .errors import short_repr as _short

EXIT_OK, EXIT_FAILED, EXIT_REFUSED, EXIT_INTERRUPTED = 0, 1, 2, 130

#: Longest message printed (a message is never the place for a whole value).
MESSAGE_MAX = 2000


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (no usage block): raised, printed by main."""

    def error(self, message):
        raise _Refused(self.prog, f"{message} (see {self.prog} --help)")


# --------------------------------------------------------------------------- output helpers


def _one_line(message: str) -> str:
    """A message as one printable line of at most MESSAGE_MAX characters: lines joined, control
    characters escaped, words longer than 200 characters (a value) shortened in the middle (a
    path keeps its file name: nlhinf._files.shown_path writes at most 130)."""
    words = []
    for word in " ".join(part.strip() for part in str(message).splitlines() if part.strip()).split(" "):
        words.append(word if len(word) <= 200 else word[:120] + "..." + word[-77:])
    text = " ".join(words)
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return text if len(text) <= MESSAGE_MAX else text[: MESSAGE_MAX - 3] + "..."


def _error(prog: str, message: str) -> None:
    try:
        sys.stderr.write(f"{prog}: error: {_one_line(message)}\n")
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError):  # no usable stderr: nothing more to do
        pass


def _warning_line(prog: str):
    def show(message, category, filename, lineno, file=None, line=None):
        try:
            sys.stderr.write(f"{prog}: warning: {_one_line(f'{category.__name__}: {message}')}\n")
        except (OSError, ValueError, AttributeError):
            pass

    return show


# --------------------------------------------------------------------------- commands


def build_parser() -> argparse.ArgumentParser:
    debug_help = "show the Python traceback of an error (for a bug report)"
    parser = _Parser(
        prog="nlhinf",
        description=__doc__.splitlines()[0].replace("``", ""),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help=debug_help)
    common = _Parser(add_help=False)  # --debug after the command too, not resetting it
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from .commands import campaign, compare, excite, identify, reproduce, simulate, synthesize, tune

    reproduce.add_parser(sub, [common])
    synthesize.add_parser(sub, [common])
    simulate.add_parser(sub, [common])
    tune.add_parser(sub)
    compare.add_parser(sub)
    campaign.add_parser(sub)
    identify.add_parser(sub)
    excite.add_parser(sub)
    return parser


# --------------------------------------------------------------------------- the one handler


def _divergence(exc: DivergenceError) -> str:
    text = str(exc)
    last = np.asarray(getattr(exc, "last_state", ()), dtype=float).ravel()
    if last.size >= 6:  # the plant's (e, v, s) of 2 joints first, then the controller's state
        labels = ("e1", "e2", "v1", "v2", "s1", "s2")
        text += "; last state within the bound: " + ", ".join(f"{k} = {v:.4g}" for k, v in zip(labels, last[:6]))
    return text + " (the closed loop left its state bound from this start; see [simulation] state_bound)"


def _option_names(command: str):
    """The command's mapping of API argument names to its options or file keys, if it has one."""
    from .commands import reproduce, simulate, synthesize

    return {
        "reproduce": reproduce.OPTION_NAMES,
        "synthesize": synthesize.OPTION_NAMES,
        "simulate": simulate.OPTION_NAMES,
    }.get(command)


def _classify(exc: BaseException, command: str) -> tuple[int, str]:
    """(exit status, message) of an exception that reached the top."""
    if isinstance(exc, _Refused):
        return EXIT_REFUSED, str(exc)
    if isinstance(exc, OutputError):  # every output path of a command is its --out
        return EXIT_REFUSED, f"--out {exc}"
    if isinstance(exc, FileError):
        return EXIT_REFUSED, str(exc)
    if isinstance(exc, ParameterError):
        names = _option_names(command)
        return EXIT_REFUSED, names.rename(exc) if names else str(exc)
    if isinstance(exc, (GammaTooSmallError, InfeasibleProblemError, GammaRangeError)):
        return EXIT_REFUSED, str(exc)
    if isinstance(exc, DivergenceError):
        return EXIT_FAILED, _divergence(exc)
    if isinstance(exc, (SynthesisError, ControllerFault)):
        return EXIT_FAILED, str(exc)
    if isinstance(exc, MemoryError):  # every stored step costs memory in these two; elsewhere no advice
        advice = " (use a shorter horizon or a larger dt)" if command in ("simulate", "reproduce") else ""
        return EXIT_FAILED, "out of memory" + advice
    if isinstance(exc, OSError):
        where = f"{shown_path(exc.filename)}: " if getattr(exc, "filename", None) else ""
        return EXIT_FAILED, f"{where}{(exc.strerror or str(exc) or type(exc).__name__)}"
    return EXIT_FAILED, (
        f"internal error ({type(exc).__name__}: {_short(str(exc))}); this is a bug: "
        f"re-run with --debug and report the traceback"
    )


def main(argv=None) -> int:
    """Run the command line ``argv`` (default: sys.argv[1:]); returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    prog, debug = "nlhinf", "--debug" in argv
    try:
        args, extra = build_parser().parse_known_args(argv)
        prog, debug = f"nlhinf {args.command}", args.debug
        if extra:  # reported by the command's name, like its other argument errors
            raise _Refused(prog, f"unrecognized arguments: {_short(' '.join(extra))} (see {prog} --help)")
        with warnings.catch_warnings():
            if not debug:  # a library warning is one line, not a source excerpt
                warnings.showwarning = _warning_line(prog)
            return args.func(args)
    except _Refused as exc:
        _error(exc.prog, str(exc))
        return EXIT_REFUSED
    except KeyboardInterrupt:
        if debug:
            raise
        return EXIT_INTERRUPTED
    except Terminated as exc:
        return 128 + exc.signum
    except SystemExit:  # --help, --version: argparse's own exit
        raise
    except BrokenPipeError:  # the reader of our output went away: nothing to say to it
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001 - the one place every error becomes one line
        if debug:
            raise
        status, message = _classify(exc, prog.split(" ", 1)[-1])
        _error(prog, message)
        return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
