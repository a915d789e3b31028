"""``make docs-check``: re-run the commands that print the numbers of docs/ and README.md.

A block of a Markdown file::

    <!-- docs-check: CMD -->
    ... text whose numbers CMD prints ...
    <!-- /docs-check -->

names the shell command ``CMD`` (run with ``bash -c`` as from the repository root) that
prints every number of the text between the two markers. A block never writes in the
repository: the commands run in a scratch folder outside it, where each top-level entry of
the repository is a symbolic link (``.venv/bin/formation``, ``docs/examples/...``,
``tests/benchmarks/...`` resolve as from the root) except the output folders
(``OUTPUT_NAMES``: ``--out results/...`` lands in the scratch folder, deleted after the
run), and a block that changes the repository anyway (through a link or an absolute path:
a tracked file, or a new name in a folder of tracked files) fails, naming what changed.
Options go before the colon, separated by spaces: ``tol=REL`` (relative tolerance,
default 1e-6), ``slow`` (the command is long: run only with ``--slow``), ``timeout=S``
(seconds, default 300, 3600 with ``slow``), ``alone`` (the command measures time: it runs
after every other, with nothing beside it). For example ``<!-- docs-check tol=0.05 slow:
CMD -->``. Each command runs once, however many blocks name it. ``--jobs N`` (default: the
usable cores) runs the commands of up to ``N`` files at once, each file's in order, then the
``alone`` ones one by one; a block that writes in the repository is then reported by every
command that ran while it wrote. ``--save DIR`` keeps each command's output (its command,
exit status, stdout and stderr) in ``DIR/FILE-LINE.txt``, the block that names it first.

The numbers of the block and those the command prints (stdout) are compared in order of
appearance: each number of the block must match a printed number after the one the
previous number matched. Two numbers match when they differ by at most ``tol`` times the
larger, or by half a unit of the block's last digit (the block shows the printed number
rounded: ``0.018`` matches a printed ``0.01812``). A number is a decimal or scientific
literal standing alone (``-0.5``, ``1.2e-3``, ``57``); digits inside a word (``x86-64``,
``eq7``, ``l-psi``), inside inline code (`` `--duration 40` ``) and in HTML comments are
not numbers of the block.

A range ``LOW - HIGH`` (or ``LOW–HIGH``) of a block, e.g. a timing over several runs,
counts as one number: it matches a printed number within ``[LOW, HIGH]`` widened by
``tol``.

**The rule: which numbers of docs/ and README.md must be in a block.** Every number the
tool or a measurement produces (a result: an error, a time, a count, a ratio, a size) is
inside a docs-check block whose command prints it. A measured timing is in a ``slow
alone`` block with ``tol=0.67``, a factor of three (the same benchmark on one quiet
virtual machine varied by two between runs an hour apart; a shared machine varies more),
or better, its command prints the ratio or the bound the text claims and the block
states that. A
chaotic quantity (a long-horizon stop time) is reported over draws (median and range over
at least 10 seeds). The numbers that are not results need no block:

1. code: fenced or indented code blocks and inline code (commands, options, file
   contents, program text: what the reader types); an output excerpt is a result;
2. HTML comments, link targets and URLs, headings, the markers of ordered lists;
3. labels: the numbers after ``eq.``, ``Eq.``, ``eqs.``, ``Fig.``, ``§``, ``Remark``,
   ``Table``, ``Section``, ``Theorem``, ``Lemma``, ``Assumption``, ``step``, ``issue``,
   ``#``, ``order``, ``row``, ``column``, reference brackets ``[11]``, and robot names
   (``robot 2``, ``followers 2 and 3``),
   lists and ranges of them included (``eq. (4)–(6)``, ``Fig. 5-12``); an integer alone
   in parentheses (``constraint (2)``: the paper's equation numbers) and an exponent
   (``G^{-1}``, ``10^4``);
4. versions and dates: after ``Python``, ``QEMU``, ``FMI``, ``ROS``, ``Debian``, ``Linux``,
   ``glibc``, ``MISRA C:``, ``version``; ISO dates and clock times;
5. inputs: a number the user or the paper gives the tool rather than one it computes (a
   scenario's parameter, a gain, a tolerance a test asserts, an exit status, a hardware
   fact of a board), either inside a region::

       <!-- docs-inputs: REASON -->
       ... text whose numbers are inputs ...
       <!-- /docs-inputs -->

   (REASON says what they are), or matching one of the phrases of ``INPUT_PHRASES`` below
   (inputs recurring across the docs: the paper's 1 ms period and 20 s horizon, a 2-core
   machine, exit statuses, the 95 % level of an interval).

Any other number is a *stray*. ``--strays`` lists them (file, line, number and the line's
text); ``check`` fails on a file that holds one.

Exit status 0 when every block matches and no file holds a stray, 1 when one does
not (each problem is one line: the file, the line, the number expected from the doc and
the number printed nearest to it), 2 for a malformed block.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import math
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from decimal import Decimal
from pathlib import Path
from typing import TextIO

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FILES = ("README.md", "docs")
DEFAULT_TOL = 1e-6
#: The repository's top-level output folders (the tool's default ``--out``, build
#: folders): the scratch folder a block runs in has its own, not a link to the root's.
OUTPUT_NAMES = frozenset({"results", "out", "build"})
FAST_TIMEOUT = 300.0
SLOW_TIMEOUT = 3600.0

_OPEN = re.compile(r"<!--\s*docs-check(?P<opts>(?:\s+[^:\s]+)*)\s*:\s*(?P<cmd>.*?)\s*-->")
_CLOSE = re.compile(r"<!--\s*/docs-check\s*-->")
_NUMBER = re.compile(r"(?<![\w.\-])-?(?:\d+(?:\.\d+)?|\.\d+)(?:[eE][-+]?\d+)?(?![\w])(?!\.\d)")
_COMMENT = re.compile(r"<!--.*?-->", re.S)
_CODE = re.compile(r"`[^`\n]*(?:\n[^`\n]+)?`")
_RANGE = re.compile(
    r"(?<![\w.\-])(?P<low>-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)\s*(?:-|–|to)\s*"
    r"(?P<high>\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(?![\w])(?!\.\d)"
)

# The rule's exemptions (module docstring): what is blanked before strays are counted.
_REGION = re.compile(r"<!--\s*docs-(?P<kind>check|inputs)\b.*?<!--\s*/docs-(?P=kind)\s*-->", re.S)
_FENCE = re.compile(r"^ *(```|~~~).*?^ *\1", re.S | re.M)
_INDENTED = re.compile(r"(?:^[ \t]*\n)((?:(?: {4}|\t).*\n|[ \t]*\n)+)", re.M)
_LINK = re.compile(r"\]\([^)]*\)|<?https?://[^\s>]+>?|\[\d+(?:\s*[,–-]\s*\d+)*\]")
_HEADING = re.compile(r"^#+ .*$|^\s*\d+[.)](?=\s)", re.M)
_NOTATION = re.compile(r"\^\{?-?\d+\}?|(?<![\w(])\(\d{1,2}\)(?![\w)])")
_DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b|\b\d{1,2}:\d{2}(?::\d{2})?\b")
_LABEL_NUM = r"\(?-?(?:\d+(?:\.\d+)*|\.\d+)[a-z]?\)?"
_LABEL = re.compile(
    r"(?<![\w-])(?:eqs?\.|Eqs?\.|[Ee]quations?|Figs?\.|Figures?|§|Remarks?|Tables?|"
    r"Sections?|Theorems?|Lemmas?|Assumptions?|[Ss]teps?|[Ii]ssues?|#|[Rr]obots?|"
    r"[Ff]ollowers?|[Oo]rders?|[Rr]ows?|[Cc]olumns?|"
    r"Python|QEMU|FMI|ROS|Debian|Linux|glibc|MISRA C:|[Vv]ersion)"
    rf"\s*{_LABEL_NUM}(?:\s*(?:–|—|-|,|and|or|to|&|/)\s*{_LABEL_NUM})*"
)
# Inputs recurring across the docs (rule 5): each phrase is a regular expression.
INPUT_PHRASES = (
    r"\b1 ms\b",  # the paper's control period (§4)
    r"\b1 kHz\b",  # the same as a rate
    r"\b20 s\b",  # the paper's horizon (§4)
    r"\b2[ -](?:cores?|vCPUs)\b",  # the machine the budget is set for
    r"\b[Ee]xits?(?: status| code)?:?\s*\d+\b|\brc \d+\b",
    r"\b95 %",  # the level of every interval
)
_INPUT = re.compile("|".join(f"(?:{p})" for p in INPUT_PHRASES))


class BlockError(ValueError):
    """A malformed block (``str()`` names the file and the line)."""


@dataclasses.dataclass(frozen=True)
class Number:
    """A number of a text: its value, its literal and its line (1-based)."""

    value: float
    text: str
    line: int
    high: float | None = None  # the upper end of a range ``LOW - HIGH`` (``ranges`` blocks)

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
    ranges: bool = False
    alone: bool = False


def _blank(m: re.Match[str]) -> str:
    return re.sub(r"[^\n]", " ", m.group())


def numbers_of(text: str, first_line: int = 1, *, ranges: bool = False) -> list[Number]:
    """The numbers of ``text`` (module docstring), with their lines; with ``ranges``, a
    range ``LOW - HIGH`` is one number."""
    blanked = _COMMENT.sub(_blank, text)
    blanked = _CODE.sub(_blank, blanked)
    found: list[tuple[int, Number]] = []
    if ranges:
        for m in _RANGE.finditer(blanked):
            line = first_line + blanked.count("\n", 0, m.start())
            low, high = float(m.group("low")), float(m.group("high"))
            found.append((m.start(), Number(low, m.group("low"), line, high)))
        blanked = _RANGE.sub(_blank, blanked)
    found += [
        (
            m.start(),
            Number(float(m.group()), m.group(), first_line + blanked.count("\n", 0, m.start())),
        )
        for m in _NUMBER.finditer(blanked)
    ]
    return [n for _, n in sorted(found, key=lambda pair: pair[0])]


def strays_of(text: str) -> list[Number]:
    """The numbers of a Markdown text that the rule (module docstring) wants in a block
    but that are in none."""
    for rx in (
        _REGION,
        _FENCE,
        _COMMENT,
        _INDENTED,
        _CODE,
        _LINK,
        _HEADING,
        _DATE,
        _LABEL,
        _NOTATION,
    ):
        text = rx.sub(_blank, text)
    text = _INPUT.sub(_blank, text)
    return numbers_of(text)


def stray_problems(files: list[Path]) -> tuple[list[str], list[str]]:
    """(problems, listing): a problem for each file that holds a stray (or an unclosed
    docs-inputs region), and one listing line per stray."""
    problems: list[str] = []
    listing: list[str] = []
    for path in files:
        text = path.read_text(encoding="utf-8")
        found = strays_of(text)
        name = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)
        lines = text.splitlines()
        listing += [f"{name}:{n.line}: {n.text}: {lines[n.line - 1].strip()[:120]}" for n in found]
        opened = len(re.findall(r"<!--\s*docs-inputs\b", text))
        closed = len(re.findall(r"<!--\s*/docs-inputs\s*-->", text))
        if opened != closed or re.search(r"<!--\s*docs-inputs\s*(?::\s*)?-->", text):
            problems.append(
                f"{name}: {opened} docs-inputs region(s) opened, {closed} closed; each is "
                "<!-- docs-inputs: REASON --> ... <!-- /docs-inputs -->, with its reason"
            )
        if found:
            problems.append(
                f"{name}:{found[0].line}: {len(found)} number(s) outside any docs-check block "
                f"(the first: {found[0].text}); put each in a block whose command prints it, "
                "or in a docs-inputs region if it is an input "
                "(tests/docs_check.py --strays lists them)"
            )
    return problems, listing


@dataclasses.dataclass(frozen=True)
class Options:
    """The options of a block's opening marker (module docstring)."""

    tol: float = DEFAULT_TOL
    slow: bool = False
    timeout: float | None = None
    ranges: bool = False
    alone: bool = False


