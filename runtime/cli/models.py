"""Models by name or by path for every command: :func:`runtime.model.reference.resolve_model`
with the derivation as the builder of a model file's cache entry.

The command line is the one place that may import both the runtime and :mod:`derive`
(SymPy), so this is where a model file given by path is generated on first use; a
shipped model, a generated folder and a cache hit never load :mod:`derive`.
"""

from __future__ import annotations

from pathlib import Path

from runtime.model.reference import ModelRef, resolve_model

__all__ = ["build_into", "resolve"]


def build_into(model_file: Path, out_dir: Path) -> None:
    """Generate the model file's folder into ``out_dir`` (new): its CasADi Functions, C,
    report and manifest, as ``formation generate --out`` writes them (the C is not
    compiled here: the export compiles and self-tests its own)."""
    from derive.generate import build_model_artifacts
    from derive.model_file import load_model

    build_model_artifacts(load_model(str(model_file)), out_dir, compile_c=False)


def resolve(model: str | Path | ModelRef, base_dir: Path | None = None) -> ModelRef:
    """The model ``model`` names; a model file's cache entry generated when needed."""
    return resolve_model(model, base_dir, build=build_into)
