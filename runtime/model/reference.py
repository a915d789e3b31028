"""Which model a command means: a shipped name, a model file, or a generated folder.

Every command that takes a model (``formation simulate --model``, ``formation export-c
--model``, a scenario's ``model`` key) accepts the same three forms, resolved by
:func:`resolve_model` into a :class:`ModelRef` (the model's own name and the folder of
its generated files):

- a **shipped name** (``paper``, ``kinematic``): the checked-in ``generated/<name>/``
  (from an installed package, or the user's ``$FORMATION_DATA/generated/<name>/``);
- a **model file** (``my/castor.toml``; in a scenario, relative to the scenario's
  file): its generated files live in the user cache
  (:func:`runtime.base.paths.user_cache_dir`, ``models/<key>/``), keyed by the
  SHA-256 of the file's bytes and of the generator (:func:`generator_fingerprint`:
  the sources of derive/, the generation's templates, CasADi, SymPy, Jinja2 and
  Python versions). A file whose bytes are those a shipped folder was generated from
  (its manifest's ``source_sha256``) is that shipped model;
- a **generated folder** (``formation generate --out DIR``, then ``--model DIR``):
  used in place, once its ``manifest.json`` vouches for every file in it.

A bare word is a shipped name; a word that is no shipped name but an existing file or
folder is that path (``./out`` always is).

The cache. An entry is a generated folder (with its ``manifest.json``) plus
``entry.json`` (the key, the model file's SHA-256, the model's name). It is verified
on every load: the entry's record, the manifest's ``source_sha256`` and the SHA-256 of
every file the manifest lists. A missing entry is generated on first use by the
``build`` callable of :func:`resolve_model` (the command line passes the derivation:
the runtime never imports SymPy), with one line on stderr; a corrupt or half-built
entry is rebuilt with one line. The build holds an exclusive lock on the entry
(``fcntl.flock`` on ``models/.<key>.lock``; a second process waits for it, at most
:data:`LOCK_SECONDS`, and then finds the entry sound), writes into a private staging
folder and renames it into place, so no process ever sees a half-written entry.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import shlex
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from runtime.base.config import read_toml
from runtime.base.errors import FormationError
from runtime.base.key_sources import sources_digest
from runtime.base.owned_dir import file_sha256
from runtime.base.paths import (
    GENERATED_DIR,
    MODELS_DIR,
    display_path,
    model_dir,
    user_cache_dir,
)
from runtime.base.special_files import read_regular_bytes, regular_file_problem

__all__ = [
    "ENTRY",
    "GENERATOR_ROOTS",
    "KINDS",
    "Builder",
    "ModelRef",
    "cache_entry",
    "entry_problem",
    "generator_fingerprint",
    "resolve_model",
    "shipped_models",
]

#: What writes a model file's generated folder: ``build(model_file, out_dir)``.
Builder = Callable[[Path, Path], None]
#: How a model was named: a shipped name, a model file, a generated folder.
KINDS = ("shipped", "file", "folder")
MANIFEST = "manifest.json"
ENTRY = "entry.json"
#: The derivation's entry points: with every module they import and every template they
#: render (:func:`runtime.base.key_sources.key_sources`: ``derive/``, ``runtime/base``,
#: ``runtime/ccode``, ``templates/derive/``), hashed into a cached model's key, so a change
#: of the derivation or of the generated files' templates regenerates the entry. Read as
#: text: the runtime never imports the derivation.
GENERATOR_ROOTS = ("derive.generate", "derive.model_file")
_TOOLS = ("casadi", "sympy", "jinja2")
_NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_-]*\Z")


@dataclass(frozen=True)
class ModelRef:
    """A resolved model: its own name (the model file's ``name``, used in C identifiers),
    the folder of its generated files, how it was given (:data:`KINDS`) and, for a
    model file, that file."""

    name: str
    folder: Path
    kind: str
    source: Path | None = None

    @property
    def label(self) -> str:
        """The model as the user named it: the shipped name, or the file or folder."""
        if self.kind == "shipped":
            return self.name
        return display_path(self.source if self.source is not None else self.folder)

    @property
    def casadi_dir(self) -> Path:
        """``<folder>/casadi``: the CasADi Functions the runtime loads."""
        return self.folder / "casadi"


def shipped_models() -> list[str]:
    """The names of the shipped generated models (folders of ``generated/``), sorted."""
    if not GENERATED_DIR.is_dir():
        return []
    return sorted(
        p.name for p in GENERATED_DIR.iterdir() if (p / MANIFEST).is_file() and p.is_dir()
    )


def generator_fingerprint() -> str:
    """SHA-256 of what shapes a model's generated files besides the model file: the
    sources behind :data:`GENERATOR_ROOTS` and the versions of CasADi, SymPy, Jinja2 and
    Python (read from the installed metadata: nothing is imported)."""
    from importlib import metadata  # here: it costs a run that loads a built model its import

    h = hashlib.sha256()
    h.update(sources_digest(GENERATOR_ROOTS).encode() + b"\0")
    for tool in _TOOLS:
        try:
            h.update(f"{tool} {metadata.version(tool)}\0".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{tool} -\0".encode())
    h.update(f"python {sys.version_info[0]}.{sys.version_info[1]}".encode())
    return h.hexdigest()


def cache_entry(source_bytes: bytes) -> Path:
    """The cache folder of the model file with these bytes."""
    h = hashlib.sha256(source_bytes + b"\0" + generator_fingerprint().encode())
    return user_cache_dir() / "models" / h.hexdigest()[:24]


def _read_json(path: Path) -> dict | None:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def manifest_problem(folder: Path, source_sha256: str | None = None) -> str | None:
    """What is wrong with the generated folder ``folder`` (None: its ``manifest.json``
    lists every file with its SHA-256, they all match, it names the model and, when
    ``source_sha256`` is given, it was generated from that model file)."""
    doc = _read_json(folder / MANIFEST)
    if doc is None:
        return f"has no readable {MANIFEST}"
    files, model = doc.get("files"), doc.get("model")
    if not isinstance(files, dict) or not isinstance(model, dict) or not files:
        return f"has a {MANIFEST} without its files and model"
    if not isinstance(model.get("name"), str) or not _NAME_RE.match(model["name"]):
        return f"has a {MANIFEST} without a model name"
    if source_sha256 is not None and model.get("source_sha256") != source_sha256:
        return "was generated from another model file"
    for rel, digest in sorted(files.items()):
        path = folder / rel
        try:
            if not path.is_file() or file_sha256(path) != digest:
                return f"holds {rel}, which differs from its {MANIFEST}"
        except OSError:
            return f"holds {rel}, which cannot be read"
    if not (folder / "casadi").is_dir():
        return "has no casadi/ folder"
    return None


def entry_problem(folder: Path, source_sha256: str) -> str | None:
    """What is wrong with the cache entry ``folder`` of the model file whose bytes have
    this SHA-256 (None: sound)."""
    if not os.path.lexists(folder):
        return "absent"
    if not folder.is_dir() or folder.is_symlink():
        return "not a folder"
    record = _read_json(folder / ENTRY)
    if record is None:
        return f"half-built (no readable {ENTRY})"
    if record.get("key") != folder.name or record.get("source_sha256") != source_sha256:
        return f"corrupt ({ENTRY} is another model's)"
    problem = manifest_problem(folder, source_sha256)
    return None if problem is None else f"corrupt (it {problem})"


def _manifest_name(folder: Path) -> str:
    doc = _read_json(folder / MANIFEST) or {}
    return str(doc.get("model", {}).get("name"))


def _say(message: str) -> None:
    print(f"formation: {message}", file=sys.stderr)


#: Seconds to wait for another process generating the same model (a large model's
#: derivation takes minutes); then the command stops with an error naming the lock.
LOCK_SECONDS = 900.0


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive lock on ``path`` (created), waiting up to :data:`LOCK_SECONDS` for
    another holder."""
    with open(path, "a", encoding="utf-8") as handle:
        deadline = time.monotonic() + LOCK_SECONDS
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise FormationError(
                        f"another formation process has held {path} for {LOCK_SECONDS:g} s "
                        "(it is generating this model); try again when it has finished"
                    ) from None
                time.sleep(0.1)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _advice_out(source: Path) -> str:
    return (
        "or generate it into a folder of your own with "
        f"`{shlex.join(['formation', 'generate', '--model', display_path(source)])} --out DIR` "
        "and give --model DIR"
    )


def _build_entry(folder: Path, source: Path, raw: bytes, build: Builder) -> None:
    """Generate the cache entry ``folder`` of the model file ``source`` (bytes ``raw``)
    under the entry's lock: in a staging folder, renamed into place when complete."""
    digest = hashlib.sha256(raw).hexdigest()
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        lock = folder.parent / f".{folder.name}.lock"
        with _locked(lock):
            problem = entry_problem(folder, digest)
            if problem is None:  # another process built it meanwhile
                return
            if problem == "absent":
                _say(
                    f"generating model file {display_path(source)} into the cache {folder} "
                    "(first use; reused until the file changes)"
                )
            else:
                _say(f"the cache entry {folder} of {display_path(source)} is {problem}; "
                     "rebuilding it")  # fmt: skip
            staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.build-"))
            try:
                out = staging / "model"
                build(source, out)
                if manifest_problem(out, digest) is not None:
                    raise FormationError(
                        f"model file {display_path(source)} changed while it was generated; "
                        "run the command again"
                    )
                record = {"key": folder.name, "source_sha256": digest, "name": _manifest_name(out)}
                (out / ENTRY).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
                if os.path.lexists(folder):  # a broken entry: out of the way first
                    os.replace(folder, staging / "stale")
                os.replace(out, folder)  # atomic: a half-built entry is never seen
            finally:
                shutil.rmtree(staging, ignore_errors=True)
    except OSError as exc:
        raise FormationError(
            f"cannot write the model cache {folder.parent} ({exc.strerror or exc}): set "
            f"FORMATION_CACHE to a writable folder, {_advice_out(source)}"
        ) from None


def _from_file(path: Path, build: Builder | None) -> ModelRef:
    """A model file: the shipped folder generated from these very bytes, else its cache
    entry (generated now with ``build`` when absent or broken)."""
    try:
        raw = read_regular_bytes(path)
    except OSError as exc:
        raise FormationError(f"model file {display_path(path)}: {exc}") from None
    digest = hashlib.sha256(raw).hexdigest()
    _, data = read_toml(path)
    name = data.get("name")
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise FormationError(
            f"{display_path(path)}: key 'name': expected the model's name (a letter, then "
            "letters, digits, '-' or '_')"
        )
    shipped = model_dir(name)
    if shipped.is_dir() and manifest_problem(shipped, digest) is None:
        return ModelRef(name, shipped, "shipped")
    folder = cache_entry(raw)
    problem = entry_problem(folder, digest)
    if problem is not None:
        if build is None:
            raise FormationError(
                f"model file {display_path(path)} has no generated functions in the cache "
                f"yet: `formation simulate` and `formation export-c` generate them on first "
                f"use, {_advice_out(path)}"
            )
        _build_entry(folder, path, raw, build)
        problem = entry_problem(folder, digest)
        if problem is not None:
            raise FormationError(f"internal: the cache entry {folder} is {problem} once built")
    return ModelRef(name, folder, "file", path)


def _from_folder(path: Path) -> ModelRef:
    problem = manifest_problem(path)
    if problem is not None:
        raise FormationError(
            f"{display_path(path)} is no generated model folder: it {problem} (generate one "
            "with `formation generate --model FILE --out DIR`, or give the model file)"
        )
    return ModelRef(_manifest_name(path), path, "folder")


def _unknown(text: str) -> FormationError:
    shipped = ", ".join(shipped_models()) or "none"
    if (MODELS_DIR / f"{text}.toml").is_file():
        return FormationError(
            f"model {text!r} (derive/models/{text}.toml) has no generated functions: run "
            f"`{shlex.join(['formation', 'generate', '--model', text])}`"
        )
    return FormationError(
        f"unknown model {text!r} (shipped models: {shipped}); a model file of your own is "
        "given by its path (e.g. --model ./my-model.toml; in a scenario's `model` key, "
        "relative to the scenario file), a folder of `formation generate --out DIR` as DIR"
    )


def resolve_model(
    model: str | Path | ModelRef,
    base_dir: Path | None = None,
    *,
    build: Builder | None = None,
) -> ModelRef:
    """The model ``model`` names (module docstring): a shipped name, a model file or a
    generated folder, a relative path taken from ``base_dir`` (default: the current
    folder). A model file's cache entry is generated with ``build`` when absent or
    broken; without ``build`` that is a :class:`FormationError` saying how to generate it.
    """
    if isinstance(model, ModelRef):
        return model
    text = str(model)
    bare = isinstance(model, str) and not any(c in text for c in "/\\") and "." not in text
    if bare and model_dir(text).is_dir():
        return ModelRef(text, model_dir(text), "shipped")
    path = Path(text).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if bare and not os.path.lexists(path):
        raise _unknown(text)
    if path.is_dir():
        return _from_folder(path)
    if path.is_file():
        return _from_file(path, build)
    if os.path.lexists(path):
        problem = regular_file_problem(path) or "not readable"
        raise FormationError(f"model file {display_path(path)}: {problem}")
    raise FormationError(f"model file {display_path(path)} not found")