_FLAGS = ("slow", "ranges", "alone")


def _options(raw: str, where: str) -> Options:
    values: dict[str, object] = {}
    for word in raw.split():
        key, _, value = word.partition("=")
        try:
            if key in ("tol", "timeout") and value:
                values[key] = float(value)
            elif key in _FLAGS and not value:
                values[key] = True
            else:
                raise ValueError(word)
        except ValueError:
            msg = f"{where}: unknown option {word!r} (tol=REL, slow, ranges, alone, timeout=S)"
            raise BlockError(msg) from None
    options = Options(**values)  # type: ignore[arg-type]
    if not (math.isfinite(options.tol) and options.tol >= 0):
        raise BlockError(f"{where}: tol must be a finite number >= 0, got {options.tol}")
    return options


def blocks_of(path: Path) -> list[Block]:
    """The docs-check blocks of the Markdown file ``path``."""
    text = path.read_text(encoding="utf-8")
    # markers inside code blocks are examples of the form, not blocks
    search = _INDENTED.sub(_blank, _FENCE.sub(_blank, text))
    out: list[Block] = []
    pos = 0
    while True:
        m = _OPEN.search(search, pos)
        if m is None:
            stray = _CLOSE.search(search, pos)
            if stray is not None:
                line = text.count("\n", 0, stray.start()) + 1
                raise BlockError(f"{path}:{line}: a closing docs-check marker without an opening")
            return out
        line = text.count("\n", 0, m.start()) + 1
        where = f"{path}:{line}"
        end = _CLOSE.search(search, m.end())
        if end is None:
            raise BlockError(f"{where}: no closing <!-- /docs-check --> after this block")
        inner = _OPEN.search(search, m.end(), end.start())
        if inner is not None:
            raise BlockError(f"{where}: a block opens inside it, before its closing marker")
        command = m.group("cmd").strip()
        if not command:
            raise BlockError(f"{where}: the block names no command")
        opts = _options(m.group("opts"), where)
        body = text[m.end() : end.start()]
        first = line + text.count("\n", m.start(), m.end())
        timeout = opts.timeout
        out.append(
            Block(
                path,
                line,
                command,
                opts.tol,
                opts.slow,
                timeout if timeout is not None else (SLOW_TIMEOUT if opts.slow else FAST_TIMEOUT),
                tuple(numbers_of(body, first, ranges=opts.ranges)),
                opts.ranges,
                opts.alone,
            )  # fmt: skip
        )
        pos = end.end()


