"""``make docs-check``: re-run the commands that print the numbers of docs/ and README.md.

A block of a Markdown file::

    <!-- docs-check: CMD -->
    ... text whose numbers CMD prints ...
    <!-- /docs-check -->

names the shell command ``CMD`` (run from the repository root with ``bash -c``) that
prints every number of the text between the two markers. Options go before the colon,
separated by spaces: ``tol=REL`` (relative tolerance, default 1e-6), ``slow`` (the
command is long: run only with ``--slow``), ``timeout=S`` (seconds, default 300, 3600
with ``slow``). For example ``<!-- docs-check tol=0.05 slow: CMD -->``.

The numbers of the block and those the command prints (stdout) are compared in order of
appearance: each number of the block must match a printed number after the one the
previous number matched. Two numbers match when they differ by at most ``tol`` times the
larger, or by half a unit of the block's last digit (the block shows the printed number
rounded: ``0.018`` matches a printed ``0.01812``). A number is a decimal or scientific
literal standing alone (``-0.5``, ``1.2e-3``, ``57``); digits inside a word (``x86-64``,
``eq7``, ``l-psi``), inside inline code (`` `--duration 40` ``) and in HTML comments are
not numbers of the block.

Exit status 0 when every block matches, 1 when one does not (each mismatch is one line:
the file, the line, the number expected from the doc and the number printed nearest to
it), 2 for a malformed block.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FILES = ("README.md", "docs")
DEFAULT_TOL = 1e-6
FAST_TIMEOUT = 300.0
SLOW_TIMEOUT = 3600.0

_OPEN = re.compile(r"<!--\s*docs-check(?P<opts>(?:\s+[^:\s]+)*)\s*:\s*(?P<cmd>.*?)\s*-->")
_CLOSE = re.compile(r"<!--\s*/docs-check\s*-->")
_NUMBER = re.compile(r"(?<![\w.\-])-?(?:\d+(?:\.\d+)?|\.\d+)(?:[eE][-+]?\d+)?(?![\w])(?!\.\d)")
_COMMENT = re.compile(r"<!--.*?-->", re.S)
_CODE = re.compile(r"`[^`\n]*`")


class BlockError(ValueError):
    """A malformed block (``str()`` names the file and the line)."""


@dataclasses.dataclass(frozen=True)
class Number:
    """A number of a text: its value, its literal and its line (1-based)."""

    value: float
    text: str
    line: int

    @property
    def half_unit(self) -> float:
        """Half a unit of the literal's last digit (``0.018`` -> 0.0005)."""
        exponent = Decimal(self.text.lstrip("-")).as_tuple().exponent
        return 0.5 * 10.0 ** int(exponent) if isinstance(exponent, int) else 0.0


@dataclasses.dataclass(frozen=True)
class Block:
    """A docs-check block: its file, its opening line, command, options and numbers."""

    path: Path
    line: int
    command: str
    tol: float
    slow: bool
    timeout: float
    numbers: tuple[Number, ...]


def numbers_of(text: str, first_line: int = 1) -> list[Number]:
    """The numbers of ``text`` (module docstring), with their lines."""
    blanked = _COMMENT.sub(lambda m: re.sub(r"[^\n]", " ", m.group()), text)
    blanked = _CODE.sub(lambda m: " " * len(m.group()), blanked)
    return [
        Number(float(m.group()), m.group(), first_line + blanked.count("\n", 0, m.start()))
        for m in _NUMBER.finditer(blanked)
    ]


def _options(raw: str, where: str) -> tuple[float, bool, float | None]:
    tol, slow, timeout = DEFAULT_TOL, False, None
    for word in raw.split():
        key, _, value = word.partition("=")
        try:
            if key == "tol" and value:
                tol = float(value)
            elif key == "timeout" and value:
                timeout = float(value)
            elif key == "slow" and not value:
                slow = True
            else:
                raise ValueError(word)
        except ValueError:
            msg = f"{where}: unknown option {word!r} (tol=REL, slow, timeout=S)"
            raise BlockError(msg) from None
        if not (math.isfinite(tol) and tol >= 0):
            raise BlockError(f"{where}: tol must be a finite number >= 0, got {value}")
    return tol, slow, timeout


