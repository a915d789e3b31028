"""``formation generate``: a model file's CasADi functions, C sources and report.

The folder ``generated/<model>/`` is written in one piece
(:mod:`runtime.base.owned_dir`): the output folder is checked first (the tool
replaces only a folder its manifest.json describes, unless ``force``), then
everything goes to a private folder, the C is compiled and its self-test run
there, and only then is the folder swapped in, so a failing derivation,
conversion or compiler leaves the existing artifacts untouched.
:func:`check_generated` also lists folders of ``generated/`` that no model file
produces.
"""

from __future__ import annotations

import difflib
import filecmp
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from derive.check import CheckResult, run_check
from derive.codegen.artifacts import write_artifacts
from derive.codegen.functions import build_functions
from derive.codegen.manifest import MANIFEST_NAME, generate_command
from derive.function_spec import FunctionSpec
from derive.functions import function_specs
from derive.model_file import ModelSpec, available_models, load_model
from derive.report import report_text
from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir
from runtime.base.paths import generated_dir
from runtime.ccode.compiler import compile_and_run_selftest

N_TEST_POINTS = 3
_FILE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")  # fullmatch
TEST_POINT_SEED = 7


@dataclass(frozen=True)
class Generated:
    """What one generation produced."""

    model: str
    out_dir: Path
    functions: tuple[str, ...]
    compiled: bool


def test_points(specs: list[FunctionSpec], seed: int = TEST_POINT_SEED) -> dict[str, list[dict]]:
    """Seeded inputs for the C self-test, robots 0.3-1.2 m apart (away from l = r)."""
    rng = np.random.default_rng(seed)
    out: dict[str, list[dict]] = {}
    for spec in specs:
        points = []
        for _ in range(N_TEST_POINTS):
            base = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0])
            point: dict[str, list[float]] = {}
            for arg in spec.inputs:
                name = arg.name
                if name.startswith("q"):
                    dist, ang = rng.uniform(0.3, 1.2), rng.uniform(-np.pi, np.pi)
                    pose = base + [dist * np.cos(ang), dist * np.sin(ang), 0.0]
                    pose[2] = rng.uniform(-np.pi, np.pi)
                    point[name] = [float(v) for v in pose]
                elif name.startswith("Delta"):
                    point[name] = [float(v) for v in rng.uniform(-0.15, 0.15, arg.size)]
                elif name == "r":
                    point[name] = [0.05]
                else:
                    point[name] = [float(v) for v in rng.normal(size=arg.size)]
            points.append(point)
        out[spec.name] = points
    return out


def build_model_artifacts(
    spec: ModelSpec,
    out_dir: Path,
    *,
    real: str = "double",
    compile_c: bool = True,
    force: bool = False,
) -> Generated:
    """Derive, audit, generate and (optionally) compile one model into ``out_dir``.

    ``out_dir`` is checked before the derivation starts; ``force`` replaces it
    even when it holds files the tool did not write. The model file's name is written
    into the generated files' banners: it must be letters, digits, ``-``, ``_`` and
    ``.`` (no newline, quote or shell syntax).
    """
    file_name = Path(spec.source).name
    if not _FILE_NAME.fullmatch(file_name):
        raise FormationError(
            f"model file name {file_name!r}: expected letters, digits, '-', '_' or '.' "
            "(it is written into the generated files)"
        )
    command = generate_command(spec.name, real)
    with owned_dir(
        Path(out_dir),
        command=command,
        force=force,
        manifest_name=MANIFEST_NAME,
        generated_ok=True,
    ) as staging:
        result: CheckResult = run_check(spec)
        specs = function_specs(result.model, result.remark4)
        functions = build_functions(specs)
        write_artifacts(
            specs,
            functions,
            staging,
            model_name=spec.name,
            model_source_text=spec.text,
            model_source=Path(spec.source).name,
            test_points=test_points(specs),
            real=real,
            extra_files={"REPORT.md": report_text(result)},
            command=command,
            staged=True,
        )
        if compile_c:
            with tempfile.TemporaryDirectory(prefix="formation-build-") as build:
                compile_and_run_selftest(staging / "c", real=real, build_dir=Path(build))
    return Generated(spec.name, Path(out_dir), tuple(s.name for s in specs), compile_c)


@dataclass(frozen=True)
class StaleFile:
    """A checked-in generated file that differs from what derive/ produces for its model."""

    model: str
    path: str
    diff: str


def _diff_text(old: Path, new: Path, limit: int = 12) -> str:
    if not old.exists():
        return "missing from generated/"
    if not new.exists():
        return "no longer generated (extra file in generated/)"
    try:
        a = old.read_text(encoding="utf-8").splitlines()
        b = new.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        return "binary file differs"
    lines = list(difflib.unified_diff(a, b, "checked-in", "regenerated", lineterm="", n=1))
    if len(lines) > limit:
        lines = [*lines[:limit], f"... ({len(lines) - limit} more diff lines)"]
    return "\n".join(lines)


def _compare_trees(model: str, old: Path, new: Path) -> list[StaleFile]:
    def files(root: Path) -> set[str]:
        if not root.exists():
            return set()
        return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}

    stale = []
    for rel in sorted(files(old) | files(new)):
        a, b = old / rel, new / rel
        if a.exists() and b.exists() and filecmp.cmp(a, b, shallow=False):
            continue
        stale.append(StaleFile(model, rel, _diff_text(a, b)))
    return stale


def _orphans(names: set[str]) -> list[StaleFile]:
    """Folders of ``generated/`` that no model file produces."""
    root = generated_dir("_").parent
    if not root.is_dir():
        return []
    return [
        StaleFile(p.name, "", "no model file produces it (derive/models/ has no such model)")
        for p in sorted(root.iterdir())
        if p.is_dir() and not p.name.startswith(".") and p.name not in names
    ]


def check_generated(models: list[str] | None = None) -> list[StaleFile]:
    """Regenerate the models into a temporary folder and list stale files.

    Without ``models``, every model of ``derive/models/`` is checked and folders
    of ``generated/`` without a model file are listed too (path ``""``).
    """
    stale: list[StaleFile] = []
    names = set()
    with tempfile.TemporaryDirectory(prefix="formation-check-") as tmp:
        for name in models or available_models():
            spec = load_model(name)
            names.add(spec.name)
            fresh = Path(tmp) / spec.name
            build_model_artifacts(spec, fresh, compile_c=False)
            stale += _compare_trees(spec.name, generated_dir(spec.name), fresh)
    if not models:
        stale += _orphans(names)
    return stale
