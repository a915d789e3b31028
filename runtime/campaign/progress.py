"""The campaign's progress line: runs done, failed, runs per second and the time left.

``[#########.....]  1234/10000 runs  15.2 runs/s  ETA 9m37s  3 failed`` on a terminal,
redrawn at most every :data:`EVERY` seconds; nothing when the stream is not a terminal.
The rate counts the runs computed by this invocation (rows reused on resume are done
but not timed).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

EVERY = 0.2


def clock(seconds: float) -> str:
    """``1h02m``, ``9m37s``, ``12s``."""
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class CampaignProgress:
    """``CampaignProgress(total, reused)``; ``advance(runs, failed)``; ``close()``."""

    def __init__(self, total: int, reused: int = 0, stream: TextIO | None = None) -> None:
        self.total = max(total, 1)
        self.done = reused
        self.computed = 0
        self.failed = 0
        self.start = time.perf_counter()
        self.stream = stream or sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._shown = 0.0

    def rate(self) -> float:
        """Runs per second computed so far."""
        elapsed = time.perf_counter() - self.start
        return self.computed / elapsed if elapsed > 0 else 0.0

    def line(self) -> str:
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(24 * frac)
        rate = self.rate()
        left = self.total - self.done
        eta = clock(left / rate) if rate > 0 else "?"
        text = f"[{bar:<24}] {self.done}/{self.total} runs  {rate:.1f} runs/s  ETA {eta}"
        return text + (f"  {self.failed} failed" if self.failed else "")

    def advance(self, runs: int, failed: int = 0) -> None:
        self.done += runs
        self.computed += runs
        self.failed += failed
        now = time.perf_counter()
        if self.enabled and (now - self._shown >= EVERY or self.done >= self.total):
            self._shown = now
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
