"""What the CLI's commands share: argument types, refusals, output lines and the mapping of an
API argument's name to the option or file key the user wrote."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from ..errors import ParameterError, short_repr

#: The help of every --force that replaces files in an --out folder.
FORCE_HELP = "replace files of the same name in --out (otherwise they are refused)"


class Refused(Exception):
    """Bad command-line input found by the CLI itself (argparse or a command's own checks):
    ``cli.main`` prints it as one line, exit status 2."""

    def __init__(self, prog: str, message: str):
        self.prog = prog
        super().__init__(message)


# --------------------------------------------------------------------------- argument types


def number(text: str) -> float:
    """argparse type: a finite real number."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a number, got {short_repr(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {short_repr(text)}")
    return value


def integer(text: str) -> int:
    """argparse type: a decimal integer."""
    try:
        return int(text, 10)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected an integer, got {short_repr(text)}") from None


def path(text: str) -> str:
    """argparse type: a non-empty path without NUL characters."""
    if not text:
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    if "\x00" in text:
        raise argparse.ArgumentTypeError(f"a path cannot contain a NUL character, got {short_repr(text)}")
    return text


def say(text: str = "") -> None:
    """Print to stdout, also when it cannot encode every character (γ on an ASCII terminal)."""
    try:
        print(text)
    except UnicodeEncodeError:
        enc = getattr(sys.stdout, "encoding", None) or "ascii"
        print(text.encode(enc, "backslashreplace").decode(enc, "replace"))


def wrote(out, names, replaced) -> str:
    """The line that says which files a command wrote into ``out`` (and which it replaced)."""
    text = f"wrote {out}/: {', '.join(names)}"
    return text + (f" (replaced {', '.join(replaced)})" if replaced else "")


class OptionNames:
    """Maps the names in ParameterError messages to what the user wrote: the option, or the
    ``[table] key`` of the file, that set the argument (the one key-to-message mapping of a
    command: the API's names reach the user as the user's own)."""

    def __init__(self, table: dict):
        self.table = table

    def rename(self, exc: ParameterError) -> str:
        option = self.table.get(exc.name)
        if not option:
            return str(exc)
        value = exc.value.tolist() if isinstance(exc.value, np.ndarray) else exc.value
        return f"{option}{' =' if option.startswith('[') else ''} {short_repr(value)}: {exc.rule}"
