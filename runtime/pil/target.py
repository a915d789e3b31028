"""A running target of the processor-in-the-loop link and its request/reply exchange.

The target is one of QEMU's boards (:mod:`runtime.pil.machines`; by default the
Cortex-M4 of ``mps2-an386``) running the firmware of :mod:`runtime.pil.firmware`,
its first serial port on QEMU's stdin/stdout (``-nographic -serial stdio``), or the
host twin (the same server built for the host, the link on its stdin/stdout). Either
way a request is written and its reply read back with a timeout; whatever goes wrong on the link
(no reply in time: a hung target; the process gone: a crashed emulator; a garbled
or refused frame; the firmware's HardFault report) raises :class:`LinkError` with
one line that says what.
"""

from __future__ import annotations

import os
import select
import shutil
import struct
import subprocess
import tempfile
import time
from contextlib import suppress
from pathlib import Path

from runtime.pil import protocol

#: Seconds a reply may take before the target counts as hung.
REPLY_TIMEOUT = 10.0
#: Seconds before a hello is sent again (a link that lost bytes while the target booted).
HELLO_RETRY = 2.0
QEMU = "qemu-system-arm"
MACHINE = "mps2-an386"


class LinkError(Exception):
    """The link to the target failed: one line saying how."""


def qemu_command(elf: Path, *, icount: bool = False, machine: str = MACHINE) -> list[str]:
    """``qemu-system-arm -M MACHINE -nographic`` with the first serial port on stdio;
    with ``icount``, one instruction per nanosecond of virtual time (``-icount
    shift=0``), so a counter of f Hz counts one tick per 1e9 / f instructions."""
    cmd = [QEMU, "-M", machine, "-nographic", "-monitor", "none", "-serial", "stdio"]
    if icount:
        cmd += ["-icount", "shift=0,align=off,sleep=off"]
    return [*cmd, "-kernel", str(elf)]


