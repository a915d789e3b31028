"""Replace a generated folder all at once, or not at all.

:func:`replacing_dir` yields a fresh temporary folder next to the target
(same file system, so renames are cheap and cannot cross devices). When the
``with`` block succeeds, the existing target is renamed aside, the new folder
renamed into place with ``os.replace`` and the old one deleted; if anything
fails before that, the temporary folder is removed and the target is left
exactly as it was. POSIX has no portable atomic exchange of two non-empty
folders, so there is a window of two renames in which the target is absent;
if the second rename fails the old folder is renamed back.
"""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from runtime.base.errors import FormationError

__all__ = ["replacing_dir"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _swap_in(new: Path, target: Path) -> None:
    if not target.exists():
        os.replace(new, target)
        return
    old = target.with_name(f".{target.name}.old-{secrets.token_hex(4)}")
    os.replace(target, old)
    try:
        os.replace(new, target)
    except BaseException:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


@contextmanager
def replacing_dir(target: Path) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``target`` if the block succeeds."""
    target = Path(target)
    try:
        exists = target.exists()
    except OSError as exc:  # e.g. a file name too long for the file system
        raise FormationError(f"cannot use {target}: {exc.strerror}") from None
    if exists and not target.is_dir():
        raise FormationError(f"{target} exists and is not a folder")
    target.parent.mkdir(parents=True, exist_ok=True)
    new = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-", dir=target.parent))
    try:
        yield new
        os.chmod(new, 0o777 & ~_umask())  # mkdtemp makes it 0700
        _swap_in(new, target)
    except BaseException:
        shutil.rmtree(new, ignore_errors=True)
        raise