def blocks_of(path: Path) -> list[Block]:
    """The docs-check blocks of the Markdown file ``path``."""
    text = path.read_text(encoding="utf-8")
    out: list[Block] = []
    pos = 0
    while True:
        m = _OPEN.search(text, pos)
        if m is None:
            stray = _CLOSE.search(text, pos)
            if stray is not None:
                line = text.count("\n", 0, stray.start()) + 1
                raise BlockError(f"{path}:{line}: a closing docs-check marker without an opening")
            return out
        line = text.count("\n", 0, m.start()) + 1
        where = f"{path}:{line}"
        end = _CLOSE.search(text, m.end())
        if end is None:
            raise BlockError(f"{where}: no closing <!-- /docs-check --> after this block")
        inner = _OPEN.search(text, m.end(), end.start())
        if inner is not None:
            raise BlockError(f"{where}: a block opens inside it, before its closing marker")
        command = m.group("cmd").strip()
        if not command:
            raise BlockError(f"{where}: the block names no command")
        tol, slow, timeout = _options(m.group("opts"), where)
        body = text[m.end() : end.start()]
        first = line + text.count("\n", m.start(), m.end())
        out.append(
            Block(
                path,
                line,
                command,
                tol,
                slow,
                timeout if timeout is not None else (SLOW_TIMEOUT if slow else FAST_TIMEOUT),
                tuple(numbers_of(body, first)),
            )  # fmt: skip
        )
        pos = end.end()


def matches(doc: Number, printed: float, tol: float) -> bool:
    """Whether the doc's number is the printed one (module docstring)."""
    if math.isnan(printed):
        return False
    diff = abs(doc.value - printed)
    return diff <= tol * max(abs(doc.value), abs(printed)) or diff <= doc.half_unit * (1 + 1e-9)


def compare(block: Block, printed: list[float]) -> list[str]:
    """The mismatches of ``block`` against the ``printed`` numbers, one line each."""
    problems: list[str] = []
    at = 0
    for number in block.numbers:
        hit = next(
            (i for i in range(at, len(printed)) if matches(number, printed[i], block.tol)), None
        )
        if hit is not None:
            at = hit + 1
            continue
        rest = printed[at:] or printed
        nearest = min(rest, key=lambda v: abs(v - number.value)) if rest else None
        shown = "nothing" if nearest is None else f"{nearest:.6g}"
        problems.append(
            f"{block.path.relative_to(ROOT) if block.path.is_relative_to(ROOT) else block.path}:"
            f"{number.line}: expected {number.text} (the doc), printed {shown} nearest "
            f"(tol {block.tol:g}; command of line {block.line}: {block.command})"
        )
    return problems


def run_command(command: str, timeout: float) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of ``bash -c command`` from the repository root."""
    try:
        res = subprocess.run(
            ["bash", "-c", command], cwd=ROOT, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return -1, "", f"timed out after {timeout:g} s"
    return res.returncode, res.stdout, res.stderr


def markdown_files(paths: list[str]) -> list[Path]:
    """The Markdown files named, folders searched for ``*.md`` (sorted)."""
    found: list[Path] = []
    for name in paths:
        path = (ROOT / name) if not Path(name).is_absolute() else Path(name)
        found += sorted(path.rglob("*.md")) if path.is_dir() else [path]
    return found


def check(files: list[Path], *, slow: bool, quiet: bool = False) -> tuple[int, list[str]]:
    """(blocks run, problems) for ``files``; the slow blocks only when ``slow``."""
    problems: list[str] = []
    ran = 0
    outputs: dict[str, tuple[int, str, str]] = {}
    for path in files:
        for block in blocks_of(path):
            if block.slow and not slow:
                continue
            if block.command not in outputs:
                if not quiet:
                    print(f"docs-check: {path.name}:{block.line}: {block.command}", flush=True)
                outputs[block.command] = run_command(block.command, block.timeout)
            rc, out, err = outputs[block.command]
            ran += 1
            if rc != 0:
                tail = err.strip().splitlines()[-1:] or ["no output"]
                problems.append(
                    f"{path}:{block.line}: the command failed (exit {rc}): {block.command}: "
                    f"{tail[0]}"
                )
                continue
            problems += compare(block, [n.value for n in numbers_of(out)])
    return ran, problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="docs_check", description="re-run the commands behind the numbers of the docs"
    )
    parser.add_argument(
        "files", nargs="*", help="Markdown files or folders (default: README.md docs)"
    )
    parser.add_argument("--slow", action="store_true", help="also run the blocks marked slow")
    parser.add_argument("--list", action="store_true", help="list the blocks, run nothing")
    args = parser.parse_args(argv)
    try:
        files = markdown_files(args.files or list(DEFAULT_FILES))
        if args.list:
            for path in files:
                for b in blocks_of(path):
                    flag = " (slow)" if b.slow else ""
                    print(f"{path}:{b.line}: {len(b.numbers)} numbers{flag}: {b.command}")
            return 0
        ran, problems = check(files, slow=args.slow)
    except (BlockError, OSError) as exc:
        print(f"docs-check: error: {exc}", file=sys.stderr)
        return 2
    for line in problems:
        print(f"docs-check: {line}", file=sys.stderr)
    print(f"docs-check: {ran} blocks, {len(problems)} mismatches")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
