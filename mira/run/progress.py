"""Progress of a campaign on stderr: a bar with rate, ETA and error count, and the runner's
one-line notes (a capped worker count, a dead worker) printed without breaking the bar."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import IO

from mira.planners.base import STATUS_ERROR

PROGRESS_INTERVAL_S = 30.0


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--:--"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


class Progress:
    """A \\r progress bar with rate and ETA on a TTY; a line every 30 s otherwise."""

    def __init__(self, label: str, total: int, enabled: bool = True,
                 stream: IO[str] | None = None) -> None:
        """`total` runs to go; nothing is printed when disabled."""
        self.stream = stream or sys.stderr
        self.label, self.total, self.enabled = label, total, enabled and total > 0
        self.quiet = not enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = self.errors = 0
        self.drawn = ""
        self.t0 = self.last = time.monotonic()

    def _line(self) -> str:
        elapsed = max(time.monotonic() - self.t0, 1e-9)
        rate = self.done / elapsed
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        frac = self.done / self.total
        bar = "#" * int(24 * frac) + "." * (24 - int(24 * frac))
        return (f"{self.label} [{bar}] {self.done}/{self.total} {100 * frac:5.1f}% "
                f"{rate:.1f} run/s ETA {_clock(eta)} errors {self.errors}")

    def update(self, records: Sequence[dict]) -> None:
        """Count finished records and redraw (TTY: at most 10 Hz)."""
        self.done += len(records)
        self.errors += sum(r["status"] == STATUS_ERROR for r in records)
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty and (now - self.last >= 0.1 or self.done == self.total):
            self.drawn = self._line()
            self.stream.write("\r" + self.drawn)
            self.stream.flush()
            self.last = now
        elif not self.tty and now - self.last >= PROGRESS_INTERVAL_S:
            self.stream.write(self._line() + "\n")
            self.stream.flush()
            self.last = now

    def note(self, text: str) -> None:
        """Print one line (unless progress output is off); on a TTY above the redrawn bar."""
        if self.quiet:
            return
        if self.tty and self.drawn:
            self.stream.write("\r" + text.ljust(len(self.drawn)) + "\n\r" + self.drawn)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar (TTY) or print the final line."""
        if self.enabled:
            self.stream.write(("\r" if self.tty else "") + self._line() + "\n")
            self.stream.flush()
