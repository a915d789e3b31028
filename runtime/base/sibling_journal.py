"""The private siblings of an output folder, named literally and journalled in its lock.

:func:`runtime.base.owned_dir.owned_dir` writes beside ``<parent>/<name>`` a lock file
``.<name>.lock``, a staging folder ``.<name>.new-<pid>-<hex>`` and, while swapping, a
backup ``.<name>.old-<pid>-<hex>``. Before it creates a sibling, it records the sibling's
name in the lock file (JSON ``{"siblings": [...]}``); the lock file is removed when the
command ends. A command killed before then leaves its journal behind, and the next writer
of the folder, once it holds the lock, recovers exactly the siblings named there: no
pattern is ever matched against the folder's neighbours (``--out 'runs/r?s'`` touches no
``.rXs.new-...``, and a user's own ``.NAME.old-...`` folder is never renamed or removed).

:func:`nested_writer` finds a live writer of an enclosing or an enclosed output folder
(a held lock file of a parent, or inside the target), so that two runs whose ``--out``
nest refuse each other instead of one replacing the other's results.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import secrets
import shutil
from pathlib import Path

__all__ = ["Journal", "is_held", "nested_writer", "sibling_name"]

_HELD: set[str] = set()  # lock files of this process (realpaths), by its journals


def sibling_name(target: Path, kind: str) -> Path:
    """A new private sibling of ``target``: ``.<name>.<kind>-<pid>-<hex>``."""
    return target.with_name(f".{target.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}")


def _is_sibling(target: Path, name: str) -> bool:
    pattern = re.escape(f".{target.name}.") + r"(new|old)-[0-9]+-[0-9a-f]{8}"
    return re.fullmatch(pattern, name) is not None


class Journal:
    """The sibling names recorded in the lock file descriptor ``fd`` of ``target``."""

    def __init__(self, fd: int, target: Path, lock: Path) -> None:
        self.fd, self.target, self.lock = fd, target, lock
        self.names: list[str] = []
        _HELD.add(os.path.realpath(lock))

    def close(self) -> None:
        _HELD.discard(os.path.realpath(self.lock))

    def _write(self) -> None:
        data = json.dumps({"siblings": self.names}).encode()
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, data, 0)
        os.fsync(self.fd)

    def record(self, sibling: Path) -> Path:
        """Journal ``sibling`` (before it is created); returns it."""
        self.names.append(sibling.name)
        self._write()
        return sibling

    def recover(self) -> None:
        """Undo what a killed writer left, as named in its journal (module docstring):
        its backup renamed back when the target is missing, its siblings removed."""
        try:
            size = os.fstat(self.fd).st_size
            doc = json.loads(os.pread(self.fd, min(size, 1 << 16), 0) or b"{}")
        except (OSError, ValueError):
            doc = {}
        names = doc.get("siblings") if isinstance(doc, dict) else None
        if not isinstance(names, list):
            names = []
        left = [
            self.target.with_name(n)
            for n in names
            if isinstance(n, str) and _is_sibling(self.target, n)
        ]
        left = [p for p in left if p.is_dir() and not p.is_symlink()]
        old = [p for p in left if ".old-" in p.name]
        if old and not os.path.lexists(self.target):
            os.replace(old[-1], self.target)
            left.remove(old[-1])
        for path in left:
            shutil.rmtree(path, ignore_errors=True)
        self.names = []
        self._write()


def is_held(lock: Path) -> bool:
    """Whether a writer (another process, or another output folder of this one) holds the
    lock file ``lock`` now."""
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def _lock_of(folder: Path) -> Path:
    return folder.with_name(f".{folder.name}.lock")


def nested_writer(target: Path) -> Path | None:
    """The folder of a live writer enclosing ``target`` or inside it, if any."""
    for parent in target.parents:
        if parent.parent == parent:
            break
        if is_held(_lock_of(parent)):
            return parent
    if target.is_dir():
        for root, _dirs, files in os.walk(target):
            for name in files:
                if name.startswith(".") and name.endswith(".lock"):
                    lock = Path(root) / name
                    if is_held(lock):
                        return lock.with_name(name[1 : -len(".lock")])
    return None
