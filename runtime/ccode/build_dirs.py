"""Staging folders of a cache (``.build-*``), each owned by the process building in it.

:func:`staging_dir` creates ``<cache>/.build-<random>/`` holding ``.owner``, a file this
process keeps locked (``fcntl.flock``) while it builds; the lock dies with the process,
however it ends. :func:`clean_stale` removes the ``.build-*`` folders whose ``.owner`` no
live process holds, and those without one (a build that died before taking it) once they
are older than :data:`UNOWNED_AGE` seconds.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["OWNER", "PREFIX", "UNOWNED_AGE", "clean_stale", "release", "staging_dir"]

PREFIX = ".build-"
OWNER = ".owner"
#: seconds after which a staging folder without an owner file is stale
UNOWNED_AGE = 600.0

_held: dict[str, int] = {}


def staging_dir(parent: Path) -> Path:
    """A new staging folder in ``parent``, locked by this process until :func:`release`."""
    staged = Path(tempfile.mkdtemp(dir=parent, prefix=PREFIX))
    fd = os.open(staged / OWNER, os.O_RDWR | os.O_CREAT, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)
    _held[str(staged)] = fd
    return staged


def release(staged: Path) -> None:
    """Drop this process's lock on ``staged`` (before it is renamed or removed)."""
    fd = _held.pop(str(staged), None)
    if fd is not None:
        os.close(fd)


def _stale(folder: Path, now: float) -> bool:
    try:
        fd = os.open(folder / OWNER, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except FileNotFoundError:
        try:
            return now - folder.lstat().st_mtime > UNOWNED_AGE
        except OSError:
            return False
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False  # a live build holds it
    finally:
        os.close(fd)
    return True


def clean_stale(parent: Path) -> list[Path]:
    """Remove the stale staging folders in ``parent`` (module docstring); those removed."""
    removed: list[Path] = []
    now = time.time()
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(PREFIX) or not entry.is_dir(follow_symlinks=False):
            continue
        folder = Path(entry.path)
        if str(folder) not in _held and _stale(folder, now):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed
