"""Building the export: its own Makefile, the Cortex-M4F flags, section sizes.

The export compiles with the strict flags of
:func:`~runtime.ccode.reals.strict_flags` on the host and, for a
single-precision FPU, with :data:`CORTEX_M4_CFLAGS`; :func:`section_sizes`
reads the footprint (text, data, bss) of a build.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.ccode.compiler import CompileError, find_compiler


def make(
    folder: Path,
    *targets: str,
    build: str = "build",
    variables: Mapping[str, str] | None = None,
    timeout: float = 300,
) -> str:
    """Run the export's Makefile in ``folder`` (``make -C folder BUILD=build ...``).

    Raises :class:`CompileError` with the compiler's first error line on failure.
    """
    make_exe = shutil.which("make")
    if make_exe is None:
        raise CompileError("'make' not found on PATH")
    variables = dict(variables or {})
    if "CC" not in variables and "CROSS_COMPILE" not in variables:
        find_compiler("gcc")
    cmd = [make_exe, "-s", "-C", str(folder), f"BUILD={build}"]
    cmd += [f"{k}={v}" for k, v in variables.items()]
    cmd += list(targets)
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise CompileError(f"make {' '.join(targets)} timed out") from exc
    if proc.returncode != 0:
        out = proc.stderr + proc.stdout
        lines = [ln for ln in out.splitlines() if "error" in ln or "warning" in ln]
        raise CompileError(f"make {' '.join(targets)} failed: {(lines or [out.strip()])[0]}")
    return proc.stdout


#: Flags of the Cortex-M4F build (float export): Debian's arm-none-eabi-gcc.
CORTEX_M4_CFLAGS = (
    "-Os -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard "
    "-ffunction-sections -fdata-sections"
)
#: Link flags of a bare-metal image (newlib-nano, no syscalls, unused sections dropped).
CORTEX_M4_LDFLAGS = "--specs=nano.specs --specs=nosys.specs -Wl,--gc-sections"
#: Seconds ``size`` may take to read an object or image.
SIZE_SECONDS = 60.0


def section_sizes(path: Path, size_tool: str = "size") -> dict[str, dict[str, int]]:
    """``{object or file: {"text", "data", "bss"}}`` from Berkeley-format ``size`` output."""
    exe = shutil.which(size_tool)
    if exe is None:
        raise FormationError(f"{size_tool!r} not found on PATH")
    try:
        proc = subprocess.run(
            [exe, str(path)], capture_output=True, text=True, check=False, timeout=SIZE_SECONDS
        )
    except subprocess.TimeoutExpired:
        raise FormationError(f"{size_tool} {path}: no answer within {SIZE_SECONDS:g} s") from None
    if proc.returncode != 0:
        raise FormationError(f"{size_tool} {path}: {proc.stderr.strip()}")
    out: dict[str, dict[str, int]] = {}
    for line in proc.stdout.splitlines()[1:]:
        parts = line.split(None, 5)
        if len(parts) == 6:
            name = parts[5].split(" (ex ")[0]
            out[name] = {"text": int(parts[0]), "data": int(parts[1]), "bss": int(parts[2])}
    return out
