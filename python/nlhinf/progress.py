"""Progress lines for long work: shown on a terminal, silent when output is piped."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress(total) as p: p.step("what")`` writes "[k/total] what" to stderr on a TTY."""

    def __init__(self, total: int, stream=None, enabled: bool | None = None):
        self.total = total
        self.count = 0
        self.stream = sys.stderr if stream is None else stream
        self.enabled = (hasattr(self.stream, "isatty") and self.stream.isatty()) if enabled is None else enabled
        self.start = time.perf_counter()

    def step(self, what: str) -> None:
        self.count += 1
        if self.enabled:
            elapsed = time.perf_counter() - self.start
            self.stream.write(f"\r\033[K[{self.count}/{self.total}] {what} ({elapsed:.1f} s)")
            self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.stream.write("\r\033[K")
            self.stream.flush()
        return False
