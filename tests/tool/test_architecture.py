"""The import layers of derive/ and runtime/ (docs/ARCHITECTURE.md), checked on the source.

An AST import graph over every module of ``derive`` and ``runtime``: top-level imports,
imports inside functions, ``if TYPE_CHECKING:`` blocks, ``importlib.import_module("...")``
and ``__import__("...")`` with a literal name, and the literal ``[..., "-m", "pkg.mod"]`` and
``[..., "-c", "code"]`` arguments of a subprocess. On it: no cycle between modules, each
module imports only its own layer and the layers its layer may import (tests/layers.py),
and SymPy only in derive and the CLI. The same checker, run on copies of the tree with an
injected cycle, layer violation or SymPy import, reports each of them.

That the product never reaches SymPy at run time (``formation simulate`` with both backends,
``formation export-c``) is tested in a fresh interpreter by tests/runtime/test_runtime_light.py.
"""

from __future__ import annotations

import ast
import importlib.util
import shutil
import sys
import textwrap
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load_layers():
    """tests/layers.py (the layer contract), loaded once by path."""
    if "layers" not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            "layers", Path(__file__).parents[1] / "layers.py"
        )
        mod = importlib.util.module_from_spec(spec)
        sys.modules["layers"] = mod
        spec.loader.exec_module(mod)
    return sys.modules["layers"]


layers = _load_layers()


@dataclass(frozen=True)
class Edge:
    """``source`` imports ``target`` (a dotted name) at ``path:line``, in the way ``how``."""

    source: str
    target: str
    path: str
    line: int
    how: str

    def where(self) -> str:
        return f"{self.path}:{self.line}"


# --- the graph -----------------------------------------------------------------------------


def project_modules(root: Path, packages=layers.PROJECT) -> dict[str, Path]:
    """Dotted module name -> file, for every ``*.py`` of the packages under ``root``."""
    modules = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join(parts)] = path
    return modules


def _is_call_to(node: ast.Call, *names: str) -> bool:
    f = node.func
    return (isinstance(f, ast.Name) and f.id in names) or (
        isinstance(f, ast.Attribute) and f.attr in names
    )


def _literal(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _absolute(name: str, level: int, package: str) -> str:
    """``from .x import y`` inside ``package`` -> the absolute module name."""
    if not level:
        return name
    parts = package.split(".")
    base = parts[: len(parts) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def imported_names(tree: ast.AST, package: str) -> list[tuple[str, int, str]]:
    """(dotted name, line, how) of every import anywhere in ``tree`` (a module's AST).

    ``from a.b import c`` gives ``a.b.c`` (the caller keeps it only if it is a module, else
    ``a.b``); relative names are made absolute within ``package``.
    """
    found: list[tuple[str, int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno, "import") for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node.module or "", node.level, package)
            found += [(f"{base}.{a.name}|{base}", node.lineno, "from") for a in node.names]
        elif isinstance(node, ast.Call) and _is_call_to(node, "import_module", "__import__"):
            name = _literal(node.args[0]) if node.args else None
            if name is not None:
                level = len(name) - len(name.lstrip("."))
                found.append(
                    (_absolute(name.lstrip("."), level, package), node.lineno, "importlib")
                )
        elif isinstance(node, (ast.List, ast.Tuple)):
            words = [_literal(e) for e in node.elts]
            for flag, arg in zip(words, words[1:], strict=False):
                if flag == "-m" and arg:
                    found.append((arg, node.lineno, "subprocess -m"))
                elif flag == "-c" and arg:
                    try:
                        code = ast.parse(arg)
                    except SyntaxError:
                        continue
                    found += [
                        (n, node.lineno, "subprocess -c")
                        for n, _, _ in imported_names(code, package)
                    ]
    return found


def _resolve(name: str, modules: dict[str, Path]) -> str:
    """The module a dotted import name loads: ``a.b.c|a.b`` is ``a.b.c`` if that is a module,
    else ``a.b``; otherwise the longest prefix of the name that is a module (or the name)."""
    if "|" in name:
        candidate, base = name.split("|")
        return candidate if candidate in modules else base
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in modules:
            return ".".join(parts[:n])
    return name


def import_edges(root: Path, packages=layers.PROJECT) -> list[Edge]:
    """Every import of every module of ``packages`` under ``root``, project or third-party."""
    modules = project_modules(root, packages)
    edges = []
    for module, path in modules.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        rel = path.relative_to(root).as_posix()
        for name, line, how in imported_names(tree, package):
            edges.append(Edge(module, _resolve(name, modules), rel, line, how))
        # importing a module first runs its top-level package's __init__ (runtime, derive),
        # which therefore may import nothing of the project (a subpackage's __init__ may
        # gather its own modules)
        top = module.split(".")[0]
        if top != module and top in modules:
            edges.append(Edge(module, top, rel, 1, "parent package"))
    return edges


def project_graph(root: Path, packages=layers.PROJECT) -> dict[str, dict[str, Edge]]:
    """module -> {imported project module -> the first edge that imports it}, every module."""
    graph: dict[str, dict[str, Edge]] = {m: {} for m in project_modules(root, packages)}
    for e in import_edges(root, packages):
        graph.setdefault(e.source, {})
        if e.target.split(".")[0] in packages and e.target != e.source:
            graph[e.source].setdefault(e.target, e)
    return graph


# --- the checks -----------------------------------------------------------------------------


def strongly_connected(graph: dict[str, dict[str, Edge]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module, iteratively."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph.get(start, {}))))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, {})))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    component.append(m)
                    if m == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def a_cycle(graph: dict[str, dict[str, Edge]], component: list[str]) -> list[Edge]:
    """A shortest cycle through the first module of a strongly connected component."""
    start, inside = component[0], set(component)
    came: dict[str, Edge] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for target, edge in sorted(graph.get(node, {}).items()):
            if target == start:
                path = [edge]
                while path[0].source != start:
                    path.insert(0, came[path[0].source])
                return path
            if target in inside and target not in came:
                came[target] = edge
                queue.append(target)
    raise AssertionError(f"no cycle through {start}")  # cannot happen in a component


def cycles(graph: dict[str, dict[str, Edge]]) -> list[str]:
    """One line per import cycle: ``a -> b (file:line) -> ... -> a``."""
    lines = []
    for component in strongly_connected(graph):
        path = a_cycle(graph, component)
        steps = " -> ".join(f"{e.target} ({e.where()})" for e in path)
        lines.append(f"{path[0].source} -> {steps}")
    return lines


def _specificity(pattern: str, module: str) -> int | None:
    """How closely ``pattern`` claims ``module`` (higher wins), or None when it does not."""
    if pattern == module:
        return 10_000
    if pattern.endswith(".*"):
        prefix = pattern[:-2]
        if module == prefix or module.startswith(prefix + "."):
            return len(prefix)
    return None


def layer_of(module: str, contract=layers.LAYERS) -> str | None:
    """The layer whose most specific pattern claims ``module``."""
    best: tuple[int, str] | None = None
    for layer in contract:
        for pattern in layer.modules:
            s = _specificity(pattern, module)
            if s is not None and (best is None or s > best[0]):
                best = (s, layer.name)
    return best[1] if best else None


def layer_violations(graph: dict[str, dict[str, Edge]], contract=layers.LAYERS) -> list[str]:
    """One line per import that goes to a layer its module's layer may not import."""
    allowed = {layer.name: set(layer.may_import) | {layer.name} for layer in contract}
    lines = []
    for module in sorted(graph):
        mine = layer_of(module, contract)
        for target, e in sorted(graph[module].items()):
            theirs = layer_of(target, contract)
            if mine is None or theirs is None or theirs not in allowed[mine]:
                may = [mine, *sorted(allowed[mine] - {mine})] if mine else []
                lines.append(
                    f"{e.where()}: {module} ({mine}) imports {target} ({theirs}) [{e.how}]; "
                    f"{mine} may import only {', '.join(may) or 'nothing'}"
                )
    return lines


def restricted_imports(edges: list[Edge], contract=layers.LAYERS, rules=layers.RESTRICTED):
    """One line per import of a restricted third-party package outside its layers."""
    lines = []
    for e in edges:
        top = e.target.split(".")[0]
        mine = layer_of(e.source, contract)
        if top in rules and mine not in rules[top]:
            lines.append(
                f"{e.where()}: {e.source} ({mine or 'no layer'}) imports {e.target} [{e.how}]; "
                f"only {', '.join(rules[top])} may import {top}"
            )
    return lines


# --- the tree -------------------------------------------------------------------------------

EDGES = import_edges(ROOT)
GRAPH = project_graph(ROOT)


def test_the_graph_covers_every_module_and_the_known_imports():
    modules = project_modules(ROOT)
    assert set(GRAPH) == set(modules) and len(modules) > 60
    # a top-level import, a lazy one inside a function, a package re-export
    assert "runtime.scenario.spec" in GRAPH["runtime.sim.simulate"]
    assert (
        "runtime.results.figures" in GRAPH["runtime.results.write"]
    )  # matplotlib only when drawing
    assert GRAPH["runtime.results.write"]["runtime.results.figures"].line > 20
    assert "runtime.export.export" in GRAPH["runtime.export"]
    assert {"derive.check", "derive.generate"} <= set().union(
        *(GRAPH[m] for m in modules if m.startswith("runtime.cli"))
    )


def test_every_module_has_a_layer():
    assert [m for m in project_modules(ROOT) if layer_of(m) is None] == []
    assert layer_of("runtime") == "base" and layer_of("runtime.base.angles") == "base"
    assert layer_of("runtime.control.fuzzy") == "control"
    assert layer_of("runtime.fsmc.model") == "fsmc"
    assert layer_of("runtime.sim.simulate") == "sim" and layer_of("runtime.cli") == "cli"
    assert layer_of("derive.codegen.artifacts") == "derive"


def test_the_contract_is_the_documented_one():
    by_name = {layer.name: layer for layer in layers.LAYERS}
    assert by_name["base"].may_import == ()
    assert set(by_name["derive"].may_import) == {"base", "ccode"}
    assert set(by_name["cli"].may_import) == set(by_name) - {"cli"}
    assert [n for n, layer in by_name.items() if "derive" in layer.may_import] == ["cli"]
    assert set(layers.RESTRICTED["sympy"]) == {"derive", "cli"}
    # a layer may import only layers listed before it: the contract itself has no cycle
    for i, layer in enumerate(layers.LAYERS):
        assert set(layer.may_import) <= {below.name for below in layers.LAYERS[:i]}, layer.name


def test_the_documented_table_is_the_contract():
    """docs/ARCHITECTURE.md's layer table says what tests/layers.py enforces."""
    doc = (ROOT / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    names = [layer.name for layer in layers.LAYERS]
    table = {}
    for row in doc.splitlines():
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        if row.startswith("| **") and len(cells) == 4:
            may = cells[2]
            if may.startswith("—"):
                table[cells[0].strip("*")] = set()
            elif may == "every layer":
                table[cells[0].strip("*")] = set(names) - {cells[0].strip("*")}
            else:
                table[cells[0].strip("*")] = {n.strip() for n in may.split(",")}
    assert table == {layer.name: set(layer.may_import) for layer in layers.LAYERS}


def _outside_parentheses(text: str) -> str:
    """``text`` without its parenthesised parts (nested too); unbalanced is an error."""
    out, depth = [], 0
    for ch in text:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            assert depth >= 0, f"unbalanced ')' in {text[:80]!r}..."
        elif depth == 0:
            out.append(ch)
    assert depth == 0, f"unbalanced '(' in {text[:80]!r}..."
    return "".join(out)


def documented_modules(doc: str) -> dict[str, str]:
    """Module -> the layer whose row of the table lists it. In a row's modules cell,
    outside parentheses: ```runtime/x/``` names the package ``runtime.x`` (its
    ``__init__``) and makes it the package of the bare names after it (```plan```
    -> ``runtime.x.plan``); ```runtime/api.py``` names a module by its path."""
    listed: dict[str, str] = {}
    for row in doc.splitlines():
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        if not (row.startswith("| **") and len(cells) == 4):
            continue
        layer, package = cells[0].strip("*"), None
        for token in _outside_parentheses(cells[1]).split("`")[1::2]:
            if token.endswith("/"):
                package = token.rstrip("/").replace("/", ".")
                name = package
            elif token.endswith(".py"):
                parts = token[: -len(".py")].split("/")
                name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            else:
                assert package is not None, f"{layer}: {token!r} before any package"
                name = package if token == "__init__" else f"{package}.{token}"
            assert name not in listed, f"{name} listed twice"
            listed[name] = layer
    return listed


def test_the_module_table_is_the_tree():
    """docs/ARCHITECTURE.md's modules column names every module of derive/ and runtime/,
    each in its layer's row, and nothing that does not exist."""
    listed = documented_modules((ROOT / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8"))
    tree = set(project_modules(ROOT))
    assert sorted(tree - set(listed)) == [], "modules missing from the table"
    assert sorted(set(listed) - tree) == [], "listed, but not in the tree"
    wrong = {m: (row, layer_of(m)) for m, row in listed.items() if layer_of(m) != row}
    assert wrong == {}, "listed in another layer's row (row, layer)"


def test_the_module_table_reader(tmp_path):
    doc = (
        "| **base** | `runtime/__init__.py` (the package, `not_a_module`); `runtime/base/`: "
        "`errors` (FormationError (and InputFileError)), `paths` | — | — |\n"
        "| **api** | `runtime/api.py` | base | — |\n"
        "| a | `not/in/a/layer/row` | | |\n"
    )
    assert documented_modules(doc) == {
        "runtime": "base",
        "runtime.base": "base",
        "runtime.base.errors": "base",
        "runtime.base.paths": "base",
        "runtime.api": "api",
    }
    with pytest.raises(AssertionError, match="unbalanced"):
        documented_modules("| **base** | `runtime/base/`: `angles` (to (-pi, pi]) | — | — |")


def test_runtime_keeps_at_most_eight_modules_at_its_top_level():
    top = sorted(p.name for p in (ROOT / "runtime").glob("*.py"))
    assert len(top) <= 8, top


def test_no_import_cycle():
    found = cycles(GRAPH)
    assert found == [], "import cycles:\n" + "\n".join(found)


def test_each_layer_imports_only_the_layers_beneath_it():
    found = layer_violations(GRAPH)
    assert found == [], "imports the layer contract forbids:\n" + "\n".join(found)


def test_sympy_only_in_derive_and_the_cli():
    found = restricted_imports(EDGES)
    assert found == [], "\n".join(found)
    assert any(e.target.startswith("sympy") for e in EDGES if e.source.startswith("derive"))


def test_jinja2_only_in_the_templating_module():
    importers = {e.source for e in EDGES if e.target.split(".")[0] == "jinja2"}
    assert importers == set(layers.ONLY_IN["jinja2"])


def test_base_imports_no_other_project_module():
    outside = {
        (m, t) for m, ts in GRAPH.items() if layer_of(m) == "base" for t in ts
        if layer_of(t) != "base"
    }  # fmt: skip
    assert outside == set()


def test_derive_never_imports_the_runtime_above_base_and_ccode():
    beyond = {
        t for m, ts in GRAPH.items() if m.startswith("derive") for t in ts
        if t.startswith("runtime") and layer_of(t) not in ("base", "ccode")
    }  # fmt: skip
    assert beyond == set()
    assert any(t.startswith("runtime.ccode") for m in GRAPH if m.startswith("derive")
               for t in GRAPH[m])  # fmt: skip


# --- the checker, on trees with injected faults ---------------------------------------------


def _fake_tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    return tmp_path


def test_the_graph_sees_every_form_of_import(tmp_path):
    root = _fake_tree(tmp_path, {
        "runtime/__init__.py": "",
        "runtime/a.py": """
            from __future__ import annotations
            import subprocess, sys
            from typing import TYPE_CHECKING
            if TYPE_CHECKING:
                from runtime.b import B
            def lazy():
                from . import c
                import importlib
                importlib.import_module("runtime.d")
                __import__("runtime.e")
                subprocess.run([sys.executable, "-m", "runtime.f", "--x"])
                subprocess.run([sys.executable, "-c", "import runtime.g; import sympy"])
        """,
        **{f"runtime/{m}.py": "" for m in "bcdefg"},
    })  # fmt: skip
    edges = [e for e in import_edges(root) if e.source == "runtime.a"]
    how = {e.target: e.how for e in edges}
    assert {t: how[t] for t in how if t.startswith("runtime")} == {
        "runtime": "parent package",
        "runtime.b": "from",
        "runtime.c": "from",
        "runtime.d": "importlib",
        "runtime.e": "importlib",
        "runtime.f": "subprocess -m",
        "runtime.g": "subprocess -c",
    }
    assert how["sympy"] == "subprocess -c"
    assert restricted_imports(edges) == [
        "runtime/a.py:13: runtime.a (no layer) imports sympy [subprocess -c]; "
        "only derive, cli may import sympy"
    ]


def test_the_checker_reports_a_cycle(tmp_path):
    root = _fake_tree(tmp_path, {
        "runtime/__init__.py": "",
        "runtime/x.py": "import runtime.y\n",
        "runtime/y.py": "def f():\n    from runtime import z\n",
        "runtime/z.py": "import importlib\nimportlib.import_module('runtime.x')\n",
        "runtime/w.py": "import runtime.x\n",
    })  # fmt: skip
    assert cycles(project_graph(root)) == [
        "runtime.x -> runtime.y (runtime/x.py:1) -> runtime.z (runtime/y.py:2) "
        "-> runtime.x (runtime/z.py:2)"
    ]


def test_a_top_level_package_importing_its_modules_is_a_cycle(tmp_path):
    """Every module runs its top-level package's __init__ first, so an __init__ that
    imports (even lazily, or for type checking only) a module of the package closes a
    cycle through every module that module imports."""
    root = _fake_tree(tmp_path, {
        "runtime/__init__.py": "from typing import TYPE_CHECKING\n"
                               "if TYPE_CHECKING:\n    from runtime.api import f\n",
        "runtime/api.py": "from runtime.core import g\n",
        "runtime/core.py": "",
    })  # fmt: skip
    found = cycles(project_graph(root))
    assert len(found) == 1 and found[0].startswith("runtime -> runtime.api (runtime/__init__.py:3)")
    (root / "runtime" / "__init__.py").write_text('"""The package: imports nothing."""\n')
    assert cycles(project_graph(root)) == []


def test_the_checker_finds_cycles_in_an_edge_list():
    def graph(pairs):
        g: dict[str, dict[str, Edge]] = {}
        for a, b in pairs:
            g.setdefault(a, {})[b] = Edge(a, b, a, 1, "import")
            g.setdefault(b, {})
        return g

    assert strongly_connected(graph([("a", "b"), ("b", "c"), ("c", "d")])) == []
    found = strongly_connected(graph([("a", "b"), ("b", "a"), ("c", "d"), ("d", "e"),
                                      ("e", "c"), ("e", "f")]))  # fmt: skip
    assert sorted(found) == [["a", "b"], ["c", "d", "e"]]
    # one long chain: the iterative Tarjan does not hit the recursion limit
    chain = [(f"m{i}", f"m{i + 1}") for i in range(5000)] + [("m5000", "m0")]
    assert [len(c) for c in strongly_connected(graph(chain))] == [5001]


def _copy_of_the_tree(tmp_path: Path) -> Path:
    for pkg in layers.PROJECT:
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def _inject(root: Path, rel: str, line: str) -> None:
    path = root / rel
    path.write_text(path.read_text(encoding="utf-8") + line + "\n", encoding="utf-8")


def test_the_checker_reports_a_base_module_importing_the_runner(tmp_path):
    """What the tree would give if runtime/base/angles.py imported runtime.sim.simulate."""
    root = _copy_of_the_tree(tmp_path)
    _inject(root, "runtime/base/angles.py", "from runtime.sim.simulate import simulate")
    graph = project_graph(root)
    violations = layer_violations(graph)
    assert len(violations) == 1
    assert violations[0].startswith("runtime/base/angles.py:")
    assert "runtime.base.angles (base) imports runtime.sim.simulate (sim)" in violations[0]
    found = cycles(graph)
    assert len(found) == 1 and "runtime.sim.simulate (runtime/base/angles.py:" in found[0]
    assert found[0].startswith("runtime.base.angles -> ")


@pytest.mark.parametrize(
    ("rel", "line", "message"),
    [
        ("derive/robot.py", "from runtime.control.sliding_mode import VARIANTS",
         "derive.robot (derive) imports runtime.control.sliding_mode (control)"),
        ("runtime/control/fuzzy.py", "from runtime.fsmc.codes import CODES",
         "runtime.control.fuzzy (control) imports runtime.fsmc.codes (fsmc)"),
        ("runtime/export/replay.py", "from derive.model_file import load_model_file",
         "runtime.export.replay (export) imports derive.model_file (derive)"),
    ],
)  # fmt: skip
def test_the_checker_reports_an_upward_import(tmp_path, rel, line, message):
    root = _copy_of_the_tree(tmp_path)
    _inject(root, rel, line)
    violations = layer_violations(project_graph(root))
    assert len(violations) == 1 and message in violations[0]


def test_the_checker_reports_sympy_in_the_runtime(tmp_path):
    root = _copy_of_the_tree(tmp_path)
    _inject(root, "runtime/control/fuzzy.py", "def _lazy():\n    import sympy.core")
    found = restricted_imports(import_edges(root))
    assert len(found) == 1
    assert "runtime.control.fuzzy (control) imports sympy.core [import]" in found[0]
