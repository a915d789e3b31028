"""A one-line progress bar on a terminal, nothing when output is piped."""

from __future__ import annotations

import sys
from typing import TextIO


class Progress:
    """``Progress(total, label)``; ``update(done)``; ``close()``. Silent unless a TTY."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        frac = min(max(done / self.total, 0.0), 1.0)
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


class Steps:
    """``Steps(label)``; ``step(name)`` at the start of each step; ``close()``. On a TTY one
    line ``label: name ... 3 s``, its clock updated twice a second by a daemon thread (a
    step without a progress bar of its own, like a derivation, still shows it is alive);
    silent otherwise."""

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        import threading

        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._name = ""
        self._start = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, daemon=True) if self.enabled else None
        if self._thread is not None:
            self._thread.start()

    def _draw(self) -> None:
        import time

        with self._lock:
            if self._name:
                seconds = time.monotonic() - self._start
                self.stream.write(f"\r\033[K{self.label}: {self._name} ... {seconds:.0f} s")
                self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            self._draw()

    def step(self, name: str) -> None:
        import time

        if not self.enabled:
            return
        with self._lock:
            self._name, self._start = name, time.monotonic()
        self._draw()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.enabled:
            self.stream.write("\r\033[K")
            self.stream.flush()
