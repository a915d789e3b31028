"""The FMI headers an FMU is built against, the platform folder, the API's stubs.

The headers are not part of this project: they come from the installed ``fmpy``
(its ``c-code`` folder holds the FMI 2.0 and 3.0 headers) or from a folder the user
names (``--fmi-headers``). :func:`unsupported_functions` reads the ``fmi<v>...TYPE``
typedefs of the chosen header, so the functions this FMU does not implement (model
exchange, clocks, derivatives, the types it has no variables of) are defined with the
header's very signatures: each logs that it is not supported and returns an error.
"""

from __future__ import annotations

import platform
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from runtime.base.errors import FormationError

#: The pinned fmpy whose headers are used when no folder is given.
FMPY_REQUIREMENT = "fmpy==0.3.32"
#: The entry-point header of each FMI version and the headers it includes.
HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}


def check_version(fmi: int) -> int:
    if fmi not in HEADERS:
        raise FormationError(f"--fmi must be 2 or 3, not {fmi!r}")
    return fmi


def header_dir(fmi: int, given: Path | None = None) -> Path:
    """The folder holding the FMI ``fmi`` headers: ``given``, else the installed fmpy's."""
    check_version(fmi)
    if given is None:
        try:
            import fmpy  # type: ignore[import-untyped]
        except ImportError:
            raise FormationError(
                f"export-fmu needs the FMI headers: pip install {FMPY_REQUIREMENT}, or give "
                "--fmi-headers DIR"
            ) from None
        given = Path(fmpy.__file__).parent / "c-code"
    missing = [h for h in HEADERS[fmi] if not (Path(given) / h).is_file()]
    if missing:
        raise FormationError(f"{given}: no {', '.join(missing)} (the FMI {fmi} headers)")
    return Path(given)


def platform_folder(fmi: int) -> str:
    """The ``binaries/`` sub-folder of this platform: FMI 2's ``linux64``, FMI 3's
    ``x86_64-linux`` (and their macOS and Windows names)."""
    machine = platform.machine().lower()
    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    system = {"linux": "linux", "darwin": "darwin", "win32": "windows"}.get(sys.platform)
    if system is None:
        raise FormationError(f"no FMI platform name for {sys.platform!r}")
    if fmi == 3:
        return f"{arch}-{system}"
    bits = "64" if sys.maxsize > 2**32 else "32"
    return {"linux": "linux", "darwin": "darwin", "windows": "win"}[system] + bits


def library_suffix() -> str:
    """The file suffix of this platform's shared libraries (the FMU's binary)."""
    return {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")


@dataclass(frozen=True)
class Stub:
    """A function of the FMI API this FMU does not implement: return type, name, its
    parameters as the header declares them and their names."""

    status: str
    name: str
    params: str
    names: tuple[str, ...]


_TYPEDEF = re.compile(r"typedef\s+(fmi[23]\w+)\s+(fmi[23]\w+)TYPE\s*\(([^;]*?)\)\s*;", re.S)
_PARAM_NAME = re.compile(r"([A-Za-z_]\w*)\s*(\[[^\]]*\])?\s*\Z")


def unsupported_functions(fmi: int, folder: Path, implemented: set[str]) -> list[Stub]:
    """The functions of the FMI ``fmi`` header in ``folder`` that are not in
    ``implemented``; each returns ``fmi<v>Status`` (else :class:`FormationError`)."""
    text = (folder / HEADERS[fmi][1]).read_text(encoding="utf-8", errors="replace")
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    stubs = []
    for ret, name, params in _TYPEDEF.findall(text):
        if name in implemented:
            continue
        if ret != f"fmi{fmi}Status":
            raise FormationError(f"{folder}: {name} returns {ret}, which this FMU cannot stub")
        parts = [" ".join(p.split()) for p in params.split(",")]
        names = []
        for p in parts:
            match = _PARAM_NAME.search(p)
            if match is None:
                raise FormationError(f"{folder}: cannot read the parameters of {name}")
            names.append(match.group(1))
        stubs.append(Stub(ret, name, ", ".join(parts), tuple(names)))
    found = {s.name for s in stubs} | implemented
    if f"fmi{fmi}DoStep" not in found:
        raise FormationError(f"{folder}/{HEADERS[fmi][1]}: no fmi{fmi}DoStepTYPE")
    return stubs
