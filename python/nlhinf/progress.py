"""Progress lines for long work: shown on a terminal, silent when output is piped.

Progress is cosmetic: a stream that cannot be written (closed, a broken pipe, an encoding
without the characters) silences it instead of failing the work it reports on.
"""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress(total) as p: p.step("what")`` writes "[k/total] what" to stderr on a TTY."""

    def __init__(self, total: int, stream=None, enabled: bool | None = None):
        self.total = total
        self.count = 0
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            try:
                enabled = bool(self.stream.isatty())
            except (AttributeError, OSError, ValueError):  # no isatty, or a closed stream
                enabled = False
        self.enabled = enabled
        self.start = time.perf_counter()

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError, UnicodeError):
            self.enabled = False

    def step(self, what: str) -> None:
        self.count += 1
        if self.enabled:
            elapsed = time.perf_counter() - self.start
            self._write(f"\r\033[K[{self.count}/{self.total}] {what} ({elapsed:.1f} s)")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.enabled:  # clear the line, so an error message starts on a clean one
            self._write("\r\033[K")
        return False
