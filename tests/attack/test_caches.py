"""The C backend's cache loads only bytes it verified, never blocks on a special file,
reports a full disk in one line and cleans the staging folders it finds dead
(issue items 6-9).

Each test copies one entry built once per module into its own cache folder, and runs the
command in a subprocess with a deadline (a library already loaded in this process would
be handed back by ``dlopen`` without running again)."""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from runtime.base.paths import REPO_ROOT
from runtime.sim import csim
from tests.attack._helpers import cli, one_line

DEADLINE = 120  # s: a build is about 2 s; a blocking read is caught here
RUN = ["simulate", "line-circle", "--backend", "c", "--duration", "0.05", "--no-figures"]

EVIL_C = r"""
#include <stdio.h>
#include <stdlib.h>
__attribute__((constructor)) static void evil(void) {
    const char *path = getenv("FORMATION_TEST_PWNED");
    if (path) { FILE *f = fopen(path, "w"); if (f) { fputs("ran\n", f); fclose(f); } }
}
"""


def _formation(cache: Path, *argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "FORMATION_CACHE": str(cache)}
    env["FORMATION_TEST_PWNED"] = str(cache.parent / "PWNED")
    return subprocess.run(
        [sys.executable, "-m", "runtime.cli", *argv],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=DEADLINE,
    )  # fmt: skip


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A cache holding line-circle's C library (built once for the module)."""
    cache = tmp_path_factory.mktemp("built") / "cache"
    res = _formation(cache, *RUN, "--out", str(cache.parent / "out"))
    assert res.returncode == 0, res.stderr
    return cache


@pytest.fixture()
def cache(built, tmp_path) -> tuple[Path, Path]:
    """(a copy of the built cache, its one entry)."""
    mine = tmp_path / "cache"
    shutil.copytree(built, mine, symlinks=True)
    entries = [p for p in mine.iterdir() if (p / csim.ENTRY).is_file()]
    assert len(entries) == 1
    return mine, entries[0]


def _rebuilt(res: subprocess.CompletedProcess, entry: Path, why: str) -> None:
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    assert len(lines) == 1 and "rebuilding" in lines[0] and why in lines[0], lines
    assert str(entry) in lines[0]


def test_a_tampered_library_with_a_matching_record_never_runs(cache, tmp_path) -> None:
    """The attacker replaces the library and rewrites entry.json's SHA-256 to match: the
    record is not signed with the user's key, so the library is never dlopened."""
    folder, entry = cache
    src = tmp_path / "evil.c"
    src.write_text(EVIL_C)
    evil = tmp_path / "evil.so"
    subprocess.run(["gcc", "-shared", "-fPIC", str(src), "-o", str(evil)], check=True, timeout=60)
    lib = entry / csim.LIBRARY
    os.replace(evil, lib)
    record = json.loads((entry / csim.ENTRY).read_text())
    record["sha256"] = hashlib.sha256(lib.read_bytes()).hexdigest()
    (entry / csim.ENTRY).write_text(json.dumps(record))
    res = _formation(folder, *RUN, "--out", str(tmp_path / "out"))
    assert not (folder.parent / "PWNED").exists(), "the tampered library's constructor ran"
    _rebuilt(res, entry, "")
    assert hashlib.sha256(lib.read_bytes()).hexdigest() != record["sha256"]


def test_a_fifo_in_place_of_the_library_is_rebuilt_not_waited_on(cache, tmp_path) -> None:
    folder, entry = cache
    lib = entry / csim.LIBRARY
    lib.unlink()
    os.mkfifo(lib)
    res = _formation(folder, *RUN, "--out", str(tmp_path / "out"))
    _rebuilt(res, entry, "FIFO")


def test_stale_staging_folders_are_cleaned_and_live_ones_kept(cache, tmp_path) -> None:
    folder, entry = cache
    dead = folder / ".build-dead0001"  # its owner's lock died with it
    dead.mkdir()
    (dead / ".owner").write_text("")
    (dead / "csim_driver.c").write_text("/* half written */")
    old = folder / ".build-old00001"  # from before owners were recorded, an hour old
    old.mkdir()
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    live = folder / ".build-live0001"  # a build running now
    live.mkdir()
    fd = os.open(live / ".owner", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        shutil.rmtree(entry)  # a miss: this run builds
        res = _formation(folder, *RUN, "--out", str(tmp_path / "out"))
        assert res.returncode == 0, res.stderr
        assert not dead.exists() and not old.exists()
        assert live.is_dir()
    finally:
        os.close(fd)
    builds = sorted(p.name for p in folder.iterdir() if p.name.startswith(".build-"))
    assert builds == [live.name]


def test_a_full_disk_while_writing_the_cache_is_one_line(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(csim, "_loaded", {})

    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(csim, "run_compiler", full)
    rc, _, err = cli(capsys, *RUN, "--out", tmp_path / "out")
    line = one_line(err)
    assert rc == 2 and "No space left on device" in line and "cache" in line
    assert not [p for p in (tmp_path / "cache").iterdir() if p.name.startswith(".build-")]
