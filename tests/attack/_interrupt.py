"""Ctrl-C (SIGINT) sent to a ``formation simulate`` subprocess once its run is under way."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from runtime.base.paths import REPO_ROOT

#: seconds a started command may take to begin its run, and to end after Ctrl-C, at most
START_DEADLINE = 60.0
END_DEADLINE = 60.0


@dataclasses.dataclass
class Interrupted:
    returncode: int
    stderr: str
    seconds: float  # from SIGINT to the process's exit


def interrupt_simulate(out: Path, *extra: str, after: float = 0.5) -> Interrupted:
    """Start ``formation simulate line-circle --duration 400 --out OUT EXTRA``, send it SIGINT
    ``after`` seconds after its staging folder appeared, and wait for it (with deadlines)."""
    cmd = [sys.executable, "-m", "runtime.cli", "simulate", "line-circle"]
    cmd += ["--duration", "400", "--out", str(out), *extra]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        cmd, cwd=REPO_ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + START_DEADLINE
        staging = f".{out.name}.new-"
        while not any(p.name.startswith(staging) for p in out.parent.iterdir()):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"the run did not start: {proc.communicate()[1]}")
            time.sleep(0.05)
        time.sleep(after)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=END_DEADLINE)
        return Interrupted(proc.returncode, err, time.monotonic() - sent)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
