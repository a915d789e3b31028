"""Where the project's data lives (a source-tree tool: installed editable)."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
GENERATED_DIR = REPO_ROOT / "generated"


def generated_dir(model: str) -> Path:
    """``generated/<model>/``."""
    return GENERATED_DIR / model
