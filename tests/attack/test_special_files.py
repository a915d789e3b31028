"""Only regular files are read: a FIFO or a device given as a scenario, model or campaign
is refused in one line with rc 2, and so is a file over the size limit (issue item 11).
Each command runs in a subprocess with a deadline: a read that blocks fails the test
instead of hanging it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from runtime.base.paths import REPO_ROOT

DEADLINE = 60  # s: the refusal is immediate; a hang is caught here


def _formation(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "runtime.cli", *argv],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=DEADLINE,
    )


def _refused(res: subprocess.CompletedProcess, path: str, what: str) -> None:
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr and path in lines[0] and what in lines[0], lines


@pytest.fixture()
def fifo(tmp_path):
    path = tmp_path / "scenario.toml"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize(
    "argv",
    [
        ("simulate", "{path}", "--no-figures", "--out", "{out}"),
        ("check", "--model", "{path}"),
        ("simulate", "line-circle", "--model", "{path}", "--no-figures", "--out", "{out}"),
        ("campaign", "{path}", "--out", "{out}"),
    ],
    ids=["scenario", "check-model", "simulate-model", "campaign"],
)
def test_a_fifo_is_refused_not_waited_on(fifo, tmp_path, argv) -> None:
    words = [a.format(path=fifo, out=tmp_path / "out") for a in argv]
    _refused(_formation(*words), str(fifo), "a FIFO, not a regular file")


def test_a_device_is_refused_not_read_to_exhaustion(tmp_path) -> None:
    res = _formation("simulate", "/dev/zero", "--no-figures", "--out", str(tmp_path / "o"))
    _refused(res, "/dev/zero", "a character device, not a regular file")


def test_a_huge_file_is_refused_unread(tmp_path) -> None:
    from runtime.base.special_files import MAX_INPUT_BYTES

    path = tmp_path / "huge.toml"
    with open(path, "wb") as handle:  # sparse: no disk used
        handle.truncate(MAX_INPUT_BYTES + 1)
    res = _formation("simulate", str(path), "--no-figures", "--out", str(tmp_path / "o"))
    _refused(res, str(path), "over the limit")
