"""The sources behind the cache keys, read off the code (runtime/base/key_sources.py).

Checked against an independent reader: the import graph that tests/tool/test_architecture.py
builds with :mod:`ast` (imports anywhere in a module, relative ones, ``TYPE_CHECKING``).
The closure of a key's roots over that graph, with the packages each module runs, is the
set of modules :func:`key_sources` finds; on a small tree of its own, each kind of import
and template reference counts, and an edit changes the digest only where it should.
"""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

import pytest

from runtime.base.key_sources import INSTALLED, Tree, key_sources, sources_digest
from runtime.campaign.plan import CODE_ROOTS
from runtime.model.reference import GENERATOR_ROOTS
from runtime.sim.csim import KEY_ROOTS

ROOT = Path(__file__).resolve().parents[2]


def _architecture():
    """tests/tool/test_architecture.py, loaded by path (its AST import graph)."""
    name = "test_architecture_graph"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, ROOT / "tests" / "tool" / "test_architecture.py"
        )
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


def _module_names(files: tuple[Path, ...]) -> set[str]:
    out = set()
    for path in files:
        label = INSTALLED.label(path)
        if label.endswith(".py"):
            parts = label[: -len(".py")].split("/")
            if parts[-1] == "__init__":
                parts.pop()
            out.add(".".join(parts))
    return out


def _ast_closure(roots: tuple[str, ...]) -> set[str]:
    """The roots, every module they reach over the AST graph, and the packages above each."""
    graph = _architecture().GRAPH
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo += list(graph.get(m, {}))
        parts = m.split(".")
        todo += [".".join(parts[:k]) for k in range(1, len(parts))]
    return seen


def _templates(files: tuple[Path, ...]) -> set[str]:
    return {INSTALLED.label(p) for p in files if p.suffix == ".jinja"}


@pytest.mark.parametrize("roots", [KEY_ROOTS, GENERATOR_ROOTS, CODE_ROOTS], ids=str)
def test_the_modules_behind_a_key_are_the_import_closure_of_its_roots(roots):
    assert _module_names(key_sources(roots)) == _ast_closure(roots)


def test_the_c_library_key_covers_its_controller_and_driver():
    files = key_sources(KEY_ROOTS)
    names = _module_names(files)
    assert {"runtime.control.fuzzy", "runtime.control.sliding_mode", "runtime.fsmc.codes"} <= names
    assert not {m for m in names if m.startswith(("runtime.cli", "runtime.report", "derive"))}
    assert {
        "templates/fsmc/controller.c.jinja",
        "templates/fsmc/controller.h.jinja",
        "templates/csim/driver.c.jinja",  # the loop and the l-l followers' unit
    } <= _templates(files)
    assert not any(t.startswith(("templates/derive/", "templates/fmu/")) for t in _templates(files))


def test_the_model_cache_key_covers_the_derivation_and_its_templates_only():
    files = key_sources(GENERATOR_ROOTS)
    names = _module_names(files)
    assert {"derive.functions", "derive.codegen.artifacts", "runtime.ccode.casadi_c"} <= names
    assert {m.split(".")[1] for m in names if m.startswith("runtime.")} <= {"base", "ccode"}
    assert _templates(files) == {
        f"templates/derive/{t}.jinja"
        for t in (
            "API.md", "CMakeLists.txt", "Makefile", "REPORT.md",
            "formation_MODEL.c", "formation_MODEL.h", "selftest.c",
        )
    }  # fmt: skip


def test_the_campaign_key_reaches_every_backend_loaded_by_name():
    names = _module_names(key_sources(CODE_ROOTS))
    assert {"runtime.sim.backends.c", "runtime.sim.csim", "runtime.pil.backend"} <= names
    assert "templates/csim/driver.c.jinja" in _templates(key_sources(CODE_ROOTS))


def _tree(root: Path, files: dict[str, str]) -> Tree:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    return Tree((("runtime", root / "runtime"),), root / "templates")


FILES = {
    "runtime/__init__.py": "",
    "runtime/pkg/__init__.py": "",
    "runtime/pkg/a.py": """
        from __future__ import annotations
        from typing import TYPE_CHECKING
        if TYPE_CHECKING:
            from runtime.pkg.typed import T
        def lazy():
            from . import b
            from runtime.pkg.c import (
                one,  # a comment
                two,
            )
    """,
    "runtime/pkg/b.py": 'TEMPLATE = "t/x.c.jinja"\n',
    "runtime/pkg/c.py": "import runtime.other.d as d\n",
    "runtime/pkg/typed.py": "",
    "runtime/other/__init__.py": "",
    "runtime/other/d.py": "",
    "runtime/other/unused.py": "import runtime.pkg.a\n",
    "templates/t/x.c.jinja": '{% include "t/y.c.jinja" %}\n',
    "templates/t/y.c.jinja": "int y;\n",
    "templates/t/z.c.jinja": "int z;\n",
}


def test_every_form_of_import_and_of_template_counts(tmp_path):
    tree = _tree(tmp_path, FILES)
    labels = [tree.label(p) for p in key_sources(("runtime.pkg.a",), tree)]
    assert labels == [
        "runtime/__init__.py",
        "runtime/other/__init__.py",
        "runtime/other/d.py",
        "runtime/pkg/__init__.py",
        "runtime/pkg/a.py",
        "runtime/pkg/b.py",
        "runtime/pkg/c.py",
        "runtime/pkg/typed.py",
        "templates/t/x.c.jinja",
        "templates/t/y.c.jinja",
    ]
    with pytest.raises(ValueError, match="runtime.pkg.nothing"):
        key_sources(("runtime.pkg.nothing",), tree)


@pytest.mark.parametrize(
    ("edit", "counts"),
    [
        ("runtime/pkg/b.py", True),
        ("runtime/other/d.py", True),
        ("templates/t/y.c.jinja", True),
        ("runtime/other/unused.py", False),
        ("templates/t/z.c.jinja", False),
    ],
)
def test_an_edit_of_a_source_changes_the_digest_and_no_other_does(tmp_path, edit, counts):
    tree = _tree(tmp_path, FILES)
    before = sources_digest(("runtime.pkg.a",), tree)
    path = tmp_path / edit
    path.write_text(path.read_text() + ("// edited\n" if edit.endswith(".jinja") else "X = 1\n"))
    assert (sources_digest(("runtime.pkg.a",), tree) != before) is counts


def test_every_shipped_template_is_named_by_the_code_or_included_by_a_template():
    """No template is rendered by a name built at run time: each is reached as a literal
    of some module or an include of another template, so each is in some key."""
    everything = tuple(_architecture().project_modules(ROOT))
    reached = _templates(key_sources(everything))
    shipped = {INSTALLED.label(p) for p in INSTALLED.templates.rglob("*.jinja")}
    assert reached == shipped
