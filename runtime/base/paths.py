"""Where the project's data lives (a source-tree tool: installed editable)."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
GENERATED_DIR = REPO_ROOT / "generated"
TEMPLATES_DIR = REPO_ROOT / "templates"


def display_path(path: str | Path) -> str:
    """``path`` relative to the repository when it is inside it (stable across machines)."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def generated_dir(model: str) -> Path:
    """``generated/<model>/``."""
    return GENERATED_DIR / model
