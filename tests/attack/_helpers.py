"""What the attack tests share: the CLI in this process, and a small scenario file."""

from __future__ import annotations

from pathlib import Path

from runtime.base.paths import REPO_ROOT
from runtime.cli import main

SCENARIO = REPO_ROOT / "runtime" / "scenarios" / "line-circle.toml"


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    """``formation ARGV`` in this process: (exit code, stdout, stderr)."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(err: str) -> str:
    """The single non-empty line of ``err`` (asserts that there is exactly one, and no
    traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


def scenario_text(**changes: str) -> str:
    """line-circle's file, top-level keys replaced (``duration="1e308"``)."""
    lines = SCENARIO.read_text(encoding="utf-8").splitlines()
    for key, value in changes.items():
        lines = [f"{key} = {value}" if ln.split("=")[0].strip() == key else ln for ln in lines]
    return "\n".join(lines) + "\n"


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path
