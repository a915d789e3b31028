"""``manifest.json`` of a generated folder: what was generated from what, with hashes.

Records the sha256 of the model source, the tool versions that shape the
output (CasADi, SymPy, Jinja2, Python major.minor), each function's input and
output names and shapes, and, under the keys of every output folder's manifest
(:func:`runtime.base.owned_dir.manifest_document`: ``tool``, ``command``,
``files``), the sha256 of every other generated file: the manifest is what makes
the folder the tool's to replace. JSON
with sorted keys, two-space indent, no timestamps, trailing newline: the same
inputs give the same bytes. JSON has no comments, so the do-not-edit notice
is the ``_generated`` key (sorted first).
"""

from __future__ import annotations

import hashlib
import json
import platform
import shlex
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from derive.function_spec import FunctionSpec
from runtime.base.owned_dir import manifest_document, tree_hashes
from runtime.ccode.casadi_c import CASADI_VERSION

__all__ = ["MANIFEST_NAME", "file_hashes", "manifest_text", "sha256_hex", "tool_versions"]

MANIFEST_NAME = "manifest.json"


def generate_command(model: str, real: str = "double") -> str:
    """The command a generated folder's manifest records (independent of ``--out``)."""
    words = ["formation", "generate", "--model", model] + (
        ["--real", "float"] if real == "float" else []
    )
    return shlex.join(words)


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
    return tree_hashes(Path(root), skip=MANIFEST_NAME)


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
    command: str,
) -> str:
    """The manifest as JSON text (sorted keys, trailing newline)."""
    manifest = {
        "_generated": notice,
        "model": {"name": model_name, "source_sha256": sha256_hex(model_source_text)},
        "real": real,
        "tools": tool_versions(),
        "functions": {s.name: _function_entry(s, c_functions[s.name]) for s in specs},
        **manifest_document(command, dict(files)),
    }
    return json.dumps(manifest, sort_keys=True, indent=2, ensure_ascii=False) + "\n"
