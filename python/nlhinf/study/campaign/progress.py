"""The campaign's progress line on a terminal: runs done, runs/s, ETA (silent when piped)."""

from __future__ import annotations

import sys
import time


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class CampaignProgress:
    """``update(runs)`` after each finished chunk; ``note(text)`` for a phase (summary, search).

    Writes one rewritten line to ``stream`` (default stderr) when it is a terminal, at most every
    ``interval`` seconds; nothing otherwise. ``enabled`` forces it on or off.
    """

    def __init__(
        self,
        total: int,
        done: int = 0,
        stream=None,
        enabled: bool | None = None,
        interval: float = 0.2,
        clock=time.monotonic,
    ):
        self.total = int(total)
        self.done = int(done)
        self.start_done = int(done)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = (hasattr(self.stream, "isatty") and self.stream.isatty()) if enabled is None else enabled
        self.interval = interval
        self.clock = clock
        self.t0 = clock()
        self._last = -1e300

    def start(self, done: int) -> None:
        """The runs already done (a resumed campaign) and the clock of the rate: now."""
        self.done = self.start_done = int(done)
        self.t0 = self.clock()
        self.update(0)

    def line(self) -> str:
        elapsed = self.clock() - self.t0
        new = self.done - self.start_done
        rate = new / elapsed if elapsed > 0 else 0.0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        text = f"campaign: {self.done}/{self.total} runs ({pct:.1f} %)"
        if new > 0 and rate > 0:
            text += f", {rate:.0f} runs/s, ETA {_duration((self.total - self.done) / rate)}"
        return text

    def update(self, runs: int) -> None:
        self.done += int(runs)
        now = self.clock()
        if self.enabled and (now - self._last >= self.interval or self.done >= self.total):
            self._last = now
            self.stream.write("\r\033[K" + self.line())
            self.stream.flush()

    def note(self, text: str) -> None:
        if self.enabled:
            self.stream.write("\r\033[K" + text)
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\r\033[K")
            self.stream.flush()
