"""Static analysis of the exported library: MISRA C:2012 (cppcheck) and clang-tidy.

:func:`findings` runs ``cppcheck --addon=misra`` and ``clang-tidy`` (checks
:data:`TIDY_CHECKS`) over the library's C (``fsmc_controller.c``, which includes
``fsmc_controller.h``, and the model's CasADi C) and returns every finding with
its rule and location (file and enclosing function). The deviation record of the
export (:mod:`runtime.export.deviations`) lists each one with why it is safe; the
tests compare the two.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

TIDY_CHECKS = "-*,bugprone-*,cert-*,clang-analyzer-*"
TOOLS = ("cppcheck", "clang-tidy")
_FINDING = re.compile(r"^(?P<file>[^:\s]+):(?P<line>\d+):\d+: \w+: .*\[(?P<rule>[\w.-]+)\]\Z")
_FUNCTION = re.compile(r"^(?:static\s+)?[A-Za-z_][\w\s\*]*?\b([A-Za-z_]\w*)\s*\(")


@dataclass(frozen=True, order=True)
class Finding:
    """One finding: tool, rule, file and the function it is in (``(file scope)`` outside)."""

    tool: str
    rule: str
    file: str
    function: str


def enclosing_functions(text: str) -> list[str]:
    """For every line (1-based index - 1) of a C file, the function it lies in."""
    out: list[str] = []
    current = "(file scope)"
    depth = 0
    pending = current
    for line in text.splitlines():
        if line.lstrip().startswith(("#", 'extern "C"', "} /* extern")) or line.strip() == "}":
            if line.strip() != "}" or depth == 0:
                out.append("(file scope)")
                continue
        if depth == 0:
            m = _FUNCTION.match(line)
            if m and not line.rstrip().endswith(";"):
                pending = m.group(1)
            if "{" in line and pending != "(file scope)":
                current = pending
        out.append(current if depth > 0 or "{" in line else "(file scope)")
        depth += line.count("{") - line.count("}")
        if depth <= 0:
            depth = 0
            current = "(file scope)"
            if line.rstrip().endswith(";") or line.strip() == "}":
                pending = "(file scope)"
    return out


def library_sources(folder: Path) -> list[str]:
    """The library's C files of an export folder (controller and model C)."""
    return sorted(
        p.name
        for p in folder.glob("*.c")
        if p.name.startswith("fsmc_")
        and (p.name == "fsmc_controller.c" or p.name.endswith("_casadi.c"))
    )


def _run(cmd: list[str], folder: Path) -> str:
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=600)
    return proc.stdout + proc.stderr


def findings(folder: Path) -> Counter[Finding]:
    """Every finding of both tools over the library in ``folder``, counted."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        raise FileNotFoundError(", ".join(missing))
    sources = library_sources(folder)
    raw = {
        "cppcheck": _run(
            ["cppcheck", "--addon=misra", "--std=c99", "-q", "--template=gcc", *sources],
            folder,
        ),
        "clang-tidy": _run(
            ["clang-tidy", f"-checks={TIDY_CHECKS}", *sources, "--", "-std=c99", "-I."],
            folder,
        ),
    }
    funcs = {s: enclosing_functions((folder / s).read_text(encoding="utf-8")) for s in sources}
    funcs["fsmc_controller.h"] = enclosing_functions(
        (folder / "fsmc_controller.h").read_text(encoding="utf-8")
    )
    out: Counter[Finding] = Counter()
    for tool, text in raw.items():
        for line in text.splitlines():
            m = _FINDING.match(line.strip())
            if not m:
                continue
            name = Path(m.group("file")).name
            lines = funcs.get(name)
            where = lines[int(m.group("line")) - 1] if lines else "(file scope)"
            rule = m.group("rule").replace("misra-c2012-", "MISRA C:2012 ")
            out[Finding(tool, rule, name, where)] += 1
    return out