def matches(doc: Number, printed: float, tol: float) -> bool:
    """Whether the doc's number is the printed one (module docstring)."""
    if math.isnan(printed):
        return False
    if doc.high is not None:
        low, high = sorted((doc.value, doc.high))
        return low - tol * abs(low) <= printed <= high + tol * abs(high)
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
        expected = number.text if number.high is None else f"{number.text} - {number.high:g}"
        problems.append(
            f"{block.path.relative_to(ROOT) if block.path.is_relative_to(ROOT) else block.path}:"
            f"{number.line}: expected {expected} (the doc), printed {shown} nearest "
            f"(tol {block.tol:g}; command of line {block.line}: {block.command})"
        )
    return problems


def scratch_root(folder: Path, root: Path = ROOT) -> Path:
    """``folder`` made a stand-in for the repository ``root``: a symbolic link to each of
    the root's entries except the output folders (:data:`OUTPUT_NAMES`)."""
    for entry in sorted(os.listdir(root)):
        if entry not in OUTPUT_NAMES:
            (folder / entry).symlink_to(root / entry)
    return folder


def _tracked(root: Path = ROOT) -> list[str]:
    """The repository's tracked files (none outside a git checkout)."""
    try:
        res = subprocess.run(
            ["git", "ls-files", "-z"], cwd=root, capture_output=True, text=True, timeout=60
        )
    except (OSError, subprocess.TimeoutExpired):
        return []
    return res.stdout.split("\0")[:-1] if res.returncode == 0 else []


