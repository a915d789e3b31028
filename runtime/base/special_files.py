"""Reading only regular files: a FIFO, a device, a socket or a folder is refused in one
line, and a regular file larger than the limit too (no hang on a FIFO, no memory
exhausted by ``/dev/zero``).

:func:`regular_file_problem` says what is wrong with a path (``None``: a regular file
within the limit); :func:`read_regular_bytes` opens with ``O_NONBLOCK`` (a FIFO whose
writer is gone never blocks the open), checks the opened descriptor with ``fstat`` (the
file read is the file checked) and reads at most ``limit + 1`` bytes.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["MAX_INPUT_BYTES", "SpecialFileError", "read_regular_bytes", "regular_file_problem"]

#: the largest model, scenario or campaign file read (bytes)
MAX_INPUT_BYTES = 4 << 20


class SpecialFileError(OSError):
    """A path that is not a regular file of at most the limit; ``str()`` says why."""


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISDIR, "a folder"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def regular_file_problem(path: str | Path, limit: int | None = None) -> str | None:
    """Why ``path`` (followed if a symlink) is not a regular file of at most ``limit``
    bytes; ``None`` when it is one. Never opens the file."""
    try:
        st = os.stat(path)
    except OSError as exc:
        return exc.strerror or str(exc)
    if not stat.S_ISREG(st.st_mode):
        return f"{_kind(st.st_mode)}, not a regular file"
    if limit is not None and st.st_size > limit:
        return f"{st.st_size} bytes, over the limit of {limit}"
    return None


def read_regular_bytes(path: str | Path, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of the regular file ``path``; :class:`SpecialFileError` for anything else
    or a file over ``limit`` bytes (module docstring)."""
    problem = regular_file_problem(path, limit)
    if problem is not None:
        raise SpecialFileError(problem)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # swapped between the stat and the open
            raise SpecialFileError(f"{_kind(st.st_mode)}, not a regular file")
        os.set_blocking(fd, True)
        chunks, size = [], 0
        while size <= limit:
            block = os.read(fd, min(1 << 20, limit + 1 - size))
            if not block:
                break
            chunks.append(block)
            size += len(block)
        if size > limit:
            raise SpecialFileError(f"over the limit of {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)
