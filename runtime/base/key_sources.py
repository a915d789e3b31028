"""The sources behind a cache key, read off the code instead of listed by hand.

A cache key must change whenever a file that shapes what is cached changes: the C
backend's library (:mod:`runtime.sim.csim`), a model file's generated folder
(:mod:`runtime.model.reference`), a campaign's rows (:mod:`runtime.campaign.plan`). Each
names only the modules that build what it caches (its *roots*); :func:`key_sources`
adds every project module they import, directly or through others, and every template
those modules render:

- imports are read from the source (nothing is executed): at the top of a module,
  inside functions, under ``if TYPE_CHECKING:``, relative ones; importing a module runs
  its packages' ``__init__``, so those count too;
- a template is a string literal of one of those modules that names a file of
  ``templates/`` (``"csim/driver.c.jinja"``), with the templates it includes or
  imports (an ``{% include %}`` of another template), recursively.

A module loaded by name at run time (``importlib.import_module``) is not followed: a
key that depends on one names it among its roots. The closure is computed once per
process and tree; the files' bytes are read every time a key is computed.
"""

from __future__ import annotations

import functools
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

from runtime.base.paths import DERIVE_DIR, RUNTIME_DIR, TEMPLATES_DIR

__all__ = ["INSTALLED", "Tree", "key_sources", "sources_digest"]

#: An import statement's first line, wherever it is indented.
_STATEMENT_RE = re.compile(r"^[ \t]*((?:from|import)[ \t][^\n]*)", re.M)
#: A string literal naming a template (relative to ``templates/``).
_TEMPLATE_RE = re.compile(r"""["']([\w./-]+\.jinja)["']""")
#: A template's ``include``/``import``/``from``/``extends`` of another, by literal name.
_INCLUDE_RE = re.compile(r"""\{%-?\s*(?:include|import|from|extends)\s+["']([^"']+)["']""")


@dataclass(frozen=True)
class Tree:
    """Where the sources are read: each top-level package's folder, and the templates'."""

    packages: tuple[tuple[str, Path], ...]
    templates: Path

    def label(self, path: Path) -> str:
        """``path`` as the repository names it (``runtime/sim/csim.py``,
        ``templates/csim/driver.c.jinja``): what the digest hashes beside its bytes."""
        for name, base in (("templates", self.templates), *self.packages):
            if path.is_relative_to(base):
                return f"{name}/{path.relative_to(base).as_posix()}"
        raise ValueError(f"{path}: not in the tree")


#: The installed packages and templates (a checkout's, or the wheel's).
INSTALLED = Tree((("runtime", RUNTIME_DIR), ("derive", DERIVE_DIR)), TEMPLATES_DIR)


def _modules(tree: Tree) -> dict[str, Path]:
    """Every module of the tree's packages: dotted name -> file."""
    found: dict[str, Path] = {}
    for top, base in tree.packages:
        for path in base.rglob("*.py"):
            parts = [top, *path.relative_to(base).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _absolute(module: str | None, level: int, package: str) -> str:
    """``from ..x import y`` inside ``package`` -> the absolute name of ``x``."""
    if not level:
        return module or ""
    parts = package.split(".")
    base = parts[: len(parts) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _names(text: str) -> list[str]:
    """``a, b as c  # note`` or ``(a,\n b,)`` -> ``["a", "b"]``."""
    if "#" in text:
        text = re.sub(r"#[^\n]*", "", text)
    return [n.split()[0] for n in text.strip("() \t\n").split(",") if n.strip()]


def _statements(text: str) -> list[str]:
    """The ``from ... import ...`` and ``import ...`` statements of a module's text, one
    string each (with its parenthesised list of names), wherever they are (indented
    inside functions or ``if TYPE_CHECKING:`` too)."""
    found = []
    for m in _STATEMENT_RE.finditer(text):
        s = m.group(1)
        if s.rstrip().endswith("("):
            s += text[m.end() : text.find(")", m.end()) + 1]
        found.append(s)
    return found


def _read(name: str, path: Path) -> tuple[set[str], set[str]]:
    """The dotted names the module ``name`` (its file ``path``) imports, anywhere in it,
    and its string literals that end in ``.jinja``.

    The statements are read off the text (a ruff-formatted module: one statement per
    line, a long list of names in parentheses), which takes milliseconds for the whole
    runtime where parsing it would take a good part of a C-backend run. A docstring line
    that reads like an import adds a module to the key, never loses one."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    text = path.read_text(encoding="utf-8")
    names: set[str] = set()
    for s in _statements(text):
        if s.startswith("import "):
            names.update(_names(s[len("import ") :]))
            continue
        module, sep, imported = s[len("from ") :].partition(" import ")
        if not sep:
            continue
        module = module.strip()
        level = len(module) - len(module.lstrip("."))
        base = _absolute(module.lstrip(".") or None, level, package)
        names.add(base)
        names.update(f"{base}.{n}" for n in _names(imported))
    templates = set(_TEMPLATE_RE.findall(text)) if ".jinja" in text else set()
    return names, templates


def _modules_of(index: dict[str, Path], dotted: str) -> list[str]:
    """The project modules importing ``dotted`` runs: the longest prefix of it that is a
    module of ``index``, and each package above that one."""
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in index:
            return [".".join(parts[:k]) for k in range(1, n + 1)]
    return []


def _templates(tree: Tree, names: set[str]) -> set[Path]:
    """The templates ``names`` (relative to the templates' folder) that exist, and those
    they include or import, recursively."""
    found: set[Path] = set()
    todo = [n for n in names if (tree.templates / n).is_file()]
    while todo:
        path = tree.templates / todo.pop()
        if path in found:
            continue
        found.add(path)
        text = path.read_text(encoding="utf-8")
        todo += [n for n in _INCLUDE_RE.findall(text) if (tree.templates / n).is_file()]
    return found


def key_sources(roots: tuple[str, ...], tree: Tree = INSTALLED) -> tuple[Path, ...]:
    """The files of the modules ``roots``, of every project module they import, directly
    or through others, and of every template those render: sorted by :meth:`Tree.label`."""
    return _closure(tuple(roots), tree)


@functools.cache
def _closure(roots: tuple[str, ...], tree: Tree) -> tuple[Path, ...]:
    index = _modules(tree)
    missing = [r for r in roots if r not in index]
    if missing:
        raise ValueError(f"not modules of the project: {', '.join(missing)}")
    seen: dict[str, Path] = {}
    literals: set[str] = set()
    todo = [m for root in roots for m in _modules_of(index, root)]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen[name] = index[name]
        names, found = _read(name, index[name])
        literals |= found
        for dotted in names:
            todo += [m for m in _modules_of(index, dotted) if m not in seen]
    files = set(seen.values()) | _templates(tree, literals)
    return tuple(sorted(files, key=tree.label))


def sources_digest(roots: tuple[str, ...], tree: Tree = INSTALLED) -> str:
    """SHA-256 of :func:`key_sources`: each file's name in the repository and its bytes."""
    h = hashlib.sha256()
    for path in key_sources(roots, tree):
        h.update(tree.label(path).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()