def repository_state(tracked: list[str], root: Path = ROOT) -> dict[str, object]:
    """What a block must not change: the size and modification time of each tracked file,
    and the names in each folder holding tracked files (the root included), but for
    caches (names starting with a dot, ``__pycache__``)."""
    state: dict[str, object] = {}
    folders = {root}
    for rel in tracked:
        path = root / rel
        folders.add(path.parent)
        try:
            st = path.lstat()
            state[rel] = (st.st_mtime_ns, st.st_size)
        except OSError:
            state[rel] = None
    for folder in folders:
        try:
            names = os.listdir(folder)
        except OSError:
            names = []
        kept = sorted(n for n in names if not n.startswith(".") and n != "__pycache__")
        state[f"{folder.relative_to(root).as_posix()}/"] = tuple(kept)
    return state


def changed_paths(before: dict[str, object], after: dict[str, object]) -> list[str]:
    """The tracked files and folders whose state differs (new names listed as ``DIR/NAME``)."""
    out: list[str] = []
    for key in sorted(before.keys() | after.keys()):
        old, new = before.get(key), after.get(key)
        if old == new:
            continue
        if key.endswith("/") and isinstance(old, tuple) and isinstance(new, tuple):
            prefix = "" if key == "./" else key
            out += [f"{prefix}{n}" for n in sorted(set(new) ^ set(old))]
        else:
            out.append(key)
    return out


