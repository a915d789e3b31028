"""``manifest.json`` of a generated folder: what was generated from what, with hashes.

Records the sha256 of the model source, the tool versions that shape the
output (CasADi, SymPy, Jinja2, Python major.minor), each function's input and
output names and shapes, and the sha256 of every other generated file. JSON
with sorted keys, two-space indent, no timestamps, trailing newline: the same
inputs give the same bytes. JSON has no comments, so the do-not-edit notice
is the ``_generated`` key (sorted first).
"""

from __future__ import annotations

import hashlib
import json
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from derive.function_spec import FunctionSpec
from runtime.ccode.casadi_c import CASADI_VERSION

__all__ = ["MANIFEST_NAME", "file_hashes", "manifest_text", "sha256_hex", "tool_versions"]

MANIFEST_NAME = "manifest.json"


def sha256_hex(data: bytes | str) -> str:
    """sha256 of ``data`` (text is hashed as UTF-8)."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    return hashlib.sha256(raw).hexdigest()


def tool_versions() -> dict[str, str]:
    """Versions of the tools whose output ends up in the generated files."""
    major, minor, _ = platform.python_version_tuple()
    return {
        "casadi": CASADI_VERSION,
        "sympy": metadata.version("sympy"),
        "jinja2": metadata.version("jinja2"),
        "python": f"{major}.{minor}",
    }


def file_hashes(root: Path) -> dict[str, str]:
    """``{posix relative path: sha256}`` of every file under ``root`` but the manifest."""
    return {
        path.relative_to(root).as_posix(): sha256_hex(path.read_bytes())
        for path in sorted(Path(root).rglob("*"))
        if path.is_file() and path.relative_to(root).as_posix() != MANIFEST_NAME
    }


def _function_entry(spec: FunctionSpec, c_function: str) -> dict[str, Any]:
    return {
        "c_function": c_function,
        "casadi_file": f"casadi/{spec.name}.casadi",
        "inputs": [{"name": a.name, "shape": [a.size, 1]} for a in spec.inputs],
        "outputs": [{"name": o.name, "shape": list(o.shape)} for o in spec.outputs],
    }


def manifest_text(
    *,
    notice: str,
    model_name: str,
    model_source_text: str,
    real: str,
    specs: Sequence[FunctionSpec],
    c_functions: Mapping[str, str],
    files: Mapping[str, str],
) -> str:
    """The manifest as JSON text (sorted keys, trailing newline)."""
    manifest = {
        "_generated": notice,
        "model": {"name": model_name, "source_sha256": sha256_hex(model_source_text)},
        "real": real,
        "tools": tool_versions(),
        "functions": {s.name: _function_entry(s, c_functions[s.name]) for s in specs},
        "files": dict(files),
    }
    return json.dumps(manifest, sort_keys=True, indent=2, ensure_ascii=False) + "\n"
