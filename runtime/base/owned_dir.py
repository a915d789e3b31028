"""Output folders the tool owns: a manifest of what it wrote, replaced whole, one writer at a time.

Every folder a command writes holds a manifest (:data:`MANIFEST_NAME`, JSON:
``tool`` name and version, ``command``, ``files`` = the sha256 of every other
file). :func:`owned_dir` replaces a folder only when the tool owns it: every
file in it is in a manifest of the tool and unchanged, and every sub-folder
holds such files. Ownership is read from the folder's own manifest, from that
of a sub-folder written by its own run (``results/<scenario>/`` inside
``results/``), or from the nearest enclosing folder's manifest. Anything else
is refused in one line naming the foreign and edited files, unless ``force``.
A missing or empty folder is free.

When :func:`owned_dir` is entered, before any computing:

- ``target`` is resolved: a symlink (the folder or a parent) is followed, the
  real folder is replaced and the link stays; the current folder, one of its
  parents and anything inside ``generated/`` (written by ``formation generate``
  only, ``generated_ok``) are refused;
- the parent folder is created; a parent that is a file or cannot be written is
  refused in one line;
- a lock (``fcntl.flock`` on the sibling ``.<name>.lock``) is taken without
  waiting: a second writer of the same folder is refused in one line;
- a live writer of an enclosing or an enclosed folder is refused in one line;
- the siblings a killed run journalled in the lock file (and only those, by their
  exact names, :mod:`runtime.base.sibling_journal`) are removed, its old folder
  renamed back when the target is missing;
- a private sibling ``.<name>.new-<pid>-<random>`` is created and yielded.

When the block succeeds, the manifest is written (or, when the block wrote its
own under ``manifest_name``, checked against the files), ownership is checked
again (files added meanwhile are not lost), the old folder is renamed aside,
the new one renamed in and the old one deleted; if the second rename fails the
old folder is renamed back. If the block fails or is interrupted, the sibling is
deleted and the target is left byte-identical. POSIX has no portable atomic
exchange of two folders: between the two renames the target is briefly absent.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import stat
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import runtime
from runtime.base.errors import FormationError
from runtime.base.paths import GENERATED_DIR
from runtime.base.sibling_journal import Journal, nested_writer, sibling_name

__all__ = [
    "MANIFEST_NAME",
    "MANIFEST_NAMES",
    "TOOL_NAME",
    "FormationError",
    "manifest_document",
    "owned_dir",
    "tool_version",
    "tree_hashes",
    "unowned_files",
]

MANIFEST_NAME = ".formation-manifest.json"
#: names a manifest may have; ``manifest.json`` is that of generated folders
#: (derive/codegen/manifest.py), with the same ``tool``, ``command`` and ``files`` keys
MANIFEST_NAMES = (MANIFEST_NAME, "manifest.json")
TOOL_NAME = "formation-smc"
SHOWN = 4  # foreign or edited files named in a refusal


def tool_version() -> str:
    """The version of formation-smc (``runtime.__version__``, the distribution's version)."""
    return runtime.__version__


def file_sha256(path: Path) -> str:
    """The SHA-256 (hex) of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def tree_hashes(root: Path, skip: str = MANIFEST_NAME) -> dict[str, str]:
    """``{posix relative path: sha256}`` of every file under ``root`` but ``root/skip``."""
    root = Path(root)
    return {
        path.relative_to(root).as_posix(): file_sha256(path)
        for path in sorted(root.rglob("*"))
        if path.is_file() and path.relative_to(root).as_posix() != skip
    }


def manifest_document(command: str, files: dict[str, str]) -> dict:
    """The manifest's keys: the tool, the command that wrote the folder, the file hashes."""
    return {
        "tool": {"name": TOOL_NAME, "version": tool_version()},
        "command": command,
        "files": dict(sorted(files.items())),
    }


def _read_manifest(folder: Path) -> tuple[str, dict[str, str]] | None:
    """(name, files) of the tool's manifest in ``folder``, if it holds one."""
    for name in MANIFEST_NAMES:
        path = folder / name
        if not path.is_file() or path.is_symlink():
            continue
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue
        if not isinstance(doc, dict) or not isinstance(doc.get("files"), dict):
            continue
        tool = doc.get("tool")
        ours = isinstance(tool, dict) and tool.get("name") == TOOL_NAME
        # a generated folder's manifest.json written before it named the tool
        generated = name == "manifest.json" and "_generated" in doc
        if ours or generated:
            return name, {str(k): str(v) for k, v in doc["files"].items()}
    return None


def _inherited(folder: Path) -> dict[str, str]:
    """The entries under ``folder`` of the nearest enclosing folder's manifest."""
    for parent in folder.parents:
        found = _read_manifest(parent)
        if found is not None:
            prefix = folder.relative_to(parent).as_posix() + "/"
            return {k[len(prefix) :]: v for k, v in found[1].items() if k.startswith(prefix)}
    return {}


def _compare(
    folder: Path,
    files: dict[str, str],
    skip: str | None,
    prefix: str,
    foreign: list[str],
    edited: list[str],
) -> None:
    for entry in sorted(os.scandir(folder), key=lambda e: e.name):
        name, rel = entry.name, prefix + entry.name
        if name == skip:
            continue
        if entry.is_dir(follow_symlinks=False):
            own = _read_manifest(Path(entry.path))
            if own is not None:
                _compare(Path(entry.path), own[1], own[0], rel + "/", foreign, edited)
                continue
            inner = {k[len(name) + 1 :]: v for k, v in files.items() if k.startswith(name + "/")}
            before = len(foreign)
            _compare(Path(entry.path), inner, None, rel + "/", foreign, edited)
            if len(foreign) == before and not inner:
                foreign.append(rel + "/")  # an empty folder the tool did not make
        elif not entry.is_file(follow_symlinks=False) or name not in files:
            foreign.append(rel)
        elif file_sha256(Path(entry.path)) != files[name]:
            edited.append(rel)


def unowned_files(folder: Path) -> tuple[list[str], list[str]]:
    """(foreign, edited) entries of ``folder``: not in a manifest of the tool, or changed."""
    folder = Path(folder)
    foreign: list[str] = []
    edited: list[str] = []
    if folder.is_dir():
        own = _read_manifest(folder)
        if own is not None:
            _compare(folder, own[1], own[0], "", foreign, edited)
        else:
            _compare(folder, _inherited(folder), None, "", foreign, edited)
    return foreign, edited


def _check_owned(path: Path, shown: str) -> None:
    foreign, edited = unowned_files(path)
    if not foreign and not edited:
        return
    items = [f"edited: {e}" for e in edited] + foreign
    named = ", ".join(items[:SHOWN]) + (", ..." if len(items) > SHOWN else "")
    raise FormationError(
        f"{shown} holds files formation did not write or that were changed since "
        f"({named}; {len(items)} in all); it would be replaced as a whole: "
        "choose another folder, or pass --force to replace it"
    )


def _resolve(target: Path, shown: str, generated_ok: bool) -> Path:
    path = Path(os.path.realpath(target))
    cwd = Path.cwd().resolve()
    if path == cwd or path in cwd.parents or path.parent == path:
        raise FormationError(
            f"--out {shown} is the current folder or contains it; it would be replaced "
            "as a whole: choose a folder inside it or elsewhere"
        )
    generated = GENERATED_DIR.resolve()
    if not generated_ok and (path == generated or generated in path.parents):
        raise FormationError(
            f"{shown} is inside generated/, which only `formation generate` writes: "
            "choose another folder"
        )
    return path


def _make_parent(parent: Path, shown: str) -> None:
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        blocker = next(
            (p for p in [parent, *parent.parents] if p.exists() and not p.is_dir()), parent
        )
        raise FormationError(f"cannot create {shown}: {blocker} is a file") from None
    except OSError as exc:
        raise FormationError(f"cannot create {shown}: {exc.strerror}") from None


#: Bytes the private siblings add to the folder's name (``.<name>.new-<pid>-<hex>``).
_SIBLING_EXTRA = 40


def _check_name_length(path: Path, shown: str) -> None:
    """The folder's name must leave room for its private siblings (lock, staging)."""
    try:
        limit = os.pathconf(path.parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    size = len(os.fsencode(path.name))
    if size + _SIBLING_EXTRA > limit:
        raise FormationError(
            f"--out {shown[:60]}...: the folder name is {size} bytes; at most "
            f"{limit - _SIBLING_EXTRA} here (the tool writes beside it)"
        )


def _lock(path: Path, shown: str) -> tuple[int, Path]:
    """Take the sibling lock of ``path`` without waiting; (fd, lock path)."""
    lock = path.with_name(f".{path.name}.lock")
    for _ in range(10):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o644)
        except OSError as exc:
            if os.path.islink(lock):
                raise FormationError(
                    f"{lock} is a symbolic link, not the tool's lock file"
                ) from None
            raise FormationError(f"cannot write {shown}: {exc.strerror} ({lock.parent})") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
            os.close(fd)  # the journal is written into it: a FIFO, a device or a hard link
            raise FormationError(f"{lock} is not a regular file of its own, not the tool's lock")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FormationError(
                f"another formation command is writing {shown} (lock {lock}); "
                "wait for it to end or choose another folder"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd, lock
        os.close(fd)  # the holder removed the file between our open and our lock
    raise FormationError(f"cannot lock {shown}: {lock} keeps changing")


def _write_or_check_manifest(staging: Path, command: str, manifest_name: str) -> None:
    files = tree_hashes(staging, skip=manifest_name)
    path = staging / manifest_name
    if path.exists():
        found = _read_manifest(staging)
        if found is None or found[0] != manifest_name or found[1] != files:
            raise RuntimeError(f"{manifest_name} written into {staging} does not list its files")
        return
    text = json.dumps(manifest_document(command, files), indent=2, sort_keys=True) + "\n"
    with open(path, "w", encoding="utf-8", newline="\n") as handle:
        handle.write(text)


def _swap_in(new: Path, target: Path, journal: Journal) -> None:
    if not target.exists():
        os.replace(new, target)
        return
    old = journal.record(sibling_name(target, "old"))
    os.replace(target, old)
    try:
        os.replace(new, target)
    except BaseException:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


@contextmanager
def owned_dir(
    target: Path,
    *,
    command: str,
    force: bool = False,
    manifest_name: str = MANIFEST_NAME,
    generated_ok: bool = False,
) -> Iterator[Path]:
    """Yield a private folder that replaces ``target`` (which the tool must own) on success.

    Parameters
    ----------
    target : the output folder (``--out``); its parent is created.
    command : recorded in the manifest (``formation simulate line-circle ...``).
    force : replace ``target`` even when it holds files the tool did not write.
    manifest_name : the manifest's name; when the block writes one itself (generate's
        ``manifest.json``), it is checked to list every file instead of written.
    generated_ok : allow a folder inside ``generated/`` (``formation generate``).

    Raises
    ------
    FormationError : one line, before the block runs, when ``target`` is not usable.
    """
    shown = str(target)
    path = _resolve(Path(target), shown, generated_ok)
    _make_parent(path.parent, shown)
    _check_name_length(path, shown)
    if path.exists() and not path.is_dir():
        raise FormationError(f"{shown} exists and is not a folder")
    fd, lock = _lock(path, shown)
    journal = Journal(fd, path, lock)
    try:
        other = nested_writer(path)
        if other is not None:
            raise FormationError(
                f"another formation command is writing {other}, which "
                f"{'contains' if other in path.parents else 'is inside'} {shown}; "
                "wait for it to end or choose a folder outside it"
            )
        journal.recover()
        if not force:
            _check_owned(path, shown)
        staging = journal.record(sibling_name(path, "new"))
        try:
            staging.mkdir()
        except OSError as exc:
            raise FormationError(f"cannot write {shown}: {exc.strerror}") from None
        try:
            yield staging
            _write_or_check_manifest(staging, command, manifest_name)
            if not force:
                _check_owned(path, shown)
            _swap_in(staging, path, journal)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    finally:
        journal.close()
        with suppress(OSError):
            os.unlink(lock)
        os.close(fd)