def run_command(command: str, timeout: float, cwd: Path = ROOT) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of ``bash -c command`` in ``cwd``."""
    try:
        res = subprocess.run(
            ["bash", "-c", command], cwd=cwd, capture_output=True, text=True, timeout=timeout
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


def check(
    files: list[Path],
    *,
    slow: bool,
    quiet: bool = False,
    jobs: int = 1,
    root: Path = ROOT,
    save: Path | None = None,
) -> tuple[int, list[str]]:
    """(blocks run, problems) for ``files``; the slow blocks only when ``slow``; up to
    ``jobs`` files' commands at once, the ``alone`` commands one by one afterwards; the
    commands run as from ``root`` (the repository) and may not write in it; with ``save``,
    each command's output is written there (:func:`save_output`)."""
    with tempfile.TemporaryDirectory(prefix="formation-docs-check-") as scratch:
        cwd = scratch_root(Path(scratch), root)
        return _check(files, slow=slow, quiet=quiet, cwd=cwd, jobs=jobs, root=root, save=save)


def save_output(folder: Path, block: Block, rc: int, out: str, err: str) -> Path:
    """``folder/FILE-LINE.txt``: the command of ``block`` (the first naming it), its exit
    status, standard output and standard error."""
    path = folder / f"{block.path.stem}-{block.line}.txt"
    text = f"$ {block.command}\n# exit {rc}\n# stdout\n{out}\n# stderr\n{err}"
    path.write_text(text, encoding="utf-8")
    return path


def _lanes(blocks: list[Block]) -> tuple[list[list[str]], list[str]]:
    """The commands of ``blocks``, each once: per file (in order) those that may run beside
    others, then those of an ``alone`` block (a timing), which run with nothing beside."""
    alone = list(dict.fromkeys(b.command for b in blocks if b.alone))
    lanes: dict[Path, list[str]] = {}
    seen = set(alone)
    for b in blocks:
        if b.command not in seen:
            seen.add(b.command)
            lanes.setdefault(b.path, []).append(b.command)
    return list(lanes.values()), alone


