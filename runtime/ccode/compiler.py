"""Compile and run the generated C: the strict-warnings build, the self-test, a .so for ctypes.

Every build uses :func:`runtime.ccode.reals.model_flags`: CasADi's own test
flags ``-std=c99 -pedantic -Wall -Wextra -Werror``; a float build adds
``-Wdouble-promotion`` and ``-Wfloat-conversion``, so any arithmetic still done
in double (a double literal, ``sin`` instead of ``sinf``) fails the build. A failing compile is
reported as one line: the compiler's first error with its file and line.

The generated ``c/`` folder holds the library sources (every ``*.c`` but
``selftest.c``), their headers and the self-test main ``selftest.c``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.ccode.reals import model_flags

__all__ = [
    "CompileError",
    "SelftestResult",
    "compile_and_run_selftest",
    "compile_shared",
    "find_compiler",
    "library_sources",
]

SELFTEST_SOURCE = "selftest.c"
_TIMEOUT_S = 120


class CompileError(FormationError):
    """The C compiler or linker rejected the generated code."""


@dataclass(frozen=True)
class SelftestResult:
    """A self-test run that passed: its executable and what it printed."""

    executable: Path
    stdout: str


def find_compiler(name: str = "gcc") -> str:
    """The full path of C compiler ``name``; FormationError if it is not on PATH."""
    path = shutil.which(name)
    if path is None:
        raise FormationError(f"C compiler {name!r} not found on PATH")
    return path


def library_sources(c_dir: Path) -> list[Path]:
    """The library's C sources in ``c_dir``: every ``*.c`` except the self-test, sorted."""
    sources = sorted(p for p in Path(c_dir).glob("*.c") if p.name != SELFTEST_SOURCE)
    if not sources:
        raise FormationError(f"{c_dir}: no C sources to compile")
    return sources


def _first_error(output: str) -> str:
    """The first error line of compiler/linker output (or its first line)."""
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    for pattern in (r"\berror\b", r"undefined reference", r"\bwarning\b"):
        for line in lines:
            if re.search(pattern, line):
                return line
    return lines[0] if lines else "(no output)"


def run_compiler(command: Sequence[str], what: str) -> None:
    """Run a compiler command; :class:`CompileError` naming ``what`` and the first error line."""
    try:
        proc = subprocess.run(
            list(command), capture_output=True, text=True, timeout=_TIMEOUT_S, check=False
        )
    except subprocess.TimeoutExpired as exc:
        raise CompileError(f"{what}: compiler timed out after {_TIMEOUT_S} s") from exc
    if proc.returncode != 0:
        raise CompileError(f"{what} failed: {_first_error(proc.stderr + proc.stdout)}")


def _compile(
    c_dir: Path,
    sources: Sequence[Path],
    output: Path,
    *,
    real: str,
    compiler: str,
    extra_flags: Sequence[str],
    what: str,
) -> Path:
    cc = find_compiler(compiler)
    command = [
        cc,
        *model_flags(real),
        "-O2",
        *extra_flags,
        "-I",
        str(c_dir),
        *(str(s) for s in sources),
        "-o",
        str(output),
        "-lm",
    ]
    run_compiler(command, what)
    return output


def compile_and_run_selftest(
    c_dir: Path,
    *,
    real: str,
    compiler: str = "gcc",
    extra_flags: Sequence[str] = (),
    build_dir: Path | None = None,
) -> SelftestResult:
    """Compile the library and ``selftest.c`` with strict warnings, then run the self-test.

    The build goes into ``build_dir`` (a fresh temporary folder if ``None``;
    the executable stays there). Raises :class:`CompileError` if the build
    fails and :class:`FormationError` if the self-test reports a mismatch.
    """
    c_dir = Path(c_dir)
    selftest = c_dir / SELFTEST_SOURCE
    if not selftest.is_file():
        raise FormationError(f"{c_dir}: no {SELFTEST_SOURCE}")
    out_dir = (
        Path(build_dir) if build_dir is not None else Path(tempfile.mkdtemp(prefix="selftest-"))
    )
    exe = _compile(
        c_dir,
        [*library_sources(c_dir), selftest],
        out_dir / "selftest",
        real=real,
        compiler=compiler,
        extra_flags=extra_flags,
        what=f"compiling the {real} self-test in {c_dir}",
    )
    try:
        proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        raise FormationError(f"self-test {exe} timed out after {_TIMEOUT_S} s") from exc
    if proc.returncode != 0:
        lines = (proc.stdout + proc.stderr).splitlines()
        first = next((line for line in lines if line.strip()), "(no output)")
        raise FormationError(f"self-test {c_dir} ({real}) failed: {first}")
    return SelftestResult(exe, proc.stdout)


def compile_shared(
    c_dir: Path,
    output: Path,
    *,
    real: str,
    compiler: str = "gcc",
    extra_flags: Sequence[str] = (),
) -> Path:
    """Build the library sources of ``c_dir`` into the shared object ``output`` (for ctypes)."""
    c_dir = Path(c_dir)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    return _compile(
        c_dir,
        library_sources(c_dir),
        output,
        real=real,
        compiler=compiler,
        extra_flags=["-shared", "-fPIC", *extra_flags],
        what=f"building {output.name} from {c_dir}",
    )
