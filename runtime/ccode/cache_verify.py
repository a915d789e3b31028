"""Loading a cached shared library only after its bytes are verified.

A cache entry's record (``entry.json``) holds the SHA-256 of its library, the layout it
is built for and ``mac``: an HMAC-SHA256 of both under a key of the user's
(``<user data folder>/cache.key``, mode 0600, created on first use, outside the cache).
Whoever can write the cache but not that key (a shared ``$FORMATION_CACHE``, a tampered
copy) cannot forge a record that matches a library of theirs.

:func:`load_verified` reads the library's bytes once (a regular file only: a FIFO or a
device is refused without opening it for reading), checks their SHA-256 and the record's
MAC, writes those same bytes to a private file (a 0700 folder of this process) and
dlopens that file: the bytes loaded are the bytes checked, and no constructor of an
unverified library ever runs.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import hmac
import json
import os
import secrets
import shutil
import tempfile
from pathlib import Path

from runtime.base.paths import user_data_dir
from runtime.base.special_files import SpecialFileError, read_regular_bytes, regular_file_problem

__all__ = [
    "MAX_LIBRARY_BYTES",
    "EntryProblem",
    "entry_mac",
    "library_problem",
    "load_verified",
]

#: the largest cached library read (bytes)
MAX_LIBRARY_BYTES = 256 << 20
KEY_NAME = "cache.key"

_keys: dict[str, bytes] = {}
_private: list[Path] = []


class EntryProblem(Exception):
    """A cache entry that must not be loaded; ``str()`` says why (``corrupt (...)``)."""


def _secret() -> bytes:
    """The user's cache key (created on first use); a key of this process alone when the
    user's data folder cannot be written (entries are then rebuilt in each process)."""
    path = user_data_dir() / KEY_NAME
    hit = _keys.get(str(path))
    if hit is not None:
        return hit
    key: bytes | None = None
    try:
        if regular_file_problem(path) is None:
            key = read_regular_bytes(path, 4096)
        if not key or len(key) < 32:
            path.parent.mkdir(parents=True, exist_ok=True)
            fresh = secrets.token_bytes(32)
            tmp = path.with_name(f".{KEY_NAME}.{os.getpid()}-{secrets.token_hex(4)}")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "wb") as handle:
                handle.write(fresh)
            try:
                os.link(tmp, path)  # first writer wins; a concurrent one reads its key
            except FileExistsError:
                pass
            finally:
                os.unlink(tmp)
            key = read_regular_bytes(path, 4096)
    except OSError:
        key = None
    if not key or len(key) < 32:
        key = secrets.token_bytes(32)
    _keys[str(path)] = key
    return key


def entry_mac(sha256: str, layout: dict) -> str:
    """The record's MAC: HMAC-SHA256 of the library's SHA-256 and its layout (JSON)."""
    text = json.dumps({"sha256": sha256, "layout": layout}, sort_keys=True)
    return hmac.new(_secret(), text.encode(), hashlib.sha256).hexdigest()


def library_problem(record: dict, lib: Path) -> str | None:
    """What is wrong with ``lib`` for ``record`` (its SHA-256 and MAC); ``None``: sound.
    Reads the library's bytes (a regular file only)."""
    try:
        _check(record, read_regular_bytes(lib, MAX_LIBRARY_BYTES))
    except SpecialFileError as exc:
        return f"corrupt ({lib.name} is {exc})"
    except OSError:
        return f"missing its {lib.name}"
    except EntryProblem as exc:
        return str(exc)
    return None


def _check(record: dict, data: bytes) -> None:
    sha = hashlib.sha256(data).hexdigest()
    if sha != record.get("sha256"):
        raise EntryProblem("corrupt (its library does not match its SHA-256)")
    mac = record.get("mac")
    if not isinstance(mac, str) or not hmac.compare_digest(
        mac, entry_mac(sha, record.get("layout") or {})
    ):
        raise EntryProblem("not signed by this user's cache key (a forged or foreign record)")


def _private_dir() -> Path:
    if not _private:
        _private.append(Path(tempfile.mkdtemp(prefix="formation-libs-")))
        atexit.register(shutil.rmtree, _private[0], True)
    return _private[0]


def load_verified(record: dict, lib: Path) -> ctypes.CDLL:
    """dlopen a private copy of ``lib``'s bytes once they match ``record`` (module
    docstring); :class:`EntryProblem` (never loading anything) when they do not."""
    try:
        data = read_regular_bytes(lib, MAX_LIBRARY_BYTES)
    except SpecialFileError as exc:
        raise EntryProblem(f"corrupt ({lib.name} is {exc})") from None
    except OSError:
        raise EntryProblem(f"missing its {lib.name}") from None
    _check(record, data)
    copy = _private_dir() / f"{secrets.token_hex(8)}-{lib.name}"
    fd = os.open(copy, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o700)
    with os.fdopen(fd, "wb") as handle:
        handle.write(data)
    try:
        return ctypes.CDLL(str(copy))
    finally:
        os.unlink(copy)  # the mapping stays; nothing else can open the file