def _check(
    files: list[Path],
    *,
    slow: bool,
    quiet: bool,
    cwd: Path,
    jobs: int,
    root: Path,
    save: Path | None,
) -> tuple[int, list[str]]:
    blocks = [b for path in files for b in blocks_of(path) if slow or not b.slow]
    found: dict[int, list[str]] = {}
    tracked = _tracked(root)
    printing = threading.Lock()

    def say(line: str, stream: TextIO = sys.stdout) -> None:
        if not quiet:
            with printing:
                print(f"docs-check: {line}", file=stream, flush=True)

    def run(command: str) -> None:
        first = next(b for b in blocks if b.command == command)
        where = f"{first.path.name}:{first.line}"
        say(f"{where}: {command}")
        before, start = repository_state(tracked, root), time.monotonic()
        rc, out, err = run_command(command, first.timeout, cwd)
        wrote = changed_paths(before, repository_state(tracked, root))
        if wrote:
            shown = ", ".join(wrote[:5]) + (" ..." if len(wrote) > 5 else "")
            rc, err = rc or 1, f"it wrote in the repository: {shown}; write under /tmp instead"
        say(f"{where}: done in {time.monotonic() - start:.0f} s (exit {rc})")
        if save is not None:
            save_output(save, first, rc, out, err)
        for i, block in enumerate(blocks):
            if block.command != command:
                continue
            if rc != 0:
                tail = err.strip().splitlines()[-1:] or ["no output"]
                found[i] = [
                    f"{block.path}:{block.line}: the command failed (exit {rc}): {command}: "
                    f"{tail[0]}"
                ]
            else:
                found[i] = compare(block, [n.value for n in numbers_of(out)])
            for line in found[i]:  # as they come: a long run shows them before its end
                say(line, sys.stderr)

    def run_lane(commands: list[str]) -> None:
        for command in commands:
            run(command)

    lanes, alone = _lanes(blocks)
    if jobs > 1 and len(lanes) > 1:
        with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            for done in [pool.submit(run_lane, lane) for lane in lanes]:
                done.result()  # each command has its timeout (run_command)
    else:
        run_lane([c for lane in lanes for c in lane])
    for command in alone:
        run(command)
    return len(blocks), [line for i in sorted(found) for line in found[i]]


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="docs_check", description="re-run the commands behind the numbers of the docs"
    )
    parser.add_argument(
        "files", nargs="*", help="Markdown files or folders (default: README.md docs)"
    )
    parser.add_argument("--slow", action="store_true", help="also run the blocks marked slow")
    parser.add_argument(
        "--jobs",
        type=_jobs,
        default=len(os.sched_getaffinity(0)),
        metavar="N",
        help="run up to N files' commands at once (default: the usable cores); "
        "the commands of an `alone` block (timings) run with nothing beside them",
    )
    parser.add_argument(
        "--save",
        type=Path,
        metavar="DIR",
        help="write each command's output to DIR/FILE-LINE.txt (DIR is created)",
    )
    parser.add_argument("--list", action="store_true", help="list the blocks, run nothing")
    parser.add_argument(
        "--strays",
        action="store_true",
        help="list the numbers outside any block (the rule of tests/docs_check.py), run nothing",
    )
    args = parser.parse_args(argv)
    try:
        files = markdown_files(args.files or list(DEFAULT_FILES))
        stray, listing = stray_problems(files)
        if args.strays:
            print("\n".join(listing + stray))
            print(f"docs-check: {len(listing)} numbers outside blocks, in {len(stray)} file(s)")
            return 1 if stray else 0
        if args.list:
            for path in files:
                for b in blocks_of(path):
                    flag = " (slow)" if b.slow else ""
                    print(f"{path}:{b.line}: {len(b.numbers)} numbers{flag}: {b.command}")
            return 0
        if args.save is not None:
            args.save.mkdir(parents=True, exist_ok=True)
        ran, problems = check(files, slow=args.slow, jobs=args.jobs, save=args.save)
    except (BlockError, OSError) as exc:
        print(f"docs-check: error: {exc}", file=sys.stderr)
        return 2
    for line in stray:
        print(f"docs-check: {line}", file=sys.stderr)
    print(
        f"docs-check: {ran} blocks, {len(problems)} mismatches, "
        f"{len(stray)} file(s) with numbers outside blocks"
    )
    return 1 if problems or stray else 0


if __name__ == "__main__":
    sys.exit(main())