class Target:
    """A target process speaking the protocol on its stdin/stdout."""

    def __init__(
        self, argv: list[str], what: str, timeout: float = REPLY_TIMEOUT, real_format: str = "f"
    ) -> None:
        if shutil.which(argv[0]) is None and not Path(argv[0]).exists():
            raise LinkError(f"{argv[0]} not found (see 'make toolchains')")
        self.what = what
        self.timeout = timeout
        #: The struct format of the frames' reals (``f``, ``d``: the firmware's fsmc_real).
        self.real_format = real_format
        self._err = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err, bufsize=0
        )
        self._buf = b""

    # the exchange -----------------------------------------------------------------
    def send(self, data: bytes) -> None:
        """Write request frames (several may be in flight)."""
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write(data)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            raise LinkError(self._gone()) from None

    def receive(self) -> protocol.Reply:
        """The next reply frame, checked; a refusal or a fault report raises."""
        head = self._read(4)
        data = head + self._read(head[3] + 2)
        try:
            reply = protocol.parse_reply(data)
        except protocol.ProtocolError as exc:
            raise LinkError(f"{self.what}: garbled reply ({exc})") from None
        if reply.command == protocol.REFUSED:
            (why,) = reply.words()
            reason = protocol.REFUSALS.get(why, f"reason {why}")
            raise LinkError(f"{self.what} refused a request frame: {reason}")
        if reply.command == protocol.FAULT:
            regs = dict(zip(protocol.FAULT_FIELDS, reply.words(), strict=False))
            text = ", ".join(f"{k.upper()} = 0x{v:08x}" for k, v in regs.items())
            raise LinkError(f"{self.what} crashed: HardFault ({text})")
        return reply

    def request(self, command: bytes, payload: bytes = b"", follower: int = 0) -> protocol.Reply:
        """One request and its reply (of the same command)."""
        self.send(protocol.frame(command, follower, payload))
        reply = self.receive()
        if reply.command != command:
            raise LinkError(f"{self.what}: reply {reply.command!r} to request {command!r}")
        return reply

    def _read(self, n: int) -> bytes:
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + self.timeout
        while len(self._buf) < n:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise LinkError(
                    f"{self.what}: no reply within {self.timeout:g} s (the target hung)"
                )
            chunk = os.read(fd, 4096)
            if not chunk:
                raise LinkError(self._gone())
            self._buf += chunk
        out, self._buf = self._buf[:n], self._buf[n:]
        return out

    def _gone(self) -> str:
        rc = self.proc.poll()
        if rc is None:
            try:
                rc = self.proc.wait(timeout=2)
            except subprocess.TimeoutExpired:
                return f"{self.what}: the link closed"
        self._err.seek(0)
        lines = [ln for ln in self._err.read().decode(errors="replace").splitlines() if ln]
        tail = f": {lines[-1]}" if lines else ""
        return f"{self.what} exited with code {rc}{tail}"

    # commands -----------------------------------------------------------------------
    def hello(self) -> dict[str, int]:
        """The target's hello. A board whose UART drops what arrives before the firmware
        enables it (the STM32's USART under QEMU: no backpressure) may lose the first
        one: hello is sent again every :data:`HELLO_RETRY` s until the target answers
        or the reply timeout passes; after a retry, the replies to earlier hellos still
        in flight are read up to that of a marker request (a calibration of 0 loops)."""
        deadline = time.monotonic() + self.timeout
        full, sent = self.timeout, 0
        try:
            while True:
                self.send(protocol.frame(protocol.HELLO, 0, b""))
                sent += 1
                self.timeout = max(min(HELLO_RETRY, deadline - time.monotonic()), 1e-3)
                try:
                    reply = self.receive()
                    break
                except LinkError as exc:
                    lost = "no reply within" in str(exc) or "refused" in str(exc)
                    if not lost or time.monotonic() >= deadline:
                        if "no reply within" in str(exc):
                            raise LinkError(
                                f"{self.what}: no reply within {full:g} s (the target hung)"
                            ) from None
                        raise
        finally:
            self.timeout = full
        if reply.command != protocol.HELLO:
            raise LinkError(f"{self.what}: reply {reply.command!r} to request {protocol.HELLO!r}")
        if sent > 1:
            self.send(protocol.frame(protocol.CALIBRATE, 0, struct.pack("<I", 0)))
            while self.receive().command != protocol.CALIBRATE:
                pass
        return dict(zip(protocol.HELLO_FIELDS, reply.words(), strict=True))

    def init(self, variant: int, n_followers: int) -> int:
        reply = self.request(protocol.INIT, struct.pack("<iI", variant, n_followers))
        return int(reply.words("i")[0])

    def stats(self) -> dict[str, int]:
        return dict(zip(protocol.STATS_FIELDS, self.request(protocol.QUERY).words(), strict=True))

    def bench(self, follower: int, n: int) -> tuple[int, int]:
        """``(ticks, rc)`` of ``n`` steps of a copy of the follower's controller."""
        lo, hi, rc = self.request(protocol.BENCH, struct.pack("<I", n), follower).words()
        return lo + (hi << 32), rc

    def calibrate(self, n: int) -> int:
        lo, hi = self.request(protocol.CALIBRATE, struct.pack("<I", n)).words()
        return lo + (hi << 32)

    def trace(self) -> list[int]:
        """The ticks of every closed-loop ``fsmc_step`` since ``init`` that the target
        kept (the first :data:`~runtime.pil.protocol.TRACE_STEPS`)."""
        out: list[int] = []
        while True:
            words = self.request(protocol.TRACE, struct.pack("<I", len(out))).words()
            out += words
            if len(words) < protocol.TRACE_WORDS:
                return out

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        with suppress(subprocess.TimeoutExpired):  # SIGKILLed: it is gone within moments
            self.proc.wait(timeout=10)
        for stream in (self.proc.stdin, self.proc.stdout):
            if stream is not None:
                stream.close()
        self._err.close()

    def __enter__(self) -> Target:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
